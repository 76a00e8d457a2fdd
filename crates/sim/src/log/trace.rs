//! The log kept in memory: the state samples and the events an MCAP log of the same run would
//! hold, for a caller that wants arrays rather than a file (the Python package's `run.state`):
//! one vehicle's as [`StateMessage`]s, a team's as the columns of its log's `/slung/team`
//! ([`TeamTrace`]).

use std::ops::ControlFlow;

use slung_control::{Observer, StepRecord};

use crate::log::state::{StateMessage, steps_between};
use crate::run::events::{EventDetector, EventMessage};
use crate::scenario::Scenario;

/// Records the state at the log rate and every cable and ground event.
#[derive(Debug, Clone)]
pub struct Trace {
    state_every: u64,
    events: Option<EventDetector>,
    /// One vehicle's state samples, one per `log.rate_hz`, as logged (none for a team).
    pub states: Vec<StateMessage>,
    /// A team's state samples, as logged (none for one vehicle).
    pub team: Option<TeamTrace>,
    /// The cable and ground events, in time order, as logged.
    pub event_log: Vec<EventMessage>,
}

/// A team's run at `log.rate_hz`: the load and every vehicle, one column each, named `load_x`,
/// … and, per vehicle, `NAME_x`, `NAME_y`, `NAME_z`, `NAME_roll`, `NAME_pitch`, `NAME_yaw`
/// (rad, Z-Y-X) and `NAME_tension` (N).
#[derive(Debug, Clone, PartialEq)]
pub struct TeamTrace {
    /// The columns' names, `t` (s) first.
    pub columns: Vec<String>,
    /// One row per sample, in the columns' order.
    pub rows: Vec<Vec<f64>>,
}

impl TeamTrace {
    /// The vehicles' names, in the team's order (from their `NAME_x` columns).
    pub fn names(&self) -> Vec<String> {
        self.columns.iter().skip(7).step_by(7).filter_map(|c| c.strip_suffix("_x")).map(String::from).collect()
    }

    /// The values of column `name`, one per row, if there is such a column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let index = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|row| row[index]).collect())
    }
}

impl Scenario {
    /// An empty trace of a run of this scenario (the same samples as its MCAP log).
    pub fn trace(&self) -> Trace {
        let state_every = steps_between(self.log.rate_hz, self.timing.physics_dt);
        let physics_dt = self.timing.physics_dt;
        let samples = (self.timing.steps() / state_every) as usize + 1;
        let team =
            self.team().map(|t| TeamTrace { columns: team_columns(t.names()), rows: Vec::with_capacity(samples) });
        Trace {
            state_every,
            events: self.has_cable_events().then(|| EventDetector::new(self.ground(), physics_dt)),
            states: if team.is_some() { Vec::new() } else { Vec::with_capacity(samples) },
            team,
            event_log: Vec::new(),
        }
    }
}

/// A team's columns (the trace's, the log's and the CSV's), for vehicles `names`.
pub fn team_columns(names: &[String]) -> Vec<String> {
    let mut columns: Vec<String> =
        ["t", "load_x", "load_y", "load_z", "load_vx", "load_vy", "load_vz"].map(String::from).to_vec();
    for name in names {
        for what in ["x", "y", "z", "roll", "pitch", "yaw", "tension"] {
            columns.push(format!("{name}_{what}"));
        }
    }
    columns
}

/// One row of a team's columns at this step.
pub(crate) fn team_row(r: &StepRecord<'_>) -> Vec<f64> {
    let mut row = Vec::with_capacity(7 + 7 * r.vehicles.len());
    row.push(r.time);
    row.extend(r.load_position.iter().chain(r.load_velocity.iter()));
    for (vehicle, tension) in r.vehicles.iter().zip(r.tensions) {
        row.extend(vehicle.position.iter());
        let (roll, pitch, yaw) = slung_math::rotation::euler_angles(&vehicle.world_from_body);
        row.extend([roll, pitch, yaw, *tension]);
    }
    row
}

impl Observer for Trace {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        if let Some(detector) = &mut self.events {
            self.event_log.extend(detector.update(r));
        }
        if r.step.is_multiple_of(self.state_every) {
            match &mut self.team {
                Some(team) => team.rows.push(team_row(r)),
                None => self.states.push(StateMessage::from_step(r)),
            }
        }
        ControlFlow::Continue(())
    }
}
