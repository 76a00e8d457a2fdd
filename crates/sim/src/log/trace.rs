//! The log kept in memory: the state samples and the events an MCAP log of the same run would
//! hold, for a caller that wants arrays rather than a file (the Python package's `run.state`);
//! a team's run as columns ([`TeamTrace`], the columns of its log's `/slung/team`).

use std::ops::ControlFlow;

use slung_control::{Observer, StepRecord, TeamObserver, TeamStepRecord};

use crate::log::state::{StateMessage, steps_between};
use crate::run::events::{EventDetector, EventMessage};
use crate::scenario::Scenario;

/// Records the state at the log rate and every cable and ground event.
#[derive(Debug, Clone)]
pub struct Trace {
    cable_length: f64,
    state_every: u64,
    events: Option<EventDetector>,
    /// The state samples, one per `log.rate_hz`, as logged.
    pub states: Vec<StateMessage>,
    /// The cable and ground events, in time order, as logged.
    pub event_log: Vec<EventMessage>,
}

impl Scenario {
    /// An empty trace of a run of this scenario (the same samples as its MCAP log).
    pub fn trace(&self) -> Trace {
        let state_every = steps_between(self.log.rate_hz, self.timing.physics_dt);
        let physics_dt = self.timing.physics_dt;
        Trace {
            cable_length: self.params.load.cable_length,
            state_every,
            events: self.has_cable_events().then(|| EventDetector::new(self.params.ground, physics_dt)),
            states: Vec::with_capacity((self.timing.steps() / state_every) as usize + 1),
            event_log: Vec::new(),
        }
    }
}

impl Observer for Trace {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        let load = r.state.load_position(self.cable_length);
        if let Some(detector) = &mut self.events {
            self.event_log.extend(detector.update(r, &load));
        }
        if r.step.is_multiple_of(self.state_every) {
            self.states.push(StateMessage::from_step(r, &load));
        }
        ControlFlow::Continue(())
    }
}

/// A team's run kept in memory at `log.rate_hz`: the load and every vehicle, one column each,
/// named `load_x`, … and, per vehicle, `NAME_x`, `NAME_y`, `NAME_z`, `NAME_roll`,
/// `NAME_pitch`, `NAME_yaw` (rad, Z-Y-X) and `NAME_tension` (N). Pass it to
/// [`Simulation::team_observer`](crate::Simulation::team_observer); [`Scenario::team_trace`]
/// makes an empty one.
#[derive(Debug, Clone)]
pub struct TeamTrace {
    cable_lengths: Vec<f64>,
    every: u64,
    /// The columns' names, `t` (s) first.
    pub columns: Vec<String>,
    /// One row per sample, in the columns' order.
    pub rows: Vec<Vec<f64>>,
}

impl Scenario {
    /// An empty trace of this scenario's team (`None` for a single vehicle: [`Scenario::trace`]).
    pub fn team_trace(&self) -> Option<TeamTrace> {
        let team = self.team()?;
        Some(TeamTrace {
            cable_lengths: team.params().cable_lengths.clone(),
            every: steps_between(self.log.rate_hz, self.timing.physics_dt),
            columns: team_columns(team.names()),
            rows: Vec::new(),
        })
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

/// One row of a team's columns at this step, the vehicles hanging on `cable_lengths` (m).
pub(crate) fn team_row(r: &TeamStepRecord<'_>, cable_lengths: &[f64]) -> Vec<f64> {
    let s = r.state;
    let mut row = Vec::with_capacity(7 + 7 * s.members.len());
    row.push(r.time);
    row.extend(s.load_position.iter().chain(s.load_velocity.iter()));
    for (i, m) in s.members.iter().enumerate() {
        row.extend(s.vehicle_position(i, cable_lengths[i]).iter());
        let (roll, pitch, yaw) = slung_math::rotation::euler_angles(&m.world_from_body);
        row.extend([roll, pitch, yaw, r.derivative.tensions[i]]);
    }
    row
}

impl TeamObserver for TeamTrace {
    fn observe(&mut self, r: &TeamStepRecord<'_>) -> ControlFlow<String> {
        if r.step.is_multiple_of(self.every) {
            self.rows.push(team_row(r, &self.cable_lengths));
        }
        ControlFlow::Continue(())
    }
}
