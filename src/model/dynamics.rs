//! The double-integrator dynamics: exact discretisation x_{k+1} = A x_k + B u_k for a step dt.

use nalgebra::{Matrix4, Matrix4x2, Vector2, Vector4};

use crate::model::kinematics::{Control, State};

/// The exact zero-order-hold discretisation of p'' = u over one interval of length dt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    pub a: Matrix4<f64>,
    pub b: Matrix4x2<f64>,
}

impl Dynamics {
    pub fn new(dt: f64) -> Dynamics {
        let h = 0.5 * dt * dt;
        #[rustfmt::skip]
        let a = Matrix4::new(
            1.0, 0.0, dt,  0.0,
            0.0, 1.0, 0.0, dt,
            0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 1.0,
        );
        #[rustfmt::skip]
        let b = Matrix4x2::new(
            h,   0.0,
            0.0, h,
            dt,  0.0,
            0.0, dt,
        );
        Dynamics { a, b }
    }

    /// x_{k+1} = A x_k + B u_k.
    pub fn step(&self, x: &State, u: &Control) -> State {
        let next = self.a * Vector4::from(*x) + self.b * Vector2::from(*u);
        next.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_matches_constant_acceleration_kinematics() {
        let dt = 0.4;
        let dynamics = Dynamics::new(dt);
        let x = [1.0, -2.0, 0.5, 3.0];
        let u = [2.0, -1.0];
        let next = dynamics.step(&x, &u);
        let expected =
            [1.0 + 0.5 * dt + 0.5 * 2.0 * dt * dt, -2.0 + 3.0 * dt - 0.5 * dt * dt, 0.5 + 2.0 * dt, 3.0 - dt];
        for i in 0..4 {
            assert!((next[i] - expected[i]).abs() < 1e-15, "component {i}");
        }
    }
}
