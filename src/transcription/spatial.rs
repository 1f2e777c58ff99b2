//! Multiple shooting for a `SpatialProblem<D>` (the model in any dimension, used for 3D):
//! variables z = [x_0, u_0, …, u_{N−1}, x_N], constraints g_0 = x_0 − start and, per step and
//! axis, the exact zero-order-hold double integrator
//! p_{k+1} − p_k − dt·v_k − ½dt²·u_k = 0 and v_{k+1} − v_k − dt·u_k = 0 (all linear), bounds
//! |u_{k,i}| ≤ max_accel_i, and the hard limits exactly as in 2D (`limit_rows`): the
//! `limits.max_velocity` box on v_1..v_N, then the `max_speed` and `max_accel_norm` rows after the
//! dynamics rows, whose curvature is the only part of the Hessian of the Lagrangian beyond the cost's.

use crate::model::spatial::SpatialProblem;
use crate::transcription::INFINITE_BOUND;
use crate::transcription::limit_rows::{self, LimitRows};
use crate::transcription::nlp::Nlp;

/// The multiple-shooting NLP of a problem in `D` dimensions.
pub struct SpatialShooting<'p, const D: usize> {
    problem: &'p SpatialProblem<D>,
    /// (row, column, value) of the constant constraint Jacobian.
    jacobian: Vec<(usize, usize, f64)>,
    /// The nonlinear limit rows and the Hessian pattern: the cost's, then the limits' diagonals.
    limits: LimitRows<D>,
}

impl<'p, const D: usize> SpatialShooting<'p, D> {
    pub fn new(problem: &'p SpatialProblem<D>) -> Self {
        let (dt, h) = (problem.dt, 0.5 * problem.dt * problem.dt);
        let mut jacobian = Vec::new();
        for c in 0..2 * D {
            jacobian.push((c, c, 1.0));
        }
        for k in 0..problem.steps {
            let row = 2 * D * (k + 1);
            let (x, u, next) = (
                SpatialProblem::<D>::state_index(k),
                SpatialProblem::<D>::control_index(k),
                SpatialProblem::<D>::state_index(k + 1),
            );
            for i in 0..D {
                jacobian.extend([(row + i, next + i, 1.0), (row + i, x + i, -1.0), (row + i, x + D + i, -dt)]);
                jacobian.push((row + i, u + i, -h));
                let v_row = row + D + i;
                jacobian.extend([(v_row, next + D + i, 1.0), (v_row, x + D + i, -1.0), (v_row, u + i, -dt)]);
            }
        }
        let cost = problem.hessian_structure().into_iter().map(|(r, c)| (index(r), index(c)));
        let velocity = |k| SpatialProblem::<D>::state_index(k) + D;
        let limits = LimitRows::new(&problem.limits, problem.steps, velocity, SpatialProblem::<D>::control_index, cost);
        SpatialShooting { problem, jacobian, limits }
    }

    /// Number of dynamics rows (the initial condition and one state per step), before the limits'.
    fn dynamics_rows(&self) -> usize {
        2 * D * (self.problem.steps + 1)
    }
}

fn index(i: usize) -> i32 {
    i32::try_from(i).expect("an index Ipopt's int can hold (the config bounds the horizon)")
}

impl<const D: usize> Nlp for SpatialShooting<'_, D> {
    fn variables(&self) -> usize {
        self.problem.variables()
    }

    fn constraints(&self) -> usize {
        self.dynamics_rows() + self.limits.rows()
    }

    fn jacobian_nonzeros(&self) -> usize {
        self.jacobian.len() + self.limits.jacobian_nonzeros()
    }

    fn hessian_nonzeros(&self) -> usize {
        self.limits.hessian_pattern().0.len()
    }

    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-INFINITE_BOUND);
        upper.fill(INFINITE_BOUND);
        for k in 0..self.problem.steps {
            let at = SpatialProblem::<D>::control_index(k);
            for i in 0..D {
                lower[at + i] = -self.problem.max_accel[i];
                upper[at + i] = self.problem.max_accel[i];
            }
        }
        let velocity = |k| SpatialProblem::<D>::state_index(k) + D;
        limit_rows::velocity_bounds(&self.problem.limits, self.problem.steps, velocity, lower, upper);
    }

    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let dynamics = self.dynamics_rows();
        lower[..dynamics].fill(0.0);
        upper[..dynamics].fill(0.0);
        self.limits.bounds(&mut lower[dynamics..], &mut upper[dynamics..]);
    }

    fn objective(&self, x: &[f64]) -> f64 {
        self.problem.cost(x)
    }

    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        self.problem.gradient(x, grad);
    }

    fn constraint_values(&self, x: &[f64], g: &mut [f64]) {
        let p = self.problem;
        let (dt, h) = (p.dt, 0.5 * p.dt * p.dt);
        for i in 0..D {
            g[i] = x[i] - p.start_position[i];
            g[D + i] = x[D + i] - p.start_velocity[i];
        }
        for k in 0..p.steps {
            let row = 2 * D * (k + 1);
            let (s, u, next) = (
                SpatialProblem::<D>::state_index(k),
                SpatialProblem::<D>::control_index(k),
                SpatialProblem::<D>::state_index(k + 1),
            );
            for i in 0..D {
                g[row + i] = x[next + i] - x[s + i] - dt * x[s + D + i] - h * x[u + i];
                g[row + D + i] = x[next + D + i] - x[s + D + i] - dt * x[u + i];
            }
        }
        self.limits.values(x, &mut g[self.dynamics_rows()..]);
    }

    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        for (e, &(r, c, _)) in self.jacobian.iter().enumerate() {
            rows[e] = index(r);
            cols[e] = index(c);
        }
        let e = self.jacobian.len();
        self.limits.jacobian_structure(self.dynamics_rows(), &mut rows[e..], &mut cols[e..]);
    }

    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        for (e, &(_, _, v)) in self.jacobian.iter().enumerate() {
            values[e] = v;
        }
        self.limits.jacobian_values(x, &mut values[self.jacobian.len()..]);
    }

    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        let (r, c) = self.limits.hessian_pattern();
        rows.copy_from_slice(r);
        cols.copy_from_slice(c);
    }

    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        // The dynamics are linear: only the objective and the limits have curvature.
        self.problem.hessian_values(x, obj_factor, values);
        self.limits.add_curvature(&lambda[self.dynamics_rows()..], values);
    }
}
