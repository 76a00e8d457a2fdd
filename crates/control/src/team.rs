//! Several vehicles carrying one load: the team's closed loop and the load-geometric team
//! controller, after Lee, Sreenath & Kumar, "Geometric control of cooperating multiple
//! quadrotor UAVs with a suspended payload" (CDC 2013), for a point-mass load.
//!
//! The controller tracks the load's reference. With M = m_L + Σ m_i the team's mass, the
//! load's commanded acceleration and the force the cables are to exert on it are
//!
//! ```text
//! a_c = ẍ_Ld − (k_x e_x + k_v e_v) / M            (e_x = x_L − x_Ld, the same gains as N = 1)
//! F_L = m_L (a_c + g e₃)
//! μ_i = F_L / N + (|F_L| / N) ĥ_i                  (cable i's pull on the load, Σ μ_i = F_L)
//! ```
//!
//! (k_x, k_v act on the whole team, as the single-vehicle law's act on vehicle and load: a team
//! flown as stiffly per kilogram scales them by the ratio of the masses), where ĥ_i is vehicle
//! i's formation direction (tan θ_i times its azimuth's horizontal unit vector, less the
//! team's mean, across F_L): the formation term, an internal force Σ = 0 that holds each cable
//! at its spread angle θ_i from F_L, so the vehicles stay apart. A cone has one θ for all; a fan
//! (one cable straight up, θ = 0, the others out to either side in one vertical plane) flies
//! in file, as narrow as one vehicle across that plane. Each vehicle carries its own
//! weight and acceleration, pulls its cable with its share of μ_i, and steers the cable to
//! q_ci = −μ_i/|μ_i| with the single-vehicle law's cable loop (`crate::load_geometric`):
//!
//! ```text
//! F_i = m_i (a_c + g e₃) + (μ_i·q_i + m_i l_i |q̇_i|²) q_i + k_q e_q + k_ω q̇_i,   e_q = q_i × (q_i × q_ci)
//! ```
//!
//! tilt-limited, with the SE(3) attitude law on F_i's direction. With every cable at q_ci,
//! F_i = m_i (a_c + g e₃) + μ_i and Σ_i F_i = M (a_c + g e₃): the team carries itself and the
//! load, and a hover in formation is an exact equilibrium (each tension m_L g / (N cos θ)).
//!
//! The loop ([`TeamLoop`]) steps the [`TeamModel`] at the physics rate and the controller at
//! the control rate, holding each vehicle's rotor forces (saturated at the rotors' limit)
//! between ticks. A negative tension stops the run naming the cable ([`LoopError::CableSlack`]).
//! With [`TeamLoop::with_attitude_loop`] every vehicle is flown through the onboard attitude
//! loop at its own rate, as one vehicle is; with [`TeamLoop::with_wind`] and the model's drag,
//! in wind and gusts. The team flies ideal sensing and no motor lag.

use std::ops::ControlFlow;

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{
    Integrator, PerVehicle, RotorAllocation, RotorForces, State, TeamDerivative, TeamInput, TeamModel, TeamParams,
    TeamState, Wind, WindParams,
};

use crate::ControlError;
use crate::attitude::{AttitudeLoop, AttitudeSetpoint};
use crate::closed_loop::{Divergence, LoopError, Timing};
use crate::closed_loop::{ForceField, Guidance};
use crate::geometric::{attitude_torque, thrust_attitude};
use crate::load_geometric::LoadGeometricGains;
use crate::open_loop::OpenLoopController;
use crate::pfl::{limit_tilt, saturated_acceleration};
use crate::reference::{Reference, ReferenceSample};

/// Where each vehicle flies around the load: each cable's spread angle θ_i from the load force
/// and each vehicle's azimuth (world frame, from +x towards +y). A cone has one θ for every
/// cable; a fan in a vertical plane (a file along the direction of travel, to pass a gap
/// narrower than a cone) has a cable at θ = 0 straight up and the others out to either side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamFormation {
    /// Spread angle θ_i of each cable from the load force (from the vertical in a hover), rad,
    /// in the team's order.
    pub spreads: Vec<f64>,
    /// Each vehicle's azimuth, rad, in the team's order (any, for a cable at θ_i = 0).
    pub azimuths: Vec<f64>,
}

/// The largest spread of a formation's cable, 75°: a cable's tension is its share of the load
/// force over cos θ, 3.9 times the share at 75°.
pub const MAX_SPREAD_DEG: f64 = 75.0;

impl TeamFormation {
    /// `n` vehicles evenly spaced in azimuth from `first_azimuth` (rad), each cable `spread`
    /// (rad) from the vertical in a hover: a cone.
    pub fn even(n: usize, spread: f64, first_azimuth: f64) -> Self {
        let step = std::f64::consts::TAU / n.max(1) as f64;
        Self { spreads: vec![spread; n], azimuths: (0..n).map(|i| first_azimuth + step * i as f64).collect() }
    }

    /// The same vehicles with every cable at `spread` (rad): a cone at their azimuths.
    pub fn with_spread(self, spread: f64) -> Self {
        Self { spreads: vec![spread; self.azimuths.len()], ..self }
    }

    /// The team's state hanging at rest in this formation with the load at `load_position`:
    /// each cable along its share of the load's weight (at its spread angle when the
    /// formation is symmetric), each vehicle tilted so that its thrust holds its own weight
    /// and its cable's pull, heading +x (the equilibrium of [`TeamLoadGeometric`]).
    pub fn hover_state(&self, params: &TeamParams, load_position: Vector3<f64>) -> TeamState {
        let shares = FormationShares::unchecked(self);
        let weight = Vector3::new(0.0, 0.0, params.load_mass * params.gravity);
        let members = shares
            .pulls(&weight)
            .iter()
            .zip(&params.vehicles)
            .map(|(pull, vehicle)| {
                // From the vehicle (out at its azimuth, above) down to the load.
                let cable_direction = cable_direction_of(pull);
                let thrust = Vector3::new(0.0, 0.0, vehicle.mass * params.gravity) + pull;
                slung_dynamics::Member {
                    // The team law's attitude at the equilibrium, heading +x.
                    world_from_body: nalgebra::UnitQuaternion::from_rotation_matrix(&thrust_attitude(
                        &thrust,
                        &Vector3::x(),
                    )),
                    angular_velocity_body: Vector3::zeros(),
                    cable_direction,
                    cable_direction_rate: Vector3::zeros(),
                    cable_extension: 0.0,
                    cable_extension_rate: 0.0,
                }
            })
            .collect();
        TeamState { load_position, load_velocity: Vector3::zeros(), members }
    }
}

/// Rotor forces for each vehicle, held until the next control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamCommand {
    /// Each vehicle's rotor forces, N (before the rotors' limit).
    pub rotor_forces: PerVehicle<RotorForces>,
    /// Each vehicle's desired force F_i, world, N: with an onboard attitude loop, its norm
    /// is the thrust setpoint.
    pub desired_forces: PerVehicle<Vector3<f64>>,
    /// Each vehicle's desired attitude (roll, pitch, yaw, Z-Y-X), rad: an onboard attitude
    /// loop's setpoint.
    pub desired_attitudes: PerVehicle<Vector3<f64>>,
}

/// A controller of a whole team (one law for all the vehicles: it sees every vehicle's state).
pub trait TeamController {
    /// The command at time `t` (s) for the `measured` team and the load's `reference`, with
    /// `external_force_xy` (world, N) the avoidance field's push on the team.
    fn command(
        &mut self,
        t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand;
}

/// The load-geometric team controller (module docs).
#[derive(Debug, Clone)]
pub struct TeamLoadGeometric {
    /// Gains, shared by every vehicle; the cable gains scale with each vehicle's m_i l_i.
    pub gains: LoadGeometricGains,
    formation: TeamFormation,
    params: TeamParams,
    allocations: Vec<RotorAllocation>,
    shares: FormationShares,
}

/// The cable direction (unit, vehicle to load) that pulls the load with `pull` (N): −μ/|μ|,
/// straight down for no pull.
pub(crate) fn cable_direction_of(pull: &Vector3<f64>) -> Vector3<f64> {
    let norm = pull.norm();
    if norm > 1e-9 { -pull / norm } else { -Vector3::z() }
}

/// How a formation shares the load's force F over the cables: cable i pulls the load with
/// μ_i = F/N + (|F|/N) ĥ_i, ĥ_i = tan θ_i û_i less the team's mean, across F, û_i its azimuth's
/// direction (module docs).
#[derive(Debug, Clone)]
pub(crate) struct FormationShares {
    /// ĥ_i / τ before the projection across F: (tan θ_i / τ) û_i less their mean.
    spread_directions: PerVehicle<Vector3<f64>>,
    /// τ, the largest tan θ_i (a cone's ratios tan θ_i / τ are exactly 1).
    tan_spread: f64,
}

impl FormationShares {
    /// The shares of `formation` over a team of `n` vehicles. Fails on a formation that does
    /// not name every vehicle once or spreads a cable by [`MAX_SPREAD_DEG`] or more.
    pub(crate) fn try_new(formation: &TeamFormation, n: usize) -> Result<Self, ControlError> {
        if formation.azimuths.len() != n || formation.spreads.len() != n || n > slung_dynamics::MAX_TEAM {
            return Err(ControlError::InvalidParameter {
                name: "controller.formation.azimuths (one per vehicle)",
                value: formation.azimuths.len() as f64,
            });
        }
        if let Some(&bad) = formation.spreads.iter().find(|&&s| !(s >= 0.0 && s < MAX_SPREAD_DEG.to_radians())) {
            return Err(ControlError::InvalidParameter {
                name: "controller.formation.spread_deg",
                value: bad.to_degrees(),
            });
        }
        Ok(Self::unchecked(formation))
    }

    /// The shares of a formation already checked.
    fn unchecked(formation: &TeamFormation) -> Self {
        let n = formation.azimuths.len().max(1) as f64;
        let tans: Vec<f64> = formation.spreads.iter().map(|&s| slung_math::tan(s)).collect();
        let tan_spread = tans.iter().copied().fold(0.0, f64::max);
        let directions: Vec<Vector3<f64>> = formation
            .azimuths
            .iter()
            .zip(&tans)
            .map(|(&a, &t)| {
                let (s, c) = slung_math::sin_cos(a);
                let ratio = if tan_spread > 0.0 { t / tan_spread } else { 1.0 };
                ratio * Vector3::new(c, s, 0.0)
            })
            .collect();
        let mean = directions.iter().sum::<Vector3<f64>>() / n;
        let spread_directions = directions.iter().map(|d| d - mean).collect();
        Self { spread_directions, tan_spread }
    }

    /// Each cable's pull on the load μ_i (world, N) for the load force `load_force` (N).
    pub(crate) fn pulls(&self, load_force: &Vector3<f64>) -> PerVehicle<Vector3<f64>> {
        let n = self.spread_directions.len() as f64;
        let norm = load_force.norm();
        let along = if norm > 1e-9 { load_force / norm } else { Vector3::z() };
        self.spread_directions
            .iter()
            .map(|h| {
                let across = h - h.dot(&along) * along;
                load_force / n + (norm / n) * self.tan_spread * across
            })
            .collect()
    }
}

impl TeamLoadGeometric {
    /// A controller for the team `params` (its model of the plant) holding `formation`. Fails
    /// on gains out of range, a formation that does not name every vehicle once or spreads the
    /// cables by 60° or more, or rotors that cannot be allocated.
    pub fn try_new(
        params: TeamParams,
        gains: LoadGeometricGains,
        formation: TeamFormation,
    ) -> Result<Self, ControlError> {
        gains.validate()?;
        let shares = FormationShares::try_new(&formation, params.vehicles.len())?;
        let allocations = params.vehicles.iter().map(RotorAllocation::try_new).collect::<Result<Vec<_>, _>>()?;
        Ok(Self { gains, formation, params, allocations, shares })
    }

    /// The formation the cables are held in (fixed: the shares are built from it).
    pub fn formation(&self) -> &TeamFormation {
        &self.formation
    }

    /// Each cable's desired pull on the load μ_i (world, N) and the load's commanded
    /// acceleration a_c (m/s²), for the `measured` team pushed by `external_force_xy` (N).
    pub fn cable_pulls(
        &self,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> (PerVehicle<Vector3<f64>>, Vector3<f64>) {
        let p = &self.params;
        let g = &self.gains;
        let total_mass = p.load_mass + p.vehicles.iter().map(|v| v.mass).sum::<f64>();
        let e_x = measured.load_position - reference.position;
        let e_v = measured.load_velocity - reference.velocity;
        // The field's push, as for one vehicle: a saturated acceleration of the whole team.
        let a_field = saturated_acceleration(external_force_xy, total_mass, g.external_acceleration_max);
        let a_c = reference.acceleration - (g.position * e_x + g.velocity * e_v) / total_mass
            + Vector3::new(a_field.x, a_field.y, 0.0);
        let gravity = Vector3::new(0.0, 0.0, p.gravity);
        let load_force = p.load_mass * (a_c + gravity);
        (self.shares.pulls(&load_force), a_c)
    }
}

impl TeamController for TeamLoadGeometric {
    fn command(
        &mut self,
        _t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        let p = &self.params;
        let g = &self.gains;
        let (pulls, a_c) = self.cable_pulls(measured, reference, external_force_xy);
        let gravity = Vector3::new(0.0, 0.0, p.gravity);
        let mut command = TeamCommand {
            rotor_forces: PerVehicle::new(),
            desired_forces: PerVehicle::new(),
            desired_attitudes: PerVehicle::new(),
        };
        for (i, member) in measured.members.iter().enumerate() {
            let (vehicle, l) = (&p.vehicles[i], p.cable_lengths[i]);
            let (q, q_rate) = (member.cable_direction, member.cable_direction_rate);
            let mu = pulls[i];
            let q_c = cable_direction_of(&mu);
            let e_q = q.cross(&q.cross(&q_c));
            let (k_q, k_omega) = g.cable_gains(vehicle.mass, l);
            // q̇_c = 0, as for one vehicle (`crate::load_geometric`).
            let pull = mu.dot(&q) + vehicle.mass * l * q_rate.norm_squared();
            let force = vehicle.mass * (a_c + gravity) + pull * q + k_q * e_q + k_omega * q_rate;
            let force = limit_tilt(force, g.max_tilt_deg.to_radians());
            let (torque, desired_attitude) = attitude_torque(
                &force,
                reference,
                &member.world_from_body,
                &member.angular_velocity_body,
                g.attitude,
                g.angular_rate,
                &vehicle.inertia,
            );
            let rotor_forces = self.allocations[i].pseudo_inverse_forces(&force, &torque, &member.world_from_body);
            command.rotor_forces.push(rotor_forces);
            command.desired_forces.push(force);
            command.desired_attitudes.push(desired_attitude);
        }
        command
    }
}

/// Each vehicle its own open-loop schedule (how the team's model is checked against others).
#[derive(Debug, Clone)]
pub struct TeamOpenLoop {
    /// One schedule per vehicle, in the team's order.
    pub schedules: Vec<OpenLoopController>,
}

impl TeamController for TeamOpenLoop {
    fn command(&mut self, t: f64, _: &TeamState, _: &ReferenceSample, _: &Vector2<f64>) -> TeamCommand {
        TeamCommand {
            rotor_forces: self.schedules.iter().map(|s| s.forces_at(t)).collect(),
            desired_forces: self.schedules.iter().map(|_| Vector3::zeros()).collect(),
            desired_attitudes: self.schedules.iter().map(|_| Vector3::zeros()).collect(),
        }
    }
}

/// One physics step of a team's run, as an observer sees it (the state at the step's start).
#[derive(Debug, Clone, Copy)]
pub struct TeamStepRecord<'a> {
    /// Physics step index.
    pub step: u64,
    /// Simulation time, s.
    pub time: f64,
    /// True state.
    pub state: &'a TeamState,
    /// The model's derivative now, with every cable's tension.
    pub derivative: &'a TeamDerivative,
    /// The load's reference now.
    pub reference: &'a ReferenceSample,
    /// Each vehicle's rotor forces applied (after the rotors' limit), N.
    pub applied: &'a [RotorForces],
    /// Whether any of a vehicle's rotors was clipped at its limit, per vehicle.
    pub saturated: &'a [bool],
    /// The avoidance field's push on the team at the last control tick, world, N.
    pub field_force: &'a Vector2<f64>,
}

/// Sees every physics step of a team's run; may stop it.
pub trait TeamObserver {
    /// Called once per physics step, before it is taken.
    fn observe(&mut self, record: &TeamStepRecord<'_>) -> ControlFlow<String>;
}

impl TeamObserver for () {
    fn observe(&mut self, _: &TeamStepRecord<'_>) -> ControlFlow<String> {
        ControlFlow::Continue(())
    }
}

impl<F: FnMut(&TeamStepRecord<'_>) -> ControlFlow<String>> TeamObserver for F {
    fn observe(&mut self, record: &TeamStepRecord<'_>) -> ControlFlow<String> {
        self(record)
    }
}

/// How a team's run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum TeamRunEnd {
    /// The full duration was simulated.
    Completed {
        /// Final state.
        state: TeamState,
    },
    /// The observer stopped the run.
    Stopped {
        /// Time of the stop, s.
        time: f64,
        /// The observer's reason.
        reason: String,
        /// State at the stop.
        state: TeamState,
    },
}

/// What steers a team around obstacles ([`TeamLoop::run`]): a repulsive field, a local planner
/// of the load's reference, both or neither (the default).
#[derive(Default)]
pub struct TeamAvoidance<'a> {
    /// The field whose strongest push on the load or a vehicle pushes the team.
    pub field: Option<&'a dyn ForceField>,
    /// The local planner that replaces the load's reference.
    pub guidance: Option<&'a mut dyn Guidance>,
}

/// A team's closed loop: its model, rotors, integrator and rates (module docs).
#[derive(Debug, Clone)]
pub struct TeamLoop {
    model: TeamModel,
    timing: Timing,
    integrator: Integrator,
    allocations: Vec<RotorAllocation>,
    onboard: Option<TeamOnboard>,
    wind: WindParams,
    wind_seed: u64,
}

/// Every vehicle's onboard attitude loop: one law, each vehicle's believed inertia.
#[derive(Debug, Clone)]
struct TeamOnboard {
    law: AttitudeLoop,
    every: u64,
    inertias: Vec<Matrix3<f64>>,
}

impl TeamLoop {
    /// The loop for `model` at `timing`'s rates, integrated with RK4. Fails on rates that do
    /// not divide each other or rotors that cannot be allocated.
    pub fn try_new(model: TeamModel, timing: Timing) -> Result<Self, ControlError> {
        timing.validate()?;
        let allocations =
            model.params().vehicles.iter().map(RotorAllocation::try_new).collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            model,
            timing,
            integrator: Integrator::Rk4,
            allocations,
            onboard: None,
            wind: WindParams::default(),
            wind_seed: 0,
        })
    }

    /// The same loop in `wind`, its gusts drawn from a stream seeded with `seed` (each run
    /// starts the stream over). It acts through the model's drag ([`TeamModel::with_drag`]).
    pub fn with_wind(mut self, wind: WindParams, seed: u64) -> Self {
        (self.wind, self.wind_seed) = (wind, seed);
        self
    }

    /// The same loop with every vehicle flown through `attitude_loop` at its own rate (the
    /// drone as flown: the team controller's force and attitude become each vehicle's thrust
    /// and attitude setpoints), each vehicle believed to have the inertia its model has.
    /// Fails as [`AttitudeLoop::steps_between_updates`] does.
    pub fn with_attitude_loop(mut self, attitude_loop: AttitudeLoop) -> Result<Self, ControlError> {
        let every = attitude_loop.steps_between_updates(self.timing.physics_dt, self.timing.control_period)?;
        let inertias = self.model.params().vehicles.iter().map(|v| v.inertia).collect();
        self.onboard = Some(TeamOnboard { law: attitude_loop, every, inertias });
        Ok(self)
    }

    /// The same loop with another integrator.
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// The team's model.
    pub fn model(&self) -> &TeamModel {
        &self.model
    }

    /// The loop's rates and duration.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// Flies `controller` tracking the load's `reference` from `initial` for the timing's
    /// duration, reporting every step to `observer`. With a `field`, the team is pushed at each
    /// control tick by the strongest push the load or a vehicle feels of it (at its position
    /// and velocity, facing the reference's heading): the formation goes around an obstacle
    /// as one. With `guidance`, a local planner replaces the load's reference at each control
    /// tick by one it plans from the load's position and velocity (its body the whole team:
    /// give the planner the formation's footprint).
    pub fn run(
        &self,
        initial: TeamState,
        controller: &mut dyn TeamController,
        reference: &dyn Reference,
        avoidance: TeamAvoidance<'_>,
        observer: &mut dyn TeamObserver,
    ) -> Result<TeamRunEnd, LoopError> {
        let TeamAvoidance { field, mut guidance } = avoidance;
        let params = self.model.params();
        let n = params.vehicles.len();
        let dt = self.timing.physics_dt;
        let mut state = initial.projected();
        let mut input = TeamInput::none(n);
        let mut wind = (!self.wind.is_calm()).then(|| Wind::new(self.wind, self.wind_seed));
        let mut applied = vec![RotorForces::default(); n];
        let mut saturated = vec![false; n];
        let mut reference_now = reference.sample(0.0);
        let mut field_force = Vector2::zeros();
        let mut setpoints = vec![AttitudeSetpoint { thrust: 0.0, attitude: Vector3::zeros(), yaw_rate: 0.0 }; n];
        let mut derivative = TeamDerivative::default();
        let mut ticks = 0;
        for step in 0..self.timing.steps() {
            let time = step as f64 * dt;
            if step == self.timing.control_step(ticks) {
                ticks += 1;
                reference_now = match guidance.as_deref_mut() {
                    Some(guidance) => {
                        let load = State {
                            position: state.load_position,
                            velocity: state.load_velocity,
                            ..State::hover(Vector3::zeros())
                        };
                        guidance.guide(time, reference, &load, &state.load_position)
                    }
                    None => reference.sample(time),
                };
                if let Some(field) = field {
                    let (s, c) = slung_math::sin_cos(reference_now.yaw);
                    let heading = Vector2::new(c, s);
                    // The strongest push any part of the team feels (load or vehicle): a sum
                    // would cancel for a formation symmetric about an obstacle, and the load
                    // alone would let the vehicles behind it turn back onto an obstacle it
                    // has passed.
                    let load = &state.load_position;
                    field_force = field.force(load, &state.load_velocity, &heading, load);
                    for i in 0..n {
                        let l = params.cable_lengths[i];
                        let (x, v) = (state.vehicle_position(i, l), state.vehicle_velocity(i, l));
                        let push = field.force(&x, &v, &heading, &x);
                        if push.norm_squared() > field_force.norm_squared() {
                            field_force = push;
                        }
                    }
                }
                let command = controller.command(time, &state, &reference_now, &field_force);
                if self.onboard.is_some() {
                    for (i, setpoint) in setpoints.iter_mut().enumerate() {
                        *setpoint = AttitudeSetpoint {
                            thrust: command.desired_forces[i].norm(),
                            attitude: command.desired_attitudes[i],
                            yaw_rate: reference_now.yaw_rate,
                        };
                    }
                } else {
                    for (i, forces) in command.rotor_forces.iter().enumerate() {
                        self.apply(i, forces, &mut applied, &mut saturated, &mut input);
                    }
                }
            }
            if let Some(onboard) = &self.onboard
                && step.is_multiple_of(onboard.every)
            {
                // At its own rate only: a new setpoint waits for the next update, as on board.
                for (i, member) in state.members.iter().enumerate() {
                    let attitude = State {
                        world_from_body: member.world_from_body,
                        angular_velocity_body: member.angular_velocity_body,
                        ..State::hover(Vector3::zeros())
                    };
                    let inertia = &onboard.inertias[i];
                    let torque = onboard.law.torque(&attitude, &setpoints[i], inertia);
                    let forces = self.allocations[i].forces_for(setpoints[i].thrust, &torque);
                    self.apply(i, &forces, &mut applied, &mut saturated, &mut input);
                }
            }
            if let Some(wind) = &wind {
                // The air at each body now, held over the step (as for one vehicle).
                for (i, air) in input.air_at_vehicles.iter_mut().enumerate() {
                    *air = wind.velocity_at(&state.vehicle_position(i, params.cable_lengths[i]));
                }
                input.air_at_load = wind.velocity_at(&state.load_position);
            }
            self.model.derivative_into(&state, &input, &mut derivative);
            check_team(&state, &derivative, time, step)?;
            let record = TeamStepRecord {
                step,
                time,
                state: &state,
                derivative: &derivative,
                reference: &reference_now,
                applied: &applied,
                saturated: &saturated,
                field_force: &field_force,
            };
            if let ControlFlow::Break(reason) = observer.observe(&record) {
                return Ok(TeamRunEnd::Stopped { time, reason, state });
            }
            if let Some(wind) = &mut wind {
                wind.advance(dt);
            }
            self.model.step_in_place(&self.integrator, &mut state, &input, &derivative, dt).map_err(|e| match e {
                slung_dynamics::DynamicsError::NonFinite { quantity, .. } => {
                    LoopError::Diverged(Divergence { quantity, value: f64::NAN, time: time + dt, step: step + 1 })
                }
                other => LoopError::Dynamics(other),
            })?;
        }
        Ok(TeamRunEnd::Completed { state })
    }
}

impl TeamLoop {
    /// Vehicle `i`'s rotors asked for `forces`: clipped at their limit, and what they then
    /// give (its thrust and torque) held in `input`.
    fn apply(
        &self,
        i: usize,
        forces: &RotorForces,
        applied: &mut [RotorForces],
        saturated: &mut [bool],
        input: &mut TeamInput,
    ) {
        let (forces, clipped) = forces.saturated(self.model.params().vehicles[i].rotor_force_max);
        let (thrust, torque) = self.allocations[i].wrench(&forces);
        (applied[i], saturated[i], input.thrusts[i], input.torques_body[i]) = (forces, clipped, thrust, torque);
    }
}

/// The bounds of the single vehicle's check, per member, and every cable pulling.
fn check_team(state: &TeamState, derivative: &TeamDerivative, time: f64, step: u64) -> Result<(), LoopError> {
    let fail = |quantity, value| Err(LoopError::Diverged(Divergence { quantity, value, time, step }));
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if !(finite(&state.load_position) && finite(&state.load_velocity)) {
        return fail("load state", f64::NAN);
    }
    if state.load_velocity.norm_squared() > 1e6 {
        return fail("load speed", state.load_velocity.norm());
    }
    for member in &state.members {
        if !finite(&member.angular_velocity_body) || !finite(&member.cable_direction_rate) {
            return fail("vehicle state", f64::NAN);
        }
        if member.angular_velocity_body.norm_squared() > 1e6 {
            return fail("angular speed", member.angular_velocity_body.norm());
        }
    }
    if let Some((cable, tension)) = derivative.slackest()
        && (tension < 0.0 || tension.is_nan())
    {
        return Err(LoopError::CableSlack { cable, tension, time, step });
    }
    Ok(())
}
