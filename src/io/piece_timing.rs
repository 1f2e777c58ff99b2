//! The timing of the Crazyflie export's pieces: durations whose floating-point sum, added in
//! file order as a loader adds them, is exactly the plan's N·dt (so `eval(N·dt)` of
//! crazyflie_py's `Trajectory` is inside it), and a one-piece plan split at dt/2 into two exact
//! pieces (a one-row CSV reads as a 1-D array in `numpy.loadtxt`, which breaks loaders that
//! iterate its rows).

use crate::io::crazyflie::Piece;

/// The pieces to write and their durations: `steps` pieces of `dt` (the last adjusted so the
/// sum is exact), or, for one piece when `split_single`, its two halves.
pub fn timed_pieces<const D: usize>(pieces: Vec<Piece<D>>, dt: f64, split_single: bool) -> Vec<(Piece<D>, f64)> {
    if pieces.len() == 1 && split_single {
        let (p, h) = (pieces[0], 0.5 * dt);
        let second = Piece {
            position: std::array::from_fn(|i| p.position[i] + h * (p.velocity[i] + 0.5 * p.accel[i] * h)),
            velocity: std::array::from_fn(|i| p.velocity[i] + p.accel[i] * h),
            accel: p.accel,
        };
        return vec![(p, h), (second, dt - h)];
    }
    let durations = exact_durations(pieces.len(), dt);
    pieces.into_iter().zip(durations).collect()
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
    fn one_piece_is_written_as_its_two_exact_halves() {
        let p = Piece { position: [1.0, 2.0], velocity: [0.5, -1.0], accel: [2.0, 4.0] };
        let out = timed_pieces(vec![p], 0.5, true);
        assert_eq!(out.len(), 2);
        assert_eq!((out[0].1, out[1].1), (0.25, 0.25));
        // The second half starts where the motion is at τ = 0.25: p + vτ + ½aτ².
        assert_eq!(out[1].0.position, [1.0 + 0.125 + 0.0625, 2.0 - 0.25 + 0.125]);
        assert_eq!(out[1].0.velocity, [1.0, 0.0]);
        assert_eq!(timed_pieces(vec![p], 0.5, false).len(), 1);
    }
}
