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
