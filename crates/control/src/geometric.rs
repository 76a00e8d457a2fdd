//! Baseline: the geometric tracking controller on SE(3) of Lee, Leok & McClamroch (2010),
//! widely used for quadrotors. It knows nothing of the cable: the load is lumped into the
//! vehicle mass, so it carries the weight but ignores the swing.
//!
//! ```text
//! f_d = −k_x e_x − k_v e_v + M (ẍ_d + g e₃) + F_ext,        thrust = f_d · R e₃
//! R_d from b₃d = f_d/|f_d| and the desired heading ψ_d
//! e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨,   e_Ω = Ω − Rᵀ R_d Ω_d (Ω_d = ψ̇_d e₃)
//! τ = −k_R e_R − k_Ω e_Ω + Ω × J Ω
//! ```

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{RotorAllocation, State, SystemParams};

use crate::{ControlOutput, Controller, ReferenceSample};

/// Gains of the geometric controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometricGains {
    /// Position gain k_x, N/m.
    pub position: f64,
    /// Velocity gain k_v, N·s/m.
    pub velocity: f64,
    /// Attitude gain k_R, N·m/rad.
    pub attitude: f64,
    /// Angular-rate gain k_Ω, N·m·s/rad.
    pub angular_rate: f64,
    /// Largest tilt asked for, degrees.
    pub max_tilt_deg: f64,
    /// Saturation of the acceleration that realises the external force, m/s² (as for PFL).
    pub external_acceleration_max: f64,
}

impl Default for GeometricGains {
    fn default() -> Self {
        // Same closed-loop bandwidths as the PFL defaults, scaled by the lumped mass 0.43 kg
        // and by J_xx (attitude: ω_n ≈ 8 rad/s, ζ ≈ 0.75).
        Self {
            position: 1.03,
            velocity: 1.16,
            attitude: 0.6,
            angular_rate: 0.11,
            max_tilt_deg: 25.0,
            external_acceleration_max: 1.0,
        }
    }
}

/// The geometric SE(3) controller.
#[derive(Debug, Clone)]
pub struct GeometricController {
    /// Gains (public: tune them in place).
    pub gains: GeometricGains,
    params: SystemParams,
    allocation: RotorAllocation,
    /// False once the controller knows the load is gone ([`Controller::release_load`]).
    carrying: bool,
}

impl GeometricController {
    /// A controller for `params` (it uses vehicle + load mass as one rigid mass). Fails on a
    /// vehicle whose rotors cannot be allocated.
    pub fn try_new(params: SystemParams, gains: GeometricGains) -> Result<Self, crate::ControlError> {
        let allocation = RotorAllocation::try_new(&params.vehicle)?;
        Ok(Self { gains, params, allocation, carrying: true })
    }
}

/// What the SE(3) position law tracks: a body of `mass` (kg) at `position` (m) moving at
/// `velocity` (m/s), world frame; the vehicle for the baseline, the load for load-geometric.
pub(crate) struct Tracked {
    pub(crate) position: Vector3<f64>,
    pub(crate) velocity: Vector3<f64>,
    pub(crate) mass: f64,
}

impl Tracked {
    /// −k_x e_x − k_v e_v + M (ẍ_d + g e₃) + M a_ext (N, world), with gains `k_x` (N/m) and
    /// `k_v` (N·s/m), gravity `gravity` (m/s²) and the external force realised as the
    /// saturated acceleration a_ext (at most `external_max`, m/s²) of `external_force_xy` (N).
    pub(crate) fn force(
        &self,
        reference: &ReferenceSample,
        k_x: f64,
        k_v: f64,
        gravity: f64,
        external_force_xy: &Vector2<f64>,
        external_max: f64,
    ) -> Vector3<f64> {
        let mass = self.mass;
        let e_x = self.position - reference.position;
        let e_v = self.velocity - reference.velocity;
        let a = crate::pfl::saturated_acceleration(external_force_xy, mass, external_max);
        -k_x * e_x - k_v * e_v
            + mass * (reference.acceleration + Vector3::new(0.0, 0.0, gravity))
            + Vector3::new(mass * a.x, mass * a.y, 0.0)
    }
}

fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// The attitude R_d whose body z is along `force` and whose body x lies in the plane of
/// `heading` (world, horizontal) and body z: b₃ = force/|force|, b₂ = b₃ × heading normalised,
/// b₁ = b₂ × b₃.
pub(crate) fn thrust_attitude(force: &Vector3<f64>, heading: &Vector3<f64>) -> Rotation3<f64> {
    let b3 = force.normalize();
    let b2 = b3.cross(heading).normalize();
    let b1 = b2.cross(&b3);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3]))
}

/// The SE(3) attitude law for a desired thrust `force` (world, N) at the reference's heading:
/// R_d from b₃d = force/|force| and ψ_d, τ = −k_R e_R − k_Ω e_Ω + Ω × J Ω with gains `k_r`
/// (N·m/rad) and `k_omega` (N·m·s/rad) for a vehicle of `inertia` (body, kg·m²). Returns the
/// torque (body, N·m) and R_d's roll, pitch, yaw (rad).
pub(crate) fn attitude_torque(
    force: &Vector3<f64>,
    reference: &ReferenceSample,
    world_from_body: &UnitQuaternion<f64>,
    angular_velocity_body: &Vector3<f64>,
    k_r: f64,
    k_omega: f64,
    inertia: &Matrix3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let heading = Vector3::new(slung_math::cos(reference.yaw), slung_math::sin(reference.yaw), 0.0);
    let desired = thrust_attitude(force, &heading);
    let r = world_from_body.to_rotation_matrix();
    let e_r = 0.5 * vee(&(desired.matrix().transpose() * r.matrix() - r.matrix().transpose() * desired.matrix()));
    let omega = *angular_velocity_body;
    let omega_desired = Vector3::new(0.0, 0.0, reference.yaw_rate);
    let e_omega = omega - r.matrix().transpose() * desired.matrix() * omega_desired;
    let torque = -k_r * e_r - k_omega * e_omega + omega.cross(&(inertia * omega));
    let (roll, pitch, yaw) = slung_math::rotation::euler_angles_of_matrix(&desired);
    (torque, Vector3::new(roll, pitch, yaw))
}

impl Controller for GeometricController {
    fn command(
        &mut self,
        _t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput {
        let p = &self.params;
        let g = &self.gains;
        let load_mass = if self.carrying { p.load.mass } else { 0.0 };
        let mass = p.vehicle.mass + load_mass;
        let tracked = Tracked { position: measured.position, velocity: measured.velocity, mass };
        let force =
            tracked.force(reference, g.position, g.velocity, p.gravity, external_force_xy, g.external_acceleration_max);
        // Tilt limit, as for the PFL controller, so the comparison is fair.
        let force = crate::pfl::limit_tilt(force, g.max_tilt_deg.to_radians());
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
            estimated_cable_force: Vector3::new(0.0, 0.0, -load_mass * p.gravity),
            saturated,
            unclipped_rotor_forces: unclipped,
        }
    }

    fn release_load(&mut self) {
        self.carrying = false;
    }
}
