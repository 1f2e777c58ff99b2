//! The seed's starting point, generalised to be invariant under translation and mirroring; used
//! by the strategies and by the transcriptions' `initial_guess`.

use crate::model::kinematics::{CONTROL_DIM, POSITION, STATE_DIM};
use crate::model::problem::Problem;
use crate::model::trajectory::{control_index, state_index, variable_count};

/// The bang-bang starting point: X_k = x_0 for every k, U_k = s ⊙ accel for k < N/2 and
/// −s ⊙ accel for k ≥ N/2, where s_i = +1 if goal_i ≥ start_i and −1 otherwise (positions).
///
/// It depends only on the start state and the direction of the goal, so translating the problem
/// or mirroring an axis transforms the guess (and hence the solution) the same way. For a start
/// at the origin at rest with the goal in the positive quadrant it is the seed's X = 0, +accel.
pub fn bang_bang_guess(problem: &Problem) -> Vec<f64> {
    let n = problem.steps;
    let mut z = vec![0.0; variable_count(n)];
    for k in 0..=n {
        z[state_index(k)..state_index(k) + STATE_DIM].copy_from_slice(&problem.start);
    }
    let g = problem.guess_accel;
    let towards = |i: usize| if problem.goal[POSITION + i] >= problem.start[POSITION + i] { 1.0 } else { -1.0 };
    let s: [f64; CONTROL_DIM] = std::array::from_fn(towards);
    for k in 0..n {
        let sign = if k < n / 2 { 1.0 } else { -1.0 };
        let i = control_index(k);
        for c in 0..CONTROL_DIM {
            z[i + c] = sign * s[c] * g[c];
        }
    }
    z
}

#[cfg(test)]
pub(crate) mod tests {
    //! Also the translation and mirroring helpers the strategy's guess tests share.
    use super::*;
    use crate::model::clearance::Rect;

    /// The problem seen through x ↦ m ⊙ x + offset (m_i = ±1).
    pub(crate) fn transformed(p: &Problem, m: [f64; 2], offset: [f64; 2]) -> Problem {
        let point = |x: f64, i: usize| m[i] * x + offset[i];
        let state = |x: &[f64; 4]| [point(x[0], 0), point(x[1], 1), m[0] * x[2], m[1] * x[3]];
        let mut q = p.clone();
        q.start = state(&p.start);
        q.goal = state(&p.goal);
        q.obstacles = p
            .obstacles
            .iter()
            .map(|r| {
                let (a, b) = ([point(r.min[0], 0), point(r.min[1], 1)], [point(r.max[0], 0), point(r.max[1], 1)]);
                Rect { min: [a[0].min(b[0]), a[1].min(b[1])], max: [a[0].max(b[0]), a[1].max(b[1])] }
            })
            .collect();
        q
    }

    /// A stage-major z mapped through the same transform, entry by entry.
    pub(crate) fn transform_z(z: &[f64], n: usize, m: [f64; 2], offset: [f64; 2]) -> Vec<f64> {
        let mut out = z.to_vec();
        for k in 0..=n {
            let i = state_index(k);
            for c in 0..2 {
                out[i + c] = m[c] * z[i + c] + offset[c];
                out[i + 2 + c] = m[c] * z[i + 2 + c];
            }
            if k < n {
                let j = control_index(k);
                for c in 0..2 {
                    out[j + c] = m[c] * z[j + c];
                }
            }
        }
        out
    }

    pub(crate) fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= tol * (1.0 + x.abs()), "{what}: entry {i}: {x} vs {y}");
        }
    }

    #[test]
    fn bang_bang_guess_on_the_seed_is_x_zero_and_plus_then_minus_accel() {
        let p = Problem::seed();
        let z = bang_bang_guess(&p);
        for k in 0..=p.steps {
            assert_eq!(&z[state_index(k)..state_index(k) + 4], &[0.0; 4], "x_{k}");
        }
        for k in 0..p.steps {
            let want = if k < 10 { [1.5, 1.5] } else { [-1.5, -1.5] };
            assert_eq!(&z[control_index(k)..control_index(k) + 2], &want, "u_{k}");
        }
    }

    #[test]
    fn bang_bang_guess_is_invariant_under_translation_and_mirroring() {
        let mut p = Problem::seed();
        p.start = [1.0, -2.0, 0.5, -0.25];
        for (m, offset) in [
            ([1.0, 1.0], [100.0, -37.5]),
            ([-1.0, 1.0], [0.0, 0.0]),
            ([1.0, -1.0], [3.0, 4.0]),
            ([-1.0, -1.0], [-7.0, 2.0]),
        ] {
            let q = transformed(&p, m, offset);
            let want = transform_z(&bang_bang_guess(&p), p.steps, m, offset);
            assert_close(&bang_bang_guess(&q), &want, 1e-12, &format!("m = {m:?}, offset = {offset:?}"));
        }
        // Every state of the guess is the start state (velocity included).
        let z = bang_bang_guess(&p);
        assert_eq!(&z[state_index(p.steps)..state_index(p.steps) + 4], &p.start);
    }
}
