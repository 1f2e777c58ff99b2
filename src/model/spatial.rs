//! The model in any dimension `D` (monomorphised for 3): axis-aligned boxes, the obstacle penalty
//! as the product of the 2·D softplus factors, the problem, its cost J with exact gradient and
//! Hessian, the translation- and mirror-invariant seed guess per axis, the exact zero-order-hold
//! motion, and the signed distance of a point and of the exact path to the boxes.
//!
//! 2D problems keep running today's planar code (`cost`, `clearance`, `dynamics`); this module
//! is what a 3D problem is solved with (`transcription::spatial`). [`box_penalty`] for `D` = 2 is
//! bit for bit `cost::penalty` (tested), so the two agree where they overlap.
//!
//! Variables, stage-major like the planar layout: z = [x_0, u_0, x_1, u_1, …, u_{N−1}, x_N] with
//! x_k = (p_k, v_k) (2·D numbers) and u_k (D numbers), so stage k starts at 3·D·k.
//!
//! J = w_u Σ_{k<N} |u_k|² + w_s Σ_{k<N−1} |u_{k+1}−u_k|² + w_t |x_N − x*|² + w_o Σ_{k=1..N} Σ_o P_o(p_k),
//! P_o(p) = Π_i σ(p_i − min_i)·σ(max_i − p_i), the weights through [`Weights::on_grid`] as in 2D.

use crate::model::cost::axis_factor;
use crate::model::limits::{Limits, clip_control};
use crate::model::problem::{SolverSettings, Weights};

/// An axis-aligned box, `min < max` on every axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb<const D: usize> {
    pub min: [f64; D],
    pub max: [f64; D],
}

impl<const D: usize> Aabb<D> {
    /// Signed distance from `p` to this box: the Euclidean distance outside, minus the depth
    /// (the distance to the nearest face) inside, 0 on the boundary.
    pub fn signed_distance(&self, p: [f64; D]) -> f64 {
        let mut outside = 0.0;
        let mut depth = f64::INFINITY;
        for ((&lo, &hi), &x) in self.min.iter().zip(&self.max).zip(&p) {
            let below = lo - x;
            let above = x - hi;
            let gap = below.max(above);
            if gap > 0.0 {
                outside += gap * gap;
            }
            depth = depth.min(-gap);
        }
        if outside > 0.0 { outside.sqrt() } else { -depth.max(0.0) }
    }

    /// The point of this box's boundary nearest to `p`: `p` clamped into the box from outside,
    /// `p` moved onto the nearest face (the first axis on ties) from inside; its distance from
    /// `p` is |[`Self::signed_distance`]|.
    pub fn nearest_boundary_point(&self, p: [f64; D]) -> [f64; D] {
        let mut q: [f64; D] = std::array::from_fn(|i| p[i].clamp(self.min[i], self.max[i]));
        if q != p {
            return q;
        }
        let mut nearest = (f64::INFINITY, 0, 0.0);
        for (i, (&x, (&lo, &hi))) in p.iter().zip(self.min.iter().zip(&self.max)).enumerate() {
            for face in [lo, hi] {
                let d = (x - face).abs();
                if d < nearest.0 {
                    nearest = (d, i, face);
                }
            }
        }
        if let Some(c) = q.get_mut(nearest.1) {
            *c = nearest.2;
        }
        q
    }
}

/// The obstacle penalty at a point with its gradient and Hessian in p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxPenalty<const D: usize> {
    pub value: f64,
    pub gradient: [f64; D],
    pub hessian: [[f64; D]; D],
}

/// P(p) = Π_i F_i(p_i), F_i(s) = σ(s − min_i)·σ(max_i − s), with exact derivatives:
/// ∂_i P = F_i' Π_{j≠i} F_j, ∂_ii P = F_i'' Π_{j≠i} F_j, ∂_ij P = F_i' F_j' Π_{k≠i,j} F_k.
/// Products run in axis order from 1.0, so for `D` = 2 this is `cost::penalty` bit for bit.
#[inline]
pub fn box_penalty<const D: usize>(alpha: f64, b: &Aabb<D>, p: [f64; D]) -> BoxPenalty<D> {
    let f: [(f64, f64, f64); D] = std::array::from_fn(|i| axis_factor(alpha, p[i], b.min[i], b.max[i]));
    let others = |skip_a: usize, skip_b: usize| {
        (0..D).filter(|&k| k != skip_a && k != skip_b).fold(1.0, |product, k| product * f[k].0)
    };
    let value = if D == 0 { 1.0 } else { others(D, D) };
    let gradient = std::array::from_fn(|i| f[i].1 * others(i, i));
    let hessian = std::array::from_fn(|i| {
        std::array::from_fn(|j| if i == j { f[i].2 * others(i, i) } else { f[i].1 * f[j].1 * others(i, j) })
    });
    BoxPenalty { value, gradient, hessian }
}

/// A validated problem in `D` dimensions (only multiple shooting and one penalty sample per
/// interval at the knot: what a 3D config may ask for), with the `limits.max_accel` box and the
/// other hard limits of `model::limits`.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialProblem<const D: usize> {
    pub steps: usize,
    pub dt: f64,
    pub start_position: [f64; D],
    pub start_velocity: [f64; D],
    pub goal_position: [f64; D],
    pub goal_velocity: [f64; D],
    pub max_accel: [f64; D],
    /// `limits.max_velocity`, `limits.max_speed`, `limits.max_accel_norm`.
    pub limits: Limits<D>,
    pub weights: Weights,
    pub obstacles: Vec<Aabb<D>>,
    pub alpha: f64,
    pub guess_accel: [f64; D],
    /// A full starting trajectory replacing the seed guess (`initial_guess.from_csv`, `--init`).
    pub initial_trajectory: Option<Vec<f64>>,
    pub solver: SolverSettings,
}

impl<const D: usize> SpatialProblem<D> {
    /// The starting point: the given trajectory, else [`Self::bang_bang_guess`].
    pub fn initial_guess(&self) -> Vec<f64> {
        self.initial_trajectory.clone().unwrap_or_else(|| self.bang_bang_guess())
    }

    /// Numbers per stage (x_k then u_k).
    pub const STAGE: usize = 3 * D;

    /// Number of variables, 3·D·N + 2·D.
    pub fn variables(&self) -> usize {
        Self::STAGE * self.steps + 2 * D
    }

    /// Offset of x_k (its position; its velocity follows at + D).
    pub fn state_index(k: usize) -> usize {
        Self::STAGE * k
    }

    /// Offset of u_k.
    pub fn control_index(k: usize) -> usize {
        Self::STAGE * k + 2 * D
    }

    /// The start state (p, v) as 2·D numbers.
    pub fn start_state(&self) -> Vec<f64> {
        self.start_position.iter().chain(&self.start_velocity).copied().collect()
    }

    /// The goal state (p, v) as 2·D numbers.
    pub fn goal_state(&self) -> Vec<f64> {
        self.goal_position.iter().chain(&self.goal_velocity).copied().collect()
    }

    /// The seed guess per axis: X_k = x_0, U_k = s ⊙ accel for k < N/2 and −s ⊙ accel after,
    /// s_i = +1 if goal_i ≥ start_i, −1 otherwise (as `guess::bang_bang_guess` in the plane).
    pub fn bang_bang_guess(&self) -> Vec<f64> {
        let n = self.steps;
        let mut z = vec![0.0; self.variables()];
        let x0 = self.start_state();
        for k in 0..=n {
            z[Self::state_index(k)..Self::state_index(k) + 2 * D].copy_from_slice(&x0);
        }
        for k in 0..n {
            let sign = if k < n / 2 { 1.0 } else { -1.0 };
            for i in 0..D {
                let towards = if self.goal_position[i] >= self.start_position[i] { 1.0 } else { -1.0 };
                z[Self::control_index(k) + i] = sign * towards * self.guess_accel[i];
            }
        }
        z
    }

    fn control(z: &[f64], k: usize) -> [f64; D] {
        std::array::from_fn(|i| z[Self::control_index(k) + i])
    }

    fn position(z: &[f64], k: usize) -> [f64; D] {
        std::array::from_fn(|i| z[Self::state_index(k) + i])
    }

    /// Sum of every box's penalty at `p` (unweighted).
    fn penalty_sum(&self, p: [f64; D]) -> BoxPenalty<D> {
        let mut total = BoxPenalty { value: 0.0, gradient: [0.0; D], hessian: [[0.0; D]; D] };
        for b in &self.obstacles {
            let one = box_penalty(self.alpha, b, p);
            total.value += one.value;
            for i in 0..D {
                total.gradient[i] += one.gradient[i];
                for j in 0..D {
                    total.hessian[i][j] += one.hessian[i][j];
                }
            }
        }
        total
    }

    /// J at z.
    pub fn cost(&self, z: &[f64]) -> f64 {
        let n = self.steps;
        let w = self.weights.on_grid(self.dt);
        let sq = |v: &[f64]| v.iter().map(|c| c * c).sum::<f64>();
        let control: f64 = (0..n).map(|k| sq(&Self::control(z, k))).sum();
        let smoothness: f64 = (1..n)
            .map(|k| {
                let (a, b) = (Self::control(z, k), Self::control(z, k - 1));
                sq(&std::array::from_fn::<f64, D, _>(|c| a[c] - b[c]))
            })
            .sum();
        let goal = self.goal_state();
        let x_n = &z[Self::state_index(n)..Self::state_index(n) + 2 * D];
        let terminal: f64 = x_n.iter().zip(&goal).map(|(x, g)| (x - g) * (x - g)).sum();
        let obstacle: f64 = if self.obstacles.is_empty() {
            0.0
        } else {
            (1..=n).map(|k| self.penalty_sum(Self::position(z, k)).value).sum()
        };
        w.control * control + w.smoothness * smoothness + w.terminal * terminal + w.obstacle * obstacle
    }

    /// ∇J at z into `grad` (every entry overwritten).
    pub fn gradient(&self, z: &[f64], grad: &mut [f64]) {
        let n = self.steps;
        let w = self.weights.on_grid(self.dt);
        grad.fill(0.0);
        for k in 0..n {
            let u = Self::control(z, k);
            let at = Self::control_index(k);
            for i in 0..D {
                let mut g = 2.0 * w.control * u[i];
                if k > 0 {
                    g += 2.0 * w.smoothness * (u[i] - z[Self::control_index(k - 1) + i]);
                }
                if k + 1 < n {
                    g -= 2.0 * w.smoothness * (z[Self::control_index(k + 1) + i] - u[i]);
                }
                grad[at + i] = g;
            }
        }
        let goal = self.goal_state();
        let at = Self::state_index(n);
        for c in 0..2 * D {
            grad[at + c] = 2.0 * w.terminal * (z[at + c] - goal[c]);
        }
        if !self.obstacles.is_empty() {
            for k in 1..=n {
                let p = self.penalty_sum(Self::position(z, k));
                for i in 0..D {
                    grad[Self::state_index(k) + i] += w.obstacle * p.gradient[i];
                }
            }
        }
    }

    /// The lower-triangle Hessian entries (row ≥ column) J can have, in a fixed order: per stage
    /// k = 0..N−1 the penalty block of p_k (k ≥ 1, with obstacles), then u_k's diagonal and its
    /// coupling to u_{k−1}; then x_N's penalty block and diagonal.
    pub fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let mut entries = Vec::new();
        let n = self.steps;
        let penalty_block = |entries: &mut Vec<(usize, usize)>, k: usize| {
            let at = Self::state_index(k);
            for i in 0..D {
                for j in 0..=i {
                    entries.push((at + i, at + j));
                }
            }
        };
        for k in 0..n {
            if k >= 1 && !self.obstacles.is_empty() {
                penalty_block(&mut entries, k);
            }
            let at = Self::control_index(k);
            for i in 0..D {
                entries.push((at + i, at + i));
                if k >= 1 {
                    entries.push((at + i, Self::control_index(k - 1) + i));
                }
            }
        }
        let at = Self::state_index(n);
        if !self.obstacles.is_empty() {
            for i in 0..D {
                for j in 0..i {
                    entries.push((at + i, at + j));
                }
            }
        }
        for c in 0..2 * D {
            entries.push((at + c, at + c));
        }
        entries
    }

    /// `scale`·∇²J at z, in [`Self::hessian_structure`]'s order.
    pub fn hessian_values(&self, z: &[f64], scale: f64, values: &mut [f64]) {
        let n = self.steps;
        let w = self.weights.on_grid(self.dt);
        let mut next = 0;
        let mut put = |v: f64| {
            values[next] = scale * v;
            next += 1;
        };
        let obstacles = !self.obstacles.is_empty();
        for k in 0..n {
            if k >= 1 && obstacles {
                let p = self.penalty_sum(Self::position(z, k));
                for i in 0..D {
                    for j in 0..=i {
                        put(w.obstacle * p.hessian[i][j]);
                    }
                }
            }
            let neighbours = usize::from(k >= 1) + usize::from(k + 1 < n);
            for _ in 0..D {
                put(2.0 * w.control + 2.0 * w.smoothness * neighbours as f64);
                if k >= 1 {
                    put(-2.0 * w.smoothness);
                }
            }
        }
        let p = if obstacles { Some(self.penalty_sum(Self::position(z, n))) } else { None };
        if let Some(p) = &p {
            for i in 0..D {
                for j in 0..i {
                    put(w.obstacle * p.hessian[i][j]);
                }
            }
        }
        for c in 0..2 * D {
            let penalty = match &p {
                Some(p) if c < D => w.obstacle * p.hessian[c][c],
                _ => 0.0,
            };
            put(2.0 * w.terminal + penalty);
        }
    }

    /// Makes a solver's result exactly feasible, as the planar `strategy::solve` does: every
    /// control projected onto the acceleration limits (`limits::clip_control`: the `max_accel`
    /// box, then the `max_accel_norm` ball, both of which Ipopt meets only to its tolerances),
    /// x_0 set to the start and the states rolled out from the controls ([`Self::roll_out`]).
    pub fn make_exactly_feasible(&self, z: &mut [f64]) {
        for k in 0..self.steps {
            let u = Self::control_index(k);
            clip_control(&mut z[u..u + D], &self.max_accel, self.limits.max_accel_norm);
        }
        z[..2 * D].copy_from_slice(&self.start_state());
        self.roll_out(z);
    }

    /// Rolls the controls of `z` out from its x_0 with the exact zero-order-hold motion,
    /// p' = p + dt·(v + ½·a·dt), v' = v + a·dt per axis, overwriting x_1..x_N.
    pub fn roll_out(&self, z: &mut [f64]) {
        for k in 0..self.steps {
            let (x, u) = (Self::state_index(k), Self::control_index(k));
            let next = Self::state_index(k + 1);
            for i in 0..D {
                let (p, v, a) = (z[x + i], z[x + D + i], z[u + i]);
                z[next + i] = p + self.dt * (v + 0.5 * a * self.dt);
                z[next + D + i] = v + a * self.dt;
            }
        }
    }

    /// The signed distance from `p` to the union of the boxes (None without boxes): outside, the
    /// distance to the nearest box; inside, minus the depth in the union, the distance to the
    /// nearest point of free space (0 on the union's boundary). A point on the face two boxes
    /// share is inside the union, not on its boundary. The depth is exact for clusters (boxes
    /// touching or overlapping, transitively) of up to [`MAX_EXACT_UNION_CLUSTER`] boxes: the
    /// cluster's coordinates cut space into cells each inside some box or outside all, and the
    /// depth is the distance to the nearest free cell. In a larger cluster it is the depth in the
    /// deepest box holding `p`, a lower bound (the sign stays exact).
    pub fn knot_distance(&self, p: [f64; D]) -> Option<f64> {
        let per_box = self.obstacles.iter().map(|b| b.signed_distance(p)).reduce(f64::min)?;
        if per_box > 0.0 {
            return Some(per_box);
        }
        // In a closed box: the boxes touching it or overlapping it, transitively.
        let touch = |a: &Aabb<D>, b: &Aabb<D>| (0..D).all(|i| a.min[i] <= b.max[i] && b.min[i] <= a.max[i]);
        let mut cluster: Vec<usize> =
            (0..self.obstacles.len()).filter(|&i| self.obstacles[i].signed_distance(p) <= 0.0).collect();
        let mut next = 0;
        while next < cluster.len() {
            let a = self.obstacles[cluster[next]];
            for (j, b) in self.obstacles.iter().enumerate() {
                if !cluster.contains(&j) && touch(&a, b) {
                    cluster.push(j);
                }
            }
            next += 1;
        }
        if cluster.len() == 1 || cluster.len() > MAX_EXACT_UNION_CLUSTER {
            return Some(per_box);
        }
        let boxes: Vec<Aabb<D>> = cluster.iter().map(|&i| self.obstacles[i]).collect();
        let cuts: [Vec<f64>; D] = std::array::from_fn(|i| {
            let mut c: Vec<f64> = boxes.iter().flat_map(|b| [b.min[i], b.max[i]]).collect();
            c.sort_by(f64::total_cmp);
            c.dedup();
            c
        });
        // Interval j of axis i runs from cuts[j − 1] to cuts[j] (unbounded at both ends).
        let bounds = |i: usize, j: usize| {
            let lo = if j == 0 { f64::NEG_INFINITY } else { cuts[i][j - 1] };
            let hi = if j == cuts[i].len() { f64::INFINITY } else { cuts[i][j] };
            (lo, hi)
        };
        let counts: [usize; D] = std::array::from_fn(|i| cuts[i].len() + 1);
        let mut depth = f64::INFINITY;
        let mut index = [0usize; D];
        'cells: loop {
            let cell: [(f64, f64); D] = std::array::from_fn(|i| bounds(i, index[i]));
            let covered = boxes.iter().any(|b| (0..D).all(|i| b.min[i] <= cell[i].0 && cell[i].1 <= b.max[i]));
            if !covered {
                let gap = (0..D).map(|i| (cell[i].0 - p[i]).max(p[i] - cell[i].1).max(0.0).powi(2)).sum::<f64>();
                depth = depth.min(gap.sqrt());
            }
            for i in 0..D {
                index[i] += 1;
                if index[i] < counts[i] {
                    continue 'cells;
                }
                index[i] = 0;
            }
            break;
        }
        Some(if depth > 0.0 { -depth } else { 0.0 })
    }
}

/// The largest cluster of touching or overlapping boxes whose union depth
/// [`SpatialProblem::knot_distance`] computes exactly (its cells grow as (2·boxes + 1)^D).
pub const MAX_EXACT_UNION_CLUSTER: usize = 16;

/// Most union-distance evaluations [`SpatialProblem::exact_path_clearance`] spends on a path
/// that touches or enters a box.
pub const CONTACT_EVALUATIONS: usize = 20_000;

/// The certified gap [`SpatialProblem::path_clearance`] closes: its lower bound is within this of
/// the distance it found, unless it ran out of evaluations.
pub const PATH_CLEARANCE_TOLERANCE: f64 = 1e-9;
/// Most distance evaluations [`SpatialProblem::path_clearance`] spends on one trajectory.
pub const PATH_CLEARANCE_EVALUATIONS: usize = 2_000_000;

/// The closest approach of the exact continuous path to the boxes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathClearance<const D: usize> {
    /// The smallest signed distance found, at a point of the path: the true minimum is at most this.
    pub distance: f64,
    /// A certified lower bound on the true minimum over the whole path (≤ `distance`; within
    /// [`PATH_CLEARANCE_TOLERANCE`] of it unless `evaluations` reached the cap).
    pub lower_bound: f64,
    /// Where `distance` is reached: time (s) and position.
    pub time: f64,
    pub position: [f64; D],
    pub evaluations: usize,
}

/// An interval [a, b] of step k with the distances at its ends and a lower bound on the distance
/// over it; ordered so that a `BinaryHeap` pops the smallest bound first.
struct Piece {
    lower: f64,
    k: usize,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
}

impl PartialEq for Piece {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for Piece {}
impl PartialOrd for Piece {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Piece {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.lower.total_cmp(&self.lower).then(other.k.cmp(&self.k)).then(other.a.total_cmp(&self.a))
    }
}

/// The real roots of a·τ² + b·τ + c strictly inside (lo, hi), appended to `out` (a linear or
/// constant polynomial when a = 0; the numerically stable pair q/a, c/q otherwise).
fn push_quadratic_roots(a: f64, b: f64, c: f64, lo: f64, hi: f64, out: &mut Vec<f64>) {
    let mut push = |r: f64| {
        if r > lo && r < hi {
            out.push(r);
        }
    };
    if a == 0.0 {
        if b != 0.0 {
            push(-c / b);
        }
        return;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q != 0.0 {
        push(q / a);
        push(c / q);
    } else {
        push(0.0);
    }
}

/// The roots of the cubic c3·τ³ + c2·τ² + c1·τ + c0 in (lo, hi): the interval is split at the
/// roots of its derivative into monotone pieces, and a piece whose ends differ in sign is bisected
/// to the last bit.
fn push_cubic_roots(c: [f64; 4], lo: f64, hi: f64, out: &mut Vec<f64>) {
    let f = |t: f64| ((c[3] * t + c[2]) * t + c[1]) * t + c[0];
    let mut cuts = vec![lo];
    push_quadratic_roots(3.0 * c[3], 2.0 * c[2], c[1], lo, hi, &mut cuts);
    cuts.push(hi);
    cuts.sort_by(f64::total_cmp);
    for w in cuts.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (f(a), f(b));
        if fa == 0.0 {
            out.push(a);
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        let rising = fb > fa;
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if (f(m) > 0.0) == rising { b = m } else { a = m }
        }
        out.push(0.5 * (a + b));
    }
}

impl<const D: usize> Aabb<D> {
    /// The smallest signed distance to this box along q(τ) = p + v·τ + ½·a·τ², τ ∈ [0, T], with
    /// the τ where it is reached: exact up to rounding. The τ where an axis enters or leaves the
    /// box's slab (roots of quadratics) split [0, T] into pieces on which each axis is below,
    /// within or above its slab throughout. Outside, the squared distance is the sum over the
    /// axes outside of (q_i − bound_i)², a quartic whose minima are roots of its cubic
    /// derivative; inside, the depth is the smallest of six quadratics, whose maximum is at an
    /// end, a vertex of one of them or a crossing of two. The distance is evaluated exactly
    /// ([`Aabb::signed_distance`]) at every such candidate and the smallest kept.
    pub fn min_along(&self, p: [f64; D], v: [f64; D], a: [f64; D], duration: f64) -> (f64, f64) {
        let at = |t: f64| -> [f64; D] { std::array::from_fn(|i| p[i] + t * (v[i] + 0.5 * a[i] * t)) };
        let mut cuts = vec![0.0, duration];
        for i in 0..D {
            for bound in [self.min[i], self.max[i]] {
                push_quadratic_roots(0.5 * a[i], v[i], p[i] - bound, 0.0, duration, &mut cuts);
            }
        }
        cuts.sort_by(f64::total_cmp);
        let mut candidates = cuts.clone();
        for w in cuts.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            if hi <= lo {
                continue;
            }
            let q = at(0.5 * (lo + hi));
            let outside: Vec<(usize, f64)> = (0..D)
                .filter_map(|i| {
                    if q[i] < self.min[i] {
                        Some((i, self.min[i]))
                    } else if q[i] > self.max[i] {
                        Some((i, self.max[i]))
                    } else {
                        None
                    }
                })
                .collect();
            if !outside.is_empty() {
                // g(τ) = Σ (α + βτ + γτ²)², g'(τ) = Σ 2(α + βτ + γτ²)(β + 2γτ).
                let mut c = [0.0; 4];
                for &(i, bound) in &outside {
                    let (al, be, ga) = (p[i] - bound, v[i], 0.5 * a[i]);
                    c[3] += 4.0 * ga * ga;
                    c[2] += 6.0 * be * ga;
                    c[1] += 2.0 * (be * be + 2.0 * al * ga);
                    c[0] += 2.0 * al * be;
                }
                push_cubic_roots(c, lo, hi, &mut candidates);
            } else {
                // Depth quadratics h(τ) = s·(q_i(τ) − bound) with s = +1 for min, −1 for max.
                let h: Vec<[f64; 3]> = (0..D)
                    .flat_map(|i| [[p[i] - self.min[i], v[i], 0.5 * a[i]], [self.max[i] - p[i], -v[i], -0.5 * a[i]]])
                    .collect();
                for (j, hj) in h.iter().enumerate() {
                    if hj[2] != 0.0 {
                        let vertex = -hj[1] / (2.0 * hj[2]);
                        if vertex > lo && vertex < hi {
                            candidates.push(vertex);
                        }
                    }
                    for hk in &h[j + 1..] {
                        push_quadratic_roots(hj[2] - hk[2], hj[1] - hk[1], hj[0] - hk[0], lo, hi, &mut candidates);
                    }
                }
            }
        }
        candidates
            .into_iter()
            .map(|t| (self.signed_distance(at(t)), t))
            .fold((f64::INFINITY, 0.0), |best, c| if c.0 < best.0 { c } else { best })
    }
}

impl<const D: usize> SpatialProblem<D> {
    /// The smallest signed distance to the union of the boxes ([`Self::knot_distance`]) over the
    /// exact continuous path and where it is reached (time, position). Per step and box
    /// [`Aabb::min_along`], the smallest over both: exact up to rounding while the path stays out
    /// of every box (then it is the distance to the union). When the path touches or enters a
    /// box, the depth in the union can exceed every single box's (boxes that touch or overlap),
    /// so the branch and bound of [`Self::path_clearance`] on the union distance takes over, with
    /// at most [`CONTACT_EVALUATIONS`] evaluations: a distance the path reaches, at least as deep
    /// as every single box's, and within [`PATH_CLEARANCE_TOLERANCE`] of the smallest unless the
    /// evaluations ran out (a path sliding at a constant depth, along a seam). None without boxes.
    pub fn exact_path_clearance(&self, z: &[f64]) -> Option<(f64, f64, [f64; D])> {
        let per_box = self.per_box_path_clearance(z)?;
        if per_box.0 > 0.0 {
            return Some(per_box);
        }
        let union = self.path_clearance_within(z, CONTACT_EVALUATIONS)?;
        Some(if union.distance < per_box.0 { (union.distance, union.time, union.position) } else { per_box })
    }

    /// [`Self::exact_path_clearance`] box by box: the smallest of the boxes' own signed distances.
    fn per_box_path_clearance(&self, z: &[f64]) -> Option<(f64, f64, [f64; D])> {
        if self.obstacles.is_empty() || self.steps == 0 {
            return None;
        }
        let mut best = (f64::INFINITY, 0.0, [0.0; D]);
        for k in 0..self.steps {
            let (x, u) = (Self::state_index(k), Self::control_index(k));
            let p: [f64; D] = std::array::from_fn(|i| z[x + i]);
            let v: [f64; D] = std::array::from_fn(|i| z[x + D + i]);
            let a: [f64; D] = std::array::from_fn(|i| z[u + i]);
            for b in &self.obstacles {
                let (d, tau) = b.min_along(p, v, a, self.dt);
                if d < best.0 {
                    best = (d, k as f64 * self.dt + tau, self.motion_at(z, k, tau).0);
                }
            }
        }
        Some(best)
    }
}

impl<const D: usize> SpatialProblem<D> {
    /// Position and velocity at time `tau` into step k of z (the exact quadratic motion,
    /// p + τ·(v + ½·a·τ) per axis as in `kinematics::position_after`).
    pub fn motion_at(&self, z: &[f64], k: usize, tau: f64) -> ([f64; D], [f64; D]) {
        let (x, u) = (Self::state_index(k), Self::control_index(k));
        let p = std::array::from_fn(|i| z[x + i] + tau * (z[x + D + i] + 0.5 * z[u + i] * tau));
        let v = std::array::from_fn(|i| z[x + D + i] + z[u + i] * tau);
        (p, v)
    }

    /// A bracket of the smallest signed distance (as [`Self::knot_distance`]) over the exact
    /// continuous path, found independently of [`Self::exact_path_clearance`] (which the outputs
    /// use; this slower one is its check in the tests), None without boxes, by branch and bound
    /// in time: that distance is 1-Lipschitz in the
    /// position, and the speed on [a, b] is at most max(|v(a)|, |v(b)|) (|v| is convex where v is
    /// linear), so with L that bound the distance on [a, b] is at least (f(a) + f(b) − L·(b − a))/2.
    /// The piece with the smallest bound is halved until every bound is within
    /// [`PATH_CLEARANCE_TOLERANCE`] of the best distance found, or [`PATH_CLEARANCE_EVALUATIONS`]
    /// are spent (a path sliding along a face at constant distance can need more): both numbers
    /// are returned, so the gap is never hidden.
    pub fn path_clearance(&self, z: &[f64]) -> Option<PathClearance<D>> {
        self.path_clearance_within(z, PATH_CLEARANCE_EVALUATIONS)
    }

    /// [`Self::path_clearance`] with at most `evaluations` distance evaluations.
    fn path_clearance_within(&self, z: &[f64], evaluations: usize) -> Option<PathClearance<D>> {
        if self.obstacles.is_empty() || self.steps == 0 {
            return None;
        }
        let norm = |v: [f64; D]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
        let mut best = PathClearance {
            distance: f64::INFINITY,
            lower_bound: f64::NEG_INFINITY,
            time: 0.0,
            position: [0.0; D],
            evaluations: 0,
        };
        let eval = |k: usize, tau: f64, best: &mut PathClearance<D>| {
            best.evaluations += 1;
            let (p, v) = self.motion_at(z, k, tau);
            let f = self.knot_distance(p).unwrap_or(f64::INFINITY);
            if f < best.distance {
                best.distance = f;
                best.time = k as f64 * self.dt + tau;
                best.position = p;
            }
            (f, norm(v))
        };
        let mut heap = std::collections::BinaryHeap::new();
        for k in 0..self.steps {
            let ((fa, sa), (fb, sb)) = (eval(k, 0.0, &mut best), eval(k, self.dt, &mut best));
            let lower = 0.5 * (fa + fb - sa.max(sb) * self.dt);
            heap.push(Piece { lower, k, a: 0.0, b: self.dt, fa, fb });
        }
        while let Some(top) = heap.peek() {
            if top.lower >= best.distance - PATH_CLEARANCE_TOLERANCE || best.evaluations >= evaluations {
                break;
            }
            let Piece { k, a, b, fa, fb, .. } = heap.pop().expect("peeked");
            let m = 0.5 * (a + b);
            let (fm, sm) = eval(k, m, &mut best);
            let speed = |tau: f64| norm(self.motion_at(z, k, tau).1);
            let (sa, sb) = (speed(a), speed(b));
            heap.push(Piece { lower: 0.5 * (fa + fm - sa.max(sm) * (m - a)), k, a, b: m, fa, fb: fm });
            heap.push(Piece { lower: 0.5 * (fm + fb - sm.max(sb) * (b - m)), k, a: m, b, fa: fm, fb });
        }
        best.lower_bound = heap.peek().map_or(best.distance, |top| top.lower.min(best.distance));
        Some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::clearance::Rect;
    use crate::model::cost::{penalty, softplus};

    fn softplus_value(alpha: f64, z: f64) -> f64 {
        softplus(alpha, z).value
    }

    #[test]
    fn the_planar_box_penalty_is_cost_penalty_bit_for_bit() {
        let rect = Rect { min: [3.5, 2.5], max: [6.2, 5.5] };
        let b = Aabb { min: rect.min, max: rect.max };
        for (i, p) in [[4.0, 3.0], [-1.0, 0.5], [6.2, 2.5], [3.9, 7.1], [5.0, 4.0]].into_iter().enumerate() {
            let (old, new) = (penalty(10.0, &rect, p), box_penalty(10.0, &b, p));
            assert_eq!(old.value.to_bits(), new.value.to_bits(), "value at {i}");
            for a in 0..2 {
                assert_eq!(old.gradient[a].to_bits(), new.gradient[a].to_bits(), "gradient at {i}");
                for c in 0..2 {
                    assert_eq!(old.hessian[a][c].to_bits(), new.hessian[a][c].to_bits(), "hessian at {i}");
                }
            }
        }
    }

    /// A problem holding only `boxes` (what the distances read), N = 1, dt = 1.
    fn with_boxes(boxes: Vec<Aabb<3>>) -> SpatialProblem<3> {
        let p = crate::model::problem::Problem::seed();
        SpatialProblem {
            steps: 1,
            dt: 1.0,
            start_position: [0.0; 3],
            start_velocity: [0.0; 3],
            goal_position: [0.0; 3],
            goal_velocity: [0.0; 3],
            max_accel: [1.0; 3],
            limits: Default::default(),
            weights: p.weights,
            obstacles: boxes,
            alpha: 10.0,
            guess_accel: [1.0; 3],
            initial_trajectory: None,
            solver: p.solver,
        }
    }

    #[test]
    fn the_union_distance_sees_the_face_two_boxes_share_as_inside() {
        // Two boxes stacked: z in [0, 1] and [1, 2] over the same 4 m x 4 m footprint.
        let stacked = with_boxes(vec![
            Aabb { min: [0.0, 0.0, 0.0], max: [4.0, 4.0, 1.0] },
            Aabb { min: [0.0, 0.0, 1.0], max: [4.0, 4.0, 2.0] },
        ]);
        // On the shared face, 1 m from the nearest side: 1 m deep in the union (each box says 0).
        assert_eq!(stacked.knot_distance([1.0, 2.0, 1.0]), Some(-1.0));
        // In the lower box, 0.5 m from its bottom: the union's bottom is nearest.
        assert_eq!(stacked.knot_distance([2.0, 2.0, 0.5]), Some(-0.5));
        // On the union's outer face, and outside: as before.
        assert_eq!(stacked.knot_distance([0.0, 2.0, 1.0]), Some(0.0));
        assert_eq!(stacked.knot_distance([2.0, 2.0, 3.0]), Some(1.0));
        // A path along the seam: every box's own distance is 0 all the way, the union's is -1.
        let mut z = vec![0.0; stacked.variables()];
        z[..3].copy_from_slice(&[1.0, 1.0, 1.0]);
        z[3..6].copy_from_slice(&[2.0, 2.0, 0.0]);
        stacked.roll_out(&mut z);
        assert_eq!(stacked.per_box_path_clearance(&z).unwrap().0, 0.0);
        let (d, t, q) = stacked.exact_path_clearance(&z).unwrap();
        // Along the seam the union's top and bottom are 1 m away; from (2, 2, 1) on, the sides too.
        assert!((d + 1.0).abs() <= PATH_CLEARANCE_TOLERANCE, "1 m deep along the seam: {d} at {t} s, {q:?}");
        // Overlapping boxes: the union is deeper than either.
        let overlapping = with_boxes(vec![
            Aabb { min: [0.0, 0.0, 0.0], max: [3.0, 2.0, 2.0] },
            Aabb { min: [1.0, 0.0, 0.0], max: [4.0, 2.0, 2.0] },
        ]);
        assert_eq!(overlapping.knot_distance([2.0, 1.0, 1.0]), Some(-1.0));
        assert!((overlapping.obstacles[0].signed_distance([2.9, 1.0, 0.5]) + 0.1).abs() < 1e-12);
        assert_eq!(overlapping.knot_distance([2.9, 1.0, 0.5]), Some(-0.5));
    }

    #[test]
    fn the_nearest_boundary_point_is_at_the_signed_distance_on_the_boundary() {
        let b = Aabb { min: [0.0, -1.0, 0.5], max: [2.0, 1.0, 3.0] };
        for p in [[3.0, 2.0, 0.0], [1.0, 0.0, 4.0], [0.3, 0.2, 1.0], [1.9, 0.0, 2.0], [1.0, 0.0, 0.6], [2.0, 1.0, 3.0]]
        {
            let q = b.nearest_boundary_point(p);
            let gap = (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt();
            assert!((gap - b.signed_distance(p).abs()).abs() < 1e-15, "{p:?} -> {q:?}");
            assert_eq!(b.signed_distance(q), 0.0, "{q:?} is on the boundary");
        }
        assert_eq!(b.nearest_boundary_point([1.0, 0.0, 0.6]), [1.0, 0.0, 0.5]);
        assert_eq!(b.nearest_boundary_point([3.0, 2.0, 0.0]), [2.0, 1.0, 0.5]);
    }

    #[test]
    fn the_box_penalty_in_3d_is_the_product_of_six_softplus_factors_with_its_derivatives() {
        let b = Aabb { min: [0.0, -1.0, 0.5], max: [2.0, 1.0, 3.0] };
        let alpha = 4.0;
        let by_hand = |p: [f64; 3]| {
            (0..3)
                .map(|i| softplus_value(alpha, p[i] - b.min[i]) * softplus_value(alpha, b.max[i] - p[i]))
                .product::<f64>()
        };
        let p = [0.7, 0.3, 2.9];
        let got = box_penalty(alpha, &b, p);
        assert!((got.value - by_hand(p)).abs() <= 1e-14 * by_hand(p));
        let h = 1e-5;
        for i in 0..3 {
            let shifted = |d: f64| {
                let mut q = p;
                q[i] += d;
                q
            };
            let fd = (by_hand(shifted(h)) - by_hand(shifted(-h))) / (2.0 * h);
            assert!((got.gradient[i] - fd).abs() < 1e-7, "gradient {i}: {} vs {fd}", got.gradient[i]);
            for j in 0..3 {
                let g = |q: [f64; 3]| box_penalty(alpha, &b, q).gradient[j];
                let fd = (g(shifted(h)) - g(shifted(-h))) / (2.0 * h);
                assert!((got.hessian[i][j] - fd).abs() < 1e-6, "hessian {i}{j}: {} vs {fd}", got.hessian[i][j]);
                assert_eq!(got.hessian[i][j], got.hessian[j][i]);
            }
        }
    }

    #[test]
    fn signed_distance_to_a_box_is_euclidean_outside_and_the_depth_inside() {
        let b = Aabb { min: [0.0, 0.0, 0.0], max: [1.0, 2.0, 3.0] };
        assert_eq!(b.signed_distance([2.0, 2.0, 3.0]), 1.0);
        assert_eq!(b.signed_distance([4.0, 6.0, 3.0]), 5.0); // (3, 4, 0) off the edge corner
        assert_eq!(b.signed_distance([2.0, 4.0, 5.0]), 3.0); // (1, 2, 2) off the corner
        assert_eq!(b.signed_distance([0.5, 1.0, 2.75]), -0.25);
        assert_eq!(b.signed_distance([1.0, 1.0, 1.0]), 0.0);
    }

    fn one_box(steps: usize, dt: f64) -> SpatialProblem<3> {
        SpatialProblem {
            steps,
            dt,
            start_position: [0.0; 3],
            start_velocity: [0.0; 3],
            goal_position: [0.0; 3],
            goal_velocity: [0.0; 3],
            max_accel: [1.0; 3],
            limits: Default::default(),
            weights: Weights { control: 1.0, smoothness: 1.0, terminal: 1.0, obstacle: 1.0, scale: Default::default() },
            obstacles: vec![Aabb { min: [-1.0, -1.0, 2.0], max: [1.0, 1.0, 3.0] }],
            alpha: 10.0,
            guess_accel: [1.0; 3],
            initial_trajectory: None,
            solver: SolverSettings { max_iter: 10, tol: 1e-8, print_level: 0, ipopt: Vec::new() },
        }
    }

    #[test]
    fn path_clearance_finds_the_dip_between_knots_to_within_its_tolerance() {
        // One step of 2 s from (-3, 0, 0) at (3, 0, 2.5) m/s with a = (0, 0, -2.5): z(t) = 2.5t − 1.25t²
        // peaks at t = 1 (z = 1.25, x = 0), straight under the box whose bottom is at z = 2: the
        // closest approach is 0.75 m at t = 1, while both knots are √(2² + 2²) = 2.83 m away.
        let mut p = one_box(1, 2.0);
        p.start_position = [-3.0, 0.0, 0.0];
        let z = [-3.0, 0.0, 0.0, 3.0, 0.0, 2.5, 0.0, 0.0, -2.5, 3.0, 0.0, 0.0, 3.0, 0.0, -2.5];
        let c = p.path_clearance(&z).unwrap();
        assert!((c.distance - 0.75).abs() <= 1e-9, "{c:?}");
        assert!(c.lower_bound <= c.distance && c.distance - c.lower_bound <= PATH_CLEARANCE_TOLERANCE, "{c:?}");
        assert!((c.time - 1.0).abs() < 1e-4, "{c:?}");
        assert!(p.knot_distance([-3.0, 0.0, 0.0]).unwrap() > 2.8);
        // Through the box: negative, found although both knots are outside.
        let mut through = z;
        through[5] = 5.0; // vz = 5: z(1) = 2.5, inside the box (depth 0.5 below its top)
        through[8] = -5.0;
        let c = p.path_clearance(&through).unwrap();
        assert!((c.distance + 0.5).abs() <= 1e-9, "{c:?}");
        assert!(p.path_clearance(&z).unwrap().evaluations < PATH_CLEARANCE_EVALUATIONS);
        assert!(SpatialProblem { obstacles: Vec::new(), ..p }.path_clearance(&z).is_none());
    }

    #[test]
    fn the_exact_path_clearance_lies_within_the_branch_and_bound_bracket() {
        // Random segments around, along and through two overlapping boxes: the exact minimum is
        // never above the distance branch and bound found and never below its certified bound.
        let mut p = one_box(3, 0.7);
        p.obstacles.push(Aabb { min: [0.5, -2.0, 2.5], max: [2.0, 0.5, 4.0] });
        let mut seed = 12345u64;
        let mut uniform = |lo: f64, hi: f64| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        for case in 0..60 {
            let mut z = vec![0.0; p.variables()];
            for (j, c) in z.iter_mut().enumerate() {
                *c = match j % 9 {
                    0..3 => uniform(-2.5, 3.5),
                    3..6 => uniform(-3.0, 3.0),
                    _ => uniform(-6.0, 6.0),
                };
            }
            p.start_position = std::array::from_fn(|i| z[i]);
            p.roll_out(&mut z);
            let (exact, t, at) = p.exact_path_clearance(&z).unwrap();
            let bb = p.path_clearance(&z).unwrap();
            assert!(
                exact <= bb.distance + 1e-12 && exact >= bb.lower_bound - 1e-12,
                "case {case}: exact {exact} outside [{}, {}]",
                bb.lower_bound,
                bb.distance
            );
            let k = ((t / p.dt) as usize).min(p.steps - 1);
            let again = p.motion_at(&z, k, t - k as f64 * p.dt).0;
            assert!((0..3).all(|i| (again[i] - at[i]).abs() < 1e-9), "case {case}");
        }
    }
}
