//! One environment ([`EnvCore`]): the task's scenario, the episode's run of it, one step at a
//! time.
//!
//! An episode ends as its run does, by the run's rules: on delivery (the forest task: within
//! `arrival_tolerance` of the target, slower than `arrival_speed`, the delivery rule of
//! [`judge`](crate::run::outcome::judge) applied after every control period, as if the run
//! ended there: [`Run::end_if_delivered`]), on contact (vehicle, load or cable with a trunk, or
//! with the ground at z = 0: the run's contact stop) and on numerical divergence (the run's
//! checks), each `terminated`; and at the run's duration (`time_limit_s`), `truncated` unless
//! the run delivered then. Its summary is the run's ([`EnvCore::summary`]). The task adds one
//! bound of its own, which ends the episode (`terminated`) but not the run: leaving the area,
//! more than 3 m beyond the forest's sides, 5 m above the cruise height or beyond the line's
//! ends; 10 m from the hover point.

use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slung_avoidance::Forest;
use slung_dynamics::State;

use crate::env::action::EnvController;
use crate::env::error::EnvError;
use crate::env::observation::Observer;
use crate::env::reward::{Clearance, StepEnd, TaskTerm};
use crate::env::task::{EnvConfig, Goal};
use crate::run::flight::Run;
use crate::run::outcome::Outcome;
use crate::run::summary::Summary;
use crate::scenario::Scenario;

/// What a step did, and how it ended the episode, for the step's `info`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Simulation time, s.
    pub time: f64,
    /// The run delivered (its outcome: at the target, slower than the arrival speed).
    pub delivered: bool,
    /// Vehicle, load or cable touched a trunk or the ground (the run's outcome: collided).
    pub collided: bool,
    /// Left the area around the line, or climbed out of it (the task's own bound).
    pub out_of_bounds: bool,
    /// The state blew up (the run's outcome: diverged).
    pub diverged: bool,
    /// Swing of the cable from the vertical, degrees.
    pub swing_deg: f64,
    /// Tilt of the vehicle, degrees.
    pub tilt_deg: f64,
    /// Smallest clearance of vehicle, load and cable to a trunk, m (∞ when no trunk came
    /// within the clearance margin).
    pub clearance: f64,
    /// Distance travelled along the line, m.
    pub progress: f64,
}

/// The result of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    /// The observation after the step.
    pub observation: Vec<f32>,
    /// The step's reward.
    pub reward: f64,
    /// The episode ended by the task's rules.
    pub terminated: bool,
    /// The episode ended at the time limit.
    pub truncated: bool,
    /// What happened.
    pub info: StepInfo,
}

/// One environment: the task's scenario, the episode's run of it, and the clearance
/// measurement of the reward.
pub struct EnvCore {
    config: EnvConfig,
    /// The task's scenario with the settings, the forest seed and initial swing of the file.
    base: Scenario,
    /// This episode's scenario.
    scenario: Scenario,
    run: Run<slung_dynamics::SlungLoadModel, EnvController>,
    rng: ChaCha8Rng,
    goal: Goal,
    /// Measures the clearances the reward needs (the run's contact stop makes the rules).
    clearance: Clearance,
    observer: Observer,
    /// The yaw of the line, rad (held by the acceleration interface).
    line_yaw: f64,
    /// Distance flown along the line, m.
    along: f64,
    finished: bool,
}

impl EnvCore {
    /// An environment with `config`, reset with seed 0 (call [`EnvCore::reset`] to choose).
    /// Fails on a setting out of range, or a task scenario that does not validate with the
    /// settings (the error at the keyword that set the key).
    pub fn new(config: EnvConfig) -> Result<Self, EnvError> {
        config.settings.validate()?;
        let base = config.scenario()?;
        let goal = Goal::of(&base)?;
        let run = Run::flown_by(&base, 0, EnvController::new(config.settings.action, &base)?)
            .map_err(|e| crate::env::error::setting("task", e.to_string()))?;
        let mut env = Self {
            clearance: Clearance::new(
                *base.bodies(),
                base.params().load.cable_length,
                config.settings.weights.clearance_margin,
            ),
            observer: Observer::new(config.settings.nearest_trunks, base.field().sensing_range),
            scenario: base.clone(),
            base,
            run,
            rng: ChaCha8Rng::seed_from_u64(0),
            goal,
            line_yaw: 0.0,
            along: 0.0,
            finished: true,
            config,
        };
        env.reset(Some(0))?;
        Ok(env)
    }

    /// The settings.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// This episode's scenario: `slung run` of it with [`EnvCore::seed`] flies the same run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The seed of this episode's random streams (the scenario's own).
    pub fn seed(&self) -> u64 {
        self.scenario.seed()
    }

    /// The trunks of this episode.
    pub fn forest(&self) -> &Forest {
        self.scenario.forest()
    }

    /// The true state now.
    pub fn state(&self) -> &State {
        self.run.stepper().physics().state()
    }

    /// The run's summary of the episode, judged by the run's rules: an episode that ended
    /// delivered, collided or diverged says so; one in flight, or ended by leaving the area
    /// (the task's bound, no rule of a run), says interrupted ("still in flight").
    pub fn summary(&self) -> Summary {
        self.run.summary(&self.scenario)
    }

    /// Where the line starts (x, y) and the target (m); the hover task's point is both.
    pub fn line(&self) -> (Vector2<f64>, Vector3<f64>) {
        match self.goal {
            Goal::Line { start, target, .. } => (start, target),
            Goal::Point { position, .. } => (Vector2::zeros(), position),
        }
    }

    /// Whether the episode has ended (a step now is an error until the next reset).
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Starts a new episode. With a seed, the environment's random stream restarts from it;
    /// without, it goes on (so a sequence of resets after one seeded reset is reproducible).
    /// Returns the first observation; fails if the episode's forest cannot be grown.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f32>, EnvError> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let (episode_seed, drawn) = self.config.draw(&mut self.rng);
        let scenario =
            self.base.with_overrides(drawn).map_err(|e| self.config.at_the_settings(e))?.with_seed(episode_seed);
        let controller = EnvController::new(self.config.settings.action, &scenario)?;
        let run = Run::flown_by(&scenario, scenario.seed(), controller)
            .map_err(|e| crate::env::error::setting("task", e.to_string()))?;
        self.scenario = scenario;
        self.run = run;
        self.along = 0.0;
        self.finished = false;
        Ok(self.observation())
    }

    /// Flies `action` for one controller period. Fails on a finished episode (reset first) or
    /// a non-finite action; components beyond [−1, 1] are clipped. The scenario interface
    /// takes any action and ignores it.
    pub fn step(&mut self, action: &[f64]) -> Result<StepResult, EnvError> {
        if self.finished {
            return Err(EnvError::Finished);
        }
        if action.iter().any(|a| !a.is_finite()) {
            return Err(EnvError::Action(action.to_vec()));
        }
        self.run.controller_mut().set_action(action, &self.config.settings.scales, &self.scenario, self.line_yaw);
        self.run.fly_control_period();
        // The task is done when the run has delivered: the episode, and the run, end there.
        self.run.end_if_delivered(&self.scenario);
        let outcome = self.run.ended().then(|| self.run.outcome(&self.scenario));
        let info = StepInfo {
            delivered: outcome == Some(Outcome::Delivered),
            collided: outcome == Some(Outcome::Collided),
            diverged: outcome == Some(Outcome::Diverged),
            ..StepInfo::default()
        };
        Ok(self.finish_step(info))
    }

    fn finish_step(&mut self, mut info: StepInfo) -> StepResult {
        let s = *self.run.stepper().physics().state();
        let timing = self.scenario.timing();
        info.time = self.run.stepper().physics().time();
        info.swing_deg = s.swing_angle().to_degrees();
        info.tilt_deg = s.tilt_angle().to_degrees();
        info.clearance = self.clearance.measure(self.scenario.forest(), &s);
        info.out_of_bounds = self.goal.left(&s.position);
        let term = match self.goal {
            Goal::Line { start, length, .. } => {
                let along = s.position.x - start.x;
                let advance = along - self.along;
                self.along = along;
                TaskTerm::Progress { advance, line_length: length, clearance: info.clearance }
            }
            Goal::Point { position, radius } => TaskTerm::Position { distance: (s.position - position).norm(), radius },
        };
        info.progress = self.along;
        let failed = info.collided || info.out_of_bounds || info.diverged;
        // Each step's share of an episode's whole cost or pay (module doc).
        let share = 1.0 / (timing.duration / timing.control_period).round().max(1.0);
        let reward = self.config.settings.weights.step(
            share,
            info.swing_deg,
            info.tilt_deg,
            term,
            StepEnd { failed, delivered: info.delivered },
        );
        let terminated = failed || info.delivered;
        let truncated = !terminated && self.run.ended();
        self.finished = terminated || truncated;
        StepResult { observation: self.observation(), reward, terminated, truncated, info }
    }

    /// The observation now (layout in the module doc).
    pub fn observation(&mut self) -> Vec<f32> {
        let s = *self.run.stepper().physics().state();
        self.observer.observe(&s, &self.goal.target(), self.line_yaw, self.scenario.forest())
    }
}
