//! The action interface: what the policy's action is, and the controller it sets before
//! each control period (a [`Controller`] of the run).
//!
//! **Action**, numbers in [−1, 1] held for one controller period (`control_rate_hz`, the
//! scenario's `controller.rate_hz`: 30 Hz as the AR.Drone's link), by the `action` setting
//! ([`ActionInterface`]; what a full action commands: [`ActionScales`]). Each hovers, near
//! enough, on the zero action:
//! - `acceleration` (3): the vehicle's commanded acceleration in the world frame (z up), as a
//!   fraction of `max_horizontal_acceleration` (x, y) and `max_vertical_acceleration` (z, on
//!   top of hovering), realised by slung's PFL controller: thrust and attitude follow from the
//!   acceleration, the load's pull is cancelled (so the vehicle accelerates as commanded
//!   whatever the load does), the yaw is held along the line, the tilt is limited to 25°.
//!   Damping the swing is the policy's job; `swing_damping = 1` (the scenario's
//!   `controller.pfl.swing_feedback`) adds the controller's own swing feedback to the command
//!   instead (an easier task).
//! - `attitude` (4): the drone as flown. Collective thrust, hovering thrust (m + m_c) g times
//!   1 + `thrust_range` · a₀; roll and pitch, `max_tilt_deg` · a₁ and a₂; yaw, the line's plus
//!   π a₃. The onboard attitude loop (`[controller.attitude_loop]`, 200 Hz, which this
//!   interface adds to the task's scenario) turns them into rotor forces, as on the AR.Drone.
//! - `rotor_forces` (4): each rotor's force, a quarter of the hovering thrust times
//!   1 + `thrust_range` · aᵢ, within the rotor's limits. Nothing between the policy and the
//!   rotors.
//! - `scenario` (0): the action is ignored and the scenario's own controller flies the mission
//!   (a baseline, and the proof that an episode is a `slung run`); with `avoidance =
//!   "anticipating"` it flies the forest with a field and delivers.

use nalgebra::{Vector2, Vector3, Vector4};
use slung_control::{ControlOutput, Controller, PflController, ReferenceSample, wrap_angle};
use slung_dynamics::{RotorForces, State};

use crate::env::error::{EnvError, setting};
use crate::scenario::{ControllerSpec, Scenario};

/// What the policy's action is ([module doc](self): each number's meaning and range). Every interface
/// hovers, near enough, on the zero action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActionInterface {
    /// The commanded acceleration, realised by the PFL controller (3 numbers).
    #[default]
    Acceleration,
    /// Thrust and attitude setpoints into the onboard attitude loop: the drone as flown
    /// (4 numbers).
    Attitude,
    /// The four rotor forces (4 numbers).
    RotorForces,
    /// None: the scenario's own controller flies (the action is ignored).
    Scenario,
}

impl ActionInterface {
    /// Every interface, by its setting's name.
    pub const NAMES: [(&'static str, Self); 4] = [
        ("acceleration", Self::Acceleration),
        ("attitude", Self::Attitude),
        ("rotor_forces", Self::RotorForces),
        ("scenario", Self::Scenario),
    ];

    /// The interface by its name (`acceleration`, `attitude`, `rotor_forces`, `scenario`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, a)| *a)
    }

    /// The interface's name.
    pub fn name(self) -> &'static str {
        Self::NAMES.iter().find(|(_, a)| *a == self).map_or("acceleration", |(n, _)| n)
    }

    /// Numbers in one action.
    pub fn size(self) -> usize {
        match self {
            Self::Acceleration => 3,
            Self::Attitude | Self::RotorForces => 4,
            Self::Scenario => 0,
        }
    }

    /// What the interface needs of the task's scenario, as overrides: the attitude interface
    /// flies through the onboard attitude loop (`[controller.attitude_loop]`, its defaults).
    pub fn scenario_overrides(self) -> Vec<(&'static str, toml::Value)> {
        match self {
            Self::Attitude => vec![("controller.attitude_loop", toml::Value::Table(toml::Table::new()))],
            _ => Vec::new(),
        }
    }
}

/// What a full action (±1) commands. SI units but for the angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionScales {
    /// Acceleration interface: acceleration of a full horizontal action, m/s².
    pub max_horizontal_acceleration: f64,
    /// Acceleration interface: acceleration of a full vertical action, m/s².
    pub max_vertical_acceleration: f64,
    /// Attitude and rotor-force interfaces: a full thrust action is hovering thrust times
    /// 1 ± this.
    pub thrust_range: f64,
    /// Attitude interface: roll or pitch of a full action, degrees.
    pub max_tilt_deg: f64,
}

impl Default for ActionScales {
    fn default() -> Self {
        Self { max_horizontal_acceleration: 3.0, max_vertical_acceleration: 3.0, thrust_range: 0.5, max_tilt_deg: 25.0 }
    }
}

impl ActionScales {
    /// Checks the ranges; an error names the keyword (the field's name).
    pub fn validate(&self) -> Result<(), EnvError> {
        for (key, value) in [
            ("max_horizontal_acceleration", self.max_horizontal_acceleration),
            ("max_vertical_acceleration", self.max_vertical_acceleration),
            ("thrust_range", self.thrust_range),
            ("max_tilt_deg", self.max_tilt_deg),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(setting(key, format!("= {value}: must be finite and > 0")));
            }
        }
        if self.thrust_range > 1.0 {
            return Err(setting("thrust_range", format!("= {}: at most 1 (no negative thrust)", self.thrust_range)));
        }
        if self.max_tilt_deg >= 90.0 {
            return Err(setting("max_tilt_deg", format!("= {}: must be below 90", self.max_tilt_deg)));
        }
        Ok(())
    }
}

/// The controller an episode is flown by: the policy's action interface, or the scenario's own.
#[expect(clippy::large_enum_variant, reason = "one per environment, stepped at every tick: boxing would buy nothing")]
pub(crate) enum EnvController {
    /// The commanded acceleration, realised by the PFL controller.
    Acceleration {
        /// The scenario's PFL controller.
        pfl: PflController,
        /// The policy's acceleration, world frame, m/s².
        commanded: Vector3<f64>,
        /// The yaw held (along the line), rad.
        yaw: f64,
    },
    /// Thrust and attitude setpoints, turned into rotor forces by the scenario's onboard
    /// attitude loop (which replaces the rotor forces of this output).
    Attitude {
        /// Collective thrust, N.
        thrust: f64,
        /// Roll, pitch, yaw setpoint, rad.
        attitude: Vector3<f64>,
    },
    /// Rotor forces, N, as commanded.
    RotorForces(RotorForces),
    /// The scenario's controller.
    Scenario(Box<dyn Controller + Send + Sync>),
}

impl EnvController {
    /// The controller of `interface` for a run of `scenario`, at the zero action. The
    /// acceleration interface is realised by the scenario's PFL controller: another
    /// controller is an error at `action`.
    pub(crate) fn new(interface: ActionInterface, scenario: &Scenario) -> Result<Self, EnvError> {
        let hover_thrust = scenario.params().total_mass() * scenario.params().gravity;
        Ok(match (interface, scenario.controller()) {
            (ActionInterface::Acceleration, ControllerSpec::Pfl(pfl)) => {
                Self::Acceleration { pfl: pfl.clone(), commanded: Vector3::zeros(), yaw: 0.0 }
            }
            (ActionInterface::Acceleration, _) => {
                return Err(setting(
                    "action",
                    "the acceleration interface is realised by the PFL controller: the task's scenario flies \
                     another (controller.kind)",
                ));
            }
            (ActionInterface::Attitude, _) => Self::Attitude { thrust: hover_thrust, attitude: Vector3::zeros() },
            (ActionInterface::RotorForces, _) => Self::RotorForces(RotorForces(Vector4::repeat(0.25 * hover_thrust))),
            (ActionInterface::Scenario, spec) => Self::Scenario(spec.boxed()),
        })
    }

    /// Sets the command of the next control period from `action` (components clipped to
    /// [−1, 1], missing ones 0), with the scales, for a run of `scenario` whose line has the
    /// yaw `line_yaw` (rad). The scenario interface ignores the action.
    pub(crate) fn set_action(&mut self, action: &[f64], scales: &ActionScales, scenario: &Scenario, line_yaw: f64) {
        let a = |i: usize| action.get(i).map_or(0.0, |a| a.clamp(-1.0, 1.0));
        let params = scenario.params();
        let hover_thrust = params.total_mass() * params.gravity;
        match self {
            Self::Acceleration { commanded, yaw, .. } => {
                *commanded = Vector3::new(
                    a(0) * scales.max_horizontal_acceleration,
                    a(1) * scales.max_horizontal_acceleration,
                    a(2) * scales.max_vertical_acceleration,
                );
                *yaw = line_yaw;
            }
            Self::Attitude { thrust, attitude } => {
                *thrust = hover_thrust * (1.0 + scales.thrust_range * a(0));
                let tilt = scales.max_tilt_deg.to_radians();
                *attitude = Vector3::new(a(1) * tilt, a(2) * tilt, wrap_angle(line_yaw + a(3) * std::f64::consts::PI));
            }
            Self::RotorForces(forces) => {
                let each = 0.25 * hover_thrust;
                let max = params.vehicle.rotor_force_max;
                let force = |i: usize| (each * (1.0 + scales.thrust_range * a(i))).clamp(0.0, max);
                *forces = RotorForces(Vector4::new(force(0), force(1), force(2), force(3)));
            }
            Self::Scenario(_) => {}
        }
    }
}

impl Controller for EnvController {
    fn command(
        &mut self,
        t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput {
        match self {
            Self::Acceleration { pfl, commanded, yaw } => {
                // The reference is where the vehicle is: the tracking terms vanish and the
                // controller realises the commanded acceleration (with its load compensation
                // and tilt limit).
                let here = ReferenceSample {
                    position: measured.position,
                    velocity: measured.velocity,
                    acceleration: *commanded,
                    yaw: *yaw,
                    ..ReferenceSample::default()
                };
                pfl.command(t, measured, &here, &Vector2::zeros())
            }
            // The onboard loop reads the setpoint from the wanted force's magnitude and the
            // desired attitude.
            Self::Attitude { thrust, attitude } => ControlOutput {
                desired_force_world: Vector3::new(0.0, 0.0, *thrust),
                desired_attitude: *attitude,
                ..ControlOutput::default()
            },
            Self::RotorForces(forces) => {
                ControlOutput { rotor_forces: *forces, unclipped_rotor_forces: *forces, ..ControlOutput::default() }
            }
            Self::Scenario(controller) => controller.command(t, measured, reference, external_force_xy),
        }
    }
}
