//! The onboard attitude loop: how real flight controllers, the AR.Drone's among them, are
//! flown. The outer controller (PFL, geometric) runs at `controller.rate_hz` and emits a thrust
//! and an attitude setpoint (roll, pitch, yaw, and the reference's yaw rate); this inner loop
//! runs faster on board (200 Hz by default) and turns them into body torques and rotor forces,
//! from the vehicle's own attitude and body rates (an IMU: taken as exact here).
//!
//! The law is a second-order attitude response per Euler angle, exactly linearized like the
//! PFL's step 5: η̈_c = ω_n² (η_d − η) + 2 ζ ω_n (η̇_d − η̇), τ = J (W_η η̈_c + Ẇ_η η̇) + Ω × J Ω.
//! The defaults, ω_n = 15 rad/s and ζ = 0.8 for roll and pitch (a 10–90% rise of about 0.1 s,
//! an attitude bandwidth near 2.7 Hz) and ω_n = 5 rad/s, ζ = 1 for yaw, are of the order of an
//! AR.Drone's closed attitude response: fast against the 30 Hz outer loop, slow against the
//! motors.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use slung_dynamics::{RotorAllocation, RotorForces, State};

use crate::pfl::linearized_torque;
use crate::reference::wrap_angle;

/// A second-order response: natural frequency and damping ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondOrder {
    /// ω_n, rad/s.
    pub natural_frequency: f64,
    /// ζ (1: critically damped).
    pub damping: f64,
}

/// The onboard attitude loop's rate and gains (`[controller.attitude_loop]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeLoop {
    /// How often the loop runs, Hz (at least the outer controller's rate).
    pub rate_hz: f64,
    /// Roll and pitch response.
    pub roll_pitch: SecondOrder,
    /// Yaw response.
    pub yaw: SecondOrder,
}

impl Default for AttitudeLoop {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            roll_pitch: SecondOrder { natural_frequency: 15.0, damping: 0.8 },
            yaw: SecondOrder { natural_frequency: 5.0, damping: 1.0 },
        }
    }
}

/// What the outer controller asks of the inner loop, held between its ticks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeSetpoint {
    /// Collective thrust along the body z axis, N.
    pub thrust: f64,
    /// Roll, pitch, yaw (ZYX), rad.
    pub attitude: Vector3<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl AttitudeLoop {
    /// Checks the rate (finite, ≥ `outer_rate_hz`) and the gains (finite, > 0).
    pub fn validate(&self, outer_rate_hz: f64) -> Result<(), crate::ControlError> {
        let bad = |name, value| Err(crate::ControlError::InvalidParameter { name, value });
        if !(self.rate_hz.is_finite() && self.rate_hz >= outer_rate_hz) {
            return Err(crate::ControlError::InvalidSetting {
                name: "controller.attitude_loop.rate_hz",
                value: self.rate_hz,
                reason: "must be finite and at least controller.rate_hz",
            });
        }
        for (name, g) in
            [("controller.attitude_loop.roll_pitch", self.roll_pitch), ("controller.attitude_loop.yaw", self.yaw)]
        {
            for value in [g.natural_frequency, g.damping] {
                if !(value.is_finite() && value > 0.0) {
                    return bad(name, value);
                }
            }
        }
        Ok(())
    }

    /// Physics steps between two updates of the loop, for a physics step `physics_dt` and an
    /// outer controller period `control_period` (s). Fails on a loop slower than the
    /// controller, faster than the physics, or whose period is not a whole number of physics
    /// steps (it would run at uneven intervals).
    pub fn steps_between_updates(&self, physics_dt: f64, control_period: f64) -> Result<u64, crate::ControlError> {
        self.validate(1.0 / control_period)?;
        let name = "controller.attitude_loop.rate_hz";
        let physics_rate_hz = 1.0 / physics_dt;
        let steps = physics_rate_hz / self.rate_hz;
        let every = steps.round();
        if steps < 1.0 - 1e-9 {
            return Err(crate::ControlError::Timing {
                name,
                reason: format!(
                    "{} Hz is faster than the physics ({physics_rate_hz} Hz, physics.dt = {physics_dt} s)",
                    self.rate_hz
                ),
            });
        }
        if (steps - every).abs() > 1e-9 * steps {
            return Err(crate::ControlError::Timing {
                name,
                reason: format!(
                    "{} Hz is not a whole number of physics steps ({physics_rate_hz} Hz / {} Hz = {steps:.4}): \
                     choose a rate that divides {physics_rate_hz} Hz",
                    self.rate_hz, self.rate_hz
                ),
            });
        }
        Ok(every as u64)
    }

    /// Body torque, N·m, that drives `state`'s attitude to `setpoint` with the loop's response,
    /// for a vehicle of inertia `inertia` (body frame, kg·m²).
    pub fn torque(&self, state: &State, setpoint: &AttitudeSetpoint, inertia: &nalgebra::Matrix3<f64>) -> Vector3<f64> {
        let eta = state.euler_angles();
        let eta_rate = state.euler_rates();
        let law = |g: SecondOrder, error: f64, rate_error: f64| {
            g.natural_frequency * g.natural_frequency * error + 2.0 * g.damping * g.natural_frequency * rate_error
        };
        let d = &setpoint.attitude;
        let eta_acceleration = Vector3::new(
            law(self.roll_pitch, d.x - eta.x, -eta_rate.x),
            law(self.roll_pitch, d.y - eta.y, -eta_rate.y),
            law(self.yaw, wrap_angle(d.z - eta.z), setpoint.yaw_rate - eta_rate.z),
        );
        linearized_torque(inertia, &state.angular_velocity_body, &eta, &eta_rate, &eta_acceleration)
    }

    /// Rotor forces for `setpoint` now, clipped to [0, `rotor_force_max`] N, and whether any
    /// was clipped.
    pub fn rotor_forces(
        &self,
        state: &State,
        setpoint: &AttitudeSetpoint,
        inertia: &nalgebra::Matrix3<f64>,
        allocation: &RotorAllocation,
        rotor_force_max: f64,
    ) -> (RotorForces, bool) {
        self.unclipped_rotor_forces(state, setpoint, inertia, allocation).saturated(rotor_force_max)
    }

    /// Rotor forces for `setpoint` now, before any limit.
    pub fn unclipped_rotor_forces(
        &self,
        state: &State,
        setpoint: &AttitudeSetpoint,
        inertia: &nalgebra::Matrix3<f64>,
        allocation: &RotorAllocation,
    ) -> RotorForces {
        let torque = self.torque(state, setpoint, inertia);
        allocation.forces_for(setpoint.thrust, &torque)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slung_dynamics::{Actuation, CABLE_LENGTH_L1, Dynamics, Integrator, SlungLoadModel, SystemParams};

    /// The vehicle alone (no load), its roll stepped by 5°: the loop at 1 kHz gives the
    /// second-order response it is designed for. Peak overshoot of ζ = 0.8 is
    /// exp(−πζ/√(1−ζ²)) = 1.52%, measured within 0.2 points; 10–90% rise time within 10% of
    /// the ideal second-order system's, integrated alongside.
    #[test]
    fn a_roll_step_follows_the_designed_second_order_response() {
        let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        params.load.mass = 1e-9;
        let model = SlungLoadModel::new(params.clone());
        let allocation = RotorAllocation::try_new(&params.vehicle).unwrap();
        let inner = AttitudeLoop::default();
        let step = 5f64.to_radians();
        let setpoint = AttitudeSetpoint {
            thrust: params.total_mass() * params.gravity,
            attitude: Vector3::new(step, 0.0, 0.0),
            yaw_rate: 0.0,
        };
        let mut state = State::hover(Vector3::new(0.0, 0.0, 10.0));
        let dt = 1e-3;
        let (mut peak, mut t10, mut t90) = (0.0f64, None, None);
        for k in 0..1000 {
            let (forces, _) = inner.rotor_forces(&state, &setpoint, &params.vehicle.inertia, &allocation, 100.0);
            let input = Actuation::from_rotor_forces(&allocation, &forces);
            state = model.step(&Integrator::Rk4, &state, &input, dt).unwrap().state;
            let roll = state.euler_angles().x;
            let t = (k + 1) as f64 * dt;
            peak = peak.max(roll);
            if t10.is_none() && roll >= 0.1 * step {
                t10 = Some(t);
            }
            if t90.is_none() && roll >= 0.9 * step {
                t90 = Some(t);
            }
        }
        let overshoot = 100.0 * (peak / step - 1.0);
        let zeta: f64 = 0.8;
        let designed = 100.0 * slung_math::exp(-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt());
        assert!((overshoot - designed).abs() < 0.2, "overshoot {overshoot:.3}% against {designed:.3}%");
        let rise = t90.unwrap() - t10.unwrap();
        // The ideal response x'' = ω²(1 − x) − 2ζωx', by semi-implicit Euler at 1 µs.
        let (omega, h) = (inner.roll_pitch.natural_frequency, 1e-6);
        let (mut x, mut v, mut t, mut ideal10, mut ideal90) = (0.0f64, 0.0f64, 0.0, None, None);
        while ideal90.is_none() {
            v += h * (omega * omega * (1.0 - x) - 2.0 * zeta * omega * v);
            x += h * v;
            t += h;
            if ideal10.is_none() && x >= 0.1 {
                ideal10 = Some(t);
            }
            if x >= 0.9 {
                ideal90 = Some(t);
            }
        }
        let ideal = ideal90.unwrap() - ideal10.unwrap();
        assert!((rise - ideal).abs() < 0.1 * ideal, "rise time {rise} s against {ideal} s");
    }

    /// From a spinning start (2, −1.5, 3 rad/s) with an inertia that has products, the loop at
    /// 1 kHz makes every Euler angle follow its designed second-order response from that start
    /// (the ideal response integrated alongside from the same angles and rates): the
    /// gyroscopic term and the Euler kinematics are exact, not just near hover (issue #24).
    #[test]
    fn from_a_spinning_start_each_angle_follows_its_designed_response() {
        let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        params.load.mass = 1e-9;
        params.vehicle.inertia = nalgebra::Matrix3::new(
            2.4e-3, 1.0e-4, -2.0e-4, //
            1.0e-4, 2.7e-3, 1.5e-4, //
            -2.0e-4, 1.5e-4, 4.9e-3,
        );
        let model = SlungLoadModel::new(params.clone());
        let allocation = RotorAllocation::try_new(&params.vehicle).unwrap();
        let inner = AttitudeLoop::default();
        let setpoint = AttitudeSetpoint {
            thrust: params.total_mass() * params.gravity,
            attitude: Vector3::new(0.0, 0.0, 0.5),
            yaw_rate: 0.0,
        };
        let mut state = State::hover(Vector3::new(0.0, 0.0, 10.0));
        state.angular_velocity_body = Vector3::new(2.0, -1.5, 3.0);
        let (mut ideal, mut ideal_rate) = (state.euler_angles(), state.euler_rates());
        let gains = [inner.roll_pitch, inner.roll_pitch, inner.yaw];
        let (dt, fine) = (1e-3, 100);
        let mut worst = 0.0f64;
        for _ in 0..1500 {
            let torque = inner.torque(&state, &setpoint, &params.vehicle.inertia);
            let forces = allocation.forces_for(setpoint.thrust, &torque);
            let input = Actuation::from_rotor_forces(&allocation, &forces);
            state = model.step(&Integrator::Rk4, &state, &input, dt).unwrap().state;
            for _ in 0..fine {
                let h = dt / fine as f64;
                for i in 0..3 {
                    let g = gains[i];
                    let w = g.natural_frequency;
                    let accel = w * w * (setpoint.attitude[i] - ideal[i]) - 2.0 * g.damping * w * ideal_rate[i];
                    ideal_rate[i] += h * accel;
                    ideal[i] += h * ideal_rate[i];
                }
            }
            worst = worst.max((state.euler_angles() - ideal).amax());
        }
        // Measured: 5.5e-4 rad at most (the torque held over each 1 ms step while the rates
        // are rad/s); without the gyroscopic term 5.5e-3 rad, with its sign wrong 1.1e-2 rad.
        assert!(worst < 2e-3, "the angles left their designed response by {worst} rad");
        assert!((state.euler_angles() - setpoint.attitude).amax() < 1e-3, "not settled: {:?}", state.euler_angles());
    }
}
