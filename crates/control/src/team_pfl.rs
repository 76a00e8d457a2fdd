//! The PFL team, after the paper's ref. \[27\] (Pizetta, Brandão, Sarcinelli-Filho, "Avoiding
//! obstacles in cooperative load transportation", ISA Trans. 2019): every vehicle flies its own
//! place in the formation with the paper's PFL controller (`crate::pfl`), its own cable's pull
//! as the modelled disturbance, and a vehicle–vehicle repulsive field keeps the vehicles apart.
//!
//! Vehicle i's place is its cable's length up its formation direction from the load's
//! reference, x_id = x_Ld − l_i q_di, moving with it. The formation direction is the one the
//! load-geometric team holds its cables in: q_di = −μ_i/|μ_i| with μ_i the formation's share of
//! the load's force F_L = m_L (ẍ_Ld + g e₃), taken from the reference (`crate::team`'s
//! shares). Each vehicle then flies eqs. 12–20 to its place, with:
//!
//! - **its cable's modelled pull** T̂_i q_i, T̂_i = max(0, (m_L/N) l_i |q̇_i|² − μ_i·q_i): the
//!   share the formation plans for it, along the cable as measured, plus its share of the
//!   load's centripetal pull. With N = 1 and θ = 0 this is the single vehicle's
//!   T = m_L (l |ṅ|² − n·(ẍ_Ld + g e₃)), the load's reference acceleration standing in for the
//!   vehicle's commanded one;
//! - **the swing term** on the cable's offset from its formation direction, l_i (q_i − q_di)
//!   and its rate l_i q̇_i (horizontal parts): a load hanging as planned asks for nothing;
//! - **the external force**: the avoidance field's push on the team (saturated per vehicle as
//!   for one vehicle, so every vehicle is pushed alike and the formation moves as one) plus the
//!   repulsion of every other vehicle closer than Δ_D ([`VehicleRepulsion`]), as F/m_i.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{PerVehicle, RotorAllocation, State, TeamParams, TeamState};

use crate::ControlError;
use crate::controller::ControlOutput;
use crate::pfl::{PflGains, PflVariant, commanded_acceleration, rotor_command, saturated_acceleration};
use crate::reference::ReferenceSample;
use crate::team::{FormationShares, TeamCommand, TeamController, TeamFormation, cable_direction_of};

/// The vehicle–vehicle repulsive field of the PFL team: eq. 21 between two vehicles, along the
/// line from the other vehicle (there is no direction of travel between them),
/// F = f_max tanh((Δ_D − d)/(Δ_D − Δ_min)) for d < Δ_D, d their distance (centres, m). Only its
/// horizontal part acts: the PFL law takes x–y external forces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleRepulsion {
    /// f_max: the largest push another vehicle gives, N.
    pub max_force: f64,
    /// Δ_min: the distance at which the push is 76% of f_max (tanh 1), m.
    pub min_distance: f64,
    /// Δ_D: the distance from which another vehicle pushes, m.
    pub influence_distance: f64,
}

impl Default for VehicleRepulsion {
    /// 1 N from 0.6 m, 0.76 N at 0.5 m: silent at the shipped teams' planned spacing (0.6 m
    /// and more), since a field felt there is a spring without damping between the vehicles
    /// (with Δ_D = 0.8 m, coop-three-line's formation breathes by ±0.1 m to the end).
    fn default() -> Self {
        Self { max_force: 1.0, min_distance: 0.5, influence_distance: 0.6 }
    }
}

impl VehicleRepulsion {
    /// Checks f_max ≥ 0 and 0 ≤ Δ_min < Δ_D, all finite.
    pub fn validate(&self) -> Result<(), ControlError> {
        if !(self.max_force.is_finite() && self.max_force >= 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "controller.formation.repulsion.max_force",
                value: self.max_force,
            });
        }
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "controller.formation.repulsion.min_distance",
                value: self.min_distance,
            });
        }
        if !(self.influence_distance.is_finite() && self.influence_distance > self.min_distance) {
            return Err(ControlError::Inconsistent {
                name: "controller.formation.repulsion.influence_distance",
                reason: "must be finite and greater than min_distance",
            });
        }
        Ok(())
    }

    /// The push (world x–y, N) on a vehicle at `position` from one at `other` (m).
    pub fn push(&self, position: &Vector3<f64>, other: &Vector3<f64>) -> Vector2<f64> {
        let apart = position - other;
        let (distance, horizontal) = (apart.norm(), apart.xy());
        let across = horizontal.norm();
        if distance >= self.influence_distance || across < 1e-9 {
            // Straight above each other, the horizontal push has no direction.
            return Vector2::zeros();
        }
        let strength =
            slung_math::tanh((self.influence_distance - distance) / (self.influence_distance - self.min_distance));
        horizontal * (self.max_force * strength / across)
    }
}

/// The PFL team (module docs).
#[derive(Debug, Clone)]
pub struct TeamPfl {
    /// The PFL gains, shared by every vehicle.
    pub gains: PflGains,
    /// The vehicle–vehicle repulsive field.
    pub repulsion: VehicleRepulsion,
    formation: TeamFormation,
    params: TeamParams,
    allocations: Vec<RotorAllocation>,
    shares: FormationShares,
    /// Whether the load has been let go: no cable's pull to model, no swing to damp.
    released: bool,
}

impl TeamPfl {
    /// A PFL team for `params` (its model of the plant) flying `formation`, its vehicles kept
    /// apart by `repulsion`. Fails on gains out of range, the paper's variant (its load
    /// cancellation is the single cable's), a formation that does not name every vehicle once
    /// or spreads the cables by 60° or more, or rotors that cannot be allocated.
    pub fn try_new(
        params: TeamParams,
        gains: PflGains,
        formation: TeamFormation,
        repulsion: VehicleRepulsion,
    ) -> Result<Self, ControlError> {
        gains.validate()?;
        if gains.variant != PflVariant::Slung {
            return Err(ControlError::Inconsistent {
                name: "controller.pfl.variant",
                reason: "a team flies slung's PFL variant: the paper's cancels one cable's force",
            });
        }
        repulsion.validate()?;
        let shares = FormationShares::try_new(&formation, params.vehicles.len())?;
        let allocations = params.vehicles.iter().map(RotorAllocation::try_new).collect::<Result<Vec<_>, _>>()?;
        Ok(Self { gains, repulsion, formation, params, allocations, shares, released: false })
    }

    /// The formation the vehicles fly.
    pub fn formation(&self) -> &TeamFormation {
        &self.formation
    }

    /// Each vehicle's place (world, m) for the load's `reference`: its cable's length up its
    /// formation direction q_di, with q_di (unit, vehicle to load).
    pub fn places(&self, reference: &ReferenceSample) -> PerVehicle<(Vector3<f64>, Vector3<f64>)> {
        self.planned(reference)
            .iter()
            .zip(&self.params.cable_lengths)
            .map(|((_, q_d), &l)| (reference.position - l * q_d, *q_d))
            .collect()
    }

    /// Each cable's planned pull on the load μ_i (N) and formation direction q_di, from the
    /// load's reference alone.
    fn planned(&self, reference: &ReferenceSample) -> PerVehicle<(Vector3<f64>, Vector3<f64>)> {
        let p = &self.params;
        let load_force = p.load_mass * (reference.acceleration + Vector3::new(0.0, 0.0, p.gravity));
        self.shares.pulls(&load_force).iter().map(|mu| (*mu, cable_direction_of(mu))).collect()
    }
}

impl TeamController for TeamPfl {
    fn command(
        &mut self,
        _t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        let p = &self.params;
        let gains = &self.gains;
        let n = p.vehicles.len();
        let planned = self.planned(reference);
        let positions: PerVehicle<Vector3<f64>> =
            (0..n).map(|i| measured.vehicle_position(i, p.cable_lengths[i])).collect();
        let mut command = TeamCommand::new();
        for (i, member) in measured.members.iter().enumerate() {
            let (vehicle, l, (mu, q_d)) = (&p.vehicles[i], p.cable_lengths[i], planned[i]);
            let (q, q_rate) = (member.cable_direction, member.cable_direction_rate);
            let state = State {
                position: positions[i],
                velocity: measured.vehicle_velocity(i, l),
                world_from_body: member.world_from_body,
                angular_velocity_body: member.angular_velocity_body,
                cable_direction: q,
                cable_direction_rate: q_rate,
                ..State::hover(Vector3::zeros())
            };
            let place = ReferenceSample { position: reference.position - l * q_d, ..*reference };
            let swing = (gains.swing_feedback && !self.released).then(|| (l * (q - q_d).xy(), l * q_rate.xy()));
            let mut external = saturated_acceleration(external_force_xy, vehicle.mass, gains.external_acceleration_max);
            for (j, other) in positions.iter().enumerate() {
                if j != i {
                    external += self.repulsion.push(&positions[i], other) / vehicle.mass;
                }
            }
            let acceleration = commanded_acceleration(gains, &state, &place, swing, &external);
            let tension = if self.released {
                0.0
            } else {
                (p.load_mass / n as f64 * l * q_rate.norm_squared() - mu.dot(&q)).max(0.0)
            };
            let force = vehicle.mass * (acceleration + Vector3::new(0.0, 0.0, p.gravity)) - tension * q;
            let output = rotor_command(
                gains,
                &vehicle.inertia,
                &self.allocations[i],
                vehicle.rotor_force_max,
                &state,
                &place,
                force,
            );
            command.push(ControlOutput { estimated_cable_force: tension * q, ..output });
        }
        command
    }

    fn release_load(&mut self) {
        self.released = true;
    }
}
