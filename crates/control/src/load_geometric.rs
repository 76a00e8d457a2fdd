//! The field's standard load controller: geometric control of the load's position through the
//! cable's direction, after Sreenath, Lee & Kumar, "Geometric control and differential
//! flatness of a quadrotor UAV with a cable-suspended load" (CDC 2013), for one vehicle.
//!
//! With q the unit vector from vehicle to load (`State::cable_direction`), x_L = x_Q + l q the
//! load's position and M = m_Q + m_L:
//!
//! ```text
//! A   = −k_x e_x − k_v e_v + M (ẍ_Ld + g e₃) + M a_ext + m_Q l |q̇|² q     (e_x = x_L − x_Ld)
//! q_c = −A / |A|                                   (the cable direction that pulls A)
//! e_q = q × (q × q_c),   e_q̇ = q̇ − (q_c × q̇_c) × q
//! F   = (A·q) q + k_q e_q + k_ω e_q̇                (thrust f = F · R e₃)
//! k_q = ω_q² m_Q l,   k_ω = 2 ζ_q ω_q m_Q l            (the cable loop's frequency and damping)
//! R_d from b₃d = F/|F| and ψ_d;  τ as the SE(3) baseline's (`crate::geometric`)
//! ```
//!
//! The load's reference is the vehicle's reference less l e₃ (the load hanging below it).
//! Departures from the paper, each for a reason: the desired cable direction is taken as
//! momentarily still (q̇_c = q̈_c = 0, so its feed-forward terms vanish: they need the
//! reference's fourth derivative, which the mission's smoothstep speed changes do not have);
//! F is tilt-limited like the other controllers'; the avoidance field's force is realised as
//! a saturated acceleration of the whole system (as the PFL's is). With the cable slack, or
//! the load let go, it flies the vehicle alone with the SE(3) law on the vehicle's reference.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{RotorAllocation, State, SystemParams};

use crate::geometric::{Tracked, attitude_torque};
use crate::pfl::limit_tilt;
use crate::{ControlError, ControlOutput, Controller, ReferenceSample};

/// Gains of the load-geometric controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadGeometricGains {
    /// Load position gain k_x, N/m.
    pub position: f64,
    /// Load velocity gain k_v, N·s/m.
    pub velocity: f64,
    /// Natural frequency ω_q of the cable-direction loop, rad/s: k_q = ω_q² m_Q l.
    pub cable_frequency: f64,
    /// Damping ratio ζ_q of the cable-direction loop: k_ω = 2 ζ_q ω_q m_Q l.
    pub cable_damping: f64,
    /// Attitude gain k_R, N·m/rad.
    pub attitude: f64,
    /// Angular-rate gain k_Ω, N·m·s/rad.
    pub angular_rate: f64,
    /// Largest tilt asked for, degrees.
    pub max_tilt_deg: f64,
    /// Saturation of the acceleration that realises the external force, m/s² (as for PFL).
    pub external_acceleration_max: f64,
}

impl Default for LoadGeometricGains {
    fn default() -> Self {
        // Load position: the SE(3) baseline's gains, so that the two differ in what they
        // control, not how hard. Cable direction: the thrust's part across the cable swings
        // it, m_Q l q̈ = −F⊥ + …, and F⊥ = k_q e_q + k_ω q̇ ≈ k_q (q − q_c) + k_ω q̇, so the
        // loop is set by its frequency and damping, whatever the cable (k_q = 5.3 N and
        // k_ω = 2.1 N·s for the AR.Drone on l1). The cable law acts through the tilt, so the
        // attitude must be several times faster: the SE(3) baseline's 8 rad/s let the swing
        // grow. k_R = 2.4 N·m/rad, k_Ω = 0.24 N·m·s/rad give 16 rad/s in roll (ζ = 0.8) and
        // 11 rad/s in pitch. Chosen on paper-exp1 and the load stabilisation test, and on an
        // empty forest at 1 m/s (l2), where gains fixed in N for l1 let the swing grow.
        Self {
            position: 1.03,
            velocity: 1.16,
            cable_frequency: 4.0,
            cable_damping: 0.8,
            attitude: 2.4,
            angular_rate: 0.24,
            max_tilt_deg: 25.0,
            external_acceleration_max: 1.0,
        }
    }
}

impl LoadGeometricGains {
    /// k_q (N) and k_ω (N·s) for a vehicle of mass `vehicle_mass` (kg) on a cable of
    /// `cable_length` (m).
    pub fn cable_gains(&self, vehicle_mass: f64, cable_length: f64) -> (f64, f64) {
        let (w, zeta, ml) = (self.cable_frequency, self.cable_damping, vehicle_mass * cable_length);
        (w * w * ml, 2.0 * zeta * w * ml)
    }

    pub(crate) fn validate(&self) -> Result<(), ControlError> {
        let gains = [
            ("controller.load_geometric.position", self.position),
            ("controller.load_geometric.velocity", self.velocity),
            ("controller.load_geometric.cable_frequency", self.cable_frequency),
            ("controller.load_geometric.cable_damping", self.cable_damping),
            ("controller.load_geometric.attitude", self.attitude),
            ("controller.load_geometric.angular_rate", self.angular_rate),
        ];
        for (name, value) in gains {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControlError::InvalidParameter { name, value });
            }
        }
        if !(self.max_tilt_deg > 0.0 && self.max_tilt_deg < 90.0) {
            return Err(ControlError::InvalidParameter {
                name: "controller.load_geometric.max_tilt_deg",
                value: self.max_tilt_deg,
            });
        }
        if self.external_acceleration_max.is_nan() || self.external_acceleration_max <= 0.0 {
            return Err(ControlError::InvalidParameter {
                name: "controller.load_geometric.external_acceleration_max",
                value: self.external_acceleration_max,
            });
        }
        Ok(())
    }
}

/// Geometric control of the load's position through the cable direction (module docs).
#[derive(Debug, Clone)]
pub struct LoadGeometricController {
    /// Gains (public: tune them in place).
    pub gains: LoadGeometricGains,
    params: SystemParams,
    allocation: RotorAllocation,
    /// False once the controller knows the load is gone ([`Controller::release_load`]).
    carrying: bool,
}

impl LoadGeometricController {
    /// A controller for the system `params` (its model of the plant). Fails on gains out of
    /// range or a vehicle whose rotors cannot be allocated.
    pub fn try_new(params: SystemParams, gains: LoadGeometricGains) -> Result<Self, ControlError> {
        gains.validate()?;
        let allocation = RotorAllocation::try_new(&params.vehicle)?;
        Ok(Self { gains, params, allocation, carrying: true })
    }

    /// The force the rotors are to supply (world, N) and the cable force the controller
    /// expects on the vehicle, for the `measured` state.
    fn desired_force(
        &self,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let p = &self.params;
        let g = &self.gains;
        let gravity = Vector3::new(0.0, 0.0, p.gravity);
        let (m_q, m_l, l) = (p.vehicle.mass, p.load.mass, p.load.cable_length);
        let force_on = |tracked: Tracked, reference: &ReferenceSample| {
            let (k_x, k_v, a_max) = (g.position, g.velocity, g.external_acceleration_max);
            tracked.force(reference, k_x, k_v, p.gravity, external_force_xy, a_max)
        };
        if !self.carrying || measured.cable_slack() {
            // The vehicle alone, on its own reference.
            let vehicle = Tracked { position: measured.position, velocity: measured.velocity, mass: m_q };
            return (force_on(vehicle, reference), Vector3::zeros());
        }
        let q = measured.cable_direction;
        let q_rate = measured.cable_direction_rate;
        let load =
            Tracked { position: measured.position + l * q, velocity: measured.velocity + l * q_rate, mass: m_q + m_l };
        let load_reference = ReferenceSample { position: reference.position - l * Vector3::z(), ..*reference };
        let a = force_on(load, &load_reference) + m_q * l * q_rate.norm_squared() * q;
        let norm = a.norm();
        let q_c = if norm > 1e-9 { -a / norm } else { -Vector3::z() };
        let e_q = q.cross(&q.cross(&q_c));
        // q̇_c = 0 (module docs): e_q̇ = q̇.
        let (k_q, k_omega) = g.cable_gains(m_q, l);
        let force = a.dot(&q) * q + k_q * e_q + k_omega * q_rate;
        // Reported, not used: the rigid cable's tension at the reference's acceleration.
        let tension = (m_l * (l * q_rate.norm_squared() - q.dot(&(reference.acceleration + gravity)))).max(0.0);
        (force, tension * q)
    }
}

impl Controller for LoadGeometricController {
    fn command(
        &mut self,
        _t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput {
        let p = &self.params;
        let g = &self.gains;
        let (force, estimated_cable_force) = self.desired_force(measured, reference, external_force_xy);
        let force = limit_tilt(force, g.max_tilt_deg.to_radians());
        let (torque, desired_attitude) = attitude_torque(
            &force,
            reference,
            &measured.world_from_body,
            &measured.angular_velocity_body,
            g.attitude,
            g.angular_rate,
            &p.vehicle.inertia,
        );
        let unclipped = self.allocation.pseudo_inverse_forces(&force, &torque, &measured.world_from_body);
        let (rotor_forces, saturated) = unclipped.saturated(p.vehicle.rotor_force_max);
        ControlOutput {
            rotor_forces,
            desired_force_world: force,
            desired_attitude,
            estimated_cable_force,
            saturated,
            unclipped_rotor_forces: unclipped,
        }
    }

    fn release_load(&mut self) {
        self.carrying = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use slung_dynamics::{CABLE_LENGTH_L1, LoadAngles};

    fn controller() -> LoadGeometricController {
        LoadGeometricController::try_new(SystemParams::ardrone_paper(CABLE_LENGTH_L1), LoadGeometricGains::default())
            .unwrap()
    }

    /// At the reference with the load hanging still, the rotors carry the total weight,
    /// vertically.
    #[test]
    fn hover_over_the_reference_carries_the_total_weight() {
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let state = State::hover(Vector3::new(0.0, 0.0, 1.5));
        let reference = ReferenceSample { position: state.position, ..Default::default() };
        let out = controller().command(0.0, &state, &reference, &Vector2::zeros());
        assert_relative_eq!(
            out.desired_force_world,
            Vector3::z() * params.total_mass() * params.gravity,
            epsilon = 1e-12
        );
        assert_relative_eq!(out.rotor_forces.0.sum(), params.total_mass() * params.gravity, epsilon = 1e-12);
    }

    /// F splits as the method says: along the cable, A·q (what accelerates the load); across
    /// it, k_q e_q + k_ω q̇ (what swings the cable towards q_c).
    #[test]
    fn the_force_is_a_along_the_cable_and_the_cable_law_across_it() {
        let gains = LoadGeometricGains::default();
        let mut state =
            State::hover(Vector3::new(0.0, 0.0, 1.5)).with_load_angles(LoadAngles { theta: 0.1, phi: -0.05 });
        state.cable_direction_rate = Vector3::new(0.02, 0.1, 0.0);
        let state = state.projected();
        let reference = ReferenceSample { position: Vector3::new(0.3, 0.1, 1.5), ..Default::default() };
        let c = controller();
        let (force, _) = c.desired_force(&state, &reference, &Vector2::zeros());
        let q = state.cable_direction;
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let (m_q, l) = (params.vehicle.mass, params.load.cable_length);
        let load = state.load_position(l);
        let load_velocity = state.load_velocity(l);
        let e_x = load - (reference.position - l * Vector3::z());
        let a = -gains.position * e_x - gains.velocity * load_velocity
            + params.total_mass() * params.gravity * Vector3::z()
            + m_q * l * state.cable_direction_rate.norm_squared() * q;
        let q_c = -a.normalize();
        assert_relative_eq!(force.dot(&q), a.dot(&q), epsilon = 1e-12);
        let across = force - force.dot(&q) * q;
        let e_q = q.cross(&q.cross(&q_c));
        let (k_q, k_omega) = gains.cable_gains(m_q, l);
        assert_relative_eq!(k_q, 16.0 * 0.38 * 0.873, epsilon = 1e-12);
        assert_relative_eq!(across, k_q * e_q + k_omega * state.cable_direction_rate, epsilon = 1e-12);
    }
}
