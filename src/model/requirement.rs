//! A requirement a run was asked to meet: a threshold, which side of it the measured value
//! must lie on, and whether it did. Pure data; the CLI decides what a failed one means for the
//! exit code.

/// Which way a requirement's measured value must lie relative to its threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// measured ≥ threshold (clearances).
    AtLeast,
    /// measured ≤ threshold (errors).
    AtMost,
}

impl Bound {
    pub(crate) fn symbol(self) -> &'static str {
        match self {
            Bound::AtLeast => ">=",
            Bound::AtMost => "<=",
        }
    }
}

/// One requirement the run was asked to meet, with what was measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Requirement {
    /// The requirement's name in the summary: `clearance`, `goal`, `goal_velocity`,
    /// `ensure_clearance`.
    pub name: &'static str,
    /// What asked for it: a flag (`--require-clearance`, `--require-goal`, `--strict`) or a key
    /// (`penalty.ensure_clearance`).
    pub asked_by: &'static str,
    pub threshold: f64,
    pub measured: f64,
    pub bound: Bound,
    /// The unit of threshold and measured value (`m`, `m/s`).
    pub unit: &'static str,
}

impl Requirement {
    /// Whether the measured value lies on the required side of the threshold. A NaN
    /// measurement never holds.
    pub fn held(&self) -> bool {
        match self.bound {
            Bound::AtLeast => self.measured >= self.threshold,
            Bound::AtMost => self.measured <= self.threshold,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requirements_hold_on_their_side_and_never_for_nan() {
        let r =
            |bound, measured| Requirement { name: "x", asked_by: "--x", threshold: 0.0, measured, bound, unit: "m" };
        assert!(r(Bound::AtLeast, 0.0).held());
        assert!(!r(Bound::AtLeast, -1e-12).held());
        assert!(r(Bound::AtLeast, f64::INFINITY).held());
        assert!(r(Bound::AtMost, 0.0).held());
        assert!(!r(Bound::AtMost, 1e-12).held());
        assert!(!r(Bound::AtLeast, f64::NAN).held());
        assert!(!r(Bound::AtMost, f64::NAN).held());
    }
}
