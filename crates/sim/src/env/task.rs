//! The task: a scenario file (`scenarios/tasks/forest.toml`, `hover.toml`, embedded) plus the
//! settings, and what each episode draws.
//!
//! Every setting that is a scenario parameter is an override of the task's scenario by dotted
//! key, applied through [`Scenario::with_overrides`]: its validation and its located errors
//! are the scenario's, at the keyword that set the key. [`EnvConfig::set`] takes the keywords
//! of the Python interface ([`Task::keywords`] lists the scenario keys each sets; a dotted key
//! is an override as it stands); the environment's own settings ([`EnvSettings`]: the action
//! interface and its scales, the reward's weights, the observed trunks, the initial swing) are
//! typed fields.

use nalgebra::{Vector2, Vector3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::env::action::{ActionInterface, ActionScales};
use crate::env::error::{EnvError, setting};
use crate::env::reward::RewardWeights;
use crate::error::ScenarioError;
use crate::scenario::{ReferenceSpec, Scenario};

/// Which task an environment poses: its scenario file, its keywords, its defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Fly a straight line through a seeded random forest to a target
    /// (`scenarios/tasks/forest.toml`).
    Forest,
    /// Hold a point while the load, released from a swing, settles (the paper's
    /// load-stabilisation test; `scenarios/tasks/hover.toml`).
    Hover,
}

/// How a keyword's value becomes a scenario key's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyValue {
    /// The number as given.
    Number,
    /// Half the number, negated (the forest's side at −y of a width).
    MinusHalf,
    /// Half the number (the forest's side at +y).
    Half,
    /// The number plus [`LINE_OVERHANG`] (the line's end past a forest of that length).
    PastTheForest,
    /// A flag: true or false, 1 or 0.
    Flag,
    /// A name, as given.
    Name,
}

/// The line of the forest task starts and ends this far outside the forest, m (as
/// `scenarios/tasks/forest.toml` has it: the forest from x = 0 to 30, the line from −3 to 33).
pub const LINE_OVERHANG: f64 = 3.0;

/// Each scenario keyword of both tasks and the keys it sets.
const COMMON: [(&str, &[(&str, KeyValue)]); 8] = [
    ("load_mass", &[("load.mass", KeyValue::Number)]),
    ("cable_length", &[("load.cable_length", KeyValue::Number)]),
    ("physics_dt", &[("physics.dt", KeyValue::Number)]),
    ("control_rate_hz", &[("controller.rate_hz", KeyValue::Number)]),
    ("time_limit_s", &[("duration_s", KeyValue::Number)]),
    ("swing_damping", &[("controller.pfl.swing_feedback", KeyValue::Flag)]),
    ("sensing_range", &[("avoidance.sensing_range", KeyValue::Number)]),
    ("avoidance", &[("avoidance.kind", KeyValue::Name)]),
];

/// The forest task's own scenario keywords.
const FOREST: [(&str, &[(&str, KeyValue)]); 8] = [
    ("cruise_height", &[("mission.cruise_height", KeyValue::Number), ("initial.position[2]", KeyValue::Number)]),
    ("forward_speed", &[("mission.forward_speed", KeyValue::Number)]),
    ("arrival_tolerance", &[("success.arrival_tolerance", KeyValue::Number)]),
    ("arrival_speed", &[("success.arrival_speed", KeyValue::Number)]),
    ("length", &[("forest.area_max[0]", KeyValue::Number), ("mission.target[0]", KeyValue::PastTheForest)]),
    ("width", &[("forest.area_min[1]", KeyValue::MinusHalf), ("forest.area_max[1]", KeyValue::Half)]),
    ("density_per_ha", &[("forest.density_per_ha", KeyValue::Number)]),
    ("min_gap", &[("forest.min_gap", KeyValue::Number)]),
];

/// The hover task's own scenario keywords.
const HOVER: [(&str, &[(&str, KeyValue)]); 1] =
    [("cruise_height", &[("hover.position[2]", KeyValue::Number), ("initial.position[2]", KeyValue::Number)])];

/// The environment's own keywords, beside the reward's weights ([`RewardWeights::keywords`]).
const ENV_KEYWORDS: [&str; 7] = [
    "action",
    "max_horizontal_acceleration",
    "max_vertical_acceleration",
    "thrust_range",
    "max_tilt_deg",
    "nearest_trunks",
    "initial_swing_deg",
];

impl Task {
    /// Every task, by its name.
    pub const NAMES: [(&'static str, Self); 2] = [("forest", Self::Forest), ("hover", Self::Hover)];

    /// The task by its name (`forest`, `hover`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::NAMES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }

    /// The task's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Forest => "forest",
            Self::Hover => "hover",
        }
    }

    /// The task's scenario file, as the repository has it (embedded: the library needs no file).
    pub fn file(self) -> &'static str {
        match self {
            Self::Forest => "scenarios/tasks/forest.toml",
            Self::Hover => "scenarios/tasks/hover.toml",
        }
    }

    /// The text of the task's scenario file.
    pub fn scenario_text(self) -> &'static str {
        match self {
            Self::Forest => include_str!("../../../../scenarios/tasks/forest.toml"),
            Self::Hover => include_str!("../../../../scenarios/tasks/hover.toml"),
        }
    }

    /// The task's scenario as its file has it (errors name the file).
    pub fn scenario(self) -> Result<Scenario, ScenarioError> {
        Scenario::from_toml_named(self.scenario_text(), &format!("<{} task: {}>", self.name(), self.file()))
    }

    /// Each scenario keyword of the task and the keys it sets (how each key's value follows
    /// from the keyword's).
    pub fn keywords(self) -> impl Iterator<Item = (&'static str, &'static [(&'static str, KeyValue)])> {
        let own: &[(&str, &[(&str, KeyValue)])] = match self {
            Self::Forest => &FOREST,
            Self::Hover => &HOVER,
        };
        own.iter().chain(COMMON.iter()).copied()
    }

    /// The environment's own settings for this task: an initial swing of up to 30° for the
    /// hover task, none for the forest task.
    pub fn settings(self) -> EnvSettings {
        let initial_swing_deg = match self {
            Self::Forest => 0.0,
            Self::Hover => 30.0,
        };
        EnvSettings { initial_swing_deg, ..EnvSettings::default() }
    }
}

/// The environment's own settings: what is no scenario parameter. SI units but for angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSettings {
    /// What the action is.
    pub action: ActionInterface,
    /// What a full action commands.
    pub scales: ActionScales,
    /// The reward's weights.
    pub weights: RewardWeights,
    /// Trunks in the observation.
    pub nearest_trunks: usize,
    /// Largest initial load angle about each axis, drawn per episode, degrees (0: the
    /// scenario's own).
    pub initial_swing_deg: f64,
}

impl Default for EnvSettings {
    fn default() -> Self {
        Self {
            action: ActionInterface::default(),
            scales: ActionScales::default(),
            weights: RewardWeights::default(),
            nearest_trunks: 8,
            initial_swing_deg: 0.0,
        }
    }
}

impl EnvSettings {
    /// The most trunks an observation holds.
    pub const MAX_NEAREST_TRUNKS: usize = 64;

    /// Checks the ranges; an error names the keyword.
    pub fn validate(&self) -> Result<(), EnvError> {
        self.scales.validate()?;
        self.weights.validate()?;
        if self.nearest_trunks > Self::MAX_NEAREST_TRUNKS {
            return Err(setting("nearest_trunks", format!("= {}: at most 64", self.nearest_trunks)));
        }
        if !(0.0..90.0).contains(&self.initial_swing_deg) {
            return Err(setting("initial_swing_deg", format!("= {}: must lie in [0, 90)", self.initial_swing_deg)));
        }
        Ok(())
    }

    /// Sets the setting `keyword` to `value`; false if no setting of the environment has that
    /// keyword.
    pub(crate) fn set(&mut self, keyword: &str, value: &toml::Value) -> Result<bool, EnvError> {
        match keyword {
            "action" => {
                let interface = value.as_str().and_then(ActionInterface::from_name);
                self.action = interface.ok_or_else(|| {
                    setting(keyword, format!("= {value}: one of acceleration, attitude, rotor_forces, scenario"))
                })?;
            }
            "nearest_trunks" => {
                let n = number(keyword, value)?;
                if !(n >= 0.0 && n.fract() == 0.0 && n <= Self::MAX_NEAREST_TRUNKS as f64) {
                    return Err(setting(keyword, format!("= {value}: needs a whole number from 0 to 64")));
                }
                self.nearest_trunks = n as usize;
            }
            "initial_swing_deg" => self.initial_swing_deg = number(keyword, value)?,
            "max_horizontal_acceleration" => self.scales.max_horizontal_acceleration = number(keyword, value)?,
            "max_vertical_acceleration" => self.scales.max_vertical_acceleration = number(keyword, value)?,
            "thrust_range" => self.scales.thrust_range = number(keyword, value)?,
            "max_tilt_deg" => self.scales.max_tilt_deg = number(keyword, value)?,
            _ => match self.weights.keywords().into_iter().find(|(k, _)| *k == keyword) {
                Some((_, weight)) => *weight = number(keyword, value)?,
                None => return Ok(false),
            },
        }
        Ok(true)
    }
}

/// A setting of the task's scenario: the keys it sets, and how it was given (what its errors
/// name).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSetting {
    /// As given: `load_mass=0.1`, or a dotted key as it stands (`mission.forward_acceleration=0.5`).
    pub given: String,
    /// The dotted keys and their values, applied in order.
    pub keys: Vec<(String, toml::Value)>,
}

/// Settings of an environment: the task, the overrides of its scenario, the environment's own.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// The task.
    pub task: Task,
    /// The environment's own settings.
    pub settings: EnvSettings,
    /// Overrides of the task's scenario, in the order given (a later one wins).
    pub scenario: Vec<ScenarioSetting>,
}

impl EnvConfig {
    /// The task's settings: its scenario as its file has it, the environment's defaults.
    pub fn new(task: Task) -> Self {
        Self { task, settings: task.settings(), scenario: Vec::new() }
    }

    /// The forest task's defaults: 30 m of forest at 400 trunks/ha, 1 m/s, cable l1.
    pub fn forest() -> Self {
        Self::new(Task::Forest)
    }

    /// The hover task's defaults: hold 1.5 m while the load settles from up to 30°, 15 s.
    pub fn hover() -> Self {
        Self::new(Task::Hover)
    }

    /// Numbers in one observation.
    pub fn observation_size(&self) -> usize {
        19 + 4 * self.settings.nearest_trunks
    }

    /// Sets `keyword` to `value`, as the Python environments' keywords do: a setting of the
    /// environment ([`EnvSettings`]: `action`, `nearest_trunks`, `reward_progress`, …), a
    /// keyword of the task's scenario (`load_mass` sets `load.mass`: [`Task::keywords`]), or a
    /// key of the scenario as it stands: dotted (`mission.forward_acceleration`), or one of the
    /// file's top level that is no keyword (`obstacles`, `duration_s`). A scenario
    /// setting is checked by the scenario, when the environment is built; the environment's
    /// own by [`EnvSettings::validate`]. Fails on an unknown keyword, one of the other task,
    /// or a value of the wrong kind.
    pub fn set(&mut self, keyword: &str, value: impl Into<toml::Value>) -> Result<(), EnvError> {
        let value = value.into();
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
        let other = Task::NAMES.iter().map(|(_, t)| *t).find(|t| t.keywords().any(|(k, _)| k == keyword));
        if let Some(other) = other {
            return setting(
                keyword,
                format!("a setting of the {} task, not of the {} task", other.name(), self.task.name()),
            );
        }
        let mut weights = RewardWeights::default();
        let mut known: Vec<&str> = ENV_KEYWORDS.to_vec();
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

    /// The task's scenario with the settings: its file, the action interface's needs
    /// ([`ActionInterface::scenario_overrides`]), then the overrides in order. An error at a
    /// key a setting set names the setting as given (`load_mass=nan`); one at a key no setting
    /// set, which the settings brought about (the task's file is valid alone), names them all.
    pub fn scenario(&self) -> Result<Scenario, EnvError> {
        let file = self.task.scenario()?;
        let own = self.settings.action.scenario_overrides();
        let settings = self.scenario.iter().flat_map(|s| s.keys.iter().map(|(k, v)| (k.as_str(), v.clone())));
        file.with_overrides(own.into_iter().chain(settings)).map_err(|e| self.at_the_settings(e))
    }

    /// A scenario error after the settings, put at the settings as given.
    pub(crate) fn at_the_settings(&self, error: ScenarioError) -> EnvError {
        at_the_settings(&self.scenario, error)
    }

    /// An episode's draws from the environment's random stream: the seed of its random
    /// streams, and the scenario keys it sets (the forest task's forest seed; the initial
    /// swing, uniform in ± `initial_swing_deg` about each axis, when that is above 0).
    pub(crate) fn draw(&self, rng: &mut ChaCha8Rng) -> (u64, Vec<(&'static str, toml::Value)>) {
        let seed: u64 = rng.random();
        let mut keys = Vec::new();
        if self.task == Task::Forest {
            keys.push(("forest.seed", toml::Value::Integer((seed >> 1) as i64)));
        }
        let max = self.settings.initial_swing_deg;
        if max > 0.0 {
            let theta = rng.random_range(-max..=max);
            let phi = rng.random_range(-max..=max);
            keys.push(("initial.load_angles_deg", toml::Value::Array(vec![theta.into(), phi.into()])));
        }
        (seed, keys)
    }
}

/// `keyword = value` as a setting of a task's scenario: a dotted key as it stands
/// (`mission.forward_acceleration`), one of the task's `keywords` (the keys it sets, each
/// value from the keyword's), or a key of the top level of the task's `file` (its text) that is
/// no keyword, as it stands (`obstacles`, `duration_s`). None if it is none of them; fails on a
/// value of the wrong kind for a keyword.
pub(crate) fn scenario_setting<'k>(
    keyword: &str,
    value: &toml::Value,
    mut keywords: impl Iterator<Item = (&'k str, &'k [(&'k str, KeyValue)])>,
    file: &str,
) -> Result<Option<ScenarioSetting>, EnvError> {
    let given = format!("{keyword}={value}");
    let as_it_stands =
        || Some(ScenarioSetting { given: given.clone(), keys: vec![(keyword.to_string(), value.clone())] });
    if keyword.contains(['.', '[']) {
        return Ok(as_it_stands());
    }
    let Some((_, keys)) = keywords.find(|(k, _)| *k == keyword) else {
        let top_level = toml::from_str::<toml::Table>(file).is_ok_and(|t| t.contains_key(keyword));
        return Ok(if top_level { as_it_stands() } else { None });
    };
    let keys = keys
        .iter()
        .map(|&(key, how)| Ok((key.to_string(), key_value(keyword, value, how)?)))
        .collect::<Result<_, EnvError>>()?;
    Ok(Some(ScenarioSetting { given, keys }))
}

/// A scenario error after `settings`, put at the settings as given: at the one that set its
/// key (`load_mass=nan`), or, at a key none set, at them all (`with load_mass=0.1, …`).
pub(crate) fn at_the_settings(settings: &[ScenarioSetting], mut error: ScenarioError) -> EnvError {
    match &error.assignment {
        Some(assignment) => {
            let set = |s: &&ScenarioSetting| s.keys.iter().any(|(k, v)| format!("{k}={v}") == *assignment);
            if let Some(s) = settings.iter().rev().find(set) {
                error.assignment = Some(s.given.clone());
            }
        }
        None if !settings.is_empty() => {
            let given: Vec<&str> = settings.iter().map(|s| s.given.as_str()).collect();
            error.assignment = Some(format!("with {}", given.join(", ")));
        }
        None => {}
    }
    error.into()
}

/// A keyword's value as a number (an integer or a float).
pub(crate) fn number(keyword: &str, value: &toml::Value) -> Result<f64, EnvError> {
    match value {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(setting(keyword, format!("= {other}: takes a number"))),
    }
}

/// The value a keyword gives one of its scenario keys.
pub(crate) fn key_value(keyword: &str, value: &toml::Value, how: KeyValue) -> Result<toml::Value, EnvError> {
    Ok(match how {
        KeyValue::Number => number(keyword, value)?.into(),
        KeyValue::MinusHalf => (-0.5 * number(keyword, value)?).into(),
        KeyValue::Half => (0.5 * number(keyword, value)?).into(),
        KeyValue::PastTheForest => (number(keyword, value)? + LINE_OVERHANG).into(),
        KeyValue::Flag => match value {
            toml::Value::Boolean(b) => (*b).into(),
            _ => match number(keyword, value) {
                Ok(0.0) => false.into(),
                Ok(1.0) => true.into(),
                _ => return Err(setting(keyword, format!("= {value}: 0 (off) or 1 (on)"))),
            },
        },
        KeyValue::Name => match value {
            toml::Value::String(_) => value.clone(),
            other => return Err(setting(keyword, format!("= {other}: takes a name"))),
        },
    })
}

/// Where an episode flies to, and the task's own bound on where it may fly (beside the run's
/// rules, which have none: leaving the area ends the episode, not the run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Goal {
    /// A mission's line: the forest task.
    Line {
        /// Where the line starts (x, y), m.
        start: Vector2<f64>,
        /// The target at the cruise height, m.
        target: Vector3<f64>,
        /// The line's length, start to target, m (what the progress term divides).
        length: f64,
        /// The area: within 5 m of the line's ends along x, within 3 m of the forest's sides
        /// (y), below 5 m above the cruise height, m.
        x: (f64, f64),
        /// See `x`.
        y: (f64, f64),
        /// See `x`.
        z_max: f64,
    },
    /// A hover's point, and the radius of the area around it, m.
    Point {
        /// The point to hold, m.
        position: Vector3<f64>,
        /// Radius of the area, m.
        radius: f64,
    },
}

impl Goal {
    /// Margin beyond the forest's sides beyond which the forest task's vehicle has left the
    /// area, m.
    const SIDE_MARGIN: f64 = 3.0;
    /// Margin beyond the line's ends, m.
    const END_MARGIN: f64 = 5.0;
    /// Height above the cruise height, m.
    const CEILING: f64 = 5.0;
    /// Distance from the hover point beyond which the hover task's vehicle has left the area, m.
    const HOVER_RADIUS: f64 = 10.0;

    /// The goal of `scenario`: its mission's line (the forest's sides from its `[forest]`, the
    /// line's if it has none), or its hover point. The line runs along +x: the progress term
    /// and the area are measured along x (a line of another direction is an error at
    /// `mission.target`).
    pub(crate) fn of(scenario: &Scenario) -> Result<Self, EnvError> {
        let mission = match scenario.reference() {
            ReferenceSpec::Hover(h) => return Ok(Self::Point { position: h.position, radius: Self::HOVER_RADIUS }),
            ReferenceSpec::Mission(m) => m.params(),
        };
        let (start, target) = (mission.start, Vector3::new(mission.target.x, mission.target.y, mission.cruise_height));
        if !(target.y == start.y && target.x > start.x) {
            return Err(setting("mission.target", "the task's line runs along +x from mission.start"));
        }
        // The file as written: the forest's area is no part of the validated scenario.
        let raw: crate::scenario::schema::RawScenario = toml::from_str(scenario.source())
            .map_err(|e| setting("task", format!("the scenario's text no longer parses: {e}")))?;
        let (y_min, y_max) = raw.forest.map_or((start.y, start.y), |f| (f.area_min.y, f.area_max.y));
        Ok(Self::Line {
            start,
            target,
            length: (target.xy() - start).norm().max(1e-9),
            x: (start.x - Self::END_MARGIN, target.x + Self::END_MARGIN),
            y: (y_min - Self::SIDE_MARGIN, y_max + Self::SIDE_MARGIN),
            z_max: mission.cruise_height + Self::CEILING,
        })
    }

    /// What the observation's target-minus-position points to, m.
    pub(crate) fn target(&self) -> Vector3<f64> {
        match *self {
            Self::Line { target, .. } => target,
            Self::Point { position, .. } => position,
        }
    }

    /// Whether `position` (m) has left the area.
    pub(crate) fn left(&self, position: &Vector3<f64>) -> bool {
        match *self {
            Self::Line { x, y, z_max, .. } => {
                position.y < y.0 || position.y > y.1 || position.z > z_max || position.x < x.0 || position.x > x.1
            }
            Self::Point { position: point, radius } => (position - point).norm() > radius,
        }
    }
}
