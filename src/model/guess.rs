//! The seed's starting point, generalised to be invariant under translation and mirroring; used
//! by the strategies and by the transcriptions' `initial_guess`.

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
        z[state_index(k)..state_index(k) + 4].copy_from_slice(&problem.start);
    }
    let g = problem.guess_accel;
    let towards = |i: usize| if problem.goal[i] >= problem.start[i] { 1.0 } else { -1.0 };
    let s = [towards(0), towards(1)];
    for k in 0..n {
        let sign = if k < n / 2 { 1.0 } else { -1.0 };
        let i = control_index(k);
        z[i] = sign * s[0] * g[0];
        z[i + 1] = sign * s[1] * g[1];
    }
    z
}
