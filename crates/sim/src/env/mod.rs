//! Learning environments: a policy flies the vehicle one controller period at a time while
//! the physics runs at its own step below. This is the stepping core of the Python package's
//! Gymnasium environments (`slung/Forest-v0`, `slung/Hover-v0`), in Rust so that one step
//! costs microseconds; a Rust learner can use it directly.
//!
//! A task is a scenario plus an action interface: [`EnvConfig::scenario_toml`] writes the
//! task's scenario, each episode is a [`Run`] of it (a new forest or initial swing per
//! episode), and the run's own rules end it: the contact stop, divergence, the duration and
//! the delivery rule of [`judge`](crate::run::outcome::judge). The action interface is a
//! [`Controller`] that the policy's action sets before each control period.
//!
//! ```
//! use slung_sim::env::{EnvConfig, EnvCore};
//!
//! let mut env = EnvCore::new(EnvConfig::forest()).unwrap();
//! let first = env.reset(Some(1)).unwrap();
//! assert_eq!(first.len(), env.config().observation_size());
//! // Full forward acceleration for one second: the vehicle moves along the line.
//! let mut progress = 0.0;
//! for _ in 0..30 {
//!     let step = env.step(&[1.0, 0.0, 0.0]).unwrap();
//!     assert!(!step.terminated);
//!     progress = step.info.progress;
//! }
//! // Less than ½ a t² = 1.5 m at 3 m/s²: the attitude takes a few tenths of a second to tilt.
//! assert!(progress > 0.9 && progress < 1.5, "{progress} m");
//! ```
//!
//! **Action**, numbers in [−1, 1] held for one controller period (`control_rate_hz`, 30 Hz as
//! the AR.Drone's link), by the `action` setting ([`ActionInterface`]). Each hovers, near
//! enough, on the zero action:
//! - `acceleration` (3): the vehicle's commanded acceleration in the world frame (z up), as a
//!   fraction of `max_horizontal_acceleration` (x, y) and `max_vertical_acceleration` (z, on
//!   top of hovering), realised by slung's PFL controller: thrust and attitude follow from the
//!   acceleration, the load's pull is cancelled (so the vehicle accelerates as commanded
//!   whatever the load does), the yaw is held along the line, the tilt is limited to 25°.
//!   Damping the swing is the policy's job; `swing_damping = 1` adds the controller's own
//!   swing feedback to the command instead (an easier task).
//! - `attitude` (4): the drone as flown. Collective thrust, hovering thrust (m + m_c) g times
//!   1 + `thrust_range` · a₀; roll and pitch, `max_tilt_deg` · a₁ and a₂; yaw, the line's plus
//!   π a₃. The onboard attitude loop (`[controller.attitude_loop]`, 200 Hz, in the task's
//!   scenario) turns them into rotor forces, as on the AR.Drone.
//! - `rotor_forces` (4): each rotor's force, a quarter of the hovering thrust times
//!   1 + `thrust_range` · aᵢ, within the rotor's limits. Nothing between the policy and the
//!   rotors.
//! - `scenario` (0): the action is ignored and the scenario's own controller flies the mission
//!   (a baseline, and the proof that an episode is a `slung run`); with `avoidance =
//!   "anticipating"` it flies the forest with a field and delivers.
//!
//! **Observation** (`19 + 4 K` numbers, `K = nearest_trunks`): height z; velocity (3); roll,
//! pitch and yaw relative to the line (3); body rates p, q, r (3); cable direction n and its
//! rate ṅ (3 + 3); target minus vehicle position (3); then the K nearest trunks within
//! `sensing_range`, nearest surface first, each as (x, y of its centre relative to the
//! vehicle, surface distance, radius), padded with (0, 0, `sensing_range`, 0). SI units, rad.
//!
//! **Reward**, with the weights of [`RewardWeights`], each what its term can add to or take from
//! a whole episode. N is the number of steps in `time_limit_s`, so that a term paid at every
//! step sums to at most its weight; the shaping terms are capped at 1 per step.
//! - forest, each step: `progress · Δx/L` (L the line's length, start to target; Δx the
//!   step's advance along it: flying the whole line earns `progress`, and flying back pays it
//!   back, so no loop or dither earns anything) `− (swing · min((β/15°)², 1) + tilt ·
//!   min((tilt/25°)², 1) + clearance · max(0, 1 − d/margin)) / N`, where β is the swing and d
//!   the smallest clearance of vehicle, load and cable (∞ when no trunk comes within the
//!   margin). At the end: `+ delivery` on arrival; `− collision` on contact, on leaving the
//!   area or on divergence.
//! - hover, each step: `(position · (1 − |p − p_hover| / 10 m) − swing · … − tilt · …) / N`
//!   (10 m: the edge of the area): holding the point for the whole episode earns `position`,
//!   so ending early forfeits what the remaining steps would pay, and every metre nearer pays.
//!   `− collision` on touching the ground or leaving the area.
//!
//! What each term is for: progress is the task; swing, tilt and clearance say how to fly it
//! (gently, upright, away from the trunks) without outweighing it; collision and delivery rank
//! the outcomes. With the defaults (100, 10, 5, 20; collision 200, delivery 100; hover: position
//! 100) a delivered forest episode scores at least 100 (1 − tolerance/L) + 100 − 35 ≈ 163, one
//! that crashes at most 100 (1 + 5 m/L) − 200 ≈ −86 (it cannot fly more than 5 m past the
//! target), and one that stays in place safely at least −35; a hover episode that holds scores
//! at least −15 and one that crashes at most −100. A test checks the ranking on scripted
//! policies over seeded forests.
//!
//! An episode terminates on delivery (the forest task: within `arrival_tolerance` of the
//! target, slower than `arrival_speed`: the run's outcome, judged after every control period as
//! if the run ended there, [`Run::end_if_delivered`]), on contact (vehicle, load or cable with a trunk, or with the ground at z = 0: the
//! run's contact stop), on numerical divergence (the run's checks), or on leaving the area (the
//! task's own bound: more than 3 m beyond the forest's sides, 5 m above the cruise height or
//! beyond the line's ends; 10 m from the hover point), and is truncated at `time_limit_s`,
//! the run's duration.

pub mod render;

use nalgebra::{Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slung_avoidance::{BodyGeometry, ClearanceMonitor, Forest};
use slung_control::{ControlOutput, Controller, PflController, ReferenceSample, wrap_angle};
use slung_dynamics::{RotorForces, State};

use crate::error::ScenarioError;
use crate::run::flight::Run;
use crate::run::outcome::Outcome;
use crate::run::summary::Summary;
use crate::scenario::{ControllerSpec, Scenario};

/// Why an environment could not be built, reset or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EnvError {
    /// A setting is unknown or out of range.
    #[error("`{key}`: {message}")]
    Setting {
        /// The setting's name.
        key: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The task's scenario does not validate (a forest too dense to grow, among others): the
    /// error names the scenario key.
    #[error(transparent)]
    Scenario(#[from] Box<ScenarioError>),
    /// A step after the episode ended.
    #[error("the episode has ended: call reset() first")]
    Finished,
    /// A non-finite action.
    #[error("the action {0:?} is not finite")]
    Action(Vec<f64>),
}

impl From<ScenarioError> for EnvError {
    fn from(error: ScenarioError) -> Self {
        Self::Scenario(Box::new(error))
    }
}

fn setting(key: &str, message: impl Into<String>) -> EnvError {
    EnvError::Setting { key: key.to_string(), message: message.into() }
}

/// What the policy's action is (module doc: each number's meaning and range). Every interface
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

    /// The setting's value by name (`acceleration`, `attitude`, `rotor_forces`, `scenario`).
    pub fn from_name(name: &str) -> Result<Self, EnvError> {
        Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, a)| *a).ok_or_else(|| {
            setting(
                "action",
                format!("unknown action interface `{name}` (acceleration, attitude, rotor_forces, scenario)"),
            )
        })
    }

    /// The setting's name.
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
}

/// Which task an environment poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Fly a straight line through a seeded random forest to a target.
    Forest,
    /// Hold a point while the load, released from a swing, settles (the paper's
    /// load-stabilisation test).
    Hover,
}

/// Weights of the reward terms (module doc). Each is what its term can add to or take from a
/// whole episode, so that the ranking of outcomes can be read off them: with the defaults a
/// delivery scores at least 165, an episode that stays safe at least −35 and one that crashes
/// at most −86 (forest task; hover: safe ≥ −15, crash ≤ −100).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// Progress: flying the whole line, start to target, earns this much; flying back pays it
    /// back.
    pub progress: f64,
    /// Swing: an episode at 15° or more throughout costs this much.
    pub swing: f64,
    /// Tilt: an episode at 25° or more throughout costs this much.
    pub tilt: f64,
    /// Clearance: an episode touching a trunk throughout costs this much (the shortfall below
    /// `clearance_margin`, linear).
    pub clearance: f64,
    /// Clearance below which the shortfall is penalised, m.
    pub clearance_margin: f64,
    /// Hover task: holding the point for the whole episode earns this much (each step pays its
    /// share less its distance from the point as a fraction of the area's 10 m radius).
    pub position: f64,
    /// Penalty on contact, on leaving the area, on divergence.
    pub collision: f64,
    /// Bonus on delivery.
    pub delivery: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            progress: 100.0,
            swing: 10.0,
            tilt: 5.0,
            clearance: 20.0,
            clearance_margin: 0.5,
            position: 100.0,
            collision: 200.0,
            delivery: 100.0,
        }
    }
}

/// Settings of an environment. SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// The task.
    pub task: Task,
    /// Length of the forest along the line, m (forest task).
    pub length: f64,
    /// Width of the forest across the line, m.
    pub width: f64,
    /// Trunks per hectare.
    pub density_per_ha: f64,
    /// Smallest gap between trunk surfaces, m.
    pub min_gap: f64,
    /// Speed the progress reward is normalised by, m/s.
    pub forward_speed: f64,
    /// Flight height of the forest task and of the hover point, m.
    pub cruise_height: f64,
    /// Cable length l, m.
    pub cable_length: f64,
    /// Load mass m_c, kg.
    pub load_mass: f64,
    /// Actions per second, Hz.
    pub control_rate_hz: f64,
    /// Physics step, s.
    pub physics_dt: f64,
    /// Episode length, s (then truncated).
    pub time_limit_s: f64,
    /// Acceleration of a full horizontal action, m/s².
    pub max_horizontal_acceleration: f64,
    /// Acceleration of a full vertical action, m/s².
    pub max_vertical_acceleration: f64,
    /// Trunks in the observation.
    pub nearest_trunks: usize,
    /// Trunks farther than this are not observed, m.
    pub sensing_range: f64,
    /// Delivery: distance to the target, m.
    pub arrival_tolerance: f64,
    /// Delivery: largest speed, m/s.
    pub arrival_speed: f64,
    /// Hover task: largest initial load angle about each axis, degrees.
    pub initial_swing_deg: f64,
    /// Add the PFL controller's swing feedback to the commanded acceleration.
    pub swing_damping: bool,
    /// Attitude and rotor-force interfaces: a full thrust action is hovering thrust times
    /// 1 ± this.
    pub thrust_range: f64,
    /// Attitude interface: roll or pitch of a full action, degrees.
    pub max_tilt_deg: f64,
    /// The reward's weights.
    pub weights: RewardWeights,
    /// What the action is.
    pub action: ActionInterface,
    /// The task scenario's `avoidance.kind` (`none`; `paper` or `anticipating` give the
    /// scenario interface a field to fly the forest with: a baseline that delivers).
    pub avoidance: String,
}

impl EnvConfig {
    /// The forest task's defaults: 30 m of forest at 400 trunks/ha, 1 m/s, cable l1.
    pub fn forest() -> Self {
        Self {
            task: Task::Forest,
            length: 30.0,
            width: 12.0,
            density_per_ha: 400.0,
            min_gap: 1.0,
            forward_speed: 1.0,
            cruise_height: 1.5,
            cable_length: slung_dynamics::CABLE_LENGTH_L1,
            load_mass: 0.05,
            control_rate_hz: 30.0,
            physics_dt: 1e-3,
            time_limit_s: 60.0,
            max_horizontal_acceleration: 3.0,
            max_vertical_acceleration: 3.0,
            nearest_trunks: 8,
            sensing_range: 5.0,
            arrival_tolerance: 0.5,
            arrival_speed: 0.5,
            initial_swing_deg: 0.0,
            swing_damping: false,
            thrust_range: 0.5,
            max_tilt_deg: 25.0,
            weights: RewardWeights::default(),
            action: ActionInterface::Acceleration,
            avoidance: "none".to_string(),
        }
    }

    /// The hover task's defaults: hold 1.5 m while the load settles from up to 30°, 15 s.
    pub fn hover() -> Self {
        Self { task: Task::Hover, time_limit_s: 15.0, initial_swing_deg: 30.0, ..Self::forest() }
    }

    /// Numbers in one observation.
    pub fn observation_size(&self) -> usize {
        19 + 4 * self.nearest_trunks
    }

    /// Sets the setting `key` (a field name; reward weights as `reward_progress`, …) to a
    /// number.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), EnvError> {
        let w = &mut self.weights;
        let field = match key {
            "length" => &mut self.length,
            "width" => &mut self.width,
            "density_per_ha" => &mut self.density_per_ha,
            "min_gap" => &mut self.min_gap,
            "forward_speed" => &mut self.forward_speed,
            "cruise_height" => &mut self.cruise_height,
            "cable_length" => &mut self.cable_length,
            "load_mass" => &mut self.load_mass,
            "control_rate_hz" => &mut self.control_rate_hz,
            "physics_dt" => &mut self.physics_dt,
            "time_limit_s" => &mut self.time_limit_s,
            "max_horizontal_acceleration" => &mut self.max_horizontal_acceleration,
            "max_vertical_acceleration" => &mut self.max_vertical_acceleration,
            "sensing_range" => &mut self.sensing_range,
            "arrival_tolerance" => &mut self.arrival_tolerance,
            "arrival_speed" => &mut self.arrival_speed,
            "initial_swing_deg" => &mut self.initial_swing_deg,
            "thrust_range" => &mut self.thrust_range,
            "max_tilt_deg" => &mut self.max_tilt_deg,
            "reward_progress" => &mut w.progress,
            "reward_swing" => &mut w.swing,
            "reward_tilt" => &mut w.tilt,
            "reward_clearance" => &mut w.clearance,
            "clearance_margin" => &mut w.clearance_margin,
            "reward_position" => &mut w.position,
            "reward_collision" => &mut w.collision,
            "reward_delivery" => &mut w.delivery,
            "swing_damping" => {
                if value != 0.0 && value != 1.0 {
                    return Err(setting(key, format!("= {value}: 0 (off) or 1 (on)")));
                }
                self.swing_damping = value == 1.0;
                return Ok(());
            }
            "nearest_trunks" => {
                if !(value.is_finite() && value >= 0.0 && value.fract() == 0.0 && value <= 64.0) {
                    return Err(setting(key, format!("= {value}: needs a whole number from 0 to 64")));
                }
                self.nearest_trunks = value as usize;
                return Ok(());
            }
            "action" => {
                return Err(setting(
                    key,
                    "takes a name (acceleration, attitude, rotor_forces, scenario), not a number",
                ));
            }
            "avoidance" => return Err(setting(key, "takes a name (none, paper, anticipating), not a number")),
            _ => return Err(setting(key, "unknown setting")),
        };
        if !value.is_finite() {
            return Err(setting(key, format!("= {value}: must be finite")));
        }
        *field = value;
        Ok(())
    }

    /// Sets the setting `key` to a name (`action`: `acceleration`, `attitude`, `rotor_forces`
    /// or `scenario`; `avoidance`: a field kind of the scenario file's `avoidance.kind`).
    pub fn set_name(&mut self, key: &str, value: &str) -> Result<(), EnvError> {
        match key {
            "action" => self.action = ActionInterface::from_name(value)?,
            "avoidance" => self.avoidance = value.to_string(),
            _ => return Err(setting(key, format!("takes a number, not `{value}`"))),
        }
        Ok(())
    }

    /// Margin around the line beyond which the forest task's vehicle has left the area, m.
    const AREA_MARGIN: f64 = 3.0;
    /// Distance from the hover point beyond which the hover task's vehicle has left the area, m.
    const HOVER_AREA_RADIUS: f64 = 10.0;

    /// The task's scenario, as TOML: what `slung run` flies for this task (the forest's seed
    /// and the hover task's initial swing are drawn per episode).
    pub fn scenario_toml(&self) -> String {
        let c = self;
        let mut text = format!(
            "name = \"env-{task}\"\nduration_s = {duration}\n\
             [load]\nmass = {mass}\ncable_length = {cable}\n\
             [physics]\ndt = {dt}\n\
             [controller]\nrate_hz = {rate}\n[controller.pfl]\nswing_feedback = {swing}\n\
             [success]\narrival_tolerance = {tolerance}\narrival_speed = {speed}\n\
             [avoidance]\nkind = {avoidance:?}\nsensing_range = {sensing}\n",
            task = if c.task == Task::Forest { "forest" } else { "hover" },
            duration = c.time_limit_s,
            mass = c.load_mass,
            cable = c.cable_length,
            dt = c.physics_dt,
            rate = c.control_rate_hz,
            swing = c.swing_damping,
            tolerance = c.arrival_tolerance,
            speed = c.arrival_speed,
            sensing = c.sensing_range.max(1.0),
            avoidance = c.avoidance,
        );
        if c.action == ActionInterface::Attitude {
            // The drone as flown: the policy's setpoints go through the onboard loop.
            text += "[controller.attitude_loop]\n";
        }
        match c.task {
            Task::Forest => {
                let margin = Self::AREA_MARGIN;
                let (start, target) = ([-margin, 0.0], [c.length + margin, 0.0]);
                text += &format!(
                    "[mission]\nstart = {start:?}\ntarget = {target:?}\ncruise_height = {h}\n\
                     forward_speed = {v}\n[initial]\nposition = [{x}, 0.0, {h}]\n",
                    h = c.cruise_height,
                    v = c.forward_speed,
                    x = start[0],
                );
                if c.density_per_ha > 0.0 {
                    text += &format!(
                        "[forest]\nseed = 0\narea_min = [0.0, {ymin}]\narea_max = [{length}, {ymax}]\n\
                         density_per_ha = {density}\nmin_gap = {gap}\nheight = 15.0\n\
                         keep_clear = [{start:?}, {target:?}]\nkeep_clear_radius = 2.0\n",
                        ymin = -0.5 * c.width,
                        ymax = 0.5 * c.width,
                        length = c.length,
                        density = c.density_per_ha,
                        gap = c.min_gap,
                    );
                }
            }
            Task::Hover => {
                text += &format!("[hover]\nposition = [0.0, 0.0, {h}]\n", h = c.cruise_height);
            }
        }
        text
    }

    fn validate(&self) -> Result<(), EnvError> {
        let positive = [
            ("length", self.length),
            ("width", self.width),
            ("forward_speed", self.forward_speed),
            ("cruise_height", self.cruise_height),
            ("cable_length", self.cable_length),
            ("load_mass", self.load_mass),
            ("control_rate_hz", self.control_rate_hz),
            ("physics_dt", self.physics_dt),
            ("time_limit_s", self.time_limit_s),
            ("max_horizontal_acceleration", self.max_horizontal_acceleration),
            ("max_vertical_acceleration", self.max_vertical_acceleration),
            ("sensing_range", self.sensing_range),
            ("arrival_tolerance", self.arrival_tolerance),
            ("arrival_speed", self.arrival_speed),
            ("clearance_margin", self.weights.clearance_margin),
            ("thrust_range", self.thrust_range),
            ("max_tilt_deg", self.max_tilt_deg),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(setting(key, format!("= {value}: must be finite and > 0")));
            }
        }
        for (key, value) in [("density_per_ha", self.density_per_ha), ("min_gap", self.min_gap)] {
            if value.is_nan() || value < 0.0 {
                return Err(setting(key, format!("= {value}: must be >= 0")));
            }
        }
        if self.thrust_range > 1.0 {
            return Err(setting("thrust_range", format!("= {}: at most 1 (no negative thrust)", self.thrust_range)));
        }
        if self.max_tilt_deg >= 90.0 {
            return Err(setting("max_tilt_deg", format!("= {}: must be below 90", self.max_tilt_deg)));
        }
        if !(0.0..90.0).contains(&self.initial_swing_deg) {
            return Err(setting("initial_swing_deg", format!("= {}: must lie in [0, 90)", self.initial_swing_deg)));
        }
        if self.cruise_height <= self.cable_length + 0.1 {
            return Err(setting(
                "cruise_height",
                format!("= {} m leaves the {} m cable's load on the ground", self.cruise_height, self.cable_length),
            ));
        }
        Ok(())
    }
}

/// Why an episode ended, and what it did, for the step's `info`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Simulation time, s.
    pub time: f64,
    /// The run delivered (its outcome: at the target, slower than the arrival speed).
    pub delivered: bool,
    /// Vehicle, load or cable touched a trunk or the ground.
    pub collided: bool,
    /// Left the area around the line, or climbed out of it.
    pub out_of_bounds: bool,
    /// The state blew up.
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

/// The controller an episode is flown by: the policy's action interface, or the scenario's own.
#[expect(clippy::large_enum_variant, reason = "one per environment, stepped at every tick: boxing would buy nothing")]
enum EnvController {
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
            Self::RotorForces(forces) => ControlOutput { rotor_forces: *forces, ..ControlOutput::default() },
            Self::Scenario(controller) => controller.command(t, measured, reference, external_force_xy),
        }
    }
}

/// One environment: the task's scenario, the episode's run of it, and the clearance
/// measurement of the reward.
pub struct EnvCore {
    config: EnvConfig,
    /// The task's scenario with the forest seed and initial swing of episode 0.
    base: Scenario,
    /// This episode's scenario.
    scenario: Scenario,
    run: Run<slung_dynamics::SlungLoadModel, EnvController>,
    rng: ChaCha8Rng,
    /// Measures the clearances the reward needs (the run's contact stop makes the rules).
    monitor: ClearanceMonitor,
    hover_point: Vector3<f64>,
    start: Vector2<f64>,
    target: Vector3<f64>,
    line_yaw: f64,
    /// Forest task: the line's length, start to target, m (what the progress term divides).
    line_length: f64,
    along: f64,
    finished: bool,
    near: Vec<usize>,
}

impl EnvCore {
    /// An environment with `config`, reset with seed 0 (call [`EnvCore::reset`] to choose).
    pub fn new(config: EnvConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let base = Scenario::from_toml_named(&config.scenario_toml(), &format!("<{:?} task>", config.task))?;
        let run =
            Run::flown_by(&base, 0, Self::controller(&config, &base)).map_err(|e| setting("task", e.to_string()))?;
        let mut env = Self {
            monitor: ClearanceMonitor::new(*base.bodies(), config.weights.clearance_margin),
            scenario: base.clone(),
            base,
            run,
            rng: ChaCha8Rng::seed_from_u64(0),
            hover_point: Vector3::zeros(),
            start: Vector2::zeros(),
            target: Vector3::zeros(),
            line_yaw: 0.0,
            line_length: 1.0,
            along: 0.0,
            finished: true,
            near: Vec::new(),
            config,
        };
        env.reset(Some(0))?;
        Ok(env)
    }

    fn controller(config: &EnvConfig, scenario: &Scenario) -> EnvController {
        let hover_thrust = scenario.params().total_mass() * scenario.params().gravity;
        match (config.action, scenario.controller()) {
            (ActionInterface::Acceleration, ControllerSpec::Pfl(pfl)) => {
                EnvController::Acceleration { pfl: pfl.clone(), commanded: Vector3::zeros(), yaw: 0.0 }
            }
            (ActionInterface::Attitude, _) => {
                EnvController::Attitude { thrust: hover_thrust, attitude: Vector3::zeros() }
            }
            (ActionInterface::RotorForces, _) => {
                EnvController::RotorForces(RotorForces(nalgebra::Vector4::repeat(0.25 * hover_thrust)))
            }
            (_, spec) => EnvController::Scenario(spec.boxed()),
        }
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

    /// Where the line starts (x, y) and the target (m).
    pub fn line(&self) -> (Vector2<f64>, Vector3<f64>) {
        (self.start, self.target)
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
        let c = &self.config;
        let episode_seed: u64 = self.rng.random();
        let drawn = match c.task {
            Task::Forest if c.density_per_ha > 0.0 => {
                vec![("forest.seed", toml::Value::Integer((episode_seed >> 1) as i64))]
            }
            Task::Forest => Vec::new(),
            Task::Hover => {
                let max = c.initial_swing_deg;
                let mut angle = || if max > 0.0 { self.rng.random_range(-max..=max) } else { 0.0 };
                let (theta, phi) = (angle(), angle());
                vec![("initial.load_angles_deg", toml::Value::Array(vec![theta.into(), phi.into()]))]
            }
        };
        let scenario = self.base.with_overrides(drawn)?.with_seed(episode_seed);
        let run = Run::flown_by(&scenario, scenario.seed(), Self::controller(c, &scenario))
            .map_err(|e| setting("task", e.to_string()))?;
        self.scenario = scenario;
        self.run = run;
        match self.scenario.mission() {
            Some(m) => {
                let p = m.params();
                self.start = p.start;
                self.target = Vector3::new(p.target.x, p.target.y, p.cruise_height);
                self.hover_point = self.scenario.initial().position;
            }
            None => {
                self.start = Vector2::zeros();
                self.target = self.scenario.initial().position;
                self.hover_point = self.target;
            }
        }
        self.line_yaw = 0.0;
        self.line_length = (self.target.xy() - self.start).norm().max(1e-9);
        self.monitor = ClearanceMonitor::new(*self.scenario.bodies(), self.config.weights.clearance_margin);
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
        let c = &self.config;
        let a = |i: usize| action.get(i).map_or(0.0, |a| a.clamp(-1.0, 1.0));
        let params = self.scenario.params();
        let hover_thrust = params.total_mass() * params.gravity;
        let rotor_force_max = params.vehicle.rotor_force_max;
        let line_yaw = self.line_yaw;
        match self.run.controller_mut() {
            EnvController::Acceleration { commanded, yaw, .. } => {
                *commanded = Vector3::new(
                    a(0) * c.max_horizontal_acceleration,
                    a(1) * c.max_horizontal_acceleration,
                    a(2) * c.max_vertical_acceleration,
                );
                *yaw = line_yaw;
            }
            EnvController::Attitude { thrust, attitude } => {
                *thrust = hover_thrust * (1.0 + c.thrust_range * a(0));
                let tilt = c.max_tilt_deg.to_radians();
                *attitude = Vector3::new(a(1) * tilt, a(2) * tilt, wrap_angle(line_yaw + a(3) * std::f64::consts::PI));
            }
            EnvController::RotorForces(forces) => {
                let each = 0.25 * hover_thrust;
                let force = |i: usize| (each * (1.0 + c.thrust_range * a(i))).clamp(0.0, rotor_force_max);
                *forces = RotorForces(nalgebra::Vector4::new(force(0), force(1), force(2), force(3)));
            }
            EnvController::Scenario(_) => {}
        }
        self.run.fly_control_period();
        // The task is done when the run has delivered: the episode, and the run, end there.
        self.run.end_if_delivered(&self.scenario);
        let outcome = self.run.ended().then(|| self.run.summary(&self.scenario).outcome);
        let info = StepInfo {
            delivered: outcome == Some(Outcome::Delivered),
            collided: outcome == Some(Outcome::Collided),
            diverged: outcome == Some(Outcome::Diverged),
            ..StepInfo::default()
        };
        Ok(self.finish_step(info))
    }

    /// The smallest clearance of vehicle, load and cable to a trunk, m, or ∞ when no trunk can
    /// be within the reward's margin: the vehicle and its load, on a taut cable, stay within
    /// `vehicle_radius + l + load_radius` of the vehicle's centre.
    fn clearance(&mut self) -> f64 {
        let s = *self.run.stepper().physics().state();
        let g = BodyGeometry::default();
        let l = self.config.cable_length;
        let reach = g.vehicle_radius + l + g.load_radius + self.config.weights.clearance_margin;
        let forest = self.scenario.forest();
        forest.near(&s.position.xy(), reach, &mut self.near);
        if self.near.is_empty() {
            return f64::INFINITY;
        }
        let (now, _) = self.monitor.clearances(forest, &s.position, &s.load_position(l));
        now.vehicle.min(now.load).min(now.cable)
    }

    fn finish_step(&mut self, mut info: StepInfo) -> StepResult {
        info.clearance = self.clearance();
        let c = &self.config;
        let w = c.weights;
        let s = *self.run.stepper().physics().state();
        let period = 1.0 / c.control_rate_hz;
        info.time = self.run.stepper().physics().time();
        info.swing_deg = s.swing_angle().to_degrees();
        info.tilt_deg = s.tilt_angle().to_degrees();
        // Each step's share of an episode's whole cost or pay: the shaping terms are capped at 1
        // per step, so no run of them outweighs the outcome's terms (module doc).
        let share = 1.0 / (c.time_limit_s / period).round().max(1.0);
        let capped = |x: f64| x.min(1.0);
        let shape = w.swing * capped((info.swing_deg / 15.0).powi(2)) + w.tilt * capped((info.tilt_deg / 25.0).powi(2));
        let mut reward = -shape * share;
        match c.task {
            Task::Forest => {
                let along = s.position.x - self.start.x;
                reward += w.progress * (along - self.along) / self.line_length;
                self.along = along;
                if info.clearance.is_finite() {
                    reward -= w.clearance * share * (1.0 - info.clearance / w.clearance_margin).max(0.0);
                }
                let margin = EnvConfig::AREA_MARGIN;
                info.out_of_bounds = s.position.y.abs() > 0.5 * c.width + margin
                    || s.position.z > c.cruise_height + 5.0
                    || s.position.x < self.start.x - 5.0
                    || s.position.x > self.target.x + 5.0;
            }
            Task::Hover => {
                // Linear out to the area's edge, so that a policy far from the point still
                // learns which way is better.
                let distance = (s.position - self.hover_point).norm();
                reward += w.position * share * (1.0 - capped(distance / EnvConfig::HOVER_AREA_RADIUS));
                info.out_of_bounds = distance > EnvConfig::HOVER_AREA_RADIUS;
            }
        }
        info.progress = self.along;
        let failed = info.collided || info.out_of_bounds || info.diverged;
        if failed {
            reward -= w.collision;
        } else if info.delivered {
            reward += w.delivery;
        }
        let terminated = failed || info.delivered;
        let truncated = !terminated && self.run.ended();
        self.finished = terminated || truncated;
        StepResult { observation: self.observation(), reward, terminated, truncated, info }
    }

    /// The observation now (layout in the module doc).
    pub fn observation(&mut self) -> Vec<f32> {
        let s = *self.run.stepper().physics().state();
        let c = &self.config;
        let euler = s.euler_angles();
        let to_target = self.target - s.position;
        let mut out: Vec<f32> = Vec::with_capacity(c.observation_size());
        let mut push = |values: &[f64]| out.extend(values.iter().map(|&v| v as f32));
        push(&[s.position.z]);
        push(s.velocity.as_slice());
        push(&[euler.x, euler.y, wrap_angle(euler.z - self.line_yaw)]);
        push(s.angular_velocity_body.as_slice());
        push(s.cable_direction.as_slice());
        push(s.cable_direction_rate.as_slice());
        push(to_target.as_slice());
        let here = s.position.xy();
        let forest = self.scenario.forest();
        forest.near(&here, c.sensing_range, &mut self.near);
        let obstacles = forest.obstacles();
        let surface = |i: usize| (obstacles[i].centre() - here).norm() - obstacles[i].footprint_radius();
        self.near.sort_by(|&a, &b| surface(a).total_cmp(&surface(b)).then(a.cmp(&b)));
        for k in 0..c.nearest_trunks {
            match self.near.get(k) {
                Some(&i) => {
                    let o = &obstacles[i];
                    let d = o.centre() - here;
                    push(&[d.x, d.y, surface(i), o.footprint_radius()]);
                }
                None => push(&[0.0, 0.0, c.sensing_range, 0.0]),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;
