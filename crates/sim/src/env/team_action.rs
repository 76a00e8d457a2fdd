//! A team's action interface: each agent's action, through the interface one vehicle's has
//! ([`ActionInterface`], [`crate::env::action`]), set before each control period, and the team
//! controller of the run that realises them (a [`TeamController`]).
//!
//! Agent i's action, numbers in [−1, 1], is the single vehicle's with vehicle i's share of the
//! load, m_L/N:
//! - `acceleration` (3): vehicle i's commanded acceleration, world frame, realised by slung's
//!   PFL controller of one vehicle ([`PflController`], its swing feedback off), flown on
//!   vehicle i's state and cable. Its model of the cable's pull is one vehicle's, T = m
//!   (l |q̇|² − q·(a + g e₃)), with the mass m = m_L / (N cos² θ) for a cone of spread θ: the
//!   tension m_L g / (N cos θ) of the formation's hover, so that the team hovers in its cone on
//!   the zero action. The yaw is held at 0 (along +x, the transport task's line).
//! - `attitude` (4): collective thrust f_i (1 + `thrust_range` a₀), roll and pitch its hover's
//!   plus `max_tilt_deg` a₁, a₂, yaw its hover's plus π a₃, into vehicle i's onboard attitude
//!   loop. Its hover is the cone's at the episode's start: f_i = |m_i g e₃ − T q_i| holds its
//!   weight and its cable's pull, T = m_L g / (N cos θ), and its attitude is the start's, tilted
//!   along that thrust.
//! - `rotor_forces` (4): each rotor a quarter of f_i times 1 + `thrust_range` aᵢ, within its
//!   limits.
//! - `scenario` (0): the scenario's own team law flies (the load-geometric team: a baseline).

use nalgebra::{Vector2, Vector3, Vector4};
use slung_control::{
    ControlOutput, Controller, PflController, PflGains, ReferenceSample, TeamCommand, TeamController, wrap_angle,
};
use slung_dynamics::{PerVehicle, RotorForces, SystemParams, TeamParams, TeamState};

use crate::env::action::{ActionInterface, ActionScales};
use crate::env::error::{EnvError, setting};
use crate::scenario::Scenario;
use crate::scenario::team::TeamSpec;

/// The controller a team episode is flown by: every agent's action through its interface, or
/// the scenario's team law.
pub(crate) enum TeamEnvController {
    /// Each vehicle's commanded acceleration, realised by its PFL controller.
    Acceleration {
        /// One per vehicle, each with its share of the load.
        pfl: Vec<PflController>,
        /// Each vehicle's commanded acceleration, world frame, m/s².
        commanded: PerVehicle<Vector3<f64>>,
        /// Each vehicle's cable length, m.
        lengths: Vec<f64>,
    },
    /// Each vehicle's thrust (N) and attitude setpoint (rad), into its onboard loop.
    Attitude {
        /// Each vehicle's hover at the start: thrust, N; attitude, rad.
        hovers: Vec<(f64, Vector3<f64>)>,
        /// The setpoints.
        setpoints: PerVehicle<(f64, Vector3<f64>)>,
    },
    /// Each vehicle's rotor forces, N.
    RotorForces {
        /// Each vehicle's hover at the start: thrust, N; attitude, rad.
        hovers: Vec<(f64, Vector3<f64>)>,
        /// The forces.
        forces: PerVehicle<RotorForces>,
    },
    /// The scenario's team law.
    Scenario(Box<dyn TeamController + Send + Sync>),
}

/// Each vehicle's hover in its cone at the episode's start: the thrust (N) that holds its own
/// weight and its cable's pull T q_i, T = m_L g / (N cos θ) the cone's tension (q_i its cable's
/// direction at the start), and its attitude at the start (roll, pitch, yaw; rad), which the
/// task tilts along that thrust.
fn hovers(team: &TeamSpec, spread: f64) -> Vec<(f64, Vector3<f64>)> {
    let (params, start) = (team.params(), team.initial());
    let tension = params.load_mass * params.gravity / (params.vehicles.len().max(1) as f64 * slung_math::cos(spread));
    params
        .vehicles
        .iter()
        .zip(&start.members)
        .map(|(v, m)| {
            let thrust = Vector3::new(0.0, 0.0, v.mass * params.gravity) - tension * m.cable_direction;
            let (roll, pitch, yaw) = slung_math::rotation::euler_angles(&m.world_from_body);
            (thrust.norm(), Vector3::new(roll, pitch, yaw))
        })
        .collect()
}

impl TeamEnvController {
    /// The controller of `interface` for a team run of `scenario` holding a cone of `spread`
    /// (rad), at the zero action.
    pub(crate) fn new(interface: ActionInterface, scenario: &Scenario, spread: f64) -> Result<Self, EnvError> {
        let team = scenario.team().ok_or_else(|| setting("vehicles", "the task's scenario flies no team"))?;
        let params = team.params();
        let n = params.vehicles.len();
        Ok(match interface {
            ActionInterface::Acceleration => {
                let cos = slung_math::cos(spread);
                let gains = PflGains { swing_feedback: false, ..PflGains::default() };
                let pfl = params
                    .vehicles
                    .iter()
                    .zip(&params.cable_lengths)
                    .map(|(vehicle, &l)| {
                        let mut own = SystemParams::ardrone_paper(l);
                        own.vehicle = vehicle.clone();
                        own.gravity = params.gravity;
                        own.load.mass = params.load_mass / (n as f64 * cos * cos);
                        PflController::try_new(own, gains.clone())
                    })
                    .collect::<Result<_, _>>()
                    .map_err(|e| setting("action", format!("the acceleration interface's controller: {e}")))?;
                Self::Acceleration {
                    pfl,
                    commanded: (0..n).map(|_| Vector3::zeros()).collect(),
                    lengths: params.cable_lengths.clone(),
                }
            }
            ActionInterface::Attitude => {
                Self::Attitude { hovers: hovers(team, spread), setpoints: hovers(team, spread).into_iter().collect() }
            }
            ActionInterface::RotorForces => {
                let hovers = hovers(team, spread);
                let forces = hovers.iter().map(|(f, _)| RotorForces(Vector4::repeat(0.25 * f))).collect();
                Self::RotorForces { hovers, forces }
            }
            ActionInterface::Scenario => Self::Scenario(team.controller().boxed()),
        })
    }

    /// Sets the commands of the next control period from `actions`, every agent's in the
    /// team's order, `size` numbers each (components clipped to [−1, 1]), with the scales.
    pub(crate) fn set_actions(&mut self, actions: &[f64], size: usize, scales: &ActionScales, params: &TeamParams) {
        let a = |i: usize, k: usize| actions.get(i * size + k).map_or(0.0, |a| a.clamp(-1.0, 1.0));
        match self {
            Self::Acceleration { commanded, .. } => {
                for (i, c) in commanded.iter_mut().enumerate() {
                    *c = Vector3::new(
                        a(i, 0) * scales.max_horizontal_acceleration,
                        a(i, 1) * scales.max_horizontal_acceleration,
                        a(i, 2) * scales.max_vertical_acceleration,
                    );
                }
            }
            Self::Attitude { hovers, setpoints } => {
                let tilt = scales.max_tilt_deg.to_radians();
                for (i, (setpoint, (thrust, attitude))) in setpoints.iter_mut().zip(hovers.iter()).enumerate() {
                    let offset = Vector3::new(a(i, 1) * tilt, a(i, 2) * tilt, a(i, 3) * std::f64::consts::PI);
                    let mut attitude = attitude + offset;
                    attitude.z = wrap_angle(attitude.z);
                    *setpoint = (thrust * (1.0 + scales.thrust_range * a(i, 0)), attitude);
                }
            }
            Self::RotorForces { hovers, forces } => {
                for (i, (f, (hover, _))) in forces.iter_mut().zip(hovers.iter()).enumerate() {
                    let max = params.vehicles[i].rotor_force_max;
                    let force = |k: usize| (0.25 * hover * (1.0 + scales.thrust_range * a(i, k))).clamp(0.0, max);
                    *f = RotorForces(Vector4::new(force(0), force(1), force(2), force(3)));
                }
            }
            Self::Scenario(_) => {}
        }
    }
}

impl TeamController for TeamEnvController {
    fn command(
        &mut self,
        t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        match self {
            Self::Acceleration { pfl, commanded, lengths } => pfl
                .iter_mut()
                .zip(commanded.iter())
                .zip(lengths.iter())
                .enumerate()
                .map(|(i, ((pfl, a), &l))| {
                    let own = measured.vehicle_state(i, l);
                    // The reference is where the vehicle is, as for one vehicle: the tracking
                    // terms vanish and the controller realises the commanded acceleration.
                    let here = ReferenceSample {
                        position: own.position,
                        velocity: own.velocity,
                        acceleration: *a,
                        ..ReferenceSample::default()
                    };
                    pfl.command(t, &own, &here, &Vector2::zeros())
                })
                .collect(),
            Self::Attitude { setpoints, .. } => setpoints
                .iter()
                .map(|(thrust, attitude)| ControlOutput {
                    desired_force_world: Vector3::new(0.0, 0.0, *thrust),
                    desired_attitude: *attitude,
                    ..ControlOutput::default()
                })
                .collect(),
            Self::RotorForces { forces, .. } => {
                let command = |f: &RotorForces| ControlOutput {
                    rotor_forces: *f,
                    unclipped_rotor_forces: *f,
                    ..ControlOutput::default()
                };
                forces.iter().map(command).collect()
            }
            Self::Scenario(law) => law.command(t, measured, reference, external_force_xy),
        }
    }

    fn release_load(&mut self) {
        if let Self::Scenario(law) = self {
            law.release_load();
        }
    }

    fn fault(&mut self, fault: &slung_control::FaultKind) -> slung_control::FaultResponse {
        match self {
            Self::Scenario(law) => law.fault(fault),
            _ => slung_control::FaultResponse::Fly,
        }
    }
}
