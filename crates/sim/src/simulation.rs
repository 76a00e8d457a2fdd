//! One run of a scenario: [`Simulation`] assembles the parts (plant, controller, reference,
//! field, sensors), hands them to the closed loop with the observers that make the summary
//! (mission metrics, cable events, contact stop), an optional MCAP recorder and any observers
//! of the caller, and builds the [`Summary`] from what they saw: for one vehicle and for a
//! team alike.
//!
//! ```
//! let scenario = slung_sim::Scenario::from_toml(
//!     "name = \"hover\"\nduration_s = 2.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n",
//! )
//! .unwrap();
//! let summary = scenario.simulation().seed(3).run().unwrap();
//! assert_eq!(summary.outcome, slung_sim::Outcome::Completed);
//! assert!(summary.motion.peak_tilt_deg < 0.1);
//! ```

use std::path::PathBuf;

use slung_control::Observer;

use crate::error::SimError;
use crate::log::live::{LiveSettings, Pacer};
use crate::log::recorder::McapRecorder;
use crate::run::flight::AnyRun;
use crate::run::summary::Summary;
use crate::scenario::Scenario;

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
    live: Option<LiveSettings>,
    observers: Vec<&'a mut dyn Observer>,
}

impl<'a> Simulation<'a> {
    /// A run of `scenario` with its own seed, no log and no extra observer.
    pub fn new(scenario: &'a Scenario) -> Self {
        Self { scenario, seed: scenario.seed, log: None, live: None, observers: Vec::new() }
    }

    /// Seeds every random stream of the run from `seed` (see [`crate::run::seeds`]).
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

    /// Serves a live view of the run on a Foxglove WebSocket server (the log's topics and
    /// schemas, [`crate::log::live`]), paced at `live.speed` × real time or as fast as it can.
    /// With [`Simulation::log`] the log is written too.
    pub fn live(mut self, live: LiveSettings) -> Self {
        self.live = Some(live);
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
        let Self { scenario, seed, log, live, observers } = self;
        let mut recorder = match (&log, &live) {
            (log, Some(live)) => Some(McapRecorder::with_live(log.as_deref(), scenario.recorder_setup(seed), live)?),
            (Some(path), None) => Some(McapRecorder::create(path, scenario.recorder_setup(seed))?),
            (None, None) => None,
        };
        // The pacer goes first, so that the recorder publishes each step on time.
        let mut pacer = live.and_then(|l| l.speed).map(Pacer::new);
        let mut observers: Vec<&mut dyn Observer> =
            pacer.iter_mut().map(|p| p as &mut dyn Observer).chain(observers).collect();
        let mut run = AnyRun::new(scenario, seed);
        run.fly_to_end(&mut recorder.as_mut(), &mut observers);
        finish(recorder, run.summary(scenario))
    }
}

/// The run's `summary`, once its log (if any) is complete: a write error that stopped the
/// run is the run's error, and the log is left nowhere.
fn finish(recorder: Option<McapRecorder>, summary: Summary) -> Result<Summary, SimError> {
    if let Some(mut recorder) = recorder {
        recorder.take_error()?;
        recorder.finish(&summary)?;
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use crate::run::outcome::Outcome;
    use crate::scenario::Scenario;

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
        assert!(
            (summary.motion.rotor_saturation_s - 0.5).abs() < 1.5e-3,
            "{} s saturated",
            summary.motion.rotor_saturation_s
        );
    }
}
