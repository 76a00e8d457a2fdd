//! The team tasks: a team's scenario file (`scenarios/tasks/team-hover.toml`,
//! `team-transport.toml`, embedded) plus the settings, and the start each episode draws.
//!
//! As for one vehicle ([`crate::env::task`]), a setting that is a scenario parameter is an
//! override of the task's scenario by dotted key through
//! [`Scenario::with_overrides`](crate::Scenario::with_overrides), its errors the scenario's at
//! the keyword that set the key. Two settings are the team's own:
//! - `vehicles`: the team. A whole number from 2 to [`MAX_AGENTS`] makes that many AR.Drones
//!   named `uav0`, `uav1`, …; a list of tables is a scenario's `[[vehicles]]` array as it stands
//!   (names, cable lengths, vehicle keys: `tomllib.load(f)["vehicles"]` of any team scenario),
//!   each entry's `initial` replaced by the drawn start; a path is a team scenario file whose
//!   `[[vehicles]]` those are. Without it, the file's three.
//! - `cable_length`: every vehicle's cable, m (the file's 0.873 m otherwise).
//!
//! **The start** ([`TeamStart`]), drawn per episode from the environment's random stream: the
//! load at the task's point (the hover point; the line's start at the cruise height) plus an
//! offset uniform in the ball of radius `initial_offset` (m); the team at rest in the cone of
//! `spread_deg` (the scenario's `controller.formation.spread_deg`, 30°; unless given, widened
//! until neighbours are 0.7 m apart: 34.5° for four vehicles, 43° for five, 53° for six, on
//! 0.873 m cables), each vehicle tilted to hold its cable's pull, vehicle i at azimuth
//! ψ₀ + 2π i / N with ψ₀ uniform in [0, 2π); and the whole formation turned about the load by
//! a swing angle uniform in [0, `initial_swing_deg`] about a horizontal axis of uniform
//! azimuth, so that the load swings when let go. Hover: 1 m and 15°; transport: none of them
//! (ψ₀ is drawn for both).

use std::f64::consts::TAU;

use nalgebra::{Rotation3, Unit, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::env::error::{EnvError, setting};
use crate::env::reward::RewardWeights;
use crate::env::task::{EnvSettings, KeyValue, ScenarioSetting, at_the_settings, number, scenario_setting};
use crate::error::ScenarioError;
use crate::scenario::Scenario;
use crate::scenario::schema::RawScenario;

/// The most vehicles a team task flies (a learner's observation grows with the team).
pub const MAX_AGENTS: usize = 6;

/// Unless `spread_deg` is given, a team's cone is widened until neighbouring vehicles are this
/// far apart, m: two AR.Drones touch at 0.52 m, and from 0.64 m (coop-three-line's 25° cone) the
/// team law squeezes two together from one swung start in four (0.76 m in the task's 30° cone).
const NEIGHBOURS: f64 = 0.7;

/// What the `vehicles` keyword takes.
const VEHICLES: &str =
    "a whole number from 2 to 6, a list of 2 to 6 [[vehicles]] tables, or the path of a scenario file that has them";

/// The fewest vehicles a team task flies.
pub const MIN_AGENTS: usize = 2;

/// Which team task an environment poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TeamTask {
    /// Hold the load at a point from a drawn start (`scenarios/tasks/team-hover.toml`).
    Hover,
    /// Carry the load along a line through a seeded forest and hold it at the target
    /// (`scenarios/tasks/team-transport.toml`).
    Transport,
}

/// Each scenario keyword of both team tasks and the keys it sets.
const COMMON: [(&str, &[(&str, KeyValue)]); 7] = [
    ("load_mass", &[("load.mass", KeyValue::Number)]),
    ("physics_dt", &[("physics.dt", KeyValue::Number)]),
    ("control_rate_hz", &[("controller.rate_hz", KeyValue::Number)]),
    ("time_limit_s", &[("duration_s", KeyValue::Number)]),
    ("sensing_range", &[("avoidance.sensing_range", KeyValue::Number)]),
    ("avoidance", &[("avoidance.kind", KeyValue::Name)]),
    ("spread_deg", &[("controller.formation.spread_deg", KeyValue::Number)]),
];

/// The transport task's own scenario keywords.
const TRANSPORT: [(&str, &[(&str, KeyValue)]); 8] = [
    ("cruise_height", &[("mission.cruise_height", KeyValue::Number)]),
    ("forward_speed", &[("mission.forward_speed", KeyValue::Number)]),
    ("arrival_tolerance", &[("success.arrival_tolerance", KeyValue::Number)]),
    ("arrival_speed", &[("success.arrival_speed", KeyValue::Number)]),
    ("length", &[("forest.area_max[0]", KeyValue::Number), ("mission.target[0]", KeyValue::PastTheForest)]),
    ("width", &[("forest.area_min[1]", KeyValue::MinusHalf), ("forest.area_max[1]", KeyValue::Half)]),
    ("density_per_ha", &[("forest.density_per_ha", KeyValue::Number)]),
    ("min_gap", &[("forest.min_gap", KeyValue::Number)]),
];

/// The hover task's own scenario keywords.
const HOVER: [(&str, &[(&str, KeyValue)]); 1] = [("cruise_height", &[("hover.position[2]", KeyValue::Number)])];

/// The team environment's own keywords, beside [`EnvSettings`]' and the reward's weights.
const TEAM_KEYWORDS: [&str; 3] = ["vehicles", "cable_length", "initial_offset"];

impl TeamTask {
    /// Every team task, by its name.
    pub const NAMES: [(&'static str, Self); 2] = [("team_hover", Self::Hover), ("team_transport", Self::Transport)];

    /// The task by its name (`team_hover`, `team_transport`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }

    /// The task's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hover => "team_hover",
            Self::Transport => "team_transport",
        }
    }

    /// The task's scenario file, as the repository has it (embedded).
    pub fn file(self) -> &'static str {
        match self {
            Self::Hover => "scenarios/tasks/team-hover.toml",
            Self::Transport => "scenarios/tasks/team-transport.toml",
        }
    }

    /// The text of the task's scenario file.
    pub fn scenario_text(self) -> &'static str {
        match self {
            Self::Hover => include_str!("../../../../scenarios/tasks/team-hover.toml"),
            Self::Transport => include_str!("../../../../scenarios/tasks/team-transport.toml"),
        }
    }

    /// The task's scenario as its file has it (errors name the file).
    pub fn scenario(self) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_named(self.scenario_text(), &format!("<{} task: {}>", self.name(), self.file()))
    }

    /// Each scenario keyword of the task and the keys it sets.
    pub fn keywords(self) -> impl Iterator<Item = (&'static str, &'static [(&'static str, KeyValue)])> {
        let own: &[(&str, &[(&str, KeyValue)])] = match self {
            Self::Hover => &HOVER,
            Self::Transport => &TRANSPORT,
        };
        own.iter().chain(COMMON.iter()).copied()
    }

    /// The environment's own settings for this task (no trunks observed in the hover task,
    /// 8 in the transport task; the initial swing of [`TeamSettings`]).
    fn settings(self) -> EnvSettings {
        let nearest_trunks = match self {
            Self::Hover => 0,
            Self::Transport => 8,
        };
        EnvSettings { nearest_trunks, initial_swing_deg: self.start().swing_deg, ..EnvSettings::default() }
    }

    /// The task's default draws of the start: hover up to 1 m away and 15° of swing;
    /// transport at the line's start, unswung.
    fn start(self) -> StartRanges {
        match self {
            Self::Hover => StartRanges { offset: 1.0, swing_deg: 15.0 },
            Self::Transport => StartRanges { offset: 0.0, swing_deg: 0.0 },
        }
    }
}

/// How far a start is drawn from the task's point (the swing is [`EnvSettings::initial_swing_deg`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct StartRanges {
    offset: f64,
    swing_deg: f64,
}

/// The team: how many vehicles, or which.
#[derive(Debug, Clone, PartialEq)]
pub enum TeamMembers {
    /// The task file's `[[vehicles]]`.
    File,
    /// This many AR.Drones, `uav0`, `uav1`, ….
    Count(usize),
    /// A scenario's `[[vehicles]]` array as given (each entry's `initial` is drawn).
    Tables(Vec<toml::Value>),
}

/// Settings of a team environment: the task, the team, the overrides of its scenario, the
/// environment's own.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamEnvConfig {
    /// The task.
    pub task: TeamTask,
    /// The environment's own settings, as one vehicle's (each agent's action interface and its
    /// scales, the team reward's weights, the trunks each agent observes, the largest initial
    /// swing, degrees).
    pub settings: EnvSettings,
    /// The team.
    pub members: TeamMembers,
    /// Every vehicle's cable length, m (the team's own otherwise).
    pub cable_length: Option<f64>,
    /// The largest distance of the load's start from the task's point, m.
    pub initial_offset: f64,
    /// Overrides of the task's scenario, in the order given.
    pub scenario: Vec<ScenarioSetting>,
}

/// The team and the point its starts are drawn around, read from the task's scenario with the
/// settings: what each episode's start is written into.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TeamTemplate {
    /// Each vehicle's `[[vehicles]]` table without its `initial`.
    tables: Vec<toml::Table>,
    /// Each vehicle's cable length, m.
    lengths: Vec<f64>,
    /// The formation's cone, rad from the vertical.
    pub(crate) spread: f64,
    /// The same in degrees, as the scenario has it.
    spread_deg: f64,
    /// Where the load starts before the offset, m.
    point: Vector3<f64>,
    /// The load's weight m_L g, N.
    load_weight: f64,
    /// Each vehicle's weight m_i g, N (its `mass`, or the AR.Drone's).
    weights: Vec<f64>,
}

/// One episode's start (module doc): the load's offset from the task's point (m), the
/// formation's first azimuth ψ₀ (rad), and its swing about the load (rad, about a horizontal
/// axis at the azimuth, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamStart {
    /// The load's offset from the task's point, m.
    pub offset: Vector3<f64>,
    /// The first vehicle's azimuth around the load, rad.
    pub first_azimuth: f64,
    /// How far the formation is turned about the load, rad.
    pub swing: f64,
    /// The azimuth of the horizontal axis it is turned about, rad.
    pub swing_axis_azimuth: f64,
}

impl TeamStart {
    /// The task's own start: at the point, the first vehicle at azimuth 0, unswung.
    pub const NOMINAL: Self =
        Self { offset: Vector3::new(0.0, 0.0, 0.0), first_azimuth: 0.0, swing: 0.0, swing_axis_azimuth: 0.0 };
}

impl TeamEnvConfig {
    /// The task's settings: its scenario and team as its file has them.
    pub fn new(task: TeamTask) -> Self {
        Self {
            task,
            settings: task.settings(),
            members: TeamMembers::File,
            cable_length: None,
            initial_offset: task.start().offset,
            scenario: Vec::new(),
        }
    }

    /// The team hover task's defaults: three AR.Drones in a 30° cone hold 0.3 kg 1.5 m up, 15 s.
    pub fn hover() -> Self {
        Self::new(TeamTask::Hover)
    }

    /// The team transport task's defaults: 20 m of forest at 200/ha, 0.5 m/s, 70 s.
    pub fn transport() -> Self {
        Self::new(TeamTask::Transport)
    }

    /// Numbers in one agent's observation in a team of `n`: `25 + 6 (n − 1) + 4 K`
    /// ([`crate::env::team_observation`]).
    pub fn observation_size(&self, n: usize) -> usize {
        25 + 6 * n.saturating_sub(1) + 4 * self.settings.nearest_trunks
    }

    /// Sets `keyword` to `value`: a setting of the team ([`TeamMembers`] by `vehicles`,
    /// `cable_length`, `initial_offset`), of the environment ([`EnvSettings`]), a keyword of the
    /// task's scenario ([`TeamTask::keywords`]), or a key of the scenario as it stands. Fails on
    /// an unknown keyword or a value of the wrong kind.
    pub fn set(&mut self, keyword: &str, value: impl Into<toml::Value>) -> Result<(), EnvError> {
        let value = value.into();
        match keyword {
            "vehicles" => {
                self.members = match value {
                    toml::Value::Integer(n) if (MIN_AGENTS as i64..=MAX_AGENTS as i64).contains(&n) => {
                        TeamMembers::Count(n as usize)
                    }
                    toml::Value::Array(tables)
                        if (MIN_AGENTS..=MAX_AGENTS).contains(&tables.len()) && tables.iter().all(|t| t.is_table()) =>
                    {
                        TeamMembers::Tables(tables)
                    }
                    toml::Value::String(path) => {
                        let tables = vehicles_of_file(&path)?;
                        return self.set(keyword, toml::Value::Array(tables));
                    }
                    other => {
                        return Err(setting(keyword, format!("= {other}: {VEHICLES}")));
                    }
                };
                return Ok(());
            }
            "cable_length" => {
                self.cable_length = Some(number(keyword, &value)?);
                return Ok(());
            }
            "initial_offset" => {
                self.initial_offset = number(keyword, &value)?;
                return Ok(());
            }
            _ => {}
        }
        if self.settings.set(keyword, &value)? {
            return Ok(());
        }
        match scenario_setting(keyword, &value, self.task.keywords(), self.task.scenario_text())? {
            Some(setting) => {
                self.scenario.push(setting);
                Ok(())
            }
            None => Err(self.unknown(keyword)),
        }
    }

    fn unknown(&self, keyword: &str) -> EnvError {
        let other = TeamTask::NAMES.iter().map(|(_, t)| *t).find(|t| t.keywords().any(|(k, _)| k == keyword));
        if let Some(other) = other {
            return setting(
                keyword,
                format!("a setting of the {} task, not of the {} task", other.name(), self.task.name()),
            );
        }
        let mut weights = RewardWeights::default();
        let mut known: Vec<&str> = TEAM_KEYWORDS.to_vec();
        known.extend(["action", "max_horizontal_acceleration", "max_vertical_acceleration", "thrust_range"]);
        known.extend(["max_tilt_deg", "nearest_trunks", "initial_swing_deg"]);
        known.extend(weights.keywords().map(|(k, _)| k));
        known.extend(self.task.keywords().map(|(k, _)| k));
        setting(
            keyword,
            format!(
                "unknown setting (the {} task's: {}; or a dotted key of its scenario)",
                self.task.name(),
                known.join(", ")
            ),
        )
    }

    /// Checks the ranges of the environment's own settings; an error names the keyword.
    pub fn validate(&self) -> Result<(), EnvError> {
        self.settings.validate()?;
        if !(self.initial_offset.is_finite() && (0.0..=5.0).contains(&self.initial_offset)) {
            return Err(setting("initial_offset", format!("= {}: must lie in [0, 5] m", self.initial_offset)));
        }
        if let Some(l) = self.cable_length
            && !(l.is_finite() && l > 0.0)
        {
            return Err(setting("cable_length", format!("= {l}: must be finite and > 0 m")));
        }
        Ok(())
    }

    /// The settings' overrides of the task's scenario, in order: the action interface's
    /// needs, then the settings as given.
    fn overrides(&self) -> Vec<(&str, toml::Value)> {
        let own = self.settings.action.scenario_overrides();
        let settings = self.scenario.iter().flat_map(|s| s.keys.iter().map(|(k, v)| (k.as_str(), v.clone())));
        own.into_iter().chain(settings).collect()
    }

    /// The team and its point, from the task's scenario with the settings (before the start
    /// is written: so the file's own start need not suit a team or a point the settings give).
    pub(crate) fn template(&self) -> Result<TeamTemplate, EnvError> {
        let mut table: toml::Table = toml::from_str(self.task.scenario_text())
            .map_err(|e| setting("task", format!("the task's scenario does not parse: {e}")))?;
        for (key, value) in self.overrides() {
            // A key that cannot be set is the scenario's error, when it is built.
            let _ = crate::scenario::overrides::set(&mut table, key, value);
        }
        let placeholder = || {
            let mut initial = toml::Table::new();
            initial.insert("position".into(), toml::Value::Array(vec![0.0.into(), 0.0.into(), 0.0.into()]));
            toml::Value::Table(initial)
        };
        let mut tables: Vec<toml::Table> = match &self.members {
            TeamMembers::File => table
                .get("vehicles")
                .and_then(toml::Value::as_array)
                .map(|a| a.iter().filter_map(|v| v.as_table().cloned()).collect())
                .unwrap_or_default(),
            TeamMembers::Count(n) => (0..*n)
                .map(|i| {
                    let mut t = toml::Table::new();
                    t.insert("name".into(), format!("uav{i}").into());
                    t.insert("cable_length".into(), slung_dynamics::CABLE_LENGTH_L1.into());
                    t
                })
                .collect(),
            TeamMembers::Tables(list) => list.iter().filter_map(|v| v.as_table().cloned()).collect(),
        };
        for t in &mut tables {
            t.insert("initial".into(), placeholder());
            if let Some(l) = self.cable_length {
                t.insert("cable_length".into(), l.into());
            }
        }
        table.insert("vehicles".into(), toml::Value::Array(tables.iter().cloned().map(toml::Value::Table).collect()));
        // Read through the scenario's own schema: a value of the wrong kind is its error (at
        // the key, when the scenario is built), not a guess here.
        let raw: RawScenario = match toml::Value::Table(table).try_into() {
            Ok(raw) => raw,
            Err(e) => {
                // The scenario's own error, located at its key and the keyword, where it has one.
                let file = self.task.scenario()?;
                file.with_overrides(self.overrides()).map_err(|e| at_the_settings(&self.scenario, e))?;
                let message = format!("the task's scenario with the settings does not parse: {}", e.message());
                return Err(setting("task", message));
            }
        };
        let point = match (&raw.hover, &raw.mission) {
            (Some(h), _) => Vector3::from(h.position),
            (None, Some(m)) => Vector3::new(m.start.x, m.start.y, m.cruise_height),
            (None, None) => return Err(setting("task", "the task's scenario has neither [hover] nor [mission]")),
        };
        let lengths: Vec<f64> = raw.vehicles.iter().map(|v| v.cable_length).collect();
        let given = self.scenario.iter().any(|s| s.keys.iter().any(|(k, _)| k == "controller.formation.spread_deg"));
        let spread_deg = raw.controller.formation.and_then(|f| f.spread_deg).unwrap_or(30.0);
        // Unless given, the cone widens for a larger team until neighbours are NEIGHBOURS m
        // apart: five or six vehicles in a 30° cone on l1 would touch.
        let shortest = lengths.iter().copied().fold(f64::INFINITY, f64::min);
        let spaced =
            NEIGHBOURS / (2.0 * slung_math::sin(std::f64::consts::PI / lengths.len().max(2) as f64) * shortest);
        let spread_deg = if given || !spread_deg.is_finite() {
            spread_deg
        } else {
            spread_deg.max(slung_math::asin(spaced.min(1.0)).to_degrees())
        };
        let swing_deg = self.settings.initial_swing_deg;
        if spread_deg.is_finite() && spread_deg + swing_deg >= slung_control::MAX_SPREAD_DEG {
            return Err(setting(
                "initial_swing_deg",
                format!(
                    "= {swing_deg}: with the formation's spread_deg = {spread_deg}, a swung cable would reach {}° \
                     from the vertical (a formation's cable stays below {}°)",
                    spread_deg + swing_deg,
                    slung_control::MAX_SPREAD_DEG
                ),
            ));
        }
        for t in &mut tables {
            t.remove("initial");
        }
        let gravity = raw.environment.gravity;
        // Its `mass`, or its preset's (an unknown preset is the scenario's error).
        let mass = |v: &crate::scenario::schema::RawTeamVehicle| {
            v.mass.unwrap_or_else(|| match v.preset.as_deref() {
                Some("crazyflie2") => slung_dynamics::VehicleParams::crazyflie2().mass,
                _ => slung_dynamics::VehicleParams::ardrone().mass,
            })
        };
        let weights = raw.vehicles.iter().map(|v| mass(v) * gravity).collect();
        let load_weight = raw.load.mass * gravity;
        Ok(TeamTemplate { tables, lengths, spread: spread_deg.to_radians(), spread_deg, point, load_weight, weights })
    }

    /// The task's scenario with the settings and `start` written in: its file, the overrides
    /// in order, then the start (`initial.load_position`, every `[[vehicles]]` entry with
    /// its drawn `initial`). An error is put at the settings as given.
    pub(crate) fn scenario_with(
        &self,
        template: &TeamTemplate,
        start: &TeamStart,
        draws: Vec<(&'static str, toml::Value)>,
    ) -> Result<Scenario, EnvError> {
        let file = self.task.scenario()?;
        let overrides = self.overrides().into_iter().chain(template.start_overrides(start)).chain(draws);
        file.with_overrides(overrides).map_err(|e| at_the_settings(&self.scenario, e))
    }

    /// An episode's draws from the environment's random stream: the seed of its random
    /// streams, its start, and the scenario keys it sets (the transport task's forest seed).
    pub(crate) fn draw(&self, rng: &mut ChaCha8Rng) -> (u64, TeamStart, Vec<(&'static str, toml::Value)>) {
        let seed: u64 = rng.random();
        let mut keys = Vec::new();
        if self.task == TeamTask::Transport {
            keys.push(("forest.seed", toml::Value::Integer((seed >> 1) as i64)));
        }
        // Uniform in the ball: the first point of the cube that lies in it.
        let offset = if self.initial_offset > 0.0 {
            loop {
                let u = Vector3::new(
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                );
                if u.norm_squared() <= 1.0 {
                    break u * self.initial_offset;
                }
            }
        } else {
            Vector3::zeros()
        };
        let first_azimuth = rng.random_range(0.0..TAU);
        let max_swing = self.settings.initial_swing_deg.to_radians();
        let swing = if max_swing > 0.0 { rng.random_range(0.0..=max_swing) } else { 0.0 };
        let swing_axis_azimuth = rng.random_range(0.0..TAU);
        (seed, TeamStart { offset, first_azimuth, swing, swing_axis_azimuth }, keys)
    }
}

/// The `[[vehicles]]` array of the scenario file at `path`, as its tables.
fn vehicles_of_file(path: &str) -> Result<Vec<toml::Value>, EnvError> {
    let unreadable = |e| setting("vehicles", format!("= {path:?}: {e} (it takes {VEHICLES})"));
    let text = std::fs::read_to_string(path).map_err(unreadable)?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| setting("vehicles", format!("= {path:?}: not TOML: {}", e.message())))?;
    match table.get("vehicles") {
        Some(toml::Value::Array(tables)) => Ok(tables.clone()),
        _ => Err(setting("vehicles", format!("= {path:?}: the scenario has no [[vehicles]]"))),
    }
}

impl TeamTemplate {
    /// The load's position and each vehicle's at `start`, m: each on its cable's sphere, in the
    /// cone turned by the swing.
    pub(crate) fn positions(&self, start: &TeamStart) -> (Vector3<f64>, Vec<Vector3<f64>>) {
        let load = self.point + start.offset;
        let n = self.lengths.len().max(1) as f64;
        let (sa, ca) = slung_math::sin_cos(start.swing_axis_azimuth);
        let swing = Rotation3::from_axis_angle(&Unit::new_unchecked(Vector3::new(ca, sa, 0.0)), start.swing);
        let (ss, cs) = slung_math::sin_cos(self.spread);
        let vehicles = self
            .lengths
            .iter()
            .enumerate()
            .map(|(i, &l)| {
                let (s, c) = slung_math::sin_cos(start.first_azimuth + TAU * i as f64 / n);
                load + l * (swing * Vector3::new(ss * c, ss * s, cs))
            })
            .collect();
        (load, vehicles)
    }

    /// Each vehicle's attitude at `start` (roll, pitch, yaw; rad), heading +x and tilted as in
    /// its formation's hover: its thrust along m_i g e₃ − T q_i, T = m_L g / (N cos θ) the
    /// cone's tension (q_i its cable's direction at the start), so that the team is at rest
    /// in its cone, not falling in towards its load while its attitudes turn.
    fn attitudes(&self, start: &TeamStart) -> Vec<Vector3<f64>> {
        let (load, vehicles) = self.positions(start);
        let n = self.lengths.len().max(1) as f64;
        let tension = self.load_weight / (n * slung_math::cos(self.spread));
        vehicles
            .iter()
            .zip(&self.weights)
            .map(|(p, weight)| {
                let q = (load - p).normalize();
                let thrust = (Vector3::new(0.0, 0.0, *weight) - tension * q).normalize();
                // Z-Y-X with yaw 0: the body's z axis is (cos φ sin θ, −sin φ, cos φ cos θ).
                Vector3::new(slung_math::asin(-thrust.y), slung_math::atan2(thrust.x, thrust.z), 0.0)
            })
            .collect()
    }

    /// The scenario keys of `start`: the load's position and velocity, every vehicle with its
    /// `initial`.
    fn start_overrides(&self, start: &TeamStart) -> Vec<(&'static str, toml::Value)> {
        let (load, vehicles) = self.positions(start);
        let array = |v: Vector3<f64>| toml::Value::Array(vec![v.x.into(), v.y.into(), v.z.into()]);
        let tables = self
            .tables
            .iter()
            .zip(vehicles)
            .zip(&self.attitudes(start))
            .map(|((t, p), attitude)| {
                let mut t = t.clone();
                let mut initial = toml::Table::new();
                initial.insert("position".into(), array(p));
                initial.insert("attitude_deg".into(), array(attitude.map(f64::to_degrees)));
                t.insert("initial".into(), toml::Value::Table(initial));
                toml::Value::Table(t)
            })
            .collect();
        vec![
            ("initial.load_position", array(load)),
            ("initial.load_velocity", array(Vector3::zeros())),
            ("vehicles", toml::Value::Array(tables)),
            ("controller.formation.spread_deg", self.spread_deg.into()),
        ]
    }
}
