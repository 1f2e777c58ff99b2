//! The dimension-generic vocabulary of the model: points, states and controls in `D` dimensions
//! (`const D: usize`, D ∈ {2, 3}; the type aliases default to the plane), the model's input
//! (`model.input`: acceleration, jerk or snap) and the one definition of the motion of the
//! integrator chain over a step.
//!
//! A state is the chain of the position and its first `order − 1` derivatives, one `[f64; D]`
//! per link: (p, v) with the acceleration as the input (the double integrator, the seed's
//! model), (p, v, a) with jerk, (p, v, a, j) with snap. **The order is a runtime number**
//! ([`Input::order`]), not a type parameter: a [`State`] holds up to [`MAX_ORDER`] links on the
//! stack and says how many it has, and every layout (`trajectory`'s indices, the transcriptions'
//! rows) is a function of (D, order). One monomorphisation per dimension covers every model, so
//! the build is not tripled, and a stage vector's length tells its order
//! (`trajectory::order_of`). The double integrator's arithmetic is written so that order 2 gives
//! the seed's numbers bit for bit: the closed forms [`position_after`]/[`velocity_after`] stay
//! its evaluation order, and the general forms ([`taylor`], [`link_after`]) serve the others.

/// Axes of the plane, the default dimension of the aliases below (what the planar-only code —
/// the exact rectangle clearance, the planar route search — is written for).
pub const DIM: usize = 2;
/// Links of the double integrator's state chain (position and velocity, the input an
/// acceleration): the seed's model, `model.input = "acceleration"`.
pub const ORDER: usize = 2;
/// Most links of a state chain: (p, v, a, j) with a snap input.
pub const MAX_ORDER: usize = 4;
/// Numbers in a state of a `DIM`-dimensional double-integrator problem.
pub const STATE_DIM: usize = state_dim(ORDER, DIM);
/// Numbers in a control of a `DIM`-dimensional problem.
pub const CONTROL_DIM: usize = DIM;

/// The control of the integrator chain (`model.input`): the derivative of the position held
/// constant over each step. Its [`Input::order`] is the number of links of the state (the
/// position and the derivatives below the input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Input {
    /// p'' = u, the state (p, v): the seed's double integrator.
    #[default]
    Acceleration,
    /// p''' = u, the state (p, v, a): a continuous, piecewise-linear acceleration.
    Jerk,
    /// p'''' = u, the state (p, v, a, j): a continuously differentiable acceleration.
    Snap,
}

impl Input {
    /// Links of the state chain: 2, 3 or 4.
    pub const fn order(self) -> usize {
        match self {
            Input::Acceleration => 2,
            Input::Jerk => 3,
            Input::Snap => 4,
        }
    }

    /// The config's name (`model.input`).
    pub const fn name(self) -> &'static str {
        match self {
            Input::Acceleration => "acceleration",
            Input::Jerk => "jerk",
            Input::Snap => "snap",
        }
    }

    /// The model of a chain of `order` links (2 to [`MAX_ORDER`]).
    pub fn of_order(order: usize) -> Input {
        match order {
            2 => Input::Acceleration,
            3 => Input::Jerk,
            4 => Input::Snap,
            _ => panic!("a state chain of 2 to {MAX_ORDER} links, not {order}"),
        }
    }
}

/// Numbers in a state of `order` links in `d` dimensions: `order`·d.
#[inline]
pub const fn state_dim(order: usize, d: usize) -> usize {
    order * d
}

/// Numbers in one stage (a state then its control) in `d` dimensions: (`order` + 1)·d.
#[inline]
pub const fn stage_dim(order: usize, d: usize) -> usize {
    (order + 1) * d
}

/// Offset of link `r` of the chain (0: position, 1: velocity, …) in a state's flat layout.
#[inline]
pub const fn link(d: usize, r: usize) -> usize {
    r * d
}

/// A position, m.
pub type Point<const D: usize = DIM> = [f64; D];
/// A velocity (or any displacement).
pub type Vector<const D: usize = DIM> = [f64; D];
/// The input, the `order`-th derivative of the position: an acceleration, jerk or snap.
pub type Control<const D: usize = DIM> = [f64; D];

/// The state chain `[p, v, a, j][..order]` (link r is the r-th derivative of the position), on
/// the stack; the links past the order are zero and never read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<const D: usize = DIM> {
    links: [[f64; D]; MAX_ORDER],
    order: usize,
}

impl<const D: usize> State<D> {
    /// The chain of `order` links, every link zero.
    pub fn zero(order: usize) -> State<D> {
        assert!((1..=MAX_ORDER).contains(&order), "a state chain of 1 to {MAX_ORDER} links");
        State { links: [[0.0; D]; MAX_ORDER], order }
    }

    /// The chain whose links are `links` (position first).
    pub fn from_links(links: &[[f64; D]]) -> State<D> {
        let mut x = State::zero(links.len());
        x.links[..links.len()].copy_from_slice(links);
        x
    }

    /// Links in the chain.
    #[inline]
    pub fn order(&self) -> usize {
        self.order
    }

    /// The links, position first.
    #[inline]
    pub fn links(&self) -> &[[f64; D]] {
        &self.links[..self.order]
    }

    /// The flat layout, link by link (p_0..p_{D−1}, v_0.., …): `state_dim(order, D)` numbers.
    #[inline]
    pub fn as_flattened(&self) -> &[f64] {
        &self.links.as_flattened()[..self.order * D]
    }

    /// The same chain with `order` links: cut, or extended by zero links.
    pub fn with_order(&self, order: usize) -> State<D> {
        let mut x = State::zero(order);
        let n = order.min(self.order);
        x.links[..n].copy_from_slice(&self.links[..n]);
        x
    }
}

impl<const D: usize> std::ops::Index<usize> for State<D> {
    type Output = [f64; D];
    #[inline]
    fn index(&self, r: usize) -> &[f64; D] {
        &self.links()[r]
    }
}

impl<const D: usize> std::ops::IndexMut<usize> for State<D> {
    #[inline]
    fn index_mut(&mut self, r: usize) -> &mut [f64; D] {
        let order = self.order;
        &mut self.links[..order][r]
    }
}

impl<const D: usize> From<[[f64; D]; 2]> for State<D> {
    /// The double integrator's `[p, v]`.
    fn from(links: [[f64; D]; 2]) -> State<D> {
        State::from_links(&links)
    }
}

/// The position part of a state.
#[inline]
pub fn position_of<const D: usize>(x: &State<D>) -> Point<D> {
    x[0]
}

/// The velocity part of a state.
#[inline]
pub fn velocity_of<const D: usize>(x: &State<D>) -> Vector<D> {
    x[1]
}

/// The double integrator's state with position `p` and velocity `v`.
#[inline]
pub fn state<const D: usize>(p: Point<D>, v: Vector<D>) -> State<D> {
    State::from_links(&[p, v])
}

/// The state whose flat layout (link by link) is `flat`: a multiple of `D` numbers, its order.
#[inline]
pub fn state_from_flat<const D: usize>(flat: &[f64]) -> State<D> {
    assert!(flat.len().is_multiple_of(D) && (D..=MAX_ORDER * D).contains(&flat.len()), "a state's length");
    let mut x = State::zero(flat.len() / D);
    for r in 0..x.order {
        x.links[r] = std::array::from_fn(|i| flat[link(D, r) + i]);
    }
    x
}

/// τ^m/m!, m = 0..=MAX_ORDER, each from the one before (w_m = w_{m−1}·τ/m): the exact
/// zero-order-hold weights of the chain over a time τ, the one definition `dynamics` and the
/// path pieces share (for m ≤ 2 exactly 1, τ, ½τ²).
#[inline]
pub fn taylor(tau: f64) -> [f64; MAX_ORDER + 1] {
    let mut w = [1.0; MAX_ORDER + 1];
    for m in 1..=MAX_ORDER {
        w[m] = w[m - 1] * tau / m as f64;
    }
    w
}

/// Link `r` of the chain `x` under the constant input `u` after `tau` seconds, the exact motion
/// of p^(order) = u: Σ_{m < order−r} x_{r+m} τ^m/m! + u τ^(order−r)/(order−r)!, summed from the
/// highest power down (for the double integrator the numbers of [`position_after`] and
/// [`velocity_after`] up to rounding; those stay its evaluation order).
#[inline]
pub fn link_after<const D: usize>(x: &State<D>, u: &Control<D>, r: usize, tau: f64) -> [f64; D] {
    let w = taylor(tau);
    let order = x.order();
    std::array::from_fn(|i| {
        let mut s = u[i] * w[order - r];
        for m in (0..order - r).rev() {
            s += x[r + m][i] * w[m];
        }
        s
    })
}

/// Position after `tau` seconds at constant acceleration `a` from position `p` with velocity
/// `v`: p + vτ + ½aτ², evaluated per axis as `p + τ·(v + ½·a·τ)` (this order is what every
/// written number — the dense CSV, the plot, the clearance report — was computed with).
#[inline]
pub fn position_after<const D: usize>(p: Point<D>, v: Vector<D>, a: Control<D>, tau: f64) -> Point<D> {
    std::array::from_fn(|i| p[i] + tau * (v[i] + 0.5 * a[i] * tau))
}

/// Velocity after `tau` seconds at constant acceleration `a`: v + aτ.
#[inline]
pub fn velocity_after<const D: usize>(v: Vector<D>, a: Control<D>, tau: f64) -> Vector<D> {
    std::array::from_fn(|i| v[i] + a[i] * tau)
}

/// The position after τ written as a linear combination of the interval's variables,
/// `c[0]·p + c[1]·v + … + c[order]·u` with c_m = τ^m/m! (for the double integrator
/// `(1, τ, ½τ²)` as [`position_after`]'s motion): the form the cost needs to differentiate a
/// position with respect to the interval's state and input. [`basis_position`] evaluates it.
#[inline]
pub(crate) fn position_basis(order: usize, tau: f64) -> [f64; MAX_ORDER + 1] {
    let mut c = [0.0; MAX_ORDER + 1];
    if order == ORDER {
        // The double integrator's coefficients as it always wrote them.
        c[..3].copy_from_slice(&[1.0, tau, 0.5 * tau * tau]);
    } else {
        c[..=order].copy_from_slice(&taylor(tau)[..=order]);
    }
    c
}

/// `c[0]·p + c[1]·v + … + c[order]·u` per axis for the coefficients of [`position_basis`], summed
/// left to right (the cost is evaluated in this order).
#[inline]
pub(crate) fn basis_position<const D: usize>(c: &[f64; MAX_ORDER + 1], x: &State<D>, u: Control<D>) -> Point<D> {
    let order = x.order();
    std::array::from_fn(|i| {
        let mut s = c[0] * x[0][i];
        for r in 1..order {
            s += c[r] * x[r][i];
        }
        s + c[order] * u[i]
    })
}

/// The Euclidean norm of `v`, folded with `hypot` axis by axis (for D = 2 exactly
/// `v[0].hypot(v[1])`): the one definition of a length the errors, routes and limits share.
#[inline]
pub fn length<const D: usize>(v: [f64; D]) -> f64 {
    v.iter().fold(0.0, |acc: f64, &c| acc.hypot(c))
}

/// |a − b|, as [`length`].
#[inline]
pub fn distance<const D: usize>(a: [f64; D], b: [f64; D]) -> f64 {
    length::<D>(std::array::from_fn(|i| a[i] - b[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_after_is_the_constant_acceleration_motion() {
        // Hand-computed: p = (1, -2), v = (0.5, 3), a = (2, -1), τ = 0.5:
        // px = 1 + 0.25 + 0.25 = 1.5, py = -2 + 1.5 - 0.125 = -0.625.
        let (p, v, a) = ([1.0, -2.0], [0.5, 3.0], [2.0, -1.0]);
        assert_eq!(position_after(p, v, a, 0.5), [1.5, -0.625]);
        assert_eq!(velocity_after(v, a, 0.5), [1.5, 2.5]);
        assert_eq!(position_after(p, v, a, 0.0), p);
        assert_eq!(basis_position(&position_basis(2, 0.5), &state(p, v), a), [1.5, -0.625]);
        assert_eq!(position_basis(2, 0.5), [1.0, 0.5, 0.125, 0.0, 0.0]);
        assert_eq!(link_after(&state(p, v), &a, 0, 0.5), [1.5, -0.625]);
        // In 3D, the same per axis.
        assert_eq!(position_after([1.0, -2.0, 0.0], [0.5, 3.0, 1.0], [2.0, -1.0, 4.0], 0.5), [1.5, -0.625, 1.0]);
    }

    #[test]
    fn a_state_is_a_position_then_a_velocity() {
        let x: State = [[1.0, 2.0], [3.0, 4.0]].into();
        assert_eq!((position_of(&x), velocity_of(&x)), ([1.0, 2.0], [3.0, 4.0]));
        assert_eq!(state([1.0, 2.0], [3.0, 4.0]), x);
        assert_eq!(state_from_flat::<2>(&[1.0, 2.0, 3.0, 4.0]), x);
        assert_eq!(x.as_flattened(), &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((STATE_DIM, CONTROL_DIM, state_dim(2, 3), stage_dim(2, 3), stage_dim(4, 3)), (4, 2, 6, 9, 15));
    }

    #[test]
    fn the_chain_moves_by_its_taylor_series() {
        // Jerk input, one axis: p = 1, v = 2, a = 3, j = 6 over τ = 1: p = 1 + 2 + 1.5 + 1 = 5.5,
        // v = 2 + 3 + 3 = 8, a = 3 + 6 = 9.
        let x = State::<1>::from_links(&[[1.0], [2.0], [3.0]]);
        assert_eq!([0, 1, 2].map(|r| link_after(&x, &[6.0], r, 1.0)[0]), [5.5, 8.0, 9.0]);
        assert_eq!(taylor(2.0), [1.0, 2.0, 2.0, 4.0 / 3.0, 2.0 / 3.0]);
        assert_eq!(x.with_order(2).as_flattened(), &[1.0, 2.0]);
        assert_eq!(x.with_order(4).as_flattened(), &[1.0, 2.0, 3.0, 0.0]);
        assert_eq!(Input::of_order(3), Input::Jerk);
        assert_eq!([Input::Acceleration, Input::Jerk, Input::Snap].map(Input::order), [2, 3, 4]);
    }

    #[test]
    fn the_norm_is_hypot_in_the_plane_and_euclidean_in_space() {
        let (x, y) = (0.1f64, 0.7f64);
        assert_eq!(length([x, y]).to_bits(), x.hypot(y).to_bits());
        assert_eq!(length([-3.0, 4.0]), 5.0);
        assert_eq!(length([2.0, 3.0, 6.0]), 7.0);
        assert_eq!(distance([1.0, 1.0, 1.0], [3.0, 4.0, 7.0]), 7.0);
    }
}
