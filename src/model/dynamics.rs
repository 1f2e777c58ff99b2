//! The double-integrator dynamics: exact discretisation x_{k+1} = A x_k + B u_k for a step dt.

use nalgebra::{Matrix4, Matrix4x2, Vector2, Vector4};

use crate::model::kinematics::{Control, STATE_DIM, State};
use crate::model::trajectory::{control_index, state_index, variable_count};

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

    /// The roll-out: overwrites the states of the stage-major `z` (`variable_count(steps)` long)
    /// with x_0 = `start` and x_{k+1} = A x_k + B u_k under the controls u_k already in `z`, which
    /// it leaves as they are. The one definition of a dynamically feasible trajectory from its
    /// controls (single shooting's objective, the re-roll of a converged multiple-shooting
    /// solution); allocates nothing, so Ipopt's callbacks may call it.
    pub fn roll_out(&self, start: &State, steps: usize, z: &mut [f64]) {
        assert_eq!(z.len(), variable_count(steps), "stage vector length");
        let mut x = *start;
        z[state_index(0)..state_index(0) + STATE_DIM].copy_from_slice(&x);
        for k in 0..steps {
            let j = control_index(k);
            let u: Control = std::array::from_fn(|c| z[j + c]);
            x = self.step(&x, &u);
            z[state_index(k + 1)..state_index(k + 1) + STATE_DIM].copy_from_slice(&x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::kinematics::CONTROL_DIM;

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

    /// Against the kinematics summed by hand (p += v dt + ½ u dt², v += u dt), not through A and B.
    #[test]
    fn roll_out_follows_the_kinematics_from_the_start_and_keeps_the_controls() {
        let (dt, steps) = (0.3, 7);
        let start = [1.0, -2.0, 0.5, 3.0];
        let mut z = vec![f64::NAN; variable_count(steps)];
        let controls: Vec<Control> = (0..steps).map(|k| [k as f64 - 3.0, 0.5 * (k % 3) as f64 - 0.4]).collect();
        for (k, u) in controls.iter().enumerate() {
            z[control_index(k)..control_index(k) + CONTROL_DIM].copy_from_slice(u);
        }
        Dynamics::new(dt).roll_out(&start, steps, &mut z);
        let (mut p, mut v) = ([start[0], start[1]], [start[2], start[3]]);
        for k in 0..=steps {
            let want = [p[0], p[1], v[0], v[1]];
            for (i, w) in want.iter().enumerate() {
                assert!((z[state_index(k) + i] - w).abs() < 1e-12, "x_{k}[{i}]: {} vs {w}", z[state_index(k) + i]);
            }
            if k < steps {
                assert_eq!(&z[control_index(k)..control_index(k) + CONTROL_DIM], &controls[k], "u_{k} unchanged");
                for c in 0..2 {
                    p[c] += v[c] * dt + 0.5 * controls[k][c] * dt * dt;
                    v[c] += controls[k][c] * dt;
                }
            }
        }
    }
}
