//! The dimension of the plane, the types named after it (points, states, controls) and the one
//! definition of the motion under constant acceleration, p(τ) = p + vτ + ½aτ², v(τ) = v + aτ.
//!
//! Everything that loops over axes or lays out a state uses [`DIM`], [`STATE_DIM`] and
//! [`CONTROL_DIM`] and the offsets below, so that making the dimension a parameter is a change
//! here and not a search for literal 2s and 4s. Still planar by nature (written out for
//! `DIM` = 2): the clearance geometry of rectangles (`clearance`), the penalty as a product of two
//! axis factors (`cost::penalty`), the `hypot` terminal errors (`trajectory`) and the 4×4
//! matrices of `dynamics` and single shooting.

/// Axes of the plane the quadrotor moves in.
pub const DIM: usize = 2;
/// A state is a position and a velocity: (px, py, vx, vy).
pub const STATE_DIM: usize = 2 * DIM;
/// A control is an acceleration: (ax, ay).
pub const CONTROL_DIM: usize = DIM;
/// Offset of the position in a state.
pub(crate) const POSITION: usize = 0;
/// Offset of the velocity in a state.
pub(crate) const VELOCITY: usize = DIM;

/// A position in the plane, m.
pub(crate) type Point = [f64; DIM];
/// A velocity (or any displacement) in the plane.
pub(crate) type Vector = [f64; DIM];
/// (px, py, vx, vy).
pub type State = [f64; STATE_DIM];
/// (ax, ay), m/s².
pub type Control = [f64; CONTROL_DIM];

/// The position part of a state.
#[inline]
pub(crate) fn position_of(x: &State) -> Point {
    std::array::from_fn(|i| x[POSITION + i])
}

/// The velocity part of a state.
#[inline]
pub(crate) fn velocity_of(x: &State) -> Vector {
    std::array::from_fn(|i| x[VELOCITY + i])
}

/// The state with position `p` and velocity `v`.
#[inline]
pub fn state(p: Point, v: Vector) -> State {
    std::array::from_fn(|i| if i < VELOCITY { p[i - POSITION] } else { v[i - VELOCITY] })
}

/// Position after `tau` seconds at constant acceleration `a` from position `p` with velocity
/// `v`: p + vτ + ½aτ², evaluated per axis as `p + τ·(v + ½·a·τ)` (this order is what every
/// written number — the dense CSV, the plot, the clearance report — was computed with).
#[inline]
pub(crate) fn position_after(p: Point, v: Vector, a: Control, tau: f64) -> Point {
    std::array::from_fn(|i| p[i] + tau * (v[i] + 0.5 * a[i] * tau))
}

/// Velocity after `tau` seconds at constant acceleration `a`: v + aτ.
#[inline]
pub(crate) fn velocity_after(v: Vector, a: Control, tau: f64) -> Vector {
    std::array::from_fn(|i| v[i] + a[i] * tau)
}

/// The same motion as [`position_after`] written as a linear combination of the interval's
/// variables, `c[0]·p + c[1]·v + c[2]·a` with `c = (1, τ, ½τ²)`: the form the cost needs to
/// differentiate a position with respect to (p, v, a). [`basis_position`] evaluates it.
#[inline]
pub(crate) fn position_basis(tau: f64) -> [f64; 3] {
    [1.0, tau, 0.5 * tau * tau]
}

/// `c[0]·p + c[1]·v + c[2]·a` per axis for the coefficients of [`position_basis`] (equal to
/// [`position_after`] up to rounding; the cost is evaluated in this order).
#[inline]
pub(crate) fn basis_position(c: &[f64; 3], p: Point, v: Vector, a: Control) -> Point {
    std::array::from_fn(|i| c[0] * p[i] + c[1] * v[i] + c[2] * a[i])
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
    }

    #[test]
    fn a_state_is_a_position_then_a_velocity() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!((position_of(&x), velocity_of(&x)), ([1.0, 2.0], [3.0, 4.0]));
        assert_eq!(state([1.0, 2.0], [3.0, 4.0]), x);
        assert_eq!((STATE_DIM, CONTROL_DIM), (4, 2));
    }
}
