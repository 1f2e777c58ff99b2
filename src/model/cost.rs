//! The cost J and its exact derivatives: quadratic control, smoothness and terminal terms, and
//! the softplus obstacle penalty.
//!
//! J = w_u Σ_{k<N} |u_k|² + w_s Σ_{k<N-1} |u_{k+1}−u_k|² + w_t |x_N − x*|² + w_o Σ_{k=1..N} Σ_o P_o(p_k),
//! P_o(p) = Π_i σ(p_i − min_i)·σ(max_i − p_i) over the D axes, σ(z) = ln(1+e^{αz})/α (each box
//! grown by `vehicle.radius` on every side: the penalty of the body, not of its centre); every
//! function is generic over the dimension D (the plane: 4 softplus factors, space: 6).
//!
//! With `weights.scale = "per-second"` the sums become integrals over time: w_u and w_o are
//! multiplied by dt and w_s divided by it (∫|Δu/dt|² dt over each step is |Δu|²/dt); every
//! function here reads the weights through [`Weights::on_grid`], so the derivatives follow.

use crate::model::aabb::Aabb;
use crate::model::box_index::{BoxIndex, penalty_reach};
use crate::model::kinematics::{MAX_ORDER, Point, basis_position, link, position_basis, stage_dim, state_dim};
use crate::model::problem::{Problem, Weights};
use crate::model::trajectory::{Stages, control_index, state_index};

/// Entries in the lower triangle of an n×n symmetric matrix.
const fn triangle(n: usize) -> usize {
    n * (n + 1) / 2
}

/// σ(z) = ln(1+e^{αz})/α and its first two derivatives, at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Softplus {
    pub value: f64,
    /// σ'(z) = 1/(1+e^{−αz}) (the logistic function of αz).
    pub slope: f64,
    /// σ''(z) = α·σ'(z)·(1−σ'(z)).
    pub curvature: f64,
}

/// Evaluates σ and its derivatives without overflow for any finite z: with t = αz,
/// ln(1+e^t) = max(t, 0) + ln(1+e^{−|t|}), and the logistic terms use e^{−|t|} ≤ 1 only.
#[inline]
pub fn softplus(alpha: f64, z: f64) -> Softplus {
    let t = alpha * z;
    let e = (-t.abs()).exp(); // in (0, 1]
    let value = (t.max(0.0) + e.ln_1p()) / alpha;
    let one_plus_e = 1.0 + e;
    let slope = if t >= 0.0 { 1.0 / one_plus_e } else { e / one_plus_e };
    let curvature = alpha * e / (one_plus_e * one_plus_e);
    Softplus { value, slope, curvature }
}

/// The obstacle penalty P at a point, with its gradient and Hessian in p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penalty<const D: usize = 2> {
    pub value: f64,
    pub gradient: [f64; D],
    /// Symmetric: hessian[i][j] = ∂²P/∂p_i∂p_j.
    pub hessian: [[f64; D]; D],
}

/// One axis's factor σ(s−lo)·σ(hi−s) with its first two derivatives in s.
#[inline]
pub(crate) fn axis_factor(alpha: f64, s: f64, lo: f64, hi: f64) -> (f64, f64, f64) {
    let a = softplus(alpha, s - lo);
    let b = softplus(alpha, hi - s);
    let value = a.value * b.value;
    let d1 = a.slope * b.value - a.value * b.slope;
    let d2 = a.curvature * b.value - 2.0 * a.slope * b.slope + a.value * b.curvature;
    (value, d1, d2)
}

/// P(p) = Π_i F_i(p_i), F_i(s) = σ(s − min_i)·σ(max_i − s), for one box, with exact
/// derivatives: ∂_i P = F_i' Π_{j≠i} F_j, ∂_ii P = F_i'' Π_{j≠i} F_j, ∂_ij P = F_i' F_j' Π_{k≠i,j} F_k.
/// The products run in axis order from 1.0, so in the plane this is X·Y, (X'·Y, X·Y'),
/// [[X''·Y, X'·Y'], [X'·Y', X·Y'']] bit for bit.
#[inline]
#[allow(clippy::needless_range_loop)] // index loops on purpose: see the first comment
pub fn penalty<const D: usize>(alpha: f64, b: &Aabb<D>, p: Point<D>) -> Penalty<D> {
    // Plain index loops (no closures or iterator adapters): this runs for every obstacle at
    // every sample of every evaluation, also in the unoptimised test builds.
    let mut f = [(0.0, 0.0, 0.0); D];
    let mut value = 1.0;
    for i in 0..D {
        f[i] = axis_factor(alpha, p[i], b.min[i], b.max[i]);
        value *= f[i].0;
    }
    let mut out = Penalty { value, gradient: [0.0; D], hessian: [[0.0; D]; D] };
    for i in 0..D {
        let mut others = 1.0;
        for k in 0..D {
            if k != i {
                others *= f[k].0;
            }
        }
        out.gradient[i] = f[i].1 * others;
        out.hessian[i][i] = f[i].2 * others;
        for j in 0..i {
            let mut rest = 1.0;
            for k in 0..D {
                if k != i && k != j {
                    rest *= f[k].0;
                }
            }
            let h = f[i].1 * f[j].1 * rest;
            out.hessian[i][j] = h;
            out.hessian[j][i] = h;
        }
    }
    out
}

/// J of `problem` at the stage vector `z` (`cost_terms`, summed), and the length of that vector.
impl<const D: usize> Problem<D> {
    /// Number of variables of this problem's stage vector, `variable_count::<D>(order, steps)`.
    pub fn variables(&self) -> usize {
        crate::model::trajectory::variable_count::<D>(self.order(), self.steps)
    }

    /// J at the stage vector `z`.
    pub fn cost(&self, z: &[f64]) -> f64 {
        cost_terms(self, Stages::<D>::new(self.steps, z)).total()
    }
}

/// The four weighted terms of J.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CostTerms {
    pub control: f64,
    pub smoothness: f64,
    pub terminal: f64,
    pub obstacle: f64,
    /// w_T·T (`weights.time` with `horizon.free_time`; 0 on a fixed grid).
    pub time: f64,
}

impl CostTerms {
    /// J, summed in a fixed order so the reported cost is reproducible to the last bit (the time
    /// term, 0.0 on a fixed grid, adds nothing there: no other term is −0.0).
    pub fn total(&self) -> f64 {
        self.control + self.smoothness + self.terminal + self.obstacle + self.time
    }
}

/// The weights the sums over the grid are multiplied by (`weights.scale` applied).
#[inline]
fn grid_weights<const D: usize>(problem: &Problem<D>) -> Weights {
    problem.weights.on_grid(problem.dt)
}

#[inline]
fn squared_norm<const D: usize>(v: [f64; D]) -> f64 {
    v.iter().map(|c| c * c).sum()
}

/// The obstacles near each point, for the penalty sums: a [`BoxIndex`] over the problem's
/// obstacles and the reach beyond which a box's penalty is exactly zero ([`penalty_reach`]).
/// The index is [`BoxIndex::shared`]: the transcription's, the solved trajectory's cost terms'
/// and the union's (of the same boxes) are one, built once per plan. A sum over the boxes it
/// finds is the sum over every box bit for bit, since each box left out adds ±0.0.
#[derive(Debug, Clone)]
pub struct NearBoxes<const D: usize> {
    index: std::sync::Arc<BoxIndex<D>>,
    reach: f64,
}

/// Obstacles from which on an index is built for the penalty sums (below it the plain loop is
/// as fast).
const INDEX_FROM: usize = 16;

impl<const D: usize> NearBoxes<D> {
    /// The index of `problem.obstacles` at its α.
    /// The boxes indexed are those the penalty sees: each grown by `vehicle.radius`.
    pub fn new(problem: &Problem<D>) -> NearBoxes<D> {
        let (lo, hi): (Vec<[f64; D]>, Vec<[f64; D]>) = problem
            .obstacles
            .iter()
            .map(|b| {
                let b = body_box(problem, b);
                (b.min, b.max)
            })
            .unzip();
        NearBoxes { index: BoxIndex::shared(&lo, &hi), reach: penalty_reach(problem.alpha) }
    }

    /// [`NearBoxes::new`] when the problem has enough obstacles for an index to pay.
    pub fn when_worth(problem: &Problem<D>) -> Option<NearBoxes<D>> {
        (problem.obstacles.len() >= INDEX_FROM).then(|| NearBoxes::new(problem))
    }
}

/// What a penalty sum runs over: every obstacle, or those `near` finds (`scratch` holds them).
struct Lookup<'a, const D: usize> {
    near: Option<&'a NearBoxes<D>>,
    scratch: Vec<usize>,
}

impl<'a, const D: usize> Lookup<'a, D> {
    fn new(near: Option<&'a NearBoxes<D>>) -> Self {
        Lookup { near, scratch: Vec::new() }
    }
}

/// The box the body's penalty sees: `rect` grown by `vehicle.radius` (`model::body`); a point's
/// (radius 0) as given. With a `[workspace]`, a box that reaches the wall of the room left for
/// the centre on an axis (no centre fits between it and the wall) is then mirrored through that
/// wall on that axis ([`through_walls`]).
#[inline]
fn body_box<const D: usize>(problem: &Problem<D>, rect: &Aabb<D>) -> Aabb<D> {
    let grown = match problem.vehicle_radius {
        0.0 => *rect,
        r => rect.grown(r),
    };
    match problem.workspace.as_ref().and_then(|w| w.for_centre(problem.vehicle_radius)) {
        None => grown,
        Some(room) => through_walls(&grown, &room),
    }
}

/// `b` extended through each wall of `room` it reaches: on an axis where b.min ≤ room.min <
/// b.max, b.min moves to room.min − (b.max − room.min), so the wall is in the middle of the box
/// on that axis (and the same for max). The penalty's product of softplus factors vanishes at a
/// box's faces, so a box standing on the floor or against a wall (a door's wall, a table leg)
/// would push least exactly where the room confines the path: a plan slipped through the corner
/// between the box and the floor. Inside the room (for the centre) the extended box covers the
/// same points as `b`, so the obstacles the clearance, the routes and the reports see are
/// unchanged; only the penalty, which is now large at the wall, differs.
#[inline]
fn through_walls<const D: usize>(b: &Aabb<D>, room: &Aabb<D>) -> Aabb<D> {
    let mut out = *b;
    for i in 0..D {
        if b.min[i] <= room.min[i] && room.min[i] < b.max[i] {
            out.min[i] = room.min[i] - (b.max[i] - room.min[i]);
        }
        if b.min[i] < room.max[i] && room.max[i] <= b.max[i] {
            out.max[i] = room.max[i] + (room.max[i] - b.min[i]);
        }
    }
    out
}

/// Adds one box's penalty at p to `total`.
#[inline]
fn add_penalty<const D: usize>(total: &mut Penalty<D>, problem: &Problem<D>, rect: &Aabb<D>, p: Point<D>) {
    let mut one = penalty(problem.alpha, rect, p);
    if problem.normalize_penalty {
        // `penalty.normalize`: near its centre the product of softplus factors is about
        // Π_i h_i², so a box's push grows with its size^{2D}; dividing by that (up to
        // `NORMALIZED_UP_TO`) gives a 0.2 m trunk the push of a 2 m block.
        let scale: f64 = (0..D)
            .map(|i| {
                let h = (0.5 * (rect.max[i] - rect.min[i])).min(crate::model::problem::NORMALIZED_UP_TO);
                h * h
            })
            .product();
        let f = 1.0 / scale;
        one.value *= f;
        for i in 0..D {
            one.gradient[i] *= f;
            for j in 0..D {
                one.hessian[i][j] *= f;
            }
        }
    }
    total.value += one.value;
    for i in 0..D {
        total.gradient[i] += one.gradient[i];
        for j in 0..D {
            total.hessian[i][j] += one.hessian[i][j];
        }
    }
}

/// Sum of every obstacle's penalty at point p (unweighted), in obstacle order; with an index,
/// over the obstacles within its reach only, which is the same sum bit for bit.
#[inline]
fn penalty_sum<const D: usize>(problem: &Problem<D>, lookup: &mut Lookup<'_, D>, p: Point<D>) -> Penalty<D> {
    let mut total = Penalty { value: 0.0, gradient: [0.0; D], hessian: [[0.0; D]; D] };
    match lookup.near {
        None => {
            for rect in &problem.obstacles {
                add_penalty(&mut total, problem, &body_box(problem, rect), p);
            }
        }
        Some(near) => {
            near.index.near(p, near.reach, &mut lookup.scratch);
            for &i in &lookup.scratch {
                add_penalty(&mut total, problem, &body_box(problem, &problem.obstacles[i]), p);
            }
        }
    }
    total
}

/// The penalty sums of one evaluation for the free-time cost (`model::free_time`): every
/// obstacle's, or those `near` finds, at a point (the same sums as the cost's own).
pub(crate) struct PenaltyProbe<'a, const D: usize>(Lookup<'a, D>);

impl<'a, const D: usize> PenaltyProbe<'a, D> {
    pub(crate) fn new(near: Option<&'a NearBoxes<D>>) -> Self {
        PenaltyProbe(Lookup::new(near))
    }

    /// Σ_o P_o(p) with its gradient and Hessian in p.
    pub(crate) fn at(&mut self, problem: &Problem<D>, p: Point<D>) -> Penalty<D> {
        penalty_sum(problem, &mut self.0, p)
    }
}

/// The positions at which the obstacle penalty is sampled, and their derivatives.
///
/// With S = `samples_per_step`, interval k contributes samples at τ_j = j·dt/S, j = 1..S: the
/// last is the knot p_{k+1} itself (the seed's term when S = 1); the others are the exact
/// position p_k + v_k τ + ½ u_k τ² between knots (with jerk or snap input the chain's Taylor
/// series, `kinematics::position_basis`), linear in interval k's own variables (x_k, u_k) with
/// the coefficients of [`position_basis`]. Every sample has weight w_o/S.
#[inline]
fn sample_coefficients(order: usize, dt: f64, samples: usize, j: usize) -> [f64; MAX_ORDER + 1] {
    position_basis(order, j as f64 * dt / samples as f64)
}

/// Position of an in-between sample from interval k's variables.
#[inline]
fn sample_position<const D: usize>(z: &Stages<'_, D>, k: usize, c: &[f64; MAX_ORDER + 1]) -> Point<D> {
    basis_position(c, &z.state(k), z.control(k))
}

/// Evaluates the four cost terms at a stage vector.
pub fn cost_terms<const D: usize>(problem: &Problem<D>, z: Stages<'_, D>) -> CostTerms {
    cost_terms_near(problem, NearBoxes::when_worth(problem).as_ref(), z)
}

/// [`cost_terms`] with the penalty sums over the obstacles `near` finds (`None`: every one);
/// the same value bit for bit.
pub fn cost_terms_near<const D: usize>(
    problem: &Problem<D>,
    near: Option<&NearBoxes<D>>,
    z: Stages<'_, D>,
) -> CostTerms {
    let lookup = &mut Lookup::new(near);
    let n = z.steps();
    let w = &grid_weights(problem);
    let control: f64 = (0..n).map(|k| squared_norm(z.control(k))).sum();
    let smoothness: f64 = (1..n)
        .map(|k| {
            let (a, b) = (z.control(k), z.control(k - 1));
            squared_norm::<D>(std::array::from_fn(|c| a[c] - b[c]))
        })
        .sum();
    let x_n = z.state(n);
    let (x_n, g) = (x_n.as_flattened(), problem.goal.as_flattened());
    let terminal: f64 = x_n.iter().zip(g).map(|(x, g)| (x - g) * (x - g)).sum();
    let mut obstacle = 0.0;
    if !problem.obstacles.is_empty() {
        obstacle = (1..=n).map(|k| penalty_sum(problem, lookup, z.position(k)).value).sum();
        let s = problem.samples_per_step;
        for j in 1..s {
            let c = sample_coefficients(z.order(), problem.dt, s, j);
            for k in 0..n {
                obstacle += penalty_sum(problem, lookup, sample_position(&z, k, &c)).value;
            }
        }
    }
    // `+ 0.0` turns −0.0 (an empty f64 sum, e.g. smoothness at N = 1, times a weight) into 0.0,
    // so no reported term is ever negative zero; it leaves every other value bit for bit as is.
    CostTerms {
        control: w.control * control + 0.0,
        smoothness: w.smoothness * smoothness + 0.0,
        terminal: w.terminal * terminal + 0.0,
        obstacle: w.obstacle / problem.samples_per_step as f64 * obstacle + 0.0,
        time: 0.0,
    }
}

/// Writes ∇J at `z` into `grad` (every entry is overwritten).
pub fn gradient<const D: usize>(problem: &Problem<D>, z: Stages<'_, D>, grad: &mut [f64]) {
    gradient_near(problem, NearBoxes::when_worth(problem).as_ref(), z, grad)
}

/// [`gradient`] with the penalty sums over the obstacles `near` finds; the same bit for bit.
pub fn gradient_near<const D: usize>(
    problem: &Problem<D>,
    near: Option<&NearBoxes<D>>,
    z: Stages<'_, D>,
    grad: &mut [f64],
) {
    let lookup = &mut Lookup::new(near);
    let (n, order) = (z.steps(), z.order());
    let w = &grid_weights(problem);
    grad.fill(0.0);
    for k in 0..n {
        let u = z.control(k);
        let i = control_index::<D>(order, k);
        for c in 0..D {
            grad[i + c] += 2.0 * w.control * u[c];
        }
        if k + 1 < n {
            let next = z.control(k + 1);
            let j = control_index::<D>(order, k + 1);
            for c in 0..D {
                let d = 2.0 * w.smoothness * (next[c] - u[c]);
                grad[j + c] += d;
                grad[i + c] -= d;
            }
        }
    }
    let x_n = z.state(n);
    let (x_n, goal) = (x_n.as_flattened(), problem.goal.as_flattened());
    let i = state_index::<D>(order, n);
    for c in 0..state_dim(order, D) {
        grad[i + c] += 2.0 * w.terminal * (x_n[c] - goal[c]);
    }
    if !problem.obstacles.is_empty() {
        let s = problem.samples_per_step;
        let wo = w.obstacle / s as f64;
        for k in 1..=n {
            let p = penalty_sum(problem, lookup, z.position(k));
            let i = state_index::<D>(order, k) + link(D, 0);
            for c in 0..D {
                grad[i + c] += wo * p.gradient[c];
            }
        }
        for j in 1..s {
            let c = sample_coefficients(z.order(), problem.dt, s, j);
            for k in 0..n {
                let p = penalty_sum(problem, lookup, sample_position(&z, k, &c));
                let i = state_index::<D>(order, k);
                // Local variables (p, v, u) of interval k are contiguous.
                for a in 0..stage_dim(order, D) {
                    grad[i + a] += wo * c[a / D] * p.gradient[a % D];
                }
            }
        }
    }
}

/// Position of (row, column) a ≥ b in a packed lower triangle (row by row).
const fn packed(a: usize, b: usize) -> usize {
    triangle(a) + b
}

/// The sparsity pattern of ∇²J (lower triangle, row ≥ column) and where each term's entries go,
/// for a problem in `dim` dimensions. The constraints are linear, so this is also the pattern
/// of the Lagrangian's Hessian.
///
/// Entries, for N steps (7N in all in the plane with S = 1, 12N in space):
/// - k = 1..N: the packed position block of p_k — knot penalty, plus terminal at k = N;
/// - the diagonal of x_N's other links (v_N) — terminal;
/// - k = 0..N−1: u_k's diagonal — control and smoothness;
/// - k = 1..N−1: (u_k,i, u_{k−1},i) — smoothness coupling;
/// - with S > 1, the rest of each interval's stage-block lower triangle — in-between samples.
#[derive(Debug, Clone)]
pub struct HessianLayout {
    pub rows: Vec<i32>,
    pub cols: Vec<i32>,
    dim: usize,
    /// Slots of the packed position block of p_k, `triangle(dim)` per knot, knot k at k − 1.
    knot: Vec<usize>,
    /// Slots of the diagonal of x_N's links after the position.
    terminal_velocity: Vec<usize>,
    /// Slots of u_k's diagonal, `dim` per step.
    control_diagonal: Vec<usize>,
    /// Slots of (u_k,i, u_{k−1},i), `dim` per step k = 1..N−1, at k − 1.
    smoothness: Vec<usize>,
    /// Per interval k, the slot of each packed stage-block lower-triangle entry; empty when S = 1.
    interval: Vec<usize>,
}

impl HessianLayout {
    pub fn new<const D: usize>(order: usize, steps: usize, samples_per_step: usize) -> HessianLayout {
        let mut rows = Vec::new();
        let mut cols = Vec::new();
        let mut slots = std::collections::HashMap::new();
        let mut slot = |r: usize, c: usize| -> usize {
            debug_assert!(r >= c);
            *slots.entry((r, c)).or_insert_with(|| {
                rows.push(r as i32);
                cols.push(c as i32);
                rows.len() - 1
            })
        };
        // The order of the `slot` calls is the order of the pattern Ipopt sees: keep it.
        let mut knot = Vec::with_capacity(triangle(D) * steps);
        for k in 1..=steps {
            let i = state_index::<D>(order, k) + link(D, 0);
            for a in 0..D {
                for b in 0..=a {
                    knot.push(slot(i + a, i + b));
                }
            }
        }
        let i = state_index::<D>(order, steps) + link(D, 1);
        let terminal_velocity = (0..state_dim(order, D) - D).map(|c| slot(i + c, i + c)).collect();
        let mut control_diagonal = Vec::with_capacity(D * steps);
        for k in 0..steps {
            let i = control_index::<D>(order, k);
            control_diagonal.extend((0..D).map(|c| slot(i + c, i + c)));
        }
        let mut smoothness = Vec::new();
        for k in 1..steps {
            let (i, j) = (control_index::<D>(order, k), control_index::<D>(order, k - 1));
            smoothness.extend((0..D).map(|c| slot(i + c, j + c)));
        }
        let mut interval = Vec::new();
        if samples_per_step > 1 {
            for k in 0..steps {
                let base = state_index::<D>(order, k);
                for a in 0..stage_dim(order, D) {
                    for b in 0..=a {
                        interval.push(slot(base + a, base + b));
                    }
                }
            }
        }
        HessianLayout { rows, cols, dim: D, knot, terminal_velocity, control_diagonal, smoothness, interval }
    }

    pub(crate) fn nonzeros(&self) -> usize {
        self.rows.len()
    }
}

/// Writes `scale`·∇²J at `z` into `values`, in the order of `layout`.
pub fn hessian_values<const D: usize>(
    problem: &Problem<D>,
    layout: &HessianLayout,
    z: Stages<'_, D>,
    scale: f64,
    values: &mut [f64],
) {
    hessian_values_near(problem, NearBoxes::when_worth(problem).as_ref(), layout, z, scale, values)
}

/// [`hessian_values`] with the penalty sums over the obstacles `near` finds; the same bit for bit.
pub fn hessian_values_near<const D: usize>(
    problem: &Problem<D>,
    near: Option<&NearBoxes<D>>,
    layout: &HessianLayout,
    z: Stages<'_, D>,
    scale: f64,
    values: &mut [f64],
) {
    let lookup = &mut Lookup::new(near);
    assert_eq!(layout.dim, D, "a Hessian layout of the problem's dimension");
    let (n, order) = (z.steps(), z.order());
    let w = &grid_weights(problem);
    let s = problem.samples_per_step;
    values.fill(0.0);
    let terminal = 2.0 * w.terminal * scale;
    let wo = w.obstacle / s as f64 * scale;
    let has_obstacles = !problem.obstacles.is_empty();
    for k in 1..=n {
        let slots = &layout.knot[triangle(D) * (k - 1)..triangle(D) * k];
        if has_obstacles {
            let h = penalty_sum(problem, lookup, z.position(k)).hessian;
            for a in 0..D {
                for b in 0..=a {
                    values[slots[packed(a, b)]] += wo * h[a][b];
                }
            }
        }
        if k == n {
            for a in 0..D {
                values[slots[packed(a, a)]] += terminal;
            }
        }
    }
    for &slot in &layout.terminal_velocity {
        values[slot] += terminal;
    }
    for (k, slots) in layout.control_diagonal.chunks(D).enumerate() {
        let neighbours = usize::from(k > 0) + usize::from(k + 1 < n);
        let d = (2.0 * w.control + 2.0 * w.smoothness * neighbours as f64) * scale;
        for &slot in slots {
            values[slot] += d;
        }
    }
    let off = -2.0 * w.smoothness * scale;
    for &slot in &layout.smoothness {
        values[slot] += off;
    }
    if has_obstacles && s > 1 {
        let block = triangle(stage_dim(order, D));
        for j in 1..s {
            let c = sample_coefficients(z.order(), problem.dt, s, j);
            for (k, slots) in layout.interval.chunks(block).enumerate() {
                let h = penalty_sum(problem, lookup, sample_position(&z, k, &c)).hessian;
                for a in 0..stage_dim(order, D) {
                    for b in 0..=a {
                        values[slots[packed(a, b)]] += wo * c[a / D] * c[b / D] * h[a % D][b % D];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::clearance::Rect;
    use crate::model::trajectory::variable_count;

    /// σ(z) = ln(1 + e^{αz})/α written plainly (no overflow guard: the tests keep αz small).
    fn plain_softplus(alpha: f64, z: f64) -> f64 {
        (alpha * z).exp().ln_1p() / alpha
    }

    fn plain_penalty(alpha: f64, r: &Rect, p: [f64; 2]) -> f64 {
        let s = |z: f64| plain_softplus(alpha, z);
        s(p[0] - r.min[0]) * s(r.max[0] - p[0]) * s(p[1] - r.min[1]) * s(r.max[1] - p[1])
    }

    /// One step of 1 s from rest at the origin under u_0 = (1, 2): x_1 = (0.5, 1, 1, 2).
    fn one_step_problem() -> (Problem, Vec<f64>) {
        let mut problem = Problem::seed();
        problem.steps = 1;
        problem.dt = 1.0;
        problem.start = [[0.0; 2]; 2].into();
        problem.goal = [[1.0, 1.0], [0.0, 0.0]].into();
        problem.weights.control = 2.0;
        problem.weights.smoothness = 3.0;
        problem.weights.terminal = 4.0;
        problem.weights.obstacle = 5.0;
        problem.alpha = 2.0;
        problem.obstacles = vec![Rect { min: [0.0, 0.5], max: [1.0, 1.5] }];
        let z = vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.5, 1.0, 1.0, 2.0];
        assert_eq!(z.len(), variable_count::<2>(2, 1));
        (problem, z)
    }

    #[test]
    fn j_of_a_one_step_problem_by_hand() {
        let (problem, z) = one_step_problem();
        let terms = cost_terms(&problem, Stages::new(1, &z));
        // w_u |u_0|² = 2·(1 + 4); no smoothness pair at N = 1 (and +0.0, not −0.0);
        // w_t |x_1 − x*|² = 4·(0.25 + 0 + 1 + 4).
        assert_eq!(terms.control, 10.0);
        assert_eq!(terms.smoothness.to_bits(), 0.0f64.to_bits());
        assert_eq!(terms.terminal, 21.0);
        // w_o P(p_1), p_1 = (0.5, 1) at the obstacle's centre: σ(0.5)⁴.
        let expected = 5.0 * plain_penalty(2.0, &problem.obstacles[0], [0.5, 1.0]);
        assert!((terms.obstacle - expected).abs() <= 1e-14 * expected, "{} vs {expected}", terms.obstacle);
        assert!((terms.obstacle - 5.0 * plain_softplus(2.0, 0.5).powi(4)).abs() < 1e-14);
        assert_eq!(terms.total(), terms.control + terms.smoothness + terms.terminal + terms.obstacle);
    }

    #[test]
    fn per_second_terms_of_a_two_step_problem_by_hand() {
        // Two steps of 0.5 s from rest under u_0 = (1, 2), u_1 = (3, −2); x_1, x_2 rolled out by hand.
        let (mut problem, _) = one_step_problem();
        problem.steps = 2;
        problem.dt = 0.5;
        problem.weights.scale = crate::model::problem::CostScale::PerSecond;
        // x_1 = (0.125, 0.25, 0.5, 1), x_2 = (0.125 + 0.25 + 0.375, 0.25 + 0.5 − 0.25, 2, 0).
        let z = vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.125, 0.25, 0.5, 1.0, 3.0, -2.0, 0.75, 0.5, 2.0, 0.0];
        let terms = cost_terms(&problem, Stages::new(2, &z));
        // ∫|u|² dt = (5 + 13)·0.5 = 9, ×w_u = 2 → 18; ∫|Δu/dt|² dt = |(2, −4)|²/0.5 = 40, ×3 → 120;
        // terminal |x_2 − (1, 1, 0, 0)|² = 0.0625 + 0.25 + 4 = 4.3125, ×4 → 17.25 (no dt).
        assert_eq!((terms.control, terms.smoothness, terms.terminal), (18.0, 120.0, 17.25));
        // The penalty at p_1 and p_2, each for 0.5 s, × w_o = 5.
        let r = &problem.obstacles[0];
        let expected = 5.0 * 0.5 * (plain_penalty(2.0, r, [0.125, 0.25]) + plain_penalty(2.0, r, [0.75, 0.5]));
        assert!((terms.obstacle - expected).abs() <= 1e-14 * expected, "{} vs {expected}", terms.obstacle);
        // Per-step, the same point: the plain sums.
        problem.weights.scale = crate::model::problem::CostScale::PerStep;
        let plain = cost_terms(&problem, Stages::new(2, &z));
        assert_eq!((plain.control, plain.smoothness, plain.terminal), (36.0, 60.0, 17.25));
    }

    #[test]
    fn in_between_samples_lie_on_the_exact_path_with_weight_w_o_over_s() {
        let (mut problem, z) = one_step_problem();
        problem.samples_per_step = 2;
        let terms = cost_terms(&problem, Stages::new(1, &z));
        // S = 2: the knot p_1 and p(½) = ½·u_0·(½)² = (0.125, 0.25), each weighted w_o/2.
        let r = &problem.obstacles[0];
        let expected = 2.5 * (plain_penalty(2.0, r, [0.5, 1.0]) + plain_penalty(2.0, r, [0.125, 0.25]));
        assert!((terms.obstacle - expected).abs() <= 1e-14 * expected, "{} vs {expected}", terms.obstacle);
        assert_eq!((terms.control, terms.terminal), (10.0, 21.0));
    }

    #[test]
    fn hessian_layout_at_s_1_has_7n_entries_and_at_s_2_every_interval_block() {
        for n in 1..6 {
            assert_eq!(HessianLayout::new::<2>(2, n, 1).nonzeros(), 7 * n, "N = {n}");
            // S > 1: each interval's 21-entry block (stage k's 6 variables; blocks share none),
            // plus what couples or lies outside them: p_N's 3 and v_N's 2 entries and the
            // 2(N − 1) smoothness entries between u_k and u_{k−1}.
            assert_eq!(HessianLayout::new::<2>(2, n, 2).nonzeros(), 21 * n + 5 + 2 * (n - 1), "N = {n}");
        }
    }

    #[test]
    fn a_box_reaching_a_wall_of_the_room_is_mirrored_through_it_by_hand() {
        let room = Aabb { min: [0.0, 0.0], max: [4.0, 3.0] };
        let mirrored = |min: [f64; 2], max: [f64; 2]| {
            let b = through_walls(&Aabb { min, max }, &room);
            (b.min, b.max)
        };
        // Standing on the floor y = 0 (and below it): y from 0 − (1 − 0) = −1.
        assert_eq!(mirrored([1.0, -0.5], [2.0, 1.0]), ([1.0, -1.0], [2.0, 1.0]));
        // Exactly on the floor, too.
        assert_eq!(mirrored([1.0, 0.0], [2.0, 1.0]), ([1.0, -1.0], [2.0, 1.0]));
        // Against the wall x = 4: x to 4 + (4 − 3.5) = 4.5.
        assert_eq!(mirrored([3.5, 1.0], [5.0, 2.0]), ([3.5, 1.0], [4.5, 2.0]));
        // Floor to ceiling: y from 0 − (4 − 0) = −4 to 3 + (3 + 1) = 7.
        assert_eq!(mirrored([1.0, -1.0], [2.0, 4.0]), ([1.0, -4.0], [2.0, 7.0]));
        // Clear of the walls, or wholly outside the room: as it was.
        assert_eq!(mirrored([1.0, 1.0], [2.0, 2.0]), ([1.0, 1.0], [2.0, 2.0]));
        assert_eq!(mirrored([5.0, 1.0], [6.0, 2.0]), ([5.0, 1.0], [6.0, 2.0]));
        // So the penalty at the foot of a wall standing on the floor is no longer ≈ 0.
        let mut problem = Problem::seed();
        problem.obstacles = vec![Aabb { min: [1.9, 0.0], max: [2.1, 2.4] }];
        let foot = [2.0, 0.05];
        let without = penalty_sum(&problem, &mut Lookup::new(None), foot).value;
        problem.workspace = Some(crate::model::room::Workspace { min: [0.0, 0.0], max: [4.5, 4.0] });
        let with = penalty_sum(&problem, &mut Lookup::new(None), foot).value;
        let s = |z: f64| plain_softplus(problem.alpha, z);
        assert!((with - s(0.1) * s(0.1) * s(2.45) * s(2.35)).abs() < 1e-12 * with);
        assert!((without - s(0.1) * s(0.1) * s(0.05) * s(2.35)).abs() < 1e-12 * without);
        assert!(with > 2.0 * without, "{with} vs {without}");
    }

    #[test]
    fn the_penalty_of_a_box_beyond_its_reach_is_exactly_zero() {
        let b = Aabb { min: [0.0, -1.0, 2.0], max: [1.0, 3.0, 2.5] };
        for alpha in [0.5, 10.0, 37.0, 1e4] {
            let r = crate::model::box_index::penalty_reach(alpha);
            for p in [[1.0 + r * 1.0000001, 0.0, 2.2], [0.5, -1.0 - r * 1.0000001, 1e3], [0.3, 0.0, -r * 2.0]] {
                let q = penalty(alpha, &b, p);
                assert_eq!(q.value, 0.0);
                assert!(q.gradient.iter().chain(q.hessian.as_flattened()).all(|&x| x == 0.0), "{q:?}");
            }
        }
    }

    #[test]
    fn sums_over_the_boxes_near_each_point_are_the_sums_over_every_box_bit_for_bit() {
        let mut problem = Problem::seed();
        problem.samples_per_step = 3;
        // Boxes at every distance from the path, some just inside and some just outside the
        // 75 m reach of α = 10, and one the path crosses.
        for i in 0..40 {
            let d = [0.5, 3.0, 20.0, 74.9, 75.1, 200.0][i % 6] + i as f64 * 0.01;
            let (x, y) = if i % 2 == 0 { (5.0 + d, 4.0) } else { (5.0, -d) };
            problem.obstacles.push(Rect { min: [x, y], max: [x + 0.3, y + 0.2] });
        }
        let n = problem.steps;
        let z: Vec<f64> = (0..variable_count::<2>(2, n)).map(|i| ((i * 37 % 101) as f64 / 10.0) - 1.0).collect();
        let near = NearBoxes::new(&problem);
        let stages = || Stages::<2>::new(n, &z);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (all, indexed) =
            (cost_terms_near(&problem, None, stages()), cost_terms_near(&problem, Some(&near), stages()));
        assert_eq!(all.obstacle.to_bits(), indexed.obstacle.to_bits());
        let (mut g1, mut g2) = (vec![0.0; z.len()], vec![0.0; z.len()]);
        gradient_near(&problem, None, stages(), &mut g1);
        gradient_near(&problem, Some(&near), stages(), &mut g2);
        assert_eq!(bits(&g1), bits(&g2));
        let layout = HessianLayout::new::<2>(2, n, problem.samples_per_step);
        let (mut h1, mut h2) = (vec![0.0; layout.nonzeros()], vec![0.0; layout.nonzeros()]);
        hessian_values_near(&problem, None, &layout, stages(), 1.0, &mut h1);
        hessian_values_near(&problem, Some(&near), &layout, stages(), 1.0, &mut h2);
        assert_eq!(bits(&h1), bits(&h2));
    }
}
