//! Beyond the paper's taut cable: a cable that can go slack (rigid hybrid or elastic) and a
//! ground the load (and the vehicle) can rest on. Both are off by default.
//!
//! The state carries the cable's extension e = |ξ_c − ξ| − l and its rate ė
//! ([`State::cable_extension`]): zero for the paper's taut cable, negative while slack,
//! positive while an elastic cable stretches. With d = l + e and the same unit direction n,
//!
//! ```text
//!   ξ_c − ξ = d n,     ë = n·(ξ̈_c − ξ̈) + d |ṅ|²,     n̈ = (ξ̈_c − ξ̈ − ë n − 2 ė ṅ) / d
//! ```
//!
//! where ξ̈ and ξ̈_c follow from the forces with a given tension T (0 when slack).
//!
//! **Hybrid rigid cable.** Taut (e = ė = 0, exactly) while the rigid-cable tension is ≥ 0;
//! when it would turn negative the load flies free (T = 0) until the distance reaches l again
//! with closing speed ė > 0. The cable then jerks taut: an inelastic impulse along n,
//!
//! ```text
//!   J = μ ė,   μ = m m_c / (m + m_c),   Δξ̇ = (J / m) n,   ė → 0
//! ```
//!
//! which keeps the total momentum and loses ½ μ ė² of kinetic energy. The jerk time is found
//! by bisection inside the physics step, so the impulse lands where the cable straightens.
//!
//! **Elastic cable.** A spring–damper that only pulls: T = max(0, k e + c ė) for e > 0, else 0.
//!
//! **Ground.** The plane z = 0 pushes back on a body whose contact point is below it
//! (penalty contact): N = max(0, k_g δ − c_g ż) with δ the penetration, and a regularised
//! Coulomb friction F_t = −μ_f N v_t / √(|v_t|² + v_s²). The vehicle's contact point is
//! `vehicle_clearance` below its centre of mass (landing gear), with no torque; the load's is
//! `load_clearance` below its centre.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::{DynamicsError, State};

/// How the cable behaves.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum CableModel {
    /// The paper's: always taut. A tension that would turn negative means the model no longer
    /// holds, and the closed loop reports it.
    #[default]
    Rigid,
    /// Taut while it pulls, slack (load in free flight) otherwise, with an inelastic jerk when
    /// it straightens again.
    Hybrid,
    /// A spring–damper that only pulls: T = max(0, k e + c ė) for e > 0.
    Elastic {
        /// Axial stiffness k, N/m.
        stiffness: f64,
        /// Axial damping c, N·s/m.
        damping: f64,
    },
}

impl CableModel {
    /// Whether the cable can go slack (the load can fly free).
    pub fn can_go_slack(&self) -> bool {
        !matches!(self, Self::Rigid)
    }

    /// Fails on an elastic cable whose stiffness is not finite and > 0, or whose damping is
    /// not finite and ≥ 0 (the other models have no parameter).
    pub(crate) fn validate(&self) -> Result<(), DynamicsError> {
        if let Self::Elastic { stiffness, damping } = *self {
            if !(stiffness.is_finite() && stiffness > 0.0) {
                let reason = "must be finite and > 0";
                return Err(DynamicsError::InvalidParameter { name: "cable.stiffness", value: stiffness, reason });
            }
            if !(damping.is_finite() && damping >= 0.0) {
                let reason = "must be finite and >= 0";
                return Err(DynamicsError::InvalidParameter { name: "cable.damping", value: damping, reason });
            }
        }
        Ok(())
    }
}

/// An elastic cable's pull T = max(0, k e + c ė) at extension `extension` (e, m) and its rate
/// (ė, m/s) while stretched, nothing while slack (e ≤ 0): one vehicle's cable and each of a
/// team's.
#[inline]
pub(crate) fn elastic_tension(stiffness: f64, damping: f64, extension: f64, rate: f64) -> f64 {
    if extension > 0.0 { (stiffness * extension + damping * rate).max(0.0) } else { 0.0 }
}

/// The ground plane z = 0 as a penalty contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundParams {
    /// Contact stiffness k_g, N/m.
    pub stiffness: f64,
    /// Contact damping c_g, N·s/m.
    pub damping: f64,
    /// Coulomb friction coefficient μ_f.
    pub friction: f64,
    /// Slip speed v_s below which friction fades out linearly (regularisation), m/s.
    pub slip_speed: f64,
    /// Height of the vehicle's centre of mass above its contact point (landing gear), m.
    pub vehicle_clearance: f64,
    /// Height of the load's centre above its contact point (its radius), m.
    pub load_clearance: f64,
}

impl Default for GroundParams {
    fn default() -> Self {
        // Stiff enough that the resting load sinks 0.25 mm, soft enough for RK4 at 1 ms
        // (ω h = 0.2 for the 50 g load).
        Self {
            stiffness: 2000.0,
            damping: 20.0,
            friction: 0.5,
            slip_speed: 0.01,
            vehicle_clearance: 0.05,
            load_clearance: 0.0,
        }
    }
}

impl GroundParams {
    /// Contact force on a body whose contact point is `clearance` below `position`, moving at
    /// `velocity`; world frame, N.
    #[inline]
    pub fn force(&self, clearance: f64, position: &Vector3<f64>, velocity: &Vector3<f64>) -> Vector3<f64> {
        let penetration = clearance - position.z;
        if penetration <= 0.0 {
            return Vector3::zeros();
        }
        let normal = (self.stiffness * penetration - self.damping * velocity.z).max(0.0);
        let slip = velocity.xy();
        let scale = -self.friction * normal / (slip.norm_squared() + self.slip_speed * self.slip_speed).sqrt();
        Vector3::new(scale * slip.x, scale * slip.y, normal)
    }

    /// Checks the values, and that the contact is stable for RK4 at `physics_dt` (s) on the
    /// lightest body (`lightest_mass`, kg) under `gravity` (m/s²): the explicit method
    /// diverges when ω h or the damping rate times h grows too large.
    pub fn validate(&self, lightest_mass: f64, gravity: f64, physics_dt: f64) -> Result<(), DynamicsError> {
        for (name, value) in [
            ("ground.stiffness", self.stiffness),
            ("ground.damping", self.damping),
            ("ground.friction", self.friction),
            ("ground.vehicle_clearance", self.vehicle_clearance),
            ("ground.load_clearance", self.load_clearance),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(DynamicsError::InvalidParameter { name, value, reason: "must be finite and >= 0" });
            }
        }
        if self.stiffness == 0.0 {
            return Err(DynamicsError::InvalidParameter {
                name: "ground.stiffness",
                value: self.stiffness,
                reason: "must be > 0",
            });
        }
        if !(self.slip_speed.is_finite() && self.slip_speed > 0.0) {
            return Err(DynamicsError::InvalidParameter {
                name: "ground.slip_speed",
                value: self.slip_speed,
                reason: "must be finite and > 0",
            });
        }
        let h = physics_dt;
        if (self.stiffness / lightest_mass).sqrt() * h > 1.0 {
            return Err(DynamicsError::InvalidParameter {
                name: "ground.stiffness",
                value: self.stiffness,
                reason: "too stiff for the physics step: needs sqrt(k/m) * physics_dt <= 1 for the load",
            });
        }
        // Near zero slip friction acts as a viscous damper of rate μ_f g / v_s on a resting body.
        let damping_rate = self.damping / lightest_mass + self.friction * gravity / self.slip_speed;
        if damping_rate * h > 1.5 {
            return Err(DynamicsError::InvalidParameter {
                name: "ground.damping",
                value: self.damping,
                reason: "damping or friction too large for the physics step (needs (c/m) * physics_dt <= 1.5)",
            });
        }
        Ok(())
    }
}

/// A jerk of the hybrid cable within one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CableJerk {
    /// Time of the jerk after the start of the step, s.
    pub time_in_step: f64,
    /// Closing speed ė just before, m/s.
    pub closing_speed: f64,
    /// Impulse J along the cable, N·s.
    pub impulse: f64,
    /// Kinetic energy lost, J.
    pub energy_lost: f64,
}

/// The result of one physics step with its discrete events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepped {
    /// State at the end of the step.
    pub state: State,
    /// The cable's jerk during the step, if it straightened.
    pub jerk: Option<CableJerk>,
    /// When the taut cable went slack during the step, s after its start (located to 1e-9 of
    /// the step), if it did.
    pub slack_onset: Option<f64>,
}

/// Applies the inelastic jerk to a state whose cable has just straightened (e ≥ 0): the
/// vehicle is pulled towards the load and the closing speed vanishes. `vehicle_mass` m and
/// `load_mass` m_c in kg.
pub fn jerk_taut(state: &State, vehicle_mass: f64, load_mass: f64) -> (State, CableJerk) {
    let closing_speed = state.cable_extension_rate.max(0.0);
    let reduced_mass = vehicle_mass * load_mass / (vehicle_mass + load_mass);
    let impulse = reduced_mass * closing_speed;
    let mut after = *state;
    after.velocity += (impulse / vehicle_mass) * state.cable_direction;
    after.cable_extension = 0.0;
    after.cable_extension_rate = 0.0;
    let jerk = CableJerk {
        time_in_step: 0.0,
        closing_speed,
        impulse,
        energy_lost: 0.5 * reduced_mass * closing_speed * closing_speed,
    };
    (after, jerk)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn resting_weight_sinks_by_weight_over_stiffness_and_friction_opposes_slip() {
        let g = GroundParams::default();
        let weight = 0.05 * 9.81;
        let depth = weight / g.stiffness;
        let f = g.force(0.0, &Vector3::new(0.0, 0.0, -depth), &Vector3::zeros());
        assert_relative_eq!(f, Vector3::new(0.0, 0.0, weight), epsilon = 1e-12);
        let f = g.force(0.0, &Vector3::new(0.0, 0.0, -depth), &Vector3::new(1.0, 0.0, 0.0));
        assert!(f.x < 0.0 && (f.x + g.friction * weight).abs() < 1e-4 * weight, "{f}");
        assert_eq!(g.force(0.1, &Vector3::new(0.0, 0.0, 0.2), &Vector3::zeros()), Vector3::zeros());
    }

    #[test]
    fn ground_that_is_too_stiff_for_the_step_is_refused() {
        let g = GroundParams { stiffness: 1e6, ..Default::default() };
        assert!(g.validate(0.05, 9.81, 1e-3).is_err());
        GroundParams::default().validate(0.05, 9.81, 1e-3).unwrap();
    }
}
