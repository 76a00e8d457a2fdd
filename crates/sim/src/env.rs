//! Learning environments: a policy flies the vehicle one controller period at a time while
//! the physics runs at its own step below. This is the stepping core of the Python package's
//! Gymnasium environments (`slung/Forest-v0`, `slung/Hover-v0`), in Rust so that one step
//! costs microseconds; a Rust learner can use it directly.
//!
//! ```
//! use slung_sim::env::{EnvConfig, EnvCore};
//!
//! let mut env = EnvCore::new(EnvConfig::forest()).unwrap();
//! let first = env.reset(Some(1));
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
//! **Action** (3 numbers in [−1, 1]): the vehicle's commanded acceleration in the world frame
//! (z up), as a fraction of `max_horizontal_acceleration` (x, y) and
//! `max_vertical_acceleration` (z, on top of hovering). It is held for one controller period
//! (`control_rate_hz`, 30 Hz as the AR.Drone's link) and realised by slung's PFL controller:
//! thrust and attitude follow from the acceleration, the load's pull is cancelled (so the
//! vehicle accelerates as commanded whatever the load does), the yaw is held along the line,
//! the tilt is limited to 25°. Damping the swing is the policy's job; `swing_damping = 1` adds
//! the controller's own swing feedback to the command instead (an easier task).
//!
//! **Observation** (`19 + 4 K` numbers, `K = nearest_trunks`): height z; velocity (3); roll,
//! pitch and yaw relative to the line (3); body rates p, q, r (3); cable direction n and its
//! rate ṅ (3 + 3); target minus vehicle position (3); then the K nearest trunks within
//! `sensing_range`, nearest surface first, each as (x, y of its centre relative to the
//! vehicle, surface distance, radius), padded with (0, 0, `sensing_range`, 0). SI units, rad.
//!
//! **Reward** per step, with the weights of [`RewardWeights`]:
//! - forest: `progress · Δs/(v T) − swing · (β/15°)² − tilt · (tilt/25°)² − clearance ·
//!   max(0, 1 − d/margin)`, where Δs is the advance along the line during the step of length T,
//!   v the `forward_speed`, β the swing, d the smallest clearance of vehicle, load and cable
//!   (∞ when no trunk comes within the margin during the step);
//!   `+ delivery` on arrival, `− collision` on contact or on leaving the area;
//! - hover: `− position · |p − p_hover| − swing · (β/15°)² − tilt · (tilt/25°)²`,
//!   `− collision` on touching the ground.
//!
//! An episode terminates on delivery (within `arrival_tolerance` of the target, slower than
//! `arrival_speed`), on contact, on leaving the area or on numerical divergence, and is
//! truncated at `time_limit_s`.

use nalgebra::{Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slung_avoidance::{BodyGeometry, ClearanceMonitor, Forest, ForestSpec};
use slung_control::{
    ClosedLoop, Controller, PflController, PflGains, Plant, ReferenceSample, TanhGains, Timing, wrap_angle,
};
use slung_dynamics::{LoadAngles, SlungLoadModel, State, SystemParams};

/// Which task an environment poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Fly a straight line through a seeded random forest to a target.
    Forest,
    /// Hold a point while the load, released from a swing, settles (the paper's
    /// load-stabilisation test).
    Hover,
}

/// Weights of the reward terms (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// Progress along the line, per step at the commanded speed.
    pub progress: f64,
    /// Squared swing, in units of 15°.
    pub swing: f64,
    /// Squared tilt, in units of 25°.
    pub tilt: f64,
    /// Clearance shortfall below `clearance_margin`.
    pub clearance: f64,
    /// Clearance below which the shortfall is penalised, m.
    pub clearance_margin: f64,
    /// Distance from the hover point, per m (hover task).
    pub position: f64,
    /// Penalty on contact, on leaving the area, on divergence.
    pub collision: f64,
    /// Bonus on delivery.
    pub delivery: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            progress: 1.0,
            swing: 0.1,
            tilt: 0.05,
            clearance: 0.5,
            clearance_margin: 0.5,
            position: 1.0,
            collision: 50.0,
            delivery: 50.0,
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
    /// The reward's weights.
    pub weights: RewardWeights,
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
            weights: RewardWeights::default(),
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

    /// Sets the setting `key` (a field name; reward weights as `reward_progress`, …).
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), String> {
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
                    return Err(format!("`swing_damping` = {value}: 0 (off) or 1 (on)"));
                }
                self.swing_damping = value == 1.0;
                return Ok(());
            }
            "nearest_trunks" => {
                if !(value.is_finite() && value >= 0.0 && value.fract() == 0.0 && value <= 64.0) {
                    return Err(format!("`nearest_trunks` = {value}: needs a whole number from 0 to 64"));
                }
                self.nearest_trunks = value as usize;
                return Ok(());
            }
            other => return Err(format!("unknown setting `{other}`")),
        };
        if !value.is_finite() {
            return Err(format!("`{key}` = {value}: must be finite"));
        }
        *field = value;
        Ok(())
    }

    fn validate(&self) -> Result<(), String> {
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
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("`{key}` = {value}: must be finite and > 0"));
            }
        }
        if !(self.density_per_ha >= 0.0 && self.min_gap >= 0.0) {
            return Err("`density_per_ha` and `min_gap` must be >= 0".into());
        }
        if !(0.0..90.0).contains(&self.initial_swing_deg) {
            return Err(format!("`initial_swing_deg` = {}: must lie in [0, 90)", self.initial_swing_deg));
        }
        if self.cruise_height <= self.cable_length + 0.1 {
            return Err(format!(
                "`cruise_height` = {} m leaves the {} m cable's load on the ground",
                self.cruise_height, self.cable_length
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
    /// Reached the target and stopped there (forest task).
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

/// One environment: a forest (or none), the plant stepped at `physics_dt`, the PFL controller
/// that realises the action, and the clearance monitor.
pub struct EnvCore {
    config: EnvConfig,
    rng: ChaCha8Rng,
    controller: PflController,
    forest: Forest,
    monitor: ClearanceMonitor,
    plant: Plant<ClosedLoop>,
    hover_point: Vector3<f64>,
    start: Vector2<f64>,
    target: Vector3<f64>,
    line_yaw: f64,
    along: f64,
    ticks: u64,
    finished: bool,
    near: Vec<usize>,
}

impl EnvCore {
    /// An environment with `config`, reset with seed 0 (call [`EnvCore::reset`] to choose).
    pub fn new(config: EnvConfig) -> Result<Self, String> {
        config.validate()?;
        let mut params = SystemParams::ardrone_paper(config.cable_length);
        params.load.mass = config.load_mass;
        let controller = PflController::try_new(params.clone(), Self::gains(&config)).map_err(|e| e.to_string())?;
        let timing = Timing {
            physics_dt: config.physics_dt,
            control_period: 1.0 / config.control_rate_hz,
            duration: config.time_limit_s,
        };
        // Built once; each episode restarts its plant.
        let closed_loop = ClosedLoop::new(SlungLoadModel::new(params), timing).map_err(|e| e.to_string())?;
        let plant = closed_loop.into_plant(State::hover(Vector3::zeros()));
        let mut env = Self {
            rng: ChaCha8Rng::seed_from_u64(0),
            controller,
            forest: Forest::empty(),
            monitor: Self::monitor(&config),
            plant,
            hover_point: Vector3::zeros(),
            start: Vector2::zeros(),
            target: Vector3::zeros(),
            line_yaw: 0.0,
            along: 0.0,
            ticks: 0,
            finished: true,
            near: Vec::new(),
            config,
        };
        env.reset(Some(0));
        Ok(env)
    }

    /// The PFL's gains: the defaults, without the swing feedback unless asked for.
    fn gains(config: &EnvConfig) -> PflGains {
        let defaults = PflGains::default();
        let swing =
            if config.swing_damping { defaults.swing } else { TanhGains { k1: 0.0, k2: 0.0, k3: 0.0, k4: 0.0 } };
        PflGains { swing, ..defaults }
    }

    /// The settings.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The trunks of this episode.
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// The true state now.
    pub fn state(&self) -> &State {
        self.plant.state()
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
    /// Returns the first observation.
    pub fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(seed) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        let c = &self.config;
        let mut initial = State::hover(Vector3::zeros());
        match c.task {
            Task::Forest => {
                let margin = 3.0;
                self.start = Vector2::new(-margin, 0.0);
                self.target = Vector3::new(c.length + margin, 0.0, c.cruise_height);
                let spec = ForestSpec {
                    seed: self.rng.random(),
                    area_min: Vector2::new(0.0, -0.5 * c.width),
                    area_max: Vector2::new(c.length, 0.5 * c.width),
                    density_per_ha: c.density_per_ha,
                    diameter_mean: 0.25,
                    diameter_std: 0.08,
                    diameter_min: 0.075,
                    diameter_max: 0.75,
                    min_gap: c.min_gap,
                    height: 15.0,
                    keep_clear: vec![self.start, self.target.xy()],
                    keep_clear_radius: 2.0,
                };
                // A forest too dense for its gap keeps the trunks it could place.
                let trunks = spec.generate().unwrap_or_default();
                self.forest = Forest::try_new(trunks, c.sensing_range.max(1.0)).unwrap_or_else(|_| Forest::empty());
                initial.position = Vector3::new(self.start.x, self.start.y, c.cruise_height);
                self.hover_point = initial.position;
            }
            Task::Hover => {
                self.forest = Forest::empty();
                self.start = Vector2::zeros();
                self.target = Vector3::new(0.0, 0.0, c.cruise_height);
                self.hover_point = self.target;
                initial.position = self.target;
                let max = c.initial_swing_deg.to_radians();
                let angle = |rng: &mut ChaCha8Rng| if max > 0.0 { rng.random_range(-max..=max) } else { 0.0 };
                let theta = angle(&mut self.rng);
                let phi = angle(&mut self.rng);
                initial = initial.with_load_angles(LoadAngles { theta, phi });
            }
        }
        self.line_yaw = 0.0;
        // The controller holds no state between commands: only the plant starts over.
        self.plant.restart(initial.projected());
        self.monitor = Self::monitor(&self.config);
        self.along = 0.0;
        self.ticks = 0;
        self.finished = false;
        self.observation()
    }

    /// Flies `action` for one controller period. Fails on a finished episode (reset first) or
    /// a non-finite action; components beyond [−1, 1] are clipped.
    pub fn step(&mut self, action: &[f64; 3]) -> Result<StepResult, String> {
        if self.finished {
            return Err("the episode has ended: call reset() first".into());
        }
        if action.iter().any(|a| !a.is_finite()) {
            return Err(format!("the action {action:?} is not finite"));
        }
        let c = &self.config;
        let a = action.map(|a| a.clamp(-1.0, 1.0));
        let commanded = Vector3::new(
            a[0] * c.max_horizontal_acceleration,
            a[1] * c.max_horizontal_acceleration,
            a[2] * c.max_vertical_acceleration,
        );
        let measured = *self.plant.state();
        // The reference is where the vehicle is: the tracking terms vanish and the controller
        // realises the commanded acceleration (with its load compensation and tilt limit).
        let reference = ReferenceSample {
            position: measured.position,
            velocity: measured.velocity,
            acceleration: commanded,
            yaw: self.line_yaw,
            ..ReferenceSample::default()
        };
        let control = self.controller.command(self.plant.time(), &measured, &reference, &Vector2::zeros());
        self.ticks += 1;
        let ticks_per_control = 1.0 / (c.control_rate_hz * c.physics_dt);
        let until = (self.ticks as f64 * ticks_per_control).round() as u64;
        let l = c.cable_length;
        let (check_trunks, trunk_near) = self.trunks_within_reach(1.0 / c.control_rate_hz);
        let mut info = StepInfo::default();
        while self.plant.steps_taken() < until {
            let acting = match self.plant.actuate(&control.rotor_forces) {
                Ok(acting) => acting,
                Err(_) => {
                    info.diverged = true;
                    break;
                }
            };
            let state = self.plant.state();
            let load = state.load_position(l);
            let ground_hit = state.position.z < BodyGeometry::default().vehicle_radius || load.z < 0.0;
            let touched =
                check_trunks && self.monitor.update(&self.forest, self.plant.time(), &state.position, &load).is_some();
            if touched || ground_hit {
                info.collided = true;
                break;
            }
            if self.plant.advance(&acting).is_err() {
                info.diverged = true;
                break;
            }
        }
        Ok(self.finish_step(info, trunk_near))
    }

    /// Whether a trunk could be touched, and whether one could come within the clearance
    /// margin, during `period` s: the vehicle and its load, on a taut cable, stay within
    /// `vehicle_radius + l + load_radius` of the vehicle's centre, and the centre moves less
    /// than `(|v| + a T) T` with a = 20 m/s² (more than the rotors can give it). Far from every
    /// trunk the exact checks are skipped: they are the costliest part of a step, and cannot
    /// find anything there.
    fn trunks_within_reach(&mut self, period: f64) -> (bool, bool) {
        const MAX_ACCELERATION: f64 = 20.0;
        let s = self.plant.state();
        let g = BodyGeometry::default();
        let travel = (s.velocity.norm() + MAX_ACCELERATION * period) * period;
        let contact_reach = g.vehicle_radius + self.config.cable_length + g.load_radius + travel;
        let here = s.position.xy();
        self.forest.near(&here, contact_reach + self.config.weights.clearance_margin, &mut self.near);
        let obstacles = self.forest.obstacles();
        let contact = self
            .near
            .iter()
            .any(|&i| (obstacles[i].centre() - here).norm() - obstacles[i].footprint_radius() < contact_reach);
        (contact, !self.near.is_empty())
    }

    /// A clearance monitor that measures only what the reward needs: obstacles within the
    /// clearance margin.
    fn monitor(config: &EnvConfig) -> ClearanceMonitor {
        ClearanceMonitor::new(BodyGeometry::default(), config.weights.clearance_margin)
    }

    fn finish_step(&mut self, mut info: StepInfo, trunk_near: bool) -> StepResult {
        let c = &self.config;
        let w = c.weights;
        let s = *self.plant.state();
        let load = s.load_position(c.cable_length);
        let period = 1.0 / c.control_rate_hz;
        info.time = self.plant.time();
        info.swing_deg = s.swing_angle().to_degrees();
        info.tilt_deg = s.tilt_angle().to_degrees();
        info.clearance = if trunk_near {
            let (now, _) = self.monitor.clearances(&self.forest, &s.position, &load);
            now.vehicle.min(now.load).min(now.cable)
        } else {
            f64::INFINITY
        };
        let shape = w.swing * (info.swing_deg / 15.0).powi(2) + w.tilt * (info.tilt_deg / 25.0).powi(2);
        let mut reward = -shape;
        match c.task {
            Task::Forest => {
                let along = s.position.x - self.start.x;
                reward += w.progress * (along - self.along) / (c.forward_speed * period);
                self.along = along;
                if info.clearance.is_finite() {
                    reward -= w.clearance * (1.0 - info.clearance / w.clearance_margin).max(0.0);
                }
                info.out_of_bounds = s.position.y.abs() > 0.5 * c.width + 3.0
                    || s.position.z > c.cruise_height + 5.0
                    || s.position.x < self.start.x - 5.0
                    || s.position.x > self.target.x + 5.0;
                info.delivered =
                    (s.position - self.target).norm() <= c.arrival_tolerance && s.velocity.norm() <= c.arrival_speed;
            }
            Task::Hover => {
                reward -= w.position * (s.position - self.hover_point).norm();
                info.out_of_bounds = (s.position - self.hover_point).norm() > 10.0;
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
        let truncated = !terminated && info.time >= c.time_limit_s - 0.5 * c.physics_dt;
        self.finished = terminated || truncated;
        StepResult { observation: self.observation(), reward, terminated, truncated, info }
    }

    /// The observation now (layout in the module doc).
    pub fn observation(&mut self) -> Vec<f32> {
        let s = self.plant.state();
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
        self.forest.near(&here, c.sensing_range, &mut self.near);
        let obstacles = self.forest.obstacles();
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
mod tests {
    use super::*;

    fn rollout(env: &mut EnvCore, seed: u64, steps: usize) -> Vec<(Vec<f32>, f64)> {
        env.reset(Some(seed));
        (0..steps)
            .map_while(|k| {
                let a = [(k as f64 * 0.37).sin(), (k as f64 * 0.11).cos() * 0.5, 0.1];
                env.step(&a).ok().map(|r| (r.observation, r.reward))
            })
            .collect()
    }

    #[test]
    fn episodes_are_reproducible_per_seed_and_differ_between_seeds() {
        let mut env = EnvCore::new(EnvConfig::forest()).unwrap();
        let a = rollout(&mut env, 5, 200);
        assert_eq!(a, rollout(&mut env, 5, 200));
        assert_ne!(a, rollout(&mut env, 6, 200));
        // Unseeded resets go on from the last seed: the same sequence of forests again.
        env.reset(Some(9));
        let first: Vec<usize> = (0..3)
            .map(|_| {
                env.reset(None);
                env.forest().len()
            })
            .collect();
        env.reset(Some(9));
        let again: Vec<usize> = (0..3)
            .map(|_| {
                env.reset(None);
                env.forest().len()
            })
            .collect();
        assert_eq!(first, again);
    }

    #[test]
    fn the_controller_realises_the_commanded_acceleration() {
        // No trunks: full forward action (3 m/s²). Once the attitude has tilted (a few tenths
        // of a second), the vehicle accelerates at the command exactly, load or no load.
        let mut config = EnvConfig::forest();
        config.density_per_ha = 0.0;
        let mut env = EnvCore::new(config).unwrap();
        env.reset(Some(0));
        let mut speed_at = Vec::new();
        for _ in 0..45 {
            env.step(&[1.0, 0.0, 0.0]).unwrap();
            speed_at.push(env.state().velocity);
        }
        // From 0.5 s (step 15) to 1.5 s (step 45): 1 s at 3 m/s². Measured 2.934 m/s: 2.2% is
        // lost to the 30 Hz hold of the rotor forces while the swinging load's pull changes
        // (the cancellation is exact at the ticks only). Asserted to 3%.
        let gained = speed_at[44].x - speed_at[14].x;
        assert!((gained - 3.0).abs() < 0.09, "gained {gained} m/s in 1 s");
        // No sideways speed; the vertical drifts a little (0.054 m/s measured) with nothing to
        // hold the height but the policy: the command is an acceleration, not a position.
        let v = speed_at[44];
        assert!(v.y.abs() < 1e-9 && v.z.abs() < 0.08, "sideways or vertical speed: {v}");
    }

    #[test]
    fn a_finished_episode_refuses_steps_and_bad_settings_are_named() {
        let mut config = EnvConfig::hover();
        config.time_limit_s = 0.1;
        let mut env = EnvCore::new(config).unwrap();
        env.reset(Some(0));
        let mut last = env.step(&[0.0; 3]).unwrap();
        while !last.truncated {
            assert!(!last.terminated);
            last = env.step(&[0.0; 3]).unwrap();
        }
        assert!(env.step(&[0.0; 3]).unwrap_err().contains("reset"));
        assert!(env.step(&[f64::NAN, 0.0, 0.0]).is_err());
        let mut config = EnvConfig::forest();
        assert!(config.set("lenght", 3.0).unwrap_err().contains("unknown setting `lenght`"));
        config.set("cruise_height", 0.4).unwrap();
        assert!(EnvCore::new(config).err().unwrap().contains("cruise_height"));
    }
}
