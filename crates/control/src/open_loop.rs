//! An open-loop controller: a piecewise-constant schedule of commands, each holding from its
//! start time until the next. For checking the model against other simulators and for
//! replaying recorded commands.

use nalgebra::{Vector2, Vector3, Vector4};
use serde::{Deserialize, Serialize};
use slung_dynamics::{RotorAllocation, RotorForces, State, VehicleParams};

use crate::{ControlError, ControlOutput, Controller, ReferenceSample};

/// One command of a schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum OpenLoopCommand {
    /// Collective thrust (N) and body torques (N·m), mapped through the X-frame allocation.
    Wrench {
        /// Collective thrust, N.
        thrust: f64,
        /// Body torque (τ_x, τ_y, τ_z), N·m.
        torque: [f64; 3],
    },
    /// The four rotor forces f1..f4, N.
    RotorForces {
        /// Rotor forces, N.
        rotor_forces: [f64; 4],
    },
}

/// A schedule entry: `command` holds from `start_s` on. In a file: `start_s` with either
/// `thrust` and `torque`, or `rotor_forces`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawScheduleEntry")]
pub struct ScheduleEntry {
    /// Time from which the command holds, s.
    pub start_s: f64,
    /// What the rotors are asked for from `start_s` on: a wrench or four rotor forces.
    #[serde(flatten)]
    pub command: OpenLoopCommand,
}

/// A schedule entry as written, before its command is told apart.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScheduleEntry {
    start_s: f64,
    thrust: Option<f64>,
    torque: Option<[f64; 3]>,
    rotor_forces: Option<[f64; 4]>,
}

impl TryFrom<RawScheduleEntry> for ScheduleEntry {
    type Error = String;

    fn try_from(raw: RawScheduleEntry) -> Result<Self, String> {
        let command = match (raw.thrust, raw.torque, raw.rotor_forces) {
            (Some(thrust), Some(torque), None) => OpenLoopCommand::Wrench { thrust, torque },
            (None, None, Some(rotor_forces)) => OpenLoopCommand::RotorForces { rotor_forces },
            (Some(_), None, None) => return Err("`thrust` needs `torque` too ([τ_x, τ_y, τ_z], N·m)".into()),
            (None, Some(_), None) => return Err("`torque` needs `thrust` too (N)".into()),
            (None, None, None) => {
                return Err("a schedule entry needs `thrust` (N) and `torque` (N·m), or `rotor_forces` \
                            (four forces, N)"
                    .into());
            }
            _ => return Err("give either `thrust` and `torque`, or `rotor_forces`, not both".into()),
        };
        Ok(Self { start_s: raw.start_s, command })
    }
}

/// Replays a schedule; before the first entry it commands zero.
#[derive(Debug, Clone)]
pub struct OpenLoopController {
    entries: Vec<(f64, RotorForces)>,
    rotor_force_max: f64,
}

impl OpenLoopController {
    /// A controller for `vehicle` replaying `schedule`. Entries must have strictly increasing,
    /// finite, non-negative start times and finite values.
    pub fn try_new(vehicle: &VehicleParams, schedule: &[ScheduleEntry]) -> Result<Self, ControlError> {
        let allocation = RotorAllocation::try_new(vehicle)?;
        let mut entries = Vec::with_capacity(schedule.len());
        let mut previous = f64::NEG_INFINITY;
        for (index, entry) in schedule.iter().enumerate() {
            if !(entry.start_s.is_finite() && entry.start_s >= 0.0 && entry.start_s > previous) {
                return Err(ControlError::BadSchedule { index, reason: "start_s must be finite, >= 0 and increasing" });
            }
            previous = entry.start_s;
            let forces = match entry.command {
                OpenLoopCommand::Wrench { thrust, torque } => allocation.forces_for(thrust, &Vector3::from(torque)),
                OpenLoopCommand::RotorForces { rotor_forces } => RotorForces(Vector4::from(rotor_forces)),
            };
            if !forces.0.iter().all(|f| f.is_finite()) {
                return Err(ControlError::BadSchedule { index, reason: "values must be finite" });
            }
            entries.push((entry.start_s, forces));
        }
        Ok(Self { entries, rotor_force_max: vehicle.rotor_force_max })
    }

    /// The rotor forces the schedule asks for at time `t` (s), before the rotors' limit: zero
    /// before its first entry.
    pub fn forces_at(&self, t: f64) -> RotorForces {
        let index = self.entries.partition_point(|(start, _)| *start <= t);
        if index == 0 { RotorForces::default() } else { self.entries[index - 1].1 }
    }
}

impl Controller for OpenLoopController {
    fn command(&mut self, t: f64, _: &State, _: &ReferenceSample, _: &Vector2<f64>) -> ControlOutput {
        let unclipped_rotor_forces = self.forces_at(t);
        let (rotor_forces, saturated) = unclipped_rotor_forces.saturated(self.rotor_force_max);
        ControlOutput { rotor_forces, saturated, unclipped_rotor_forces, ..ControlOutput::default() }
    }
}
