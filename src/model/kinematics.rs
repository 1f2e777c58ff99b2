//! The dimension-generic vocabulary of the model: points, states and controls in `D` dimensions
//! (`const D: usize`, D ∈ {2, 3}; the type aliases default to the plane), the integrator order
//! and the one definition of the motion under constant acceleration,
//! p(τ) = p + vτ + ½aτ², v(τ) = v + aτ.
//!
//! A state is the chain of the position and its first [`ORDER`]` − 1` derivatives, one `[f64; D]`
//! per link: today (p, v) with the acceleration as the input, the double integrator. A jerk or
//! snap input is a larger [`ORDER`] (the state (p, v, a[, j]), the input the next derivative);
//! everything that lays out a state or discretises the dynamics (`dynamics`, `trajectory`, the
//! transcriptions) reads [`ORDER`], [`state_dim`] and [`stage_dim`] and not literal 2s and 4s.
//! Still written for the double integrator: the closed forms below ([`position_after`]) and the
//! exact path pieces built on them (`clearance`, `limits`).

/// Axes of the plane, the default dimension of the aliases below (what the planar-only code —
/// the exact rectangle clearance, the planar route search — is written for).
pub const DIM: usize = 2;
/// Links of the state chain: the position and its derivatives below the input's order
/// (2: position and velocity, the input an acceleration).
pub const ORDER: usize = 2;
/// Numbers in a state of a `DIM`-dimensional problem.
pub const STATE_DIM: usize = state_dim(DIM);
/// Numbers in a control of a `DIM`-dimensional problem.
pub const CONTROL_DIM: usize = DIM;

/// Numbers in a state in `d` dimensions: `ORDER`·d.
#[inline]
pub const fn state_dim(d: usize) -> usize {
    ORDER * d
}

/// Numbers in one stage (a state then its control) in `d` dimensions: (`ORDER` + 1)·d.
#[inline]
pub const fn stage_dim(d: usize) -> usize {
    (ORDER + 1) * d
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
/// The state chain: `[p, v]` (link r is the r-th derivative of the position).
pub type State<const D: usize = DIM> = [[f64; D]; ORDER];
/// The input, the `ORDER`-th derivative of the position: an acceleration, m/s².
pub type Control<const D: usize = DIM> = [f64; D];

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

/// The state with position `p` and velocity `v`.
#[inline]
pub fn state<const D: usize>(p: Point<D>, v: Vector<D>) -> State<D> {
    [p, v]
}

/// The state whose flat layout (p then v) is `flat` (`state_dim(D)` numbers).
#[inline]
pub fn state_from_flat<const D: usize>(flat: &[f64]) -> State<D> {
    assert_eq!(flat.len(), state_dim(D), "a state's length");
    std::array::from_fn(|r| std::array::from_fn(|i| flat[link(D, r) + i]))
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

/// The same motion as [`position_after`] written as a linear combination of the interval's
/// variables, `c[0]·p + c[1]·v + c[2]·a` with `c = (1, τ, ½τ²)`: the form the cost needs to
/// differentiate a position with respect to (p, v, a). [`basis_position`] evaluates it.
#[inline]
pub(crate) fn position_basis(tau: f64) -> [f64; ORDER + 1] {
    [1.0, tau, 0.5 * tau * tau]
}

/// `c[0]·p + c[1]·v + c[2]·a` per axis for the coefficients of [`position_basis`] (equal to
/// [`position_after`] up to rounding; the cost is evaluated in this order).
#[inline]
pub(crate) fn basis_position<const D: usize>(
    c: &[f64; ORDER + 1],
    p: Point<D>,
    v: Vector<D>,
    a: Control<D>,
) -> Point<D> {
    std::array::from_fn(|i| c[0] * p[i] + c[1] * v[i] + c[2] * a[i])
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
        assert_eq!(basis_position(&position_basis(0.5), p, v, a), [1.5, -0.625]);
        assert_eq!(position_basis(0.5), [1.0, 0.5, 0.125]);
        // In 3D, the same per axis.
        assert_eq!(position_after([1.0, -2.0, 0.0], [0.5, 3.0, 1.0], [2.0, -1.0, 4.0], 0.5), [1.5, -0.625, 1.0]);
    }

    #[test]
    fn a_state_is_a_position_then_a_velocity() {
        let x = [[1.0, 2.0], [3.0, 4.0]];
        assert_eq!((position_of(&x), velocity_of(&x)), ([1.0, 2.0], [3.0, 4.0]));
        assert_eq!(state([1.0, 2.0], [3.0, 4.0]), x);
        assert_eq!(state_from_flat::<2>(&[1.0, 2.0, 3.0, 4.0]), x);
        assert_eq!(x.as_flattened(), &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((STATE_DIM, CONTROL_DIM, state_dim(3), stage_dim(3)), (4, 2, 6, 9));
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
