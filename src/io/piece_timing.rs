//! The timing of the Crazyflie export's pieces: durations whose floating-point sum, added in
//! file order as a loader adds them, is exactly the plan's N·dt (so `eval(N·dt)` of
//! crazyflie_py's `Trajectory` is inside it), and a one-piece plan split at dt/2 into two exact
//! pieces (a one-row CSV reads as a 1-D array in `numpy.loadtxt`, which breaks loaders that
//! iterate its rows): `io::crazyflie` writes them.

/// The state after `tau` seconds of a piece p + vτ + ½aτ² (its position by
/// `kinematics::position_after`'s order of operations, so a piece that starts there continues
/// the same motion): where the second half of a split piece begins.
pub fn advance<const D: usize>(p: [f64; D], v: [f64; D], a: [f64; D], tau: f64) -> ([f64; D], [f64; D]) {
    (crate::model::kinematics::position_after(p, v, a, tau), crate::model::kinematics::velocity_after(v, a, tau))
}

/// `n` durations of `dt` but the last, chosen so that their sum from the first is exactly
/// `n as f64 * dt` (the total the summary and the CSV's last time report).
pub fn exact_durations(n: usize, dt: f64) -> Vec<f64> {
    let mut out = vec![dt; n];
    if n < 2 {
        return out;
    }
    let total = n as f64 * dt;
    let before = out[..n - 1].iter().fold(0.0, |s, &d| s + d);
    let mut last = total - before;
    // before ≥ total/2 makes total − before exact (Sterbenz), so this settles at once; the walk is
    // a guard that the sum, not the formula, decides.
    for _ in 0..64 {
        let sum = before + last;
        if sum == total {
            break;
        }
        last = if sum < total { last.next_up() } else { last.next_down() };
    }
    out[n - 1] = last;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_durations_sum_to_n_dt_exactly_in_file_order() {
        for (n, dt) in [(24, 0.25), (20, 0.3), (31, 0.1), (3, 0.1), (2, 0.7), (1, 0.3), (30, 0.2), (7, 1.0 / 3.0)] {
            let d = exact_durations(n, dt);
            let sum = d.iter().fold(0.0, |s, &x| s + x);
            assert_eq!(sum, n as f64 * dt, "n = {n}, dt = {dt}");
            assert!(d[..n - 1].iter().all(|&x| x == dt) && (d[n - 1] - dt).abs() < 1e-12);
        }
        // The case: 0.2 added 30 times is 5.999999999999999, not 6.
        assert_ne!((0..30).fold(0.0, |s, _| s + 0.2), 6.0);
    }

    #[test]
    fn the_second_half_of_a_split_piece_starts_where_the_motion_is() {
        let (p, v) = advance([1.0, 2.0], [0.5, -1.0], [2.0, 4.0], 0.25);
        assert_eq!(p, [1.0 + 0.125 + 0.0625, 2.0 - 0.25 + 0.125]);
        assert_eq!(v, [1.0, 0.0]);
    }
}
