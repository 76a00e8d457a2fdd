//! The validated scenario: everything a run needs, built and checked once from a TOML file.
//! [`Scenario::from_path`] and [`Scenario::from_toml`] parse the raw layer
//! ([`crate::schema`]), then one conversion validates it ([`crate::validate`]) with errors that
//! name the file, line, column and key.

use std::path::Path;

use slung_avoidance::{BodyGeometry, FieldParams, Forest, LidarParams, Obstacle};
use slung_control::{GeometricController, Hover, Mission, OpenLoopController, PflController, SensorParams, Timing};
use slung_dynamics::{Integrator, State, SystemParams, WindParams};

use crate::location::path_at;
use crate::schema::{LogSettings, RawScenario, SuccessCriteria};
use crate::{ScenarioError, Simulation};

/// What the vehicle is asked to do.
#[derive(Debug, Clone)]
#[expect(clippy::large_enum_variant, reason = "one per scenario: boxing would buy nothing")]
pub enum ReferenceSpec {
    /// The paper's mission: take off, fly the line at constant speed, hold (and land).
    Mission(Mission),
    /// Hold a point and a yaw.
    Hover(Hover),
}

/// The controller, built and ready to fly (each run flies a fresh copy).
#[derive(Debug, Clone)]
pub enum ControllerSpec {
    /// The paper's partial-feedback-linearization controller.
    Pfl(PflController),
    /// The geometric SE(3) baseline.
    Geometric(GeometricController),
    /// A replayed schedule of rotor commands.
    OpenLoop(OpenLoopController),
}

/// A validated scenario, ready to run. It is immutable: what it holds was checked together
/// (the start outside every trunk, the physics step within the controller period, …), so a
/// variation goes through [`Scenario::with_overrides`], which checks it again.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) seed: u64,
    pub(crate) params: SystemParams,
    pub(crate) initial: State,
    pub(crate) reference: ReferenceSpec,
    pub(crate) controller: ControllerSpec,
    pub(crate) timing: Timing,
    pub(crate) integrator: Integrator,
    pub(crate) field: FieldParams,
    pub(crate) forest: std::sync::Arc<Forest>,
    pub(crate) sensor: SensorParams,
    pub(crate) log: LogSettings,
    pub(crate) bodies: BodyGeometry,
    pub(crate) success: SuccessCriteria,
    pub(crate) wind: WindParams,
    pub(crate) lidar: Option<LidarParams>,
    pub(crate) source: String,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let source = std::fs::read_to_string(path).map_err(|e| ScenarioError::unreadable(&file, &e))?;
        Self::from_toml_named(&source, &file)
    }

    /// Validates scenario text (errors name it `<toml>`).
    pub fn from_toml(source: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_named(source, "<toml>")
    }

    /// Validates scenario text; `file` names it in errors.
    pub fn from_toml_named(source: &str, file: &str) -> Result<Self, ScenarioError> {
        let raw: RawScenario = toml::from_str(source).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let key = if span.is_empty() { None } else { path_at(source, &span) };
            ScenarioError::at(file, source, span.start, key, e.message().trim().to_string())
        })?;
        raw.validate(source).map_err(|p| {
            let span = crate::location::span_of(source, &p.key).unwrap_or(0..0);
            ScenarioError::at(file, source, span.start, Some(p.key), p.message)
        })
    }

    /// This scenario with some keys set to other values, validated again. Keys are dotted
    /// paths as in batch files (`mission.forward_speed`, `load.mass`); tables on the way are
    /// created. Errors name this scenario and the key.
    pub fn with_overrides<'k>(
        &self,
        overrides: impl IntoIterator<Item = (&'k str, toml::Value)>,
    ) -> Result<Self, ScenarioError> {
        let file = format!("{} (with overrides)", self.name);
        let fail = |key: &str, message: String| ScenarioError {
            file: file.clone(),
            location: None,
            key: Some(key.to_string()),
            message,
        };
        let mut table: toml::Table =
            toml::from_str(&self.source).map_err(|e| fail("", format!("the scenario text no longer parses: {e}")))?;
        for (key, value) in overrides {
            crate::overrides::set(&mut table, key, value).map_err(|message| fail(key, message))?;
        }
        let text = toml::to_string(&table).map_err(|e| fail("", e.to_string()))?;
        Self::from_toml_named(&text, &file)
    }

    /// The same scenario with another default seed (the one [`Scenario::simulation`] starts from).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// A run of this scenario, to configure and start with [`Simulation::run`].
    pub fn simulation(&self) -> Simulation<'_> {
        Simulation::new(self)
    }

    /// Short name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// What the scenario shows, in words.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The default seed of a run's random streams (sensor noise, gusts, LIDAR noise).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Physical parameters of the plant.
    pub fn params(&self) -> &SystemParams {
        &self.params
    }

    /// State at t = 0.
    pub fn initial(&self) -> &State {
        &self.initial
    }

    /// What the vehicle is asked to do.
    pub fn reference(&self) -> &ReferenceSpec {
        &self.reference
    }

    /// The mission, if the scenario flies one.
    pub fn mission(&self) -> Option<&Mission> {
        match &self.reference {
            ReferenceSpec::Mission(m) => Some(m),
            ReferenceSpec::Hover(_) => None,
        }
    }

    /// The controller as built.
    pub fn controller(&self) -> &ControllerSpec {
        &self.controller
    }

    /// Physics step, controller period and duration.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// Integration method.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Settings of the avoidance field.
    pub fn field(&self) -> &FieldParams {
        &self.field
    }

    /// Every obstacle (listed and generated), indexed for queries.
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// Every obstacle (listed and generated), in the forest's canonical order.
    pub fn obstacles(&self) -> &[Obstacle] {
        self.forest.obstacles()
    }

    /// The sensor model.
    pub fn sensor(&self) -> &SensorParams {
        &self.sensor
    }

    /// What the log records and how often.
    pub fn log(&self) -> &LogSettings {
        &self.log
    }

    /// Sizes of vehicle and load for the clearance checks.
    pub fn bodies(&self) -> &BodyGeometry {
        &self.bodies
    }

    /// When the mission counts as delivered.
    pub fn success(&self) -> &SuccessCriteria {
        &self.success
    }

    /// The wind (calm by default).
    pub fn wind(&self) -> &WindParams {
        &self.wind
    }

    /// The LIDAR, when the field sees only the trunks it detects.
    pub fn lidar(&self) -> Option<&LidarParams> {
        self.lidar.as_ref()
    }

    /// The TOML text it came from (embedded in logs).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Whether the mission lands at the target.
    pub fn lands(&self) -> bool {
        self.mission().is_some_and(|m| m.params().land)
    }
}
