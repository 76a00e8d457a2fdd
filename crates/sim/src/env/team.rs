//! One team environment ([`TeamEnvCore`]): the team task's scenario, the episode's run of it
//! by the team (a [`Run`] of the [`TeamModel`] through the one loop), one control period of
//! every agent's action at a time.
//!
//! An episode ends as its run does, by the run's rules (delivery for the transport task, as
//! [`Run::end_if_delivered`] judges it; contact of any vehicle, cable or the load with a trunk
//! or the ground; divergence), `terminated`, or at the run's duration, `truncated`; and on the
//! task's own bound, `terminated`: the load or a vehicle leaving the area (as one vehicle's
//! task has it: 3 m beside the forest, 5 m above the cruise height, 5 m beyond the line's ends;
//! 10 m from the hover point).
//!
//! **Reward**: one team reward a step, every agent's, by the single vehicle's terms and
//! weights ([`crate::env::reward`]), read off the team: the swing term on the largest departure
//! of a cable's angle from the vertical from the formation's spread, the tilt term on the most
//! tilted vehicle, the clearance term on the smallest clearance of any vehicle, cable or the
//! load; the task's term on the load (transport: its advance along the line; hover: its
//! distance from the point); `− collision` on a crash (contact, leaving the area, divergence)
//! and `+ delivery` when the run delivers. It ranks the outcomes as one vehicle's does:
//! delivered (transport ≥ 163) above a safe stop (≥ −35; hover, holding: ≥ −15) above a crash
//! (≤ −86; hover ≤ −100).

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slung_avoidance::Forest;
use slung_dynamics::{TeamModel, TeamState};

use crate::env::error::{EnvError, setting};
use crate::env::observation::Observer;
use crate::env::reward::{Clearance, StepEnd, TaskTerm};
use crate::env::task::Goal;
use crate::env::team_action::TeamEnvController;
use crate::env::team_observation::observe;
use crate::env::team_task::{TeamEnvConfig, TeamStart, TeamTemplate};
use crate::run::flight::Run;
use crate::run::outcome::Outcome;
use crate::run::summary::Summary;
use crate::scenario::Scenario;

/// What a team step did, and how it ended the episode, for the step's `info`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TeamStepInfo {
    /// Simulation time, s.
    pub time: f64,
    /// The run delivered (its outcome: the load at the target, slower than the arrival speed).
    pub delivered: bool,
    /// A vehicle, cable or the load touched a trunk or the ground (the run's outcome).
    pub collided: bool,
    /// The load or a vehicle left the area (the task's own bound).
    pub out_of_bounds: bool,
    /// The state blew up (the run's outcome: diverged).
    pub diverged: bool,
    /// The largest departure of a cable's angle from the vertical from the formation's
    /// spread, degrees.
    pub swing_deg: f64,
    /// The largest tilt of a vehicle, degrees.
    pub tilt_deg: f64,
    /// The smallest clearance of any vehicle, cable or the load to a trunk, m (∞ when no trunk
    /// came within the clearance margin).
    pub clearance: f64,
    /// The load's distance along the line from its start, m (0 for the hover task).
    pub progress: f64,
    /// The load's distance from the target (the hover point, or the line's target), m.
    pub target_distance: f64,
}

/// The result of one team step.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamStepResult {
    /// Every agent's observation after the step, in the team's order.
    pub observations: Vec<Vec<f32>>,
    /// The team's reward: every agent's.
    pub reward: f64,
    /// The episode ended by the task's rules.
    pub terminated: bool,
    /// The episode ended at the time limit.
    pub truncated: bool,
    /// What happened.
    pub info: TeamStepInfo,
}

/// One team environment: the task's scenario, the episode's team run of it, the team's
/// clearance measurement.
///
/// ```
/// use slung_sim::env::{TeamEnvConfig, TeamEnvCore};
///
/// let mut config = TeamEnvConfig::hover();
/// config.set("vehicles", 4).unwrap(); // four AR.Drones, uav0 … uav3
/// let mut env = TeamEnvCore::new(config).unwrap();
/// assert_eq!(env.agents(), ["uav0", "uav1", "uav2", "uav3"]);
/// let first = env.reset(Some(1)).unwrap();
/// assert_eq!(first.len(), 4);
/// assert_eq!(first[0].len(), env.observation_size()); // 25 + 6 · 3
/// // Every agent climbing at a third of the vertical scale for a second: the load rises.
/// let start = env.state().load_position.z;
/// for _ in 0..30 {
///     let step = env.step(&[0.0, 0.0, 1.0 / 3.0].repeat(4)).unwrap();
///     assert!(!step.terminated);
/// }
/// assert!(env.state().load_position.z > start + 0.2);
/// ```
pub struct TeamEnvCore {
    config: TeamEnvConfig,
    template: TeamTemplate,
    /// This episode's scenario.
    scenario: Scenario,
    run: Run<TeamModel, TeamEnvController>,
    agents: Vec<String>,
    rng: ChaCha8Rng,
    goal: Goal,
    /// One per vehicle (each on its own cable).
    clearances: Vec<Clearance>,
    trunks: Observer,
    /// The load's distance along the line, m.
    along: f64,
    finished: bool,
}

impl TeamEnvCore {
    /// An environment with `config`, reset with seed 0. Fails on a setting out of range, or a
    /// task scenario that does not validate with the settings (the error at the keyword).
    pub fn new(config: TeamEnvConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let template = config.template()?;
        let scenario = config.scenario_with(&template, &TeamStart::NOMINAL, Vec::new())?;
        let goal = Goal::of(&scenario)?;
        let team = scenario.team().ok_or_else(|| setting("vehicles", "the task's scenario flies no team"))?;
        let agents = team.names().to_vec();
        let clearances = team
            .params()
            .cable_lengths
            .iter()
            .map(|&l| Clearance::new(*scenario.bodies(), l, config.settings.weights.clearance_margin))
            .collect();
        let controller = TeamEnvController::new(config.settings.action, &scenario, template.spread)?;
        let run = Run::flown_by(&scenario, 0, controller).map_err(|e| setting("task", e.to_string()))?;
        let mut env = Self {
            trunks: Observer::new(config.settings.nearest_trunks, scenario.field().sensing_range),
            clearances,
            agents,
            scenario,
            run,
            rng: ChaCha8Rng::seed_from_u64(0),
            goal,
            along: 0.0,
            finished: true,
            template,
            config,
        };
        env.reset(Some(0))?;
        Ok(env)
    }

    /// The settings.
    pub fn config(&self) -> &TeamEnvConfig {
        &self.config
    }

    /// The agents' names: the scenario's `[[vehicles]]`, in the team's order.
    pub fn agents(&self) -> &[String] {
        &self.agents
    }

    /// Numbers in one agent's observation.
    pub fn observation_size(&self) -> usize {
        self.config.observation_size(self.agents.len())
    }

    /// Numbers in one agent's action (its interface's).
    pub fn action_size(&self) -> usize {
        self.config.settings.action.size()
    }

    /// This episode's scenario, its start written in: `slung run` of it with
    /// [`TeamEnvCore::seed`] flies the same run with the scenario's team law.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The seed of this episode's random streams.
    pub fn seed(&self) -> u64 {
        self.scenario.seed()
    }

    /// The trunks of this episode.
    pub fn forest(&self) -> &Forest {
        self.scenario.forest()
    }

    /// The true state of the team now.
    pub fn state(&self) -> &TeamState {
        self.run.stepper().physics().state()
    }

    /// The target the load is to be held at, m: the hover point, or the line's target.
    pub fn target(&self) -> Vector3<f64> {
        self.goal.target()
    }

    /// The run's summary of the episode, by the run's rules (as [`crate::env::EnvCore::summary`]).
    pub fn summary(&self) -> Summary {
        self.run.summary(&self.scenario)
    }

    /// Whether the episode has ended.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Starts a new episode (with a seed, the environment's random stream restarts from it);
    /// returns every agent's first observation. Fails if the episode's forest cannot be grown.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<Vec<Vec<f32>>, EnvError> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let (episode_seed, start, draws) = self.config.draw(&mut self.rng);
        let scenario = self.config.scenario_with(&self.template, &start, draws)?.with_seed(episode_seed);
        let controller = TeamEnvController::new(self.config.settings.action, &scenario, self.template.spread)?;
        self.run = Run::flown_by(&scenario, scenario.seed(), controller).map_err(|e| setting("task", e.to_string()))?;
        self.scenario = scenario;
        self.along = 0.0;
        self.finished = false;
        Ok(self.observations())
    }

    /// Flies every agent's action for one controller period: `actions` holds
    /// [`TeamEnvCore::action_size`] numbers per agent, in the team's order (none for the
    /// scenario interface). Fails on a finished episode, an action of the wrong size or a
    /// non-finite one; components beyond [−1, 1] are clipped.
    pub fn step(&mut self, actions: &[f64]) -> Result<TeamStepResult, EnvError> {
        if self.finished {
            return Err(EnvError::Finished);
        }
        let size = self.action_size();
        if size > 0 && actions.len() != size * self.agents.len() {
            return Err(setting(
                "action",
                format!(
                    "the team's action has {} numbers ({} agents × {size}), not {}",
                    size * self.agents.len(),
                    self.agents.len(),
                    actions.len()
                ),
            ));
        }
        if actions.iter().any(|a| !a.is_finite()) {
            return Err(EnvError::Action(actions.to_vec()));
        }
        if let Some(team) = self.scenario.team() {
            self.run.controller_mut().set_actions(actions, size, &self.config.settings.scales, team.params());
        }
        self.run.fly_control_period();
        self.run.end_if_delivered(&self.scenario);
        let outcome = self.run.ended().then(|| self.run.outcome(&self.scenario));
        let info = TeamStepInfo {
            delivered: outcome == Some(Outcome::Delivered),
            collided: outcome == Some(Outcome::Collided),
            diverged: outcome == Some(Outcome::Diverged),
            ..TeamStepInfo::default()
        };
        Ok(self.finish_step(info))
    }

    fn finish_step(&mut self, mut info: TeamStepInfo) -> TeamStepResult {
        let s = self.run.stepper().physics().state();
        let lengths = self.scenario.team().map_or(&[][..], |t| &t.params().cable_lengths[..]);
        let vehicles: Vec<_> = (0..s.members.len()).map(|i| s.vehicle_state(i, lengths[i])).collect();
        let load = s.load_position;
        info.time = self.run.stepper().physics().time();
        info.swing_deg = s
            .members
            .iter()
            .map(|m| (slung_math::acos((-m.cable_direction.z).clamp(-1.0, 1.0)) - self.template.spread).abs())
            .fold(0.0, f64::max)
            .to_degrees();
        info.tilt_deg = vehicles.iter().map(|v| v.tilt_angle()).fold(0.0, f64::max).to_degrees();
        let forest = self.scenario.forest();
        info.clearance =
            self.clearances.iter_mut().zip(&vehicles).map(|(c, v)| c.measure(forest, v)).fold(f64::INFINITY, f64::min);
        info.out_of_bounds = self.goal.left(&load) || vehicles.iter().any(|v| self.goal.left(&v.position));
        info.target_distance = (self.goal.target() - load).norm();
        let term = match self.goal {
            Goal::Line { start, length, .. } => {
                let along = load.x - start.x;
                let advance = along - self.along;
                self.along = along;
                TaskTerm::Progress { advance, line_length: length, clearance: info.clearance }
            }
            Goal::Point { position, radius } => TaskTerm::Position { distance: (load - position).norm(), radius },
        };
        info.progress = self.along;
        let failed = info.collided || info.out_of_bounds || info.diverged;
        let timing = self.scenario.timing();
        // Each step's share of an episode's whole cost or pay, as for one vehicle.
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
        TeamStepResult { observations: self.observations(), reward, terminated, truncated, info }
    }

    /// Every agent's observation now ([`crate::env::team_observation`]).
    pub fn observations(&mut self) -> Vec<Vec<f32>> {
        let Some(team) = self.scenario.team() else { return Vec::new() };
        let s = self.run.stepper().physics().state();
        observe(s, team.params(), &self.goal.target(), self.scenario.forest(), &mut self.trunks)
    }
}
