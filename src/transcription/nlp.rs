//! The nonlinear program handed to Ipopt, and multiple shooting over the stage-major variables
//! of a problem in any dimension D.
//!
//! Variables z = [x_0, u_0, …, u_{N-1}, x_N] (see `trajectory`); constraints
//! g_0 = x_0 − start = 0 and g_{k+1} = x_{k+1} − A x_k − B u_k = 0 (k = 0..N−1), all linear;
//! bounds |a_i| ≤ max_accel_i and, with `limits.max_velocity`, |v_{k,i}| ≤ max_velocity_i on the
//! states x_1..x_N; objective J from `cost`.
//!
//! The nonlinear limits (`limits.max_speed`, `limits.max_accel_norm`, on the knots and, with jerk
//! or snap input, on the interior Bézier points of each step) follow the dynamics rows, with
//! their Jacobian after the dynamics' constant entries and their curvature after the cost's
//! Hessian pattern, as `limit_rows` lays them out for any dimension.

use crate::model::cost;
use crate::model::dynamics::Dynamics;
use crate::model::free_time;
use crate::model::kinematics::{link, state_dim};
use crate::model::problem::Problem;
use crate::model::trajectory::{Stages, control_index, state_index, variable_count};
use crate::transcription::INFINITE_BOUND;
use crate::transcription::bezier_rows::BezierRows;
use crate::transcription::limit_rows::{self, LimitRows};
use crate::transcription::time_rows::TimeRows;
use crate::transcription::waypoint_rows::WaypointRows;
use crate::transcription::workspace_rows::WorkspaceRows;

/// Constraint-Jacobian entries per step of the double integrator in `d` dimensions: the identity
/// on x_{k+1} (2d), A's diagonal and its dt entries (2d + d) and B's h and dt entries (2d). The
/// initial condition adds 2d, so 4 + 14N in the plane, 6 + 21N in space.
pub(crate) const fn jacobian_nonzeros_per_step(d: usize) -> usize {
    3 * state_dim(2, d) + d
}

/// A smooth NLP with exact first and second derivatives, evaluated in place.
///
/// Implementations are called from Ipopt's callbacks: they must not allocate, print or block.
pub trait Nlp {
    fn variables(&self) -> usize;
    fn constraints(&self) -> usize;
    fn jacobian_nonzeros(&self) -> usize;
    fn hessian_nonzeros(&self) -> usize;
    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    fn objective(&self, x: &[f64]) -> f64;
    fn gradient(&self, x: &[f64], grad: &mut [f64]);
    fn constraint_values(&self, x: &[f64], g: &mut [f64]);
    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]);
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]);
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]);
    /// `obj_factor`·∇²f + Σ λ_i ∇²g_i, lower triangle, in `hessian_structure`'s order.
    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]);
}

/// The multiple-shooting transcription of a `Problem<D>`.
pub struct MultipleShooting<'p, const D: usize = 2> {
    problem: &'p Problem<D>,
    dynamics: Dynamics<D>,
    /// (row, column, value) of the constant constraint Jacobian (the dynamics rows).
    jacobian: Vec<(i32, i32, f64)>,
    hessian: cost::HessianLayout,
    /// The obstacles near each point, for the penalty sums (built once per solve).
    near: Option<cost::NearBoxes<D>>,
    /// The nonlinear limit rows after the dynamics rows (see `limit_rows`).
    limits: LimitRows<D>,
    /// The waypoints' and `goal.hard`'s rows after the limits' (see `waypoint_rows`).
    tour: WaypointRows<D>,
    /// `[workspace]`: bounds on the knot positions and linear rows after the waypoints'.
    workspace: WorkspaceRows<D>,
    /// With jerk or snap input: the interior Bézier points of the box limits, after the
    /// workspace's rows (`bezier_rows`; none for the double integrator).
    bezier: BezierRows,
    /// `horizon.free_time`: the segments' lengths after the trajectory's variables, the duration
    /// row after every other row (see `time_rows`); None on the fixed grid. The workspace's and
    /// the Bézier rows then read each step's length from the iterate.
    time: Option<TimeRows<D>>,
}

/// The constraint-Jacobian entries of the initial condition and the dynamics rows of a chain of
/// `order` links, in their order, with the dynamics of interval k from `dynamics_of(k)`.
fn dynamics_jacobian<const D: usize>(
    order: usize,
    steps: usize,
    dynamics_of: impl Fn(usize) -> Dynamics<D>,
    mut push: impl FnMut(i32, i32, f64),
) {
    let n = state_dim(order, D);
    for i in 0..n {
        push(i as i32, i as i32, 1.0);
    }
    for k in 0..steps {
        let dynamics = dynamics_of(k);
        let row0 = n * (k + 1);
        for i in 0..n {
            let row = (row0 + i) as i32;
            for j in 0..n {
                let a = dynamics.a(i, j);
                if a != 0.0 {
                    push(row, (state_index::<D>(order, k) + j) as i32, -a);
                }
            }
            for j in 0..D {
                let b = dynamics.b(i, j);
                if b != 0.0 {
                    push(row, (control_index::<D>(order, k) + j) as i32, -b);
                }
            }
            push(row, (state_index::<D>(order, k + 1) + i) as i32, 1.0);
        }
    }
}

/// Offset of link r of x_k in the stage-major vector of a chain of `order` links.
fn link_index<const D: usize>(order: usize, k: usize, r: usize) -> usize {
    state_index::<D>(order, k) + link(D, r)
}

impl<'p, const D: usize> MultipleShooting<'p, D> {
    pub fn new(problem: &'p Problem<D>) -> MultipleShooting<'p, D> {
        let order = problem.order();
        let dynamics = Dynamics::<D>::new(order, problem.dt);
        let n = state_dim(order, D);
        let mut jacobian = Vec::with_capacity(n + jacobian_nonzeros_per_step(D) * problem.steps);
        dynamics_jacobian(order, problem.steps, |_| dynamics, |r, c, v| jacobian.push((r, c, v)));
        let hessian = cost::HessianLayout::new::<D>(problem.order(), problem.steps, problem.samples_per_step);
        let cost_pattern = hessian.rows.iter().copied().zip(hessian.cols.iter().copied());
        // With jerk or snap input `limits.max_accel_norm` bounds the state's a_1..a_N, and both
        // norm limits the interior Bézier points of a link of degree ≥ 2 (`limit_rows`).
        let accel = move |k: usize| {
            if order == 2 { control_index::<D>(order, k) } else { link_index::<D>(order, k + 1, 2) }
        };
        let layout = limit_rows::Layout {
            order,
            steps: problem.steps,
            dt: problem.dt,
            velocity: |k| link_index::<D>(order, k, 1),
            accel,
            link: |k, r| link_index::<D>(order, k, r),
            // Under free time the interior Bézier points' weights follow each step's length.
            lengths: problem.free_time.map(|_| {
                let h_index = variable_count::<D>(order, problem.steps);
                problem.segment_of_interval().iter().map(|s| h_index + s).collect()
            }),
        };
        let limits = LimitRows::new(&problem.limits, layout, cost_pattern);
        let near = cost::NearBoxes::when_worth(problem);
        let tour = WaypointRows::new(problem);
        let workspace = WorkspaceRows::new(problem);
        let bezier = BezierRows::new(problem);
        let time = problem.free_time.map(|_| TimeRows::new(problem, limits.hessian_pattern()));
        MultipleShooting { problem, dynamics, jacobian, hessian, near, limits, tour, workspace, bezier, time }
    }

    /// The bang-bang starting point (`model::guess::bang_bang_guess`): X_k = x_0, U = ±s ⊙ accel
    /// (lifted to a jerk or snap chain: `model::guess::lift`).
    pub fn initial_guess(&self) -> Vec<f64> {
        crate::model::guess::lift(self.problem, crate::model::guess::bang_bang_guess(self.problem))
    }

    fn stages<'x>(&self, x: &'x [f64]) -> Stages<'x, D> {
        Stages::new(self.problem.steps, &x[..variable_count::<D>(self.problem.order(), self.problem.steps)])
    }

    /// Extends a trajectory's stage vector with the first guess of the free-time lengths
    /// (`horizon.dt` each); leaves it as it is on the fixed grid.
    pub fn extend_guess(&self, z: &mut Vec<f64>) {
        if let Some(time) = &self.time {
            time.extend_guess(z);
        }
    }

    /// The duration row's index (after every other row).
    fn duration_row(&self) -> usize {
        self.bezier_first_row() + self.bezier.rows()
    }

    /// Rows of the initial condition and the dynamics, before the limits'.
    fn dynamics_rows(&self) -> usize {
        state_dim(self.problem.order(), D) * (self.problem.steps + 1)
    }

    /// The first of the Bézier rows (after the workspace's).
    fn bezier_first_row(&self) -> usize {
        self.dynamics_rows() + self.limits.rows() + self.tour.rows() + self.workspace.rows()
    }
}

impl<const D: usize> Nlp for MultipleShooting<'_, D> {
    fn variables(&self) -> usize {
        variable_count::<D>(self.problem.order(), self.problem.steps)
            + self.time.as_ref().map_or(0, TimeRows::variables)
    }

    fn constraints(&self) -> usize {
        self.duration_row() + self.time.as_ref().map_or(0, TimeRows::rows)
    }

    fn jacobian_nonzeros(&self) -> usize {
        self.jacobian.len()
            + self.limits.jacobian_nonzeros()
            + self.tour.rows()
            + self.workspace.jacobian_nonzeros()
            + self.bezier.jacobian_nonzeros()
            + self.time.as_ref().map_or(0, TimeRows::jacobian_nonzeros)
    }

    fn hessian_nonzeros(&self) -> usize {
        match &self.time {
            Some(time) => time.hessian_pattern().0.len(),
            None => self.limits.hessian_pattern().0.len(),
        }
    }

    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-INFINITE_BOUND);
        upper.fill(INFINITE_BOUND);
        let order = self.problem.order();
        if let Some(bound) = self.problem.input_bound() {
            for k in 0..self.problem.steps {
                let i = control_index::<D>(order, k);
                for c in 0..D {
                    lower[i + c] = -bound[c];
                    upper[i + c] = bound[c];
                }
            }
        }
        limit_rows::velocity_bounds(
            &self.problem.limits,
            self.problem.steps,
            |k| link_index::<D>(order, k, 1),
            lower,
            upper,
        );
        // The acceleration and jerk of the chain's state at x_1..x_N (their knot values; between
        // the knots `bezier_rows`).
        for (r, bound) in [(2, Some(self.problem.max_accel)), (3, self.problem.limits.max_jerk)] {
            let Some(bound) = bound.filter(|_| r < order) else { continue };
            for k in 1..=self.problem.steps {
                let i = link_index::<D>(order, k, r);
                for c in 0..D {
                    lower[i + c] = -bound[c];
                    upper[i + c] = bound[c];
                }
            }
        }
        self.workspace.position_bounds(order, lower, upper);
        if let Some(time) = &self.time {
            time.bounds(lower, upper);
        }
    }

    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let dynamics = self.dynamics_rows();
        lower[..dynamics].fill(0.0);
        upper[..dynamics].fill(0.0);
        let tour = dynamics + self.limits.rows();
        let workspace = tour + self.tour.rows();
        self.limits.bounds(&mut lower[dynamics..tour], &mut upper[dynamics..tour]);
        lower[tour..workspace].fill(0.0);
        upper[tour..workspace].fill(0.0);
        let bezier = self.bezier_first_row();
        self.workspace.bounds(&mut lower[workspace..bezier], &mut upper[workspace..bezier]);
        let last = self.duration_row();
        self.bezier.bounds(&mut lower[bezier..last], &mut upper[bezier..last]);
        if let Some(time) = &self.time {
            time.row_bounds(&mut lower[last..], &mut upper[last..]);
        }
    }

    fn objective(&self, x: &[f64]) -> f64 {
        match &self.time {
            Some(time) => free_time::timed_cost_terms(self.problem, self.near.as_ref(), time.point(x)).total(),
            None => cost::cost_terms_near(self.problem, self.near.as_ref(), self.stages(x)).total(),
        }
    }

    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        match &self.time {
            Some(time) => free_time::timed_gradient(self.problem, self.near.as_ref(), time.point(x), grad),
            None => cost::gradient_near(self.problem, self.near.as_ref(), self.stages(x), grad),
        }
    }

    fn constraint_values(&self, x: &[f64], g: &mut [f64]) {
        let z = self.stages(x);
        let n = state_dim(self.problem.order(), D);
        let (x0, start) = (z.state(0), self.problem.start);
        for (g, (x, s)) in g.iter_mut().zip(x0.as_flattened().iter().zip(start.as_flattened())) {
            *g = x - s;
        }
        for k in 0..self.problem.steps {
            let predicted = match &self.time {
                Some(time) => {
                    Dynamics::<D>::new(self.problem.order(), time.interval(x, k)).step(&z.state(k), &z.control(k))
                }
                None => self.dynamics.step(&z.state(k), &z.control(k)),
            };
            let next = z.state(k + 1);
            let row = n * (k + 1);
            for (i, (x, p)) in next.as_flattened().iter().zip(predicted.as_flattened()).enumerate() {
                g[row + i] = x - p;
            }
        }
        let tour = self.dynamics_rows() + self.limits.rows();
        let workspace = tour + self.tour.rows();
        self.limits.values(x, &mut g[self.dynamics_rows()..tour]);
        self.tour.values(x, &mut g[tour..workspace]);
        let bezier = self.bezier_first_row();
        self.workspace.values(x, &mut g[workspace..bezier]);
        let last = self.duration_row();
        self.bezier.values(x, &mut g[bezier..last]);
        if let Some(time) = &self.time {
            g[last] = time.row_value(x);
        }
    }

    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        for (e, &(r, c, _)) in self.jacobian.iter().enumerate() {
            rows[e] = r;
            cols[e] = c;
        }
        let e = self.jacobian.len();
        self.limits.jacobian_structure(self.dynamics_rows(), &mut rows[e..], &mut cols[e..]);
        let (e, first) = (e + self.limits.jacobian_nonzeros(), self.dynamics_rows() + self.limits.rows());
        self.tour.jacobian_structure(first, &mut rows[e..], &mut cols[e..]);
        let (e, first) = (e + self.tour.rows(), first + self.tour.rows());
        self.workspace.jacobian_structure(first, &mut rows[e..], &mut cols[e..]);
        let e = e + self.workspace.jacobian_nonzeros();
        self.bezier.jacobian_structure(self.bezier_first_row(), &mut rows[e..], &mut cols[e..]);
        if let Some(time) = &self.time {
            let e = e + self.bezier.jacobian_nonzeros();
            time.jacobian_structure(self.duration_row(), &mut rows[e..], &mut cols[e..]);
        }
    }

    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        match &self.time {
            Some(time) => {
                let (order, mut e) = (self.problem.order(), 0);
                let dynamics_of = |k| Dynamics::<D>::new(order, time.interval(x, k));
                dynamics_jacobian(order, self.problem.steps, dynamics_of, |_, _, v| {
                    values[e] = v;
                    e += 1;
                });
            }
            None => {
                for (v, &(_, _, value)) in values.iter_mut().zip(&self.jacobian) {
                    *v = value;
                }
            }
        }
        let e = self.jacobian.len() + self.limits.jacobian_nonzeros();
        self.limits.jacobian_values(x, &mut values[self.jacobian.len()..e]);
        self.tour.jacobian_values(&mut values[e..e + self.tour.rows()]);
        let (e, bezier) = (e + self.tour.rows(), e + self.tour.rows() + self.workspace.jacobian_nonzeros());
        self.workspace.jacobian_values(x, &mut values[e..bezier]);
        let last = bezier + self.bezier.jacobian_nonzeros();
        self.bezier.jacobian_values(x, &mut values[bezier..last]);
        if let Some(time) = &self.time {
            time.jacobian_values(x, &mut values[last..]);
        }
    }

    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        let (r, c) = match &self.time {
            Some(time) => time.hessian_pattern(),
            None => self.limits.hessian_pattern(),
        };
        rows.copy_from_slice(r);
        cols.copy_from_slice(c);
    }

    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        if let Some(time) = &self.time {
            // With free time the dynamics are bilinear in (x, u) and h: their curvature joins
            // the objective's (the time's pattern holds both), then the limits' as on the grid.
            // The workspace's middle points and the Bézier points are bilinear in (x, h) too.
            let dynamics = &lambda[..self.dynamics_rows()];
            let workspace = self.dynamics_rows() + self.limits.rows() + self.tour.rows();
            let (bezier, last) = (self.bezier_first_row(), self.duration_row());
            let norms = &lambda[self.dynamics_rows()..self.dynamics_rows() + self.limits.rows()];
            let more = |add: &mut dyn FnMut(usize, usize, f64)| {
                self.limits.add_time_curvature(x, norms, add);
                self.workspace.add_curvature(&lambda[workspace..bezier], add);
                self.bezier.add_curvature(x, &lambda[bezier..last], add);
            };
            time.curvature(self.problem, self.near.as_ref(), x, obj_factor, dynamics, values, more);
            let limits = self.limits.hessian_pattern().0.len();
            self.limits.add_curvature(x, &lambda[self.dynamics_rows()..], &mut values[..limits]);
            return;
        }
        // The dynamics are linear: only the objective and the limits have curvature.
        let cost_part = &mut values[..self.hessian.nonzeros()];
        cost::hessian_values_near(
            self.problem,
            self.near.as_ref(),
            &self.hessian,
            self.stages(x),
            obj_factor,
            cost_part,
        );
        self.limits.add_curvature(x, &lambda[self.dynamics_rows()..], values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(steps: usize, samples_per_step: usize) -> Problem {
        let mut p = Problem::seed();
        p.steps = steps;
        p.samples_per_step = samples_per_step;
        p
    }

    #[test]
    fn sizes_and_sparsity_counts() {
        for n in [1, 2, 5, 20] {
            let p = problem(n, 1);
            let nlp = MultipleShooting::new(&p);
            assert_eq!(nlp.variables(), 6 * n + 4, "N = {n}");
            assert_eq!(nlp.constraints(), 4 * (n + 1), "N = {n}");
            assert_eq!(nlp.jacobian_nonzeros(), 4 + 14 * n, "N = {n}");
            assert_eq!(nlp.hessian_nonzeros(), 7 * n, "N = {n}");
        }
    }

    #[test]
    fn the_limits_add_their_rows_after_the_dynamics_and_only_the_missing_diagonals() {
        use crate::model::limits::Limits;
        for (n, s) in [(1, 1), (5, 1), (20, 1), (5, 2)] {
            let plain = problem(n, s);
            let mut limited = plain.clone();
            limited.limits = Limits {
                max_velocity: Some([1.0, 2.0]),
                max_speed: Some(3.0),
                max_accel_norm: Some(2.0),
                max_jerk: None,
            };
            let (a, b) = (MultipleShooting::new(&plain), MultipleShooting::new(&limited));
            assert_eq!(b.constraints(), a.constraints() + 2 * n, "N = {n}: a row per knot and per control");
            assert_eq!(b.jacobian_nonzeros(), a.jacobian_nonzeros() + 2 * 2 * n);
            // S = 1 lacks the diagonals of v_1..v_{N−1} (v_N has the terminal term); S > 1 has all.
            let missing = if s == 1 { 2 * (n - 1) } else { 0 };
            assert_eq!(b.hessian_nonzeros(), a.hessian_nonzeros() + missing, "N = {n}, S = {s}");
            // The dynamics' Jacobian and the cost's Hessian pattern come first, unchanged.
            let structure = |nlp: &MultipleShooting<'_>, jacobian: bool| {
                let nnz = if jacobian { nlp.jacobian_nonzeros() } else { nlp.hessian_nonzeros() };
                let (mut rows, mut cols) = (vec![0; nnz], vec![0; nnz]);
                if jacobian {
                    nlp.jacobian_structure(&mut rows, &mut cols);
                } else {
                    nlp.hessian_structure(&mut rows, &mut cols);
                }
                rows.into_iter().zip(cols).collect::<Vec<_>>()
            };
            for jacobian in [true, false] {
                let (before, after) = (structure(&a, jacobian), structure(&b, jacobian));
                assert_eq!(after[..before.len()], before[..]);
                let mut unique = after.clone();
                unique.sort_unstable();
                unique.dedup();
                assert_eq!(unique.len(), after.len(), "no duplicate entries (jacobian = {jacobian})");
            }
        }
    }

    #[test]
    fn the_jacobian_is_the_exact_derivative_of_the_linear_constraints() {
        // g is affine: g(z) − g(0) = J z for every z, which checks every entry and its place.
        let p = problem(3, 1);
        let nlp = MultipleShooting::new(&p);
        let (m, nv, nnz) = (nlp.constraints(), nlp.variables(), nlp.jacobian_nonzeros());
        let (mut rows, mut cols, mut values) = (vec![0; nnz], vec![0; nnz], vec![0.0; nnz]);
        nlp.jacobian_structure(&mut rows, &mut cols);
        let z: Vec<f64> = (0..nv).map(|i| (0.37 * i as f64).sin() + 0.1 * i as f64).collect();
        nlp.jacobian_values(&z, &mut values);
        let (mut g, mut g0) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_values(&z, &mut g);
        nlp.constraint_values(&vec![0.0; nv], &mut g0);
        let mut jz = vec![0.0; m];
        for e in 0..nnz {
            jz[rows[e] as usize] += values[e] * z[cols[e] as usize];
        }
        for i in 0..m {
            assert!((g[i] - g0[i] - jz[i]).abs() < 1e-12, "row {i}: {} vs {}", g[i] - g0[i], jz[i]);
        }
        // Exactly one entry per (row, column).
        let mut seen: Vec<(i32, i32)> = rows.iter().copied().zip(cols.iter().copied()).collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), nnz);
    }

    #[test]
    fn an_exact_rollout_from_the_start_satisfies_every_constraint() {
        let p = problem(4, 1);
        let nlp = MultipleShooting::new(&p);
        let mut z = Vec::new();
        let mut x = p.start;
        for k in 0..p.steps {
            let u = [1.0 - k as f64, 0.5 * k as f64];
            z.extend_from_slice(x.as_flattened());
            z.extend_from_slice(&u);
            x = nlp.dynamics.step(&x, &u);
        }
        z.extend_from_slice(x.as_flattened());
        let mut g = vec![1.0; nlp.constraints()];
        nlp.constraint_values(&z, &mut g);
        assert!(g.iter().all(|&v| v == 0.0), "{g:?}");
        let (mut lower, mut upper) = (vec![0.0; z.len()], vec![0.0; z.len()]);
        nlp.variable_bounds(&mut lower, &mut upper);
        assert_eq!(
            (lower[control_index::<2>(2, 2)], upper[control_index::<2>(2, 2) + 1]),
            (-p.max_accel[0], p.max_accel[1])
        );
        assert_eq!((lower[state_index::<2>(2, 2)], upper[state_index::<2>(2, 2)]), (-INFINITE_BOUND, INFINITE_BOUND));
    }
}
