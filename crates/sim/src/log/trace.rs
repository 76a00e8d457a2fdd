//! The log kept in memory: the state samples and the events an MCAP log of the same run would
//! hold, for a caller that wants arrays rather than a file (the Python package's `run.state`).

use std::ops::ControlFlow;

use slung_control::{Observer, StepRecord};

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
