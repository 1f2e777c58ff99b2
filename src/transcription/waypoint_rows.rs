//! The tour's equality rows in either transcription, in any dimension `D`: each waypoint's
//! position (and its velocity when given) at its knot, then with `goal.hard` the whole terminal
//! state x_N = goal, one row per component, in this order, bounds [0, 0]. With jerk or snap input
//! and no `goal.hard`, the terminal acceleration (and jerk) a_N = `goal.acceleration` are such
//! rows too (the position and velocity stay the terminal cost's).
//!
//! A row is c = x_k[r·D + i] − target_i for link r (0: position, 1: velocity) of knot k. In
//! multiple shooting x_k is a variable: the row's Jacobian is one entry 1. In single shooting
//! x_k = A^k x_0 + Σ_{j<k} A^{k−1−j} B u_j is affine in the controls, so the row depends on
//! u_{j,i} (j < k, its own axis only) with the constant coefficient (A^{k−1−j} B)[r·D + i, i]
//! (for the double integrator dt²(k − j − ½) on a position, dt on a velocity). Either way the
//! rows are affine: they add nothing to the Hessian of the Lagrangian.

use crate::model::dynamics::Dynamics;
use crate::model::kinematics::{link, state_dim};
use crate::model::problem::Problem;
use crate::model::trajectory::state_index;

/// One pinned link of one knot: x_k's link `link` equals `target` (D rows).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pin<const D: usize> {
    knot: usize,
    link: usize,
    target: [f64; D],
}

/// The tour's rows of a problem (none without waypoints and `goal.hard`).
pub(crate) struct WaypointRows<const D: usize> {
    pins: Vec<Pin<D>>,
    /// Links of the problem's state chain (its stage layout).
    order: usize,
}

impl<const D: usize> WaypointRows<D> {
    pub(crate) fn new(problem: &Problem<D>) -> WaypointRows<D> {
        let mut pins = Vec::new();
        for w in &problem.waypoints {
            pins.push(Pin { knot: w.step, link: 0, target: w.position });
            if let Some(v) = w.velocity {
                pins.push(Pin { knot: w.step, link: 1, target: v });
            }
        }
        if problem.goal_hard {
            for (r, target) in problem.goal.links().iter().enumerate() {
                pins.push(Pin { knot: problem.steps, link: r, target: *target });
            }
        } else {
            // With jerk or snap input the plan ends exactly at the goal's acceleration (and
            // jerk): the vehicle hovers after the last piece, so its feed-forward acceleration
            // ends at `goal.acceleration` (0 by default), not near it.
            for (r, target) in problem.goal.links().iter().enumerate().skip(2) {
                pins.push(Pin { knot: problem.steps, link: r, target: *target });
            }
        }
        WaypointRows { pins, order: problem.order() }
    }

    /// Number of rows (D per pin).
    pub(crate) fn rows(&self) -> usize {
        D * self.pins.len()
    }

    /// Index in the stage vector of row `row`'s state component, and its target.
    fn component(&self, row: usize) -> (usize, f64) {
        let (pin, i) = (&self.pins[row / D], row % D);
        (state_index::<D>(self.order, pin.knot) + link(D, pin.link) + i, pin.target[i])
    }

    /// The rows' values at the stage vector `z` (the iterate of multiple shooting, the roll-out
    /// of single shooting).
    pub(crate) fn values(&self, z: &[f64], g: &mut [f64]) {
        for (row, g) in g.iter_mut().enumerate().take(self.rows()) {
            let (index, target) = self.component(row);
            *g = z[index] - target;
        }
    }

    /// Multiple shooting: one entry per row, on its state component; rows numbered from `first_row`.
    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        for row in 0..self.rows() {
            rows[row] = index(first_row + row);
            cols[row] = index(self.component(row).0);
        }
    }

    /// Multiple shooting's entries, all 1.
    pub(crate) fn jacobian_values(&self, values: &mut [f64]) {
        values[..self.rows()].fill(1.0);
    }

    /// Single shooting's rows as functions of the controls (see the module docs).
    pub(crate) fn on_controls(&self, dynamics: &Dynamics<D>) -> ControlRows {
        let n = state_dim(self.order, D);
        let mut entries = Vec::new();
        for row in 0..self.rows() {
            let (pin, i) = (&self.pins[row / D], row % D);
            // w = e_(r·D+i)ᵀ A^m, m = 0, 1, …: the coefficient of u_{k−1−m} is w·B[:, i].
            let mut w = vec![0.0; n];
            w[link(D, pin.link) + i] = 1.0;
            let mut coefficients = vec![0.0; pin.knot];
            for j in (0..pin.knot).rev() {
                coefficients[j] = (0..n).map(|s| w[s] * dynamics.b(s, i)).sum();
                w = (0..n).map(|t| (0..n).map(|s| w[s] * dynamics.a(s, t)).sum()).collect();
            }
            for (j, c) in coefficients.into_iter().enumerate() {
                entries.push((row, D * j + i, c));
            }
        }
        ControlRows { entries }
    }
}

/// The tour's rows' constant Jacobian with respect to single shooting's controls.
pub(crate) struct ControlRows {
    /// (row, control index, coefficient), rows in order.
    entries: Vec<(usize, usize, f64)>,
}

impl ControlRows {
    pub(crate) fn jacobian_nonzeros(&self) -> usize {
        self.entries.len()
    }

    pub(crate) fn jacobian_structure(&self, first_row: usize, rows: &mut [i32], cols: &mut [i32]) {
        for (e, &(r, c, _)) in self.entries.iter().enumerate() {
            rows[e] = index(first_row + r);
            cols[e] = index(c);
        }
    }

    pub(crate) fn jacobian_values(&self, values: &mut [f64]) {
        for (v, &(_, _, c)) in values.iter_mut().zip(&self.entries) {
            *v = c;
        }
    }
}

fn index(i: usize) -> i32 {
    i32::try_from(i).expect("an index Ipopt's int can hold (the config bounds N)")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::trajectory::{control_index, roll_out, variable_count};
    use crate::model::waypoints::Waypoint;

    #[test]
    fn single_shooting_coefficients_are_the_roll_outs_derivatives() {
        // Rolling out a unit control u_{j,i} from rest at the origin gives each row's coefficient.
        let mut p = Problem::<3>::at_rest(6, 0.3, [0.0; 3], [1.0, 2.0, 3.0], 2.0);
        p.waypoints = vec![Waypoint { position: [0.5, 0.5, 0.5], velocity: Some([0.1, 0.2, 0.3]), step: 3 }];
        p.goal_hard = true;
        let rows = WaypointRows::new(&p);
        assert_eq!(rows.rows(), 3 * 4);
        let dynamics = Dynamics::<3>::new(2, p.dt);
        let control = rows.on_controls(&dynamics);
        for (e, &(row, col, c)) in control.entries.iter().enumerate() {
            let mut z = vec![0.0; variable_count::<3>(2, p.steps)];
            z[control_index::<3>(2, col / 3) + col % 3] = 1.0;
            roll_out(&dynamics, &[[0.0; 3]; 2].into(), p.steps, &mut z);
            let (index, _) = rows.component(row);
            assert!((z[index] - c).abs() < 1e-15, "entry {e}: {} vs {c}", z[index]);
        }
        // Position rows at knot k on u_j: dt²(k − j − ½).
        assert!((control.entries[0].2 - 0.09 * 2.5).abs() < 1e-15);
    }
}
