//! The single-shooting transcription: the controls are the only variables and the states are
//! rolled out from `problem.start`.
//!
//! With `model.input = "jerk" | "snap"` (a chain of order 3 or 4) the variables are the inputs,
//! the rows are `ChainRows` (the box limits of the state's links and `[workspace]` at the knots
//! and the interior Bézier points, linear in U; the norm limits on the same points, quadratic:
//! `ChainNormRow`; then the waypoints' and the pinned end state's) and the Hessian's sweep uses
//! the stored powers A^δ B (`chain_sweep`). The rest of this description is the double
//! integrator's, whose NLP is unchanged.
//!
//! Variables U = [ax_0, ay_0, ax_1, ay_1, …, ax_{N−1}, ay_{N−1}] (2N), bounds |a| ≤ max_accel,
//! no constraints (m = 0) unless the limits of `model::limits` are configured: then, in this
//! order, `max_velocity`'s linear rows v_k,i (k = 1..N, bounds ±max_velocity_i), `max_speed`'s
//! |v_k|²/s² ≤ 1 and `max_accel_norm`'s |u_k|²/a² ≤ 1, on the rolled-out velocities
//! v_k = v_0 + dt·Σ_{j<k} u_j (their derivatives: `jacobian_values`, `add_limit_curvature`).
//! The objective is `cost::cost_terms` on the rolled-out stage vector
//! z(U) = [x_0, u_0, …, u_{N−1}, x_N] (see `trajectory`), so J is the multiple-shooting J at every
//! dynamically feasible point, bit for bit, and `expand` turns a solution into the trajectory the
//! rest of the planner reads.
//!
//! Derivatives, by the chain rule through the rollout z = z(U), which is affine in U:
//!
//! - x_k = A^k x_0 + Σ_{j<k} Φ_{k,j} u_j with Φ_{k,j} = A^{k−1−j} B. For the double integrator
//!   A^m = [[I, m·dt·I], [0, I]], so Φ_{k,j} = B + (k−1−j)·D with D = (A − I)B = [dt²·I; 0]: per
//!   axis, ∂p_k/∂u_j = dt²(k − j − ½) and ∂v_k/∂u_j = dt for j < k (zero for j ≥ k). Each axis is
//!   driven only by its own control.
//! - Gradient (adjoint, O(N)): λ_N = ∂J/∂x_N, λ_k = ∂J/∂x_k + Aᵀ λ_{k+1}, and
//!   dJ/du_j = ∂J/∂u_j + Bᵀ λ_{j+1}, with the partial derivatives from `cost::gradient` at z(U).
//! - Hessian: ∇²_U J = Eᵀ ∇²_z J E with E = ∂z/∂U. The cost's Hessian (`cost::hessian_values`)
//!   has, per stage k, a state block Q_k (4×4: knot penalty, terminal), a state–control block
//!   C_k (x_k with u_k: the in-between penalty samples) and control–control entries R
//!   (control, smoothness, samples). Then, for i ≥ j and δ = i − j,
//!
//!   H_{ij} = Bᵀ M_i A^δ B + [δ ≥ 1] C_iᵀ Φ_{i,j} + R_{ij},  M_i = Σ_{k>i} (A^{k−1−i})ᵀ Q_k A^{k−1−i},
//!
//!   where M_{N−1} = Q_N and M_{i−1} = Q_i + Aᵀ M_i A (a backward sweep, O(N)). Since
//!   A^δ B = B + δD and Φ_{i,j} = B + (δ−1)D, every 2×2 block of row i is affine in the lag δ:
//!   H_{ij} = α_i + δ β_i for j < i, with α_i = Bᵀ M_i B + C_iᵀ (B − D) and β_i = Bᵀ M_i D + C_iᵀ D.
//!   So the full lower triangle costs O(1) per entry and O(N²) in all, not O(N³).
//!
//! The obstacle penalty makes the Q_k indefinite and couples the axes, and the terminal and
//! penalty terms reach back to every earlier control, so the Hessian is full (no zero entries to
//! skip): 2N(2N+1)/2
//! entries, which is why the horizon is capped at `MAX_SINGLE_SHOOTING_STEPS`.

use std::cell::RefCell;

use crate::model::cost::{self, HessianLayout};
use crate::model::dynamics::Dynamics;
use crate::model::kinematics::{link, stage_dim, state_dim};
use crate::model::problem::Problem;
use crate::model::trajectory::{Stages, control_index, roll_out, state_index, variable_count};
use crate::transcription::INFINITE_BOUND;
use crate::transcription::nlp::Nlp;
use crate::transcription::waypoint_rows::{ControlRows, WaypointRows};
use crate::transcription::workspace_rows::WorkspaceRows;

/// Largest horizon single shooting accepts: its Hessian is full, 2N(2N+1)/2 entries, and
/// MUMPS factorises it as a dense matrix every iteration (measured: 0.58 s at N = 200 against
/// 0.16 s for multiple shooting, and 485 s at N = 2000 against 0.89 s).
pub const MAX_SINGLE_SHOOTING_STEPS: usize = 500;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SingleShootingError {
    #[error(
        "single shooting supports at most {max} steps, but horizon.steps = {steps}: its Hessian is \
         dense ({entries} entries, memory growing as N² and factorisation time as N³); use \
         solver.formulation = \"multiple-shooting\" for long horizons",
        max = MAX_SINGLE_SHOOTING_STEPS
    )]
    TooManySteps { steps: usize, entries: usize },
}

/// Largest state the small dense matrices below hold: (p, v, a, j) in three dimensions.
const MAX_STATE: usize = 12;

/// A small dense matrix (at most `MAX_STATE` × `MAX_STATE`) on the stack, so the callbacks
/// allocate nothing in any dimension. Products are summed over the inner index in order from the
/// first term, `out = a_0·b_0; out = a_k·b_k + out`, as nalgebra's matrix product sums them,
/// so a planar solve is bit for bit what the 4×4 nalgebra matrices gave.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mat {
    rows: usize,
    cols: usize,
    data: [[f64; MAX_STATE]; MAX_STATE],
}

impl Mat {
    fn zeros(rows: usize, cols: usize) -> Mat {
        assert!(rows <= MAX_STATE && cols <= MAX_STATE, "a state of at most {MAX_STATE} numbers");
        Mat { rows, cols, data: [[0.0; MAX_STATE]; MAX_STATE] }
    }

    fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> Mat {
        let mut m = Mat::zeros(rows, cols);
        for r in 0..rows {
            for c in 0..cols {
                m.data[r][c] = f(r, c);
            }
        }
        m
    }

    fn at(&self, r: usize, c: usize) -> f64 {
        self.data[r][c]
    }

    fn transpose(&self) -> Mat {
        Mat::from_fn(self.cols, self.rows, |r, c| self.data[c][r])
    }

    fn mul(&self, other: &Mat) -> Mat {
        debug_assert_eq!(self.cols, other.rows);
        Mat::from_fn(self.rows, other.cols, |r, c| {
            let mut sum = self.data[r][0] * other.data[0][c];
            for k in 1..self.cols {
                sum += self.data[r][k] * other.data[k][c];
            }
            sum
        })
    }

    fn add(&self, other: &Mat) -> Mat {
        Mat::from_fn(self.rows, self.cols, |r, c| self.data[r][c] + other.data[r][c])
    }

    fn sub(&self, other: &Mat) -> Mat {
        Mat::from_fn(self.rows, self.cols, |r, c| self.data[r][c] - other.data[r][c])
    }

    /// The column vector of `v`.
    fn column(v: &[f64]) -> Mat {
        Mat::from_fn(v.len(), 1, |r, _| v[r])
    }
}

/// Number of entries in the full lower triangle of an n×n matrix.
const fn triangle(n: usize) -> usize {
    n * (n + 1) / 2
}

/// One variable of the stage vector z.
#[derive(Debug, Clone, Copy)]
enum Var {
    State { k: usize, s: usize },
    Control { k: usize, c: usize },
}

fn locate<const D: usize>(order: usize, index: usize) -> Var {
    let (k, offset) = (index / stage_dim(order, D), index % stage_dim(order, D));
    if offset < state_dim(order, D) {
        Var::State { k, s: offset }
    } else {
        Var::Control { k, c: offset - state_dim(order, D) }
    }
}

/// Where one entry of the cost's Hessian (in z) goes in the chain rule.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// Involves x_0, which does not depend on U.
    Ignore,
    /// (x_k[a], x_k[b]) of Q_k, k ≥ 1.
    State { k: usize, a: usize, b: usize },
    /// (x_k[s], u_k[c]) of C_k, k ≥ 1.
    Cross { k: usize, s: usize, c: usize },
    /// A control–control entry, at this slot of the full lower triangle in U.
    Control { slot: usize },
}

/// Buffers the callbacks work in (they take `&self` and must not allocate).
struct Scratch {
    /// The rolled-out stage vector z(U).
    z: Vec<f64>,
    /// ∂J/∂z at z(U).
    grad_z: Vec<f64>,
    /// ∇²_z J at z(U), in `HessianLayout` order.
    hess_z: Vec<f64>,
    /// Q_k (state × state), k = 0..=N (index 0 unused).
    q: Vec<Mat>,
    /// C_k (state × control), k = 0..N (index 0 unused).
    cross: Vec<Mat>,
    /// Σ_{k ≥ m} λ_k of the speed rows (index m = 1..N, N + 1 holds 0).
    suffix: Vec<f64>,
}

/// The single-shooting transcription of a `Problem<D>` (controls only; see the module docs).
pub struct SingleShooting<'p, const D: usize = 2> {
    problem: &'p Problem<D>,
    /// Links of the chain (`problem.order()`): 2 for the double integrator.
    order: usize,
    dynamics: Dynamics<D>,
    /// A and B as dense matrices.
    a: Mat,
    b: Mat,
    /// (A − I) B: A^δ B = B + δ·(A − I) B for the double integrator.
    d: Mat,
    layout: HessianLayout,
    targets: Vec<Target>,
    /// The obstacles near each point, for the penalty sums (built once per solve).
    near: Option<cost::NearBoxes<D>>,
    /// Ipopt's callbacks are serialised on one thread, so one set of buffers suffices.
    scratch: RefCell<Scratch>,
    /// The waypoints' and `goal.hard`'s rows after the limits' (affine in U: `waypoint_rows`).
    tour: WaypointRows<D>,
    tour_jacobian: ControlRows,
    /// `[workspace]`: linear rows after the waypoints' (`workspace_rows`; the double
    /// integrator's only: a longer chain's workspace is one of `chain`'s boxes).
    workspace: WorkspaceRows<D>,
    /// With jerk or snap input: A^δ B for δ = 0..N−1 (the chain's Hessian sweep and `chain`).
    powers: Vec<Mat>,
    /// With jerk or snap input: the box limits on the state's links as linear rows (before the
    /// tour's); None for the double integrator.
    chain: Option<ChainRows>,
}

/// The box limits of a chain of order 3 or 4 on the rolled-out states (`Problem::link_boxes`:
/// `[workspace]`, `limits.max_velocity`, `limits.max_accel`, `limits.max_jerk` below the input):
/// per link r and axis, the knot values x_1..x_N and the interior Bézier control points of each
/// step (`bezier_rows::control_point_weights`), the rows multiple shooting holds as variable
/// bounds and `bezier_rows`. Each row is linear in z, so affine in U with a constant Jacobian:
/// a term w·x_{k,s} contributes w·(A^{k−1−j} B)_{s,i} to u_{j,i}, j < k (i the term's axis).
struct ChainRows {
    /// Per row: lower and upper bound.
    bounds: Vec<(f64, f64)>,
    /// (row, index in z, weight).
    on_z: Vec<(usize, usize, f64)>,
    /// (row, index in U, coefficient): the Jacobian, rows in order.
    on_u: Vec<(usize, usize, f64)>,
    /// The norm limits' rows after these (`limits.max_speed`, then `limits.max_accel_norm`).
    norms: Vec<ChainNormRow>,
}

/// One norm row of a chain, |b|²/bound² ≤ 1 with b = Σ_terms w·x_{k,r} (a knot's link or an
/// interior Bézier point, as `limit_rows` has them). The dynamics act on every axis alike, so b's
/// component c is Σ_{j<k} coefficient_j·u_{j,c} plus the start's share: one coefficient vector
/// serves every axis. Jacobian 2 b_c coefficient_j/bound², Hessian 2 coefficient_j
/// coefficient_l/bound² on (u_{j,c}, u_{l,c}).
struct ChainNormRow {
    scale: f64,
    k: usize,
    /// (link, weight) of x_k.
    terms: Vec<(usize, f64)>,
    /// coefficient_j, j < k.
    coefficients: Vec<f64>,
}

impl ChainRows {
    fn new<const D: usize>(problem: &Problem<D>, powers: &[Mat]) -> ChainRows {
        let order = problem.order();
        let (mut bounds, mut on_z, mut on_u) = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |k: usize, c: usize, (lo, hi): (f64, f64), terms: &[(usize, f64)]| {
            // terms: (link, weight) of x_k's axis c.
            let row = bounds.len();
            bounds.push((lo, hi));
            let mut coefficients = vec![0.0; k];
            for &(r, w) in terms {
                let s = link(D, r) + c;
                on_z.push((row, state_index::<D>(order, k) + s, w));
                for (j, coefficient) in coefficients.iter_mut().enumerate() {
                    *coefficient += w * powers[k - 1 - j].at(s, c);
                }
            }
            for (j, coefficient) in coefficients.into_iter().enumerate() {
                on_u.push((row, D * j + c, coefficient));
            }
        };
        for (r, lo, hi) in problem.link_boxes() {
            if r >= order {
                continue;
            }
            for k in 1..=problem.steps {
                for c in 0..D {
                    push(k, c, (lo[c], hi[c]), &[(r, 1.0)]);
                }
            }
            let n = order - r;
            for k in 0..problem.steps {
                for i in 1..n {
                    let terms: Vec<(usize, f64)> =
                        crate::transcription::bezier_rows::control_point_weights(n, i, problem.dt)
                            .into_iter()
                            .enumerate()
                            .map(|(m, w)| (r + m, w))
                            .collect();
                    for c in 0..D {
                        push(k, c, (lo[c], hi[c]), &terms);
                    }
                }
            }
        }
        let mut norms = Vec::new();
        let mut norm_rows = |r: usize, bound: f64| {
            let mut add = |k: usize, terms: Vec<(usize, f64)>| {
                let coefficients =
                    (0..k).map(|j| terms.iter().map(|&(r, w)| w * powers[k - 1 - j].at(link(D, r), 0)).sum()).collect();
                norms.push(ChainNormRow { scale: 1.0 / (bound * bound), k, terms, coefficients });
            };
            for k in 1..=problem.steps {
                add(k, vec![(r, 1.0)]);
            }
            let n = order - r;
            for k in 0..problem.steps {
                for i in 1..n {
                    let w = crate::transcription::bezier_rows::control_point_weights(n, i, problem.dt);
                    add(k, w.into_iter().enumerate().map(|(m, w)| (r + m, w)).collect());
                }
            }
        };
        if let Some(s) = problem.limits.max_speed {
            norm_rows(1, s);
        }
        if let Some(a) = problem.limits.max_accel_norm {
            norm_rows(2, a);
        }
        ChainRows { bounds, on_z, on_u, norms }
    }

    /// The linear rows (the norm rows follow them).
    fn rows(&self) -> usize {
        self.bounds.len()
    }

    /// All rows: the linear ones, then the norm rows.
    fn all_rows(&self) -> usize {
        self.bounds.len() + self.norms.len()
    }

    /// Jacobian entries: the linear rows', then D·k per norm row of knot k.
    fn nonzeros<const D: usize>(&self) -> usize {
        self.on_u.len() + self.norms.iter().map(|row| D * row.k).sum::<usize>()
    }

    /// A norm row's vector b at the rolled-out z.
    fn vector<const D: usize>(row: &ChainNormRow, order: usize, z: &[f64]) -> [f64; D] {
        std::array::from_fn(|c| {
            row.terms.iter().map(|&(r, w)| w * z[state_index::<D>(order, row.k) + link(D, r) + c]).sum()
        })
    }
}

impl<'p, const D: usize> SingleShooting<'p, D> {
    /// Builds the NLP; refuses horizons above `MAX_SINGLE_SHOOTING_STEPS`.
    pub fn new(problem: &'p Problem<D>) -> Result<SingleShooting<'p, D>, SingleShootingError> {
        let n = problem.steps;
        if n > MAX_SINGLE_SHOOTING_STEPS {
            return Err(SingleShootingError::TooManySteps { steps: n, entries: triangle(D * n) });
        }
        let order = problem.order();
        let dynamics = Dynamics::<D>::new(order, problem.dt);
        let sd = state_dim(order, D);
        let a = Mat::from_fn(sd, sd, |r, c| dynamics.a(r, c));
        let b = Mat::from_fn(sd, D, |r, c| dynamics.b(r, c));
        let identity = Mat::from_fn(sd, sd, |r, c| if r == c { 1.0 } else { 0.0 });
        let d = a.sub(&identity).mul(&b);
        // The double integrator's A^δ B = B + δ D relies on (A − I)² B = 0 (exact: the products
        // involve only zeros); a longer chain's sweep uses the powers A^δ B themselves.
        let square = a.sub(&identity).mul(&d);
        assert!(
            order > 2 || (0..sd).all(|r| (0..D).all(|c| square.at(r, c) == 0.0)),
            "single shooting assumes the double integrator's (A − I)²B = 0"
        );
        let mut powers = Vec::new();
        if order > 2 {
            powers.push(b);
            for _ in 1..n {
                let next = a.mul(powers.last().expect("B first"));
                powers.push(next);
            }
        }
        let chain = (order > 2).then(|| ChainRows::new(problem, &powers));
        let layout = HessianLayout::new::<D>(order, n, problem.samples_per_step);
        let targets = layout
            .rows
            .iter()
            .zip(&layout.cols)
            .map(|(&r, &c)| target::<D>(locate::<D>(order, r as usize), locate::<D>(order, c as usize)))
            .collect();
        let scratch = Scratch {
            z: vec![0.0; variable_count::<D>(order, n)],
            grad_z: vec![0.0; variable_count::<D>(order, n)],
            hess_z: vec![0.0; layout.nonzeros()],
            q: vec![Mat::zeros(sd, sd); n + 1],
            cross: vec![Mat::zeros(sd, D); n + 1],
            suffix: vec![0.0; n + 2],
        };
        let near = cost::NearBoxes::when_worth(problem);
        let tour = WaypointRows::new(problem);
        let tour_jacobian = tour.on_controls(&dynamics);
        let workspace = WorkspaceRows::new(problem);
        let scratch = RefCell::new(scratch);
        Ok(SingleShooting {
            problem,
            order,
            dynamics,
            a,
            b,
            d,
            layout,
            targets,
            near,
            scratch,
            tour,
            tour_jacobian,
            workspace,
            powers,
            chain,
        })
    }

    /// The controls of the seed guess (`model::guess::bang_bang_guess` without the states;
    /// lifted to a jerk or snap chain by `model::guess::lift`).
    pub fn initial_guess(&self) -> Vec<f64> {
        self.controls(&crate::model::guess::lift(self.problem, crate::model::guess::bang_bang_guess(self.problem)))
    }

    /// The controls U of a stage-major vector z (`variable_count(N)` long), e.g. a warm start.
    pub fn controls(&self, z: &[f64]) -> Vec<f64> {
        let stages = Stages::<D>::new(self.problem.steps, z);
        (0..self.problem.steps).flat_map(|k| stages.control(k)).collect()
    }

    /// The stage-major trajectory [x_0, u_0, …, u_{N−1}, x_N] rolled out from `problem.start`
    /// under the controls `u` (2N long) — the vector the objective is evaluated on.
    pub fn expand(&self, u: &[f64]) -> Vec<f64> {
        let mut z = vec![0.0; variable_count::<D>(self.order, self.problem.steps)];
        self.rollout(u, &mut z);
        z
    }

    /// Puts `u` into the control slots of `z`, then rolls the states out (`trajectory::roll_out`).
    fn rollout(&self, u: &[f64], z: &mut [f64]) {
        let n = self.problem.steps;
        assert_eq!(u.len(), D * n, "control vector length");
        for k in 0..n {
            let j = control_index::<D>(self.order, k);
            z[j..j + D].copy_from_slice(&u[D * k..D * (k + 1)]);
        }
        roll_out(&self.dynamics, &self.problem.start, n, z);
    }
}

/// Classifies one (row, column) entry of the cost's Hessian in z.
fn target<const D: usize>(r: Var, c: Var) -> Target {
    match (r, c) {
        (Var::State { k, s: a }, Var::State { k: k2, s: b }) => {
            assert_eq!(k, k2, "single shooting assumes the cost couples no states of different stages");
            if k == 0 { Target::Ignore } else { Target::State { k, a, b } }
        }
        (Var::State { k, s }, Var::Control { k: k2, c }) | (Var::Control { k: k2, c }, Var::State { k, s }) => {
            assert_eq!(k, k2, "single shooting assumes the cost couples a state only with its own stage's control");
            if k == 0 { Target::Ignore } else { Target::Cross { k, s, c } }
        }
        (Var::Control { k: k1, c: c1 }, Var::Control { k: k2, c: c2 }) => {
            let (i, j) = (D * k1 + c1, D * k2 + c2);
            let (row, col) = (i.max(j), i.min(j));
            Target::Control { slot: triangle(row) + col }
        }
    }
}

impl<const D: usize> Nlp for SingleShooting<'_, D> {
    fn variables(&self) -> usize {
        D * self.problem.steps
    }

    fn constraints(&self) -> usize {
        if let Some(chain) = &self.chain {
            return chain.all_rows() + self.tour.rows();
        }
        let (n, l) = (self.problem.steps, &self.problem.limits);
        let mut rows = 0;
        if l.max_velocity.is_some() {
            rows += D * n;
        }
        if l.max_speed.is_some() {
            rows += n;
        }
        if l.max_accel_norm.is_some() {
            rows += n;
        }
        rows + self.tour.rows() + self.workspace.single_shooting_rows()
    }

    fn jacobian_nonzeros(&self) -> usize {
        // Row k (k = 1..N) of a velocity or speed limit depends on u_0..u_{k−1}: k entries per
        // axis, N(N+1)/2 per axis in all; a control's norm row on its own D entries.
        if let Some(chain) = &self.chain {
            return chain.nonzeros::<D>() + self.tour_jacobian.jacobian_nonzeros();
        }
        let (n, l) = (self.problem.steps, &self.problem.limits);
        let mut entries = 0;
        if l.max_velocity.is_some() {
            entries += D * triangle(n);
        }
        if l.max_speed.is_some() {
            entries += D * triangle(n);
        }
        if l.max_accel_norm.is_some() {
            entries += D * n;
        }
        entries + self.tour_jacobian.jacobian_nonzeros() + self.workspace.single_shooting_nonzeros()
    }

    fn hessian_nonzeros(&self) -> usize {
        triangle(self.variables())
    }

    fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        // The input's box: `max_accel` (acceleration), `max_jerk` (jerk), none (snap).
        let bound = self.problem.input_bound().copied().unwrap_or([INFINITE_BOUND; D]);
        for k in 0..self.problem.steps {
            for c in 0..D {
                lower[D * k + c] = -bound[c];
                upper[D * k + c] = bound[c];
            }
        }
    }

    fn constraint_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        if let Some(chain) = &self.chain {
            for (row, &(lo, hi)) in chain.bounds.iter().enumerate() {
                (lower[row], upper[row]) = (lo, hi);
            }
            lower[chain.rows()..chain.all_rows()].fill(-INFINITE_BOUND);
            upper[chain.rows()..chain.all_rows()].fill(1.0);
            lower[chain.all_rows()..].fill(0.0);
            upper[chain.all_rows()..].fill(0.0);
            return;
        }
        let (n, l) = (self.problem.steps, &self.problem.limits);
        let mut row = 0;
        if let Some(bound) = l.max_velocity {
            for _ in 1..=n {
                for b in bound {
                    (lower[row], upper[row]) = (-b, b);
                    row += 1;
                }
            }
        }
        // The norm rows, |v_k|²/s² ≤ 1 and |u_k|²/a² ≤ 1, then the tour's equalities, then the
        // workspace's rows.
        let limits = self.limit_rows();
        let tour = limits + self.tour.rows();
        lower[row..limits].fill(-INFINITE_BOUND);
        upper[row..limits].fill(1.0);
        lower[limits..tour].fill(0.0);
        upper[limits..tour].fill(0.0);
        self.workspace.single_shooting_bounds(&mut lower[tour..], &mut upper[tour..]);
    }

    fn objective(&self, x: &[f64]) -> f64 {
        let mut scratch = self.scratch.borrow_mut();
        self.rollout(x, &mut scratch.z);
        cost::cost_terms_near(self.problem, self.near.as_ref(), Stages::<D>::new(self.problem.steps, &scratch.z))
            .total()
    }

    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        let n = self.problem.steps;
        let scratch = &mut *self.scratch.borrow_mut();
        self.rollout(x, &mut scratch.z);
        cost::gradient_near(self.problem, self.near.as_ref(), Stages::<D>::new(n, &scratch.z), &mut scratch.grad_z);
        let g = &scratch.grad_z;
        let order = self.order;
        let state =
            |k: usize| Mat::column(&g[state_index::<D>(order, k)..state_index::<D>(order, k) + state_dim(order, D)]);
        let (at, bt) = (self.a.transpose(), self.b.transpose());
        let mut lambda = state(n);
        for j in (0..n).rev() {
            let du =
                Mat::column(&g[control_index::<D>(order, j)..control_index::<D>(order, j) + D]).add(&bt.mul(&lambda));
            for c in 0..D {
                grad[D * j + c] = du.at(c, 0);
            }
            lambda = state(j).add(&at.mul(&lambda));
        }
    }

    /// The limit rows on the rolled-out velocities (see the module docs): v_k,i for
    /// `max_velocity`, then |v_k|²/s², then |u_k|²/a².
    fn constraint_values(&self, x: &[f64], g: &mut [f64]) {
        let (n, l) = (self.problem.steps, &self.problem.limits);
        if self.constraints() == 0 {
            return;
        }
        let mut scratch = self.scratch.borrow_mut();
        self.rollout(x, &mut scratch.z);
        let z = &scratch.z;
        if let Some(chain) = &self.chain {
            let rows = chain.rows();
            g[..rows].fill(0.0);
            for &(row, i, w) in &chain.on_z {
                g[row] += w * z[i];
            }
            for (e, row) in chain.norms.iter().enumerate() {
                let b = ChainRows::vector::<D>(row, self.order, z);
                g[rows + e] = row.scale * b.iter().map(|b| b * b).sum::<f64>();
            }
            self.tour.values(z, &mut g[chain.all_rows()..]);
            return;
        }
        let limits = self.limit_rows();
        let tour = limits + self.tour.rows();
        self.tour.values(z, &mut g[limits..tour]);
        self.workspace.single_shooting_values(z, &mut g[tour..]);
        let velocity = |k: usize| &z[velocity_index::<D>(2, k)..velocity_index::<D>(2, k) + D];
        let mut row = 0;
        if l.max_velocity.is_some() {
            for k in 1..=n {
                g[row..row + D].copy_from_slice(velocity(k));
                row += D;
            }
        }
        if let Some(s) = l.max_speed {
            for k in 1..=n {
                g[row] = velocity(k).iter().map(|v| v * v).sum::<f64>() / (s * s);
                row += 1;
            }
        }
        if let Some(a) = l.max_accel_norm {
            for k in 0..n {
                g[row] = x[D * k..D * (k + 1)].iter().map(|u| u * u).sum::<f64>() / (a * a);
                row += 1;
            }
        }
    }

    /// Velocity and speed rows k = 1..N: the entries (row, u_j,i) for j < k, axis by axis; norm
    /// rows: (row, u_k,i). `jacobian_values` walks the same order.
    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        if let Some(chain) = &self.chain {
            for (e, &(r, c, _)) in chain.on_u.iter().enumerate() {
                (rows[e], cols[e]) = (r as i32, c as i32);
            }
            let mut e = chain.on_u.len();
            for (i, row) in chain.norms.iter().enumerate() {
                for j in 0..row.k {
                    for c in 0..D {
                        (rows[e], cols[e]) = ((chain.rows() + i) as i32, (D * j + c) as i32);
                        e += 1;
                    }
                }
            }
            self.tour_jacobian.jacobian_structure(chain.all_rows(), &mut rows[e..], &mut cols[e..]);
            return;
        }
        let (n, l) = (self.problem.steps, &self.problem.limits);
        let (mut e, mut row) = (0, 0);
        let mut push = |r: usize, c: usize| {
            rows[e] = r as i32;
            cols[e] = c as i32;
            e += 1;
        };
        if l.max_velocity.is_some() {
            for k in 1..=n {
                for i in 0..D {
                    for j in 0..k {
                        push(row, D * j + i);
                    }
                    row += 1;
                }
            }
        }
        if l.max_speed.is_some() {
            for k in 1..=n {
                for i in 0..D {
                    for j in 0..k {
                        push(row, D * j + i);
                    }
                }
                row += 1;
            }
        }
        if l.max_accel_norm.is_some() {
            for k in 0..n {
                for i in 0..D {
                    push(row, D * k + i);
                }
                row += 1;
            }
        }
        let e = self.limit_nonzeros();
        self.tour_jacobian.jacobian_structure(row, &mut rows[e..], &mut cols[e..]);
        let (e, row) = (e + self.tour_jacobian.jacobian_nonzeros(), row + self.tour.rows());
        self.workspace.single_shooting_structure(row, &mut rows[e..], &mut cols[e..]);
    }

    /// ∂v_k,i/∂u_j,i = dt for j < k; ∂(|v_k|²/s²)/∂u_j,i = 2 v_k,i dt/s²; ∂(|u_k|²/a²)/∂u_k,i = 2u_k,i/a².
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        if let Some(chain) = &self.chain {
            for (v, &(_, _, c)) in values.iter_mut().zip(&chain.on_u) {
                *v = c;
            }
            let mut e = chain.on_u.len();
            if !chain.norms.is_empty() {
                let mut scratch = self.scratch.borrow_mut();
                self.rollout(x, &mut scratch.z);
                for row in &chain.norms {
                    let b = ChainRows::vector::<D>(row, self.order, &scratch.z);
                    for &coefficient in &row.coefficients {
                        for bc in b {
                            values[e] = 2.0 * row.scale * bc * coefficient;
                            e += 1;
                        }
                    }
                }
            }
            self.tour_jacobian.jacobian_values(&mut values[e..]);
            return;
        }
        let (n, l, dt) = (self.problem.steps, &self.problem.limits, self.problem.dt);
        let limits = self.limit_nonzeros();
        let tour = limits + self.tour_jacobian.jacobian_nonzeros();
        self.tour_jacobian.jacobian_values(&mut values[limits..tour]);
        self.workspace.single_shooting_jacobian(&mut values[tour..]);
        if !l.any() {
            return;
        }
        let mut e = 0;
        if l.max_velocity.is_some() {
            let count = D * triangle(n);
            values[..count].fill(dt);
            e = count;
        }
        if let Some(s) = l.max_speed {
            let mut scratch = self.scratch.borrow_mut();
            self.rollout(x, &mut scratch.z);
            let z = &scratch.z;
            for k in 1..=n {
                for i in 0..D {
                    let d = 2.0 * z[velocity_index::<D>(2, k) + i] * dt / (s * s);
                    values[e..e + k].fill(d);
                    e += k;
                }
            }
        }
        if let Some(a) = l.max_accel_norm {
            for k in 0..n {
                for i in 0..D {
                    values[e] = 2.0 * x[D * k + i] / (a * a);
                    e += 1;
                }
            }
        }
    }

    /// The full lower triangle, row by row: (0,0), (1,0), (1,1), (2,0), …
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        let mut e = 0;
        for r in 0..self.variables() {
            for c in 0..=r {
                rows[e] = r as i32;
                cols[e] = c as i32;
                e += 1;
            }
        }
        debug_assert_eq!(e, self.hessian_nonzeros());
    }

    fn hessian_values(&self, x: &[f64], obj_factor: f64, lambda: &[f64], values: &mut [f64]) {
        let n = self.problem.steps;
        let scratch = &mut *self.scratch.borrow_mut();
        self.rollout(x, &mut scratch.z);
        cost::hessian_values_near(
            self.problem,
            self.near.as_ref(),
            &self.layout,
            Stages::<D>::new(n, &scratch.z),
            obj_factor,
            &mut scratch.hess_z,
        );

        // Sort the cost's curvature into Q_k and C_k (R goes straight into `values` below).
        let sd = state_dim(self.order, D);
        scratch.q.fill(Mat::zeros(sd, sd));
        scratch.cross.fill(Mat::zeros(sd, D));
        for (&t, &v) in self.targets.iter().zip(&scratch.hess_z) {
            match t {
                Target::State { k, a, b } => {
                    scratch.q[k].data[a][b] += v;
                    if a != b {
                        scratch.q[k].data[b][a] += v;
                    }
                }
                Target::Cross { k, s, c } => scratch.cross[k].data[s][c] += v,
                Target::Ignore | Target::Control { .. } => {}
            }
        }

        if self.order > 2 {
            self.chain_sweep(scratch, values);
            for (&t, &v) in self.targets.iter().zip(&scratch.hess_z) {
                if let Target::Control { slot } = t {
                    values[slot] += v;
                }
            }
            // The linear rows have no curvature; each norm row 2λ·c_j·c_l/bound² per axis.
            if let Some(chain) = &self.chain {
                for (i, row) in chain.norms.iter().enumerate() {
                    let weight = 2.0 * row.scale * lambda[chain.rows() + i];
                    for (j, &cj) in row.coefficients.iter().enumerate() {
                        for (l, &cl) in row.coefficients[..=j].iter().enumerate() {
                            for c in 0..D {
                                values[triangle(D * j + c) + D * l + c] += weight * cj * cl;
                            }
                        }
                    }
                }
            }
            return;
        }
        // Backward sweep over rows i = N−1..0 with M_i = Q_{i+1} + Aᵀ M_{i+1} A.
        let (a, b, d) = (&self.a, &self.b, &self.d);
        let (at, bt) = (a.transpose(), b.transpose());
        let b_minus_d = b.sub(d);
        let mut m = Mat::zeros(sd, sd);
        for i in (0..n).rev() {
            m = scratch.q[i + 1].add(&at.mul(&m).mul(a));
            let bt_m = bt.mul(&m);
            let diagonal = bt_m.mul(b);
            let (alpha, beta) = if i > 0 {
                let ct = scratch.cross[i].transpose();
                (diagonal.add(&ct.mul(&b_minus_d)), bt_m.mul(d).add(&ct.mul(d)))
            } else {
                (diagonal, bt_m.mul(d))
            };
            for row_axis in 0..D {
                let r = D * i + row_axis;
                let row = &mut values[triangle(r)..triangle(r) + r + 1];
                for j in 0..i {
                    let lag = (i - j) as f64;
                    for col_axis in 0..D {
                        row[D * j + col_axis] = alpha.at(row_axis, col_axis) + lag * beta.at(row_axis, col_axis);
                    }
                }
                for col_axis in 0..=row_axis {
                    row[D * i + col_axis] = diagonal.at(row_axis, col_axis);
                }
            }
        }

        for (&t, &v) in self.targets.iter().zip(&scratch.hess_z) {
            if let Target::Control { slot } = t {
                values[slot] += v;
            }
        }
        self.add_limit_curvature(lambda, &mut scratch.suffix, values);
    }
}

/// Offset of v_k in the stage-major vector of a chain of `order` links.
fn velocity_index<const D: usize>(order: usize, k: usize) -> usize {
    state_index::<D>(order, k) + link(D, 1)
}

impl<const D: usize> SingleShooting<'_, D> {
    /// The Hessian's sweep for a chain of order 3 or 4, where A^δ B is a polynomial of degree
    /// order − 1 in δ (not affine): with M_i as for the double integrator, block (i, j), j < i,
    /// δ = i − j, is Bᵀ M_i (A^δ B) + C_iᵀ (A^{δ−1} B), the diagonal block Bᵀ M_i B, from the
    /// stored powers (O(N²) blocks of O(D²·order·D) each). The controls' own R follows.
    fn chain_sweep(&self, scratch: &Scratch, values: &mut [f64]) {
        let (n, sd) = (self.problem.steps, state_dim(self.order, D));
        let (a, b, powers) = (&self.a, &self.b, &self.powers);
        let (at, bt) = (a.transpose(), b.transpose());
        let mut m = Mat::zeros(sd, sd);
        for i in (0..n).rev() {
            m = scratch.q[i + 1].add(&at.mul(&m).mul(a));
            let bt_m = bt.mul(&m);
            let diagonal = bt_m.mul(b);
            let ct = scratch.cross[i].transpose();
            for j in 0..i {
                let lag = i - j;
                let block = bt_m.mul(&powers[lag]).add(&ct.mul(&powers[lag - 1]));
                for row_axis in 0..D {
                    let r = D * i + row_axis;
                    for col_axis in 0..D {
                        values[triangle(r) + D * j + col_axis] = block.at(row_axis, col_axis);
                    }
                }
            }
            for row_axis in 0..D {
                let r = D * i + row_axis;
                for col_axis in 0..=row_axis {
                    values[triangle(r) + D * i + col_axis] = diagonal.at(row_axis, col_axis);
                }
            }
        }
    }

    /// Rows of the limits, before the tour's and the workspace's.
    fn limit_rows(&self) -> usize {
        self.constraints() - self.tour.rows() - self.workspace.single_shooting_rows()
    }

    /// Jacobian entries of the limits, before the tour's and the workspace's.
    fn limit_nonzeros(&self) -> usize {
        self.jacobian_nonzeros() - self.tour_jacobian.jacobian_nonzeros() - self.workspace.single_shooting_nonzeros()
    }

    /// The limits' λ-weighted curvature in the Hessian of the Lagrangian (the velocity rows are
    /// linear): a speed row k adds (2dt²/s²)·λ_k to every (u_j,i, u_l,i) with j, l < k, so entry
    /// (u_j,i, u_l,i), l ≤ j, gets (2dt²/s²)·Σ_{k>j} λ_k (a suffix sum: O(N²) in all); a norm row
    /// adds 2λ_k/a² to u_k's diagonal.
    fn add_limit_curvature(&self, lambda: &[f64], suffix: &mut [f64], values: &mut [f64]) {
        let (n, l, dt) = (self.problem.steps, &self.problem.limits, self.problem.dt);
        let mut row = if l.max_velocity.is_some() { D * n } else { 0 };
        if let Some(s) = l.max_speed {
            // suffix[m] = Σ_{k=m..N} λ of knot k's row.
            suffix[n + 1] = 0.0;
            for k in (1..=n).rev() {
                suffix[k] = suffix[k + 1] + lambda[row + k - 1];
            }
            let scale = 2.0 * dt * dt / (s * s);
            for j in 0..n {
                let w = scale * suffix[j + 1];
                for i in 0..D {
                    let r = D * j + i;
                    for m in 0..=j {
                        values[triangle(r) + D * m + i] += w;
                    }
                }
            }
            row += n;
        }
        if let Some(a) = l.max_accel_norm {
            for k in 0..n {
                for i in 0..D {
                    let r = D * k + i;
                    values[triangle(r) + r] += 2.0 * lambda[row + k] / (a * a);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lower_triangle_slots_are_row_major() {
        assert_eq!(triangle(0), 0);
        assert_eq!(triangle(1), 1);
        assert_eq!(triangle(4), 10);
        match target::<2>(Var::Control { k: 1, c: 0 }, Var::Control { k: 0, c: 1 }) {
            Target::Control { slot } => assert_eq!(slot, triangle(2) + 1),
            other => panic!("{other:?}"),
        }
    }
}
