//! Rotors of the X-frame quadrotor: allocation between rotor forces and thrust + torques
//! (paper eqs. 6, 8, 13), saturation, and first-order motor lag.
//!
//! Rotor numbering follows the signs of the paper's 𝒜_r (eq. 8), body frame x forward,
//! y left: rotor 1 front-left, 2 rear-left, 3 rear-right, 4 front-right; rotors 1 and 3
//! spin clockwise seen from above (their reaction torque is +z).
//!
//! ```text
//! [ thrust ]   [  1   1   1   1 ] [f1]
//! [ τ_x    ] = [  a   a  -a  -a ] [f2]      a = k1/√2 (lever of a diagonal rotor)
//! [ τ_y    ]   [ -a   a   a  -a ] [f3]      k2 = yaw reaction torque per newton
//! [ τ_z    ]   [ k2 -k2  k2 -k2 ] [f4]
//! ```

use nalgebra::{Matrix4, UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::VehicleParams;

/// The four rotor forces f1..f4 along body +z, N (order as in the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RotorForces(pub Vector4<f64>);

impl RotorForces {
    /// Each rotor clamped to `[0, max]` N. Returns the clamped forces and whether any
    /// rotor was saturated.
    pub fn saturated(self, max: f64) -> (Self, bool) {
        let clamped = self.0.map(|f| f.clamp(0.0, max));
        (Self(clamped), clamped != self.0)
    }

    /// The forces moved along the one direction that changes the yaw torque alone, n = (1, −1,
    /// 1, −1) (orthogonal to the thrust, τ_x and τ_y rows of the mixer), by the least amount
    /// that brings every rotor within `[0, limits[i]]` N, then clamped (where no such move
    /// exists): a vehicle with a weak rotor keeps its thrust and roll and pitch torques and
    /// gives up yaw, after Mueller & D'Andrea (ICRA 2014). Returns the forces and whether they
    /// had to change.
    pub fn giving_up_yaw(self, limits: &[f64; 4]) -> (Self, bool) {
        const YAW_ONLY: [f64; 4] = [1.0, -1.0, 1.0, -1.0];
        let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
        for ((&f, &limit), &n) in self.0.iter().zip(limits).zip(&YAW_ONLY) {
            // 0 ≤ f + s n ≤ limit, with n = ±1.
            let (a, b) = (-f * n, (limit - f) * n);
            low = low.max(a.min(b));
            high = high.min(a.max(b));
        }
        let shift = if low <= high { 0.0_f64.clamp(low, high) } else { 0.5 * (low + high) };
        let moved = self.0 + Vector4::from(YAW_ONLY) * shift;
        let clamped = Vector4::from_fn(|i, _| moved[i].clamp(0.0, limits[i]));
        (Self(clamped), clamped != self.0)
    }
}

/// The linear map between rotor forces and collective thrust + body torques.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorAllocation {
    /// Rotor forces → (thrust, τ_x, τ_y, τ_z).
    mixer: Matrix4<f64>,
    /// Its exact inverse (the mixer is square and full rank for any positive k1, k2).
    mixer_inverse: Matrix4<f64>,
}

impl RotorAllocation {
    /// The allocation of a vehicle's X frame. Fails unless the arm length k1 and the yaw
    /// moment per thrust k2 are finite and > 0: otherwise the mixer has no inverse.
    pub fn try_new(vehicle: &VehicleParams) -> Result<Self, crate::DynamicsError> {
        for (name, value) in [
            ("vehicle.arm_length", vehicle.arm_length),
            ("vehicle.yaw_moment_per_thrust", vehicle.yaw_moment_per_thrust),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(crate::DynamicsError::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite and > 0 for the rotor mixer to be invertible",
                });
            }
        }
        let a = vehicle.arm_length / std::f64::consts::SQRT_2;
        let k2 = vehicle.yaw_moment_per_thrust;
        #[rustfmt::skip]
        let mixer = Matrix4::new(
            1.0, 1.0, 1.0, 1.0,
            a, a, -a, -a,
            -a, a, a, -a,
            k2, -k2, k2, -k2,
        );
        // The rows are mutually orthogonal and non-zero for a, k2 > 0 (checked above), so the
        // inverse exists; a failure here could only come from overflow of huge values.
        let mixer_inverse = mixer.try_inverse().ok_or(crate::DynamicsError::InvalidParameter {
            name: "vehicle.arm_length",
            value: vehicle.arm_length,
            reason: "the rotor mixer is singular",
        })?;
        Ok(Self { mixer, mixer_inverse })
    }

    /// Collective thrust (N, along body +z) and body torque (N·m) produced by `forces`.
    pub fn wrench(&self, forces: &RotorForces) -> (f64, Vector3<f64>) {
        let w = self.mixer * forces.0;
        (w.x, Vector3::new(w.y, w.z, w.w))
    }

    /// Rotor forces that produce exactly `thrust` and `torque_body` (no saturation).
    pub fn forces_for(&self, thrust: f64, torque_body: &Vector3<f64>) -> RotorForces {
        RotorForces(self.mixer_inverse * Vector4::new(thrust, torque_body.x, torque_body.y, torque_body.z))
    }

    /// Paper eq. 13: F = A^# [f; τ] with A = [𝓡 𝒜_t; 𝒜_r] ∈ ℝ^{6×4} and A^# its left
    /// Moore–Penrose pseudo-inverse, for a desired world-frame force `force_world` and body
    /// torque. Because the three force rows of A all equal the body z axis b₃, the least-
    /// squares solution meets the torque exactly and gives the thrust b₃·f (the part of the
    /// desired force the rotors can produce); this closed form costs a 4×4 product instead of
    /// an SVD, and a test checks it against the SVD pseudo-inverse.
    pub fn pseudo_inverse_forces(
        &self,
        force_world: &Vector3<f64>,
        torque_body: &Vector3<f64>,
        world_from_body: &UnitQuaternion<f64>,
    ) -> RotorForces {
        let body_z = world_from_body * Vector3::z();
        self.forces_for(body_z.dot(force_world), torque_body)
    }

    /// The 4×4 mixer matrix [𝒜_t row; 𝒜_r] (rows: thrust, τ_x, τ_y, τ_z).
    pub fn mixer(&self) -> &Matrix4<f64> {
        &self.mixer
    }
}

/// First-order motor lag ḟ = (f_cmd − f)/τ_m, discretised exactly for a command held over
/// each step (zero-order hold), so it is stable for any step size.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorLag {
    /// Time constant τ_m, s (0: no lag).
    pub time_constant: f64,
    /// Rotor forces now, N.
    pub forces: RotorForces,
}

impl MotorLag {
    /// A lag starting at `forces`.
    pub fn new(time_constant: f64, forces: RotorForces) -> Self {
        Self { time_constant, forces }
    }

    /// Advances by `dt` s towards `command` and returns the new rotor forces.
    pub fn advance(&mut self, command: &RotorForces, dt: f64) -> RotorForces {
        if self.time_constant <= 0.0 {
            self.forces = *command;
        } else {
            let decay = slung_math::exp(-dt / self.time_constant);
            self.forces = RotorForces(command.0 + (self.forces.0 - command.0) * decay);
        }
        self.forces
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn allocation_round_trips() {
        let alloc = RotorAllocation::try_new(&VehicleParams::ardrone()).unwrap();
        let torque = Vector3::new(0.01, -0.02, 0.003);
        let forces = alloc.forces_for(4.2, &torque);
        let (thrust, back) = alloc.wrench(&forces);
        assert_relative_eq!(thrust, 4.2, epsilon = 1e-12);
        assert_relative_eq!(back, torque, epsilon = 1e-12);
    }

    #[test]
    fn rotor_signs_follow_paper_eq_8() {
        let v = VehicleParams::ardrone();
        let alloc = RotorAllocation::try_new(&v).unwrap();
        // Rotor 1 alone (front-left) lifts the left side (+τ_x) and the nose (−τ_y about
        // the left-pointing y axis), and its reaction torque yaws the body +z.
        let (_, t) = alloc.wrench(&RotorForces(Vector4::new(1.0, 0.0, 0.0, 0.0)));
        assert!(t.x > 0.0 && t.y < 0.0 && t.z > 0.0);
        assert_relative_eq!(t.x, v.arm_length / 2f64.sqrt(), epsilon = 1e-15);
        assert_relative_eq!(t.z, v.yaw_moment_per_thrust, epsilon = 1e-15);
    }

    #[test]
    fn closed_form_equals_svd_pseudo_inverse_of_eq_13() {
        let alloc = RotorAllocation::try_new(&VehicleParams::ardrone()).unwrap();
        let attitude = slung_math::rotation::from_euler_angles(0.2, -0.15, 0.7);
        let force = Vector3::new(0.8, -0.5, 4.1);
        let torque = Vector3::new(0.004, -0.01, 0.002);
        let r_at = attitude * Vector3::z();
        let mut a = DMatrix::<f64>::zeros(6, 4);
        for j in 0..4 {
            for i in 0..3 {
                a[(i, j)] = r_at[i];
            }
            for i in 0..3 {
                a[(3 + i, j)] = alloc.mixer()[(1 + i, j)];
            }
        }
        let rhs = DVector::from_vec(vec![force.x, force.y, force.z, torque.x, torque.y, torque.z]);
        let svd = a.pseudo_inverse(1e-12).unwrap() * rhs;
        let closed = alloc.pseudo_inverse_forces(&force, &torque, &attitude);
        for i in 0..4 {
            assert_relative_eq!(svd[i], closed.0[i], epsilon = 1e-10);
        }
    }

    #[test]
    fn motor_lag_is_exact_first_order() {
        let mut lag = MotorLag::new(0.05, RotorForces::default());
        let cmd = RotorForces(Vector4::repeat(1.0));
        for _ in 0..50 {
            lag.advance(&cmd, 1e-3);
        }
        // After one time constant: 1 − e^{-1}.
        assert_relative_eq!(lag.forces.0.x, 1.0 - slung_math::exp(-1f64), epsilon = 1e-12);
    }

    #[test]
    fn saturation_clamps_and_reports() {
        let (f, hit) = RotorForces(Vector4::new(-0.1, 0.5, 3.0, 1.0)).saturated(2.0);
        assert!(hit);
        assert_eq!(f.0, Vector4::new(0.0, 0.5, 2.0, 1.0));
        assert!(!RotorForces(Vector4::repeat(1.0)).saturated(2.0).1);
    }

    /// Regression (#13): a zero yaw moment per thrust reached the mixer from a scenario and
    /// panicked; it is an error naming the parameter.
    #[test]
    fn a_singular_mixer_is_an_error_not_a_panic() {
        for (arm, k2) in [(0.178, 0.0), (0.0, 0.01), (f64::NAN, 0.01), (0.178, -1.0)] {
            let vehicle = VehicleParams { arm_length: arm, yaw_moment_per_thrust: k2, ..VehicleParams::ardrone() };
            let error = RotorAllocation::try_new(&vehicle).unwrap_err();
            let expected =
                if arm.is_finite() && arm > 0.0 { "vehicle.yaw_moment_per_thrust" } else { "vehicle.arm_length" };
            assert_eq!(error.key(), Some(expected));
        }
    }
}

#[cfg(test)]
mod giving_up_yaw_tests {
    use super::*;

    /// A hover's forces with rotor 2 (index 1) limited below them: moved along (1, −1, 1, −1)
    /// by just enough, the thrust and roll and pitch torques are those asked for to 1e-12 and
    /// the yaw torque alone changes; forces already within their limits are left as they are.
    #[test]
    fn a_weak_rotor_costs_yaw_torque_only() {
        let allocation = RotorAllocation::try_new(&VehicleParams::ardrone()).unwrap();
        let asked = allocation.forces_for(4.2, &Vector3::new(0.01, -0.02, 0.005));
        let limits = [1.92, 0.6, 1.92, 1.92];
        let (given, changed) = asked.giving_up_yaw(&limits);
        assert!(changed);
        assert!((given.0[1] - 0.6).abs() < 1e-12, "the weak rotor at its limit: {}", given.0[1]);
        let ((thrust, torque), (asked_thrust, asked_torque)) = (allocation.wrench(&given), allocation.wrench(&asked));
        assert!((thrust - asked_thrust).abs() < 1e-12);
        assert!((torque.xy() - asked_torque.xy()).norm() < 1e-12);
        assert!((torque.z - asked_torque.z).abs() > 0.01, "yaw given up: {} N·m", torque.z);
        let plain = [1.92; 4];
        assert_eq!(asked.giving_up_yaw(&plain), (asked, false));
    }
}
