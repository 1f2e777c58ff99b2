//! The integrator-chain dynamics in `D` dimensions: the exact zero-order-hold discretisation
//! x_{k+1} = A x_k + B u_k of p^(order) = u over a step dt, for the chain of `order` links
//! (`kinematics::Input`: 2 the double integrator p'' = u, 3 jerk, 4 snap). The one place the
//! order enters the discrete dynamics: A's entries are dt^m/m! from each link to the links below
//! it, B's dt^(order−r)/(order−r)! into link r ([`crate::model::kinematics::taylor`]). Both are
//! functions of (order, dt) only, so a transcription with the step length as a variable builds
//! them from the same weights.
//!
//! The flat state layout is link-major (p_0..p_{D−1}, v_0..v_{D−1}, …), so A is
//! (order·D)² and B (order·D)×D; [`Dynamics::step`] evaluates the dense products column by
//! column, zeros included, in the order nalgebra's matrix–vector product does, so a planar
//! double-integrator step is bit for bit what the 4×4 nalgebra matrices gave.

use crate::model::kinematics::{Control, MAX_ORDER, State, taylor};

/// The exact zero-order-hold discretisation of p^(order) = u over one interval of length dt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics<const D: usize = 2> {
    order: usize,
    /// taylor[m] = dt^m / m!, m = 0..=MAX_ORDER.
    taylor: [f64; MAX_ORDER + 1],
    /// block[r][c]: A's coefficient from link c to link r of one axis (taylor[c − r], 0 below).
    block: [[f64; MAX_ORDER]; MAX_ORDER],
}

impl<const D: usize> Dynamics<D> {
    /// The chain of `order` links (2 to `MAX_ORDER`) over a step of `dt` seconds.
    pub fn new(order: usize, dt: f64) -> Dynamics<D> {
        assert!((1..=MAX_ORDER).contains(&order), "a state chain of 1 to {MAX_ORDER} links");
        let taylor = taylor(dt);
        let block = std::array::from_fn(|r| std::array::from_fn(|c| if c >= r { taylor[c - r] } else { 0.0 }));
        Dynamics { order, taylor, block }
    }

    /// Links of the chain.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Entry (row, col) of A in the flat layout: dt^m/m! from link c to link r = c − m of the
    /// same axis (m ≥ 0), else 0.
    #[inline]
    pub fn a(&self, row: usize, col: usize) -> f64 {
        let ((r, i), (c, j)) = ((row / D, row % D), (col / D, col % D));
        if i == j { self.block[r][c] } else { 0.0 }
    }

    /// Entry (row, col) of B: dt^(order−r)/(order−r)! from axis `col` of the input into link r
    /// of the same axis, else 0.
    #[inline]
    pub fn b(&self, row: usize, col: usize) -> f64 {
        let (r, i) = (row / D, row % D);
        if i == col { self.taylor[self.order - r] } else { 0.0 }
    }

    /// x_{k+1} = A x_k + B u_k, each product summed over the columns in order from the first
    /// (as nalgebra's gemv: `y = a_0·x_0`, then `y = a_j·x_j + y`, zeros included), then the
    /// two added.
    pub fn step(&self, x: &State<D>, u: &Control<D>) -> State<D> {
        debug_assert_eq!(x.order(), self.order, "a state of the dynamics' order");
        let mut next = State::zero(self.order);
        for r in 0..self.order {
            let into = self.taylor[self.order - r];
            let link = &mut next[r];
            for (i, out) in link.iter_mut().enumerate() {
                let mut ax = f64::NAN;
                for (c, xc) in x.links().iter().enumerate() {
                    for (j, &v) in xc.iter().enumerate() {
                        let a = if i == j { self.block[r][c] } else { 0.0 };
                        ax = if c == 0 && j == 0 { a * v } else { a * v + ax };
                    }
                }
                let mut bu = f64::NAN;
                for (j, &v) in u.iter().enumerate() {
                    let b = if i == j { into } else { 0.0 };
                    bu = if j == 0 { b * v } else { b * v + bu };
                }
                *out = ax + bu;
            }
        }
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_matches_constant_acceleration_kinematics() {
        let dt = 0.4;
        let dynamics = Dynamics::<2>::new(2, dt);
        let x = [[1.0, -2.0], [0.5, 3.0]].into();
        let u = [2.0, -1.0];
        let next = dynamics.step(&x, &u);
        let expected =
            [1.0 + 0.5 * dt + 0.5 * 2.0 * dt * dt, -2.0 + 3.0 * dt - 0.5 * dt * dt, 0.5 + 2.0 * dt, 3.0 - dt];
        for (i, (got, want)) in next.as_flattened().iter().zip(expected).enumerate() {
            assert!((got - want).abs() < 1e-15, "component {i}");
        }
    }

    #[test]
    fn the_matrices_are_the_double_integrators_in_any_dimension() {
        let dt = 0.5;
        let d = Dynamics::<3>::new(2, dt);
        // A = [[I, dt·I], [0, I]], B = [½dt²·I; dt·I], written out by hand.
        for row in 0..6 {
            for col in 0..6 {
                let want = match (row / 3, col / 3, row % 3 == col % 3) {
                    (_, _, false) | (1, 0, _) => 0.0,
                    (0, 1, true) => dt,
                    _ => 1.0,
                };
                assert_eq!(d.a(row, col), want, "A[{row}][{col}]");
            }
            for col in 0..3 {
                let want = if row % 3 != col {
                    0.0
                } else if row < 3 {
                    0.125
                } else {
                    dt
                };
                assert_eq!(d.b(row, col), want, "B[{row}][{col}]");
            }
        }
        let next = d.step(&[[1.0, 2.0, 3.0], [0.0, 1.0, -2.0]].into(), &[4.0, 0.0, 8.0]);
        assert_eq!(next, [[1.5, 2.5, 3.0], [2.0, 1.0, 2.0]].into());
    }

    /// The jerk and snap chains against their Taylor series written out per link.
    #[test]
    fn the_jerk_and_snap_steps_are_the_taylor_series_of_the_chain() {
        let dt = 0.5;
        let x = crate::model::kinematics::State::<1>::from_links(&[[1.0], [2.0], [3.0], [4.0]]);
        let u = [8.0];
        let next = Dynamics::<1>::new(4, dt).step(&x, &u);
        let (p, v, a, j, s) = (1.0, 2.0, 3.0, 4.0, 8.0);
        let want = [
            p + v * dt + a * dt * dt / 2.0 + j * dt.powi(3) / 6.0 + s * dt.powi(4) / 24.0,
            v + a * dt + j * dt * dt / 2.0 + s * dt.powi(3) / 6.0,
            a + j * dt + s * dt * dt / 2.0,
            j + s * dt,
        ];
        for (r, w) in want.iter().enumerate() {
            assert!((next[r][0] - w).abs() < 1e-14, "link {r}: {} vs {w}", next[r][0]);
        }
        let jerk = Dynamics::<1>::new(3, dt).step(&x.with_order(3), &u);
        let want = [p + v * dt + a * dt * dt / 2.0 + s * dt.powi(3) / 6.0, v + a * dt + s * dt * dt / 2.0, a + s * dt];
        for (r, w) in want.iter().enumerate() {
            assert!((jerk[r][0] - w).abs() < 1e-14, "jerk link {r}: {} vs {w}", jerk[r][0]);
        }
    }
}
