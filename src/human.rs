//! Numbers in human-readable messages (stderr lines, warnings, errors): fixed notation where it is
//! readable, exponent notation for very large or very small magnitudes, so that `1e200` never
//! prints as 201 digits and `3e-9` never prints as `0.0000`.
//!
//! Machine-readable outputs (CSV, JSON) do not use these: they keep every bit (`output::format_float`).

/// Magnitudes from here up are shown in exponent form.
pub(crate) const LARGE: f64 = 1e6;

/// A measured value rounded to `decimals` places, e.g. `fixed(0.123456, 4)` = `0.1235`.
///
/// Exponent form (`1.2346e200`, `3.0000e-9`, the same number of decimals in the mantissa) when
/// |x| ≥ 10⁶ or when the fixed form would round a non-zero value to zero. Zero (of either sign)
/// prints as `0.0000`, never `-0.0000`; NaN and infinities print as `NaN`, `inf`, `-inf`.
pub fn fixed(x: f64, decimals: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return format!("{:.*}", decimals, 0.0);
    }
    let smallest_shown = 0.5 * 10f64.powi(-(decimals.min(300) as i32));
    if x.abs() >= LARGE || x.abs() < smallest_shown { format!("{x:.decimals$e}") } else { format!("{x:.decimals$}") }
}

/// A value exactly as given (the shortest text that parses back to it), e.g. to echo a user's
/// input: `250`, `0.05`, `-1`, and in exponent form `1e200`, `1.5e-7` when |x| ≥ 10¹⁶ or
/// |x| < 10⁻⁵, where plain notation would spell out every zero.
pub fn exact(x: f64) -> String {
    if x.is_finite() && x != 0.0 && (x.abs() >= 1e16 || x.abs() < 1e-5) { format!("{x:e}") } else { format!("{x}") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_keeps_ordinary_numbers_and_switches_for_extremes() {
        assert_eq!(fixed(12.378874, 6), "12.378874");
        assert_eq!(fixed(0.00203, 5), "0.00203");
        assert_eq!(fixed(-3.25, 4), "-3.2500");
        assert_eq!(fixed(999_999.0, 1), "999999.0");
        assert_eq!(fixed(1e200, 4), "1.0000e200");
        assert_eq!(fixed(2.5e6, 4), "2.5000e6");
        assert_eq!(fixed(-1e-9, 4), "-1.0000e-9");
        assert_eq!(fixed(0.00004, 4), "4.0000e-5");
        assert_eq!(fixed(0.00005, 4), "0.0001", "rounds to a shown digit: stays fixed");
        assert_eq!(fixed(-0.0, 4), "0.0000");
        assert_eq!(fixed(f64::NAN, 4), "NaN");
    }

    #[test]
    fn exact_round_trips_and_is_short() {
        for x in [250.0, 0.05, -1.0, 1e200, 1.5e-7, 123456.789, -2.5e-300, 1e16, 9.999e15] {
            let text = exact(x);
            assert_eq!(text.parse::<f64>().unwrap(), x, "{text}");
            assert!(text.len() <= 24, "{text}");
        }
        assert_eq!(exact(250.0), "250");
        assert_eq!(exact(-1.0), "-1");
        assert_eq!(exact(1e200), "1e200");
        assert_eq!(exact(1.5e-7), "1.5e-7");
    }
}
