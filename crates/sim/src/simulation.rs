//! One run of a scenario: [`Simulation`] assembles the parts (plant, controller, reference,
//! field, sensor), hands them to the closed loop with the observers that make the summary
//! (mission metrics, cable events, contact stop), an optional MCAP recorder and any observers
//! of the caller, and builds the [`Summary`] from what they saw.
//!
//! ```
//! let scenario = slung_sim::Scenario::from_toml(
//!     "name = \"hover\"\nduration_s = 2.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n",
//! )
//! .unwrap();
//! let summary = scenario.simulation().seed(3).run().unwrap();
//! assert_eq!(summary.outcome, slung_sim::Outcome::Completed);
//! assert!(summary.peak_tilt_deg < 0.1);
//! ```

use std::path::PathBuf;

use slung_avoidance::{FieldKind, LatticePlanner, Lidar, RepulsiveField};
use slung_control::{Controller, Flight, LoopError, Observer, Reference, RunEnd, Sensor};

use crate::contact::ContactStop;
use crate::events::CableEvents;
use crate::field::{FieldAdapter, PlannerGuidance};
use crate::metrics::{Line, MissionMetrics};
use crate::outcome::{Delivery, LoopEnd, judge};
use crate::recorder::McapRecorder;
use crate::scenario::{ControllerSpec, ReferenceSpec};
use crate::seeds::{Stream, stream_seed};
use crate::summary::{Ending, Summary};
use crate::{Scenario, SimError};

impl Scenario {
    /// A run of this scenario, to configure and start with [`Simulation::run`].
    pub fn simulation(&self) -> Simulation<'_> {
        Simulation::new(self)
    }
}

/// A run of a scenario being set up: a seed, an optional log, observers. Start it with
/// [`Simulation::run`]; the scenario itself is not changed, so it can be run again.
pub struct Simulation<'a> {
    scenario: &'a Scenario,
    seed: u64,
    log: Option<PathBuf>,
    observers: Vec<&'a mut dyn Observer>,
}

impl<'a> Simulation<'a> {
    /// A run of `scenario` with its own seed, no log and no extra observer.
    pub fn new(scenario: &'a Scenario) -> Self {
        Self { scenario, seed: scenario.seed, log: None, observers: Vec::new() }
    }

    /// Seeds every random stream of the run from `seed` (see [`crate::seeds`]).
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Writes an MCAP log to `path` (through a temporary file, moved into place when the run
    /// is complete).
    pub fn log(mut self, path: impl Into<PathBuf>) -> Self {
        self.log = Some(path.into());
        self
    }

    /// Reports every physics step to `observer` too, after the contact check; it may stop
    /// the run (the outcome is then [`Outcome::Interrupted`](crate::Outcome::Interrupted)).
    pub fn observer(mut self, observer: &'a mut dyn Observer) -> Self {
        self.observers.push(observer);
        self
    }

    /// Flies the run and returns its summary. A run that collides, times out or diverges is
    /// not an error: its summary says so. The errors are a log that cannot be created or
    /// written.
    pub fn run(self) -> Result<Summary, SimError> {
        let Self { scenario, seed, log, mut observers } = self;
        let mut recorder = match &log {
            Some(path) => Some(McapRecorder::create(path, scenario.recorder_setup(seed))?),
            None => None,
        };
        let summary = fly(scenario, seed, recorder.as_mut(), &mut observers)?;
        if let Some(recorder) = recorder {
            recorder.finish(&summary)?;
        }
        Ok(summary)
    }
}

fn fly(
    scenario: &Scenario,
    seed: u64,
    recorder: Option<&mut McapRecorder>,
    observers: &mut Vec<&mut dyn Observer>,
) -> Result<Summary, SimError> {
    let mut controller: Box<dyn Controller> = match &scenario.controller {
        ControllerSpec::Pfl(c) => Box::new(c.clone()),
        ControllerSpec::Geometric(c) => Box::new(c.clone()),
        ControllerSpec::OpenLoop(c) => Box::new(c.clone()),
    };
    let reference: &dyn Reference = match &scenario.reference {
        ReferenceSpec::Mission(m) => m,
        ReferenceSpec::Hover(h) => h,
    };
    let lidar = scenario.lidar.map(|p| Lidar::new(p, stream_seed(seed, Stream::Lidar)));
    let planning = scenario.field.kind == FieldKind::LatticePlanner;
    let (field_lidar, planner_lidar) = if planning { (None, lidar) } else { (lidar, None) };
    let field = FieldAdapter::new(RepulsiveField::new(scenario.field), &scenario.forest, field_lidar);
    let mut planner = planning.then(|| {
        let planner =
            LatticePlanner::new(scenario.field.planner, scenario.bodies.vehicle_radius, scenario.field.sensing_range);
        PlannerGuidance::new(planner, &scenario.forest, planner_lidar, scenario.field.sensing_range)
    });
    let sim = scenario.closed_loop.clone().with_wind(scenario.wind, stream_seed(seed, Stream::Gusts));
    let params = &scenario.params;
    let cable_length = params.load.cable_length;
    let physics_dt = scenario.timing.physics_dt;
    let line = scenario.mission().map(Line::of);
    let mut metrics =
        MissionMetrics::new(line, scenario.success.arrival_tolerance, physics_dt, scenario.initial.position);
    let mut events = scenario.has_cable_events().then(|| CableEvents::new(cable_length, params.ground, physics_dt));
    let mut contact = ContactStop::new(&scenario.forest, scenario.bodies, params.ground, cable_length);
    let mut sensor = Sensor::new(scenario.sensor, stream_seed(seed, Stream::Sensor));
    // The order of the observers is the order of their work at each step: metrics and events
    // count the step, the log records it, then a contact may stop the run.
    let mut watch = ((&mut metrics, &mut events), (recorder, (&mut contact, observers)));
    let mut flight = Flight::new(controller.as_mut(), reference, scenario.initial).field(&field).sensor(&mut sensor);
    if let Some(planner) = planner.as_mut() {
        flight = flight.guidance(planner);
    }
    let result = sim.run(flight.observer(&mut watch));
    let ((_, _), (recorder, _)) = watch;
    if let Some(recorder) = recorder {
        recorder.take_error()?;
    }
    let (end, reason, final_position) = match result {
        Ok(RunEnd::Completed { state }) => {
            (LoopEnd::Completed { position: state.position, speed: state.velocity.norm() }, None, state.position)
        }
        Ok(RunEnd::Stopped { reason, state, .. }) => {
            (LoopEnd::Stopped { contact: contact.contact().is_some() }, Some(reason), state.position)
        }
        Err(LoopError::Diverged(d)) => (LoopEnd::Diverged, Some(d.to_string()), metrics.last_position()),
        Err(other) => (LoopEnd::Diverged, Some(other.to_string()), metrics.last_position()),
    };
    let line = metrics.line();
    let delivery = match (line, &events) {
        (Some(line), Some(events)) if params.ground.is_some() && scenario.lands() => Delivery::LoadSetDown {
            target: line.target.xy(),
            load_xy: events.load_xy(),
            load_on_ground: events.load_on_ground(),
        },
        (Some(line), _) => Delivery::Vehicle { end: line.end },
        (None, _) => Delivery::NoTarget,
    };
    let success = &scenario.success;
    let outcome = judge(end, delivery, success.arrival_tolerance, success.arrival_speed);
    let ending = Ending { outcome, reason, final_position };
    let mut summary = Summary::new(scenario, seed, ending, &metrics, events.as_ref(), &contact);
    summary.planner = planner.as_ref().map(PlannerGuidance::summary);
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use crate::{Outcome, Scenario};

    /// An open-loop schedule may ask for more than the rotors give: it runs, clipped, and the
    /// summary says for how long (issue #15). Here 0.5 s of a thrust beyond four rotors' limit.
    #[test]
    fn an_open_loop_schedule_beyond_the_rotors_reports_its_saturation_time() {
        let weight = 0.43 * 9.81;
        let text = format!(
            "name = \"open\"\nduration_s = 2.0\n[initial]\nposition = [0.0, 0.0, 1.5]\n\
             [controller]\nkind = \"open_loop\"\n\
             [[controller.schedule]]\nstart_s = 0.0\nthrust = {weight}\ntorque = [0.0, 0.0, 0.0]\n\
             [[controller.schedule]]\nstart_s = 1.0\nthrust = 100.0\ntorque = [0.0, 0.0, 0.0]\n\
             [[controller.schedule]]\nstart_s = 1.5\nthrust = {weight}\ntorque = [0.0, 0.0, 0.0]\n"
        );
        let summary = Scenario::from_toml(&text).unwrap().simulation().run().unwrap();
        assert_eq!(summary.outcome, Outcome::Completed, "{:?}", summary.reason);
        // Measured: exactly 0.5 s, 500 physics steps of 1 ms (the switches fall on controller
        // ticks); asserted to the step.
        assert!((summary.rotor_saturation_s - 0.5).abs() < 1.5e-3, "{} s saturated", summary.rotor_saturation_s);
    }
}
