//! The scenario: the file as written ([`schema`], serde types with `deny_unknown_fields`), its
//! one validation into a [`Scenario`] (ranges, finiteness, geometry; everything a run needs
//! built once: [`Scenario::from_path`], [`Scenario::from_toml`]), errors located at file, line
//! and key, and dotted-key [`overrides`].

mod build;
mod faults;
pub mod overrides;
mod problem;
pub mod release;
pub mod schema;
pub mod team;
mod validate;

use slung_avoidance::{BodyGeometry, FieldParams, Forest, LidarParams, Obstacle};
use slung_control::{
    ClosedLoop, Controller, GeometricController, Hover, LoadGeometricController, Mission, OpenLoopController,
    PflController, Reference, SensorParams, Timing,
};
use slung_dynamics::{Integrator, State, SystemParams, WindParams};

use crate::scenario::release::ReleaseSpec;
use crate::scenario::schema::{LogSettings, SuccessCriteria};
use crate::scenario::team::TeamSpec;

/// What the vehicle is asked to do.
#[derive(Debug, Clone)]
#[expect(clippy::large_enum_variant, reason = "one per scenario: boxing would buy nothing")]
pub enum ReferenceSpec {
    /// The paper's mission: take off, fly the line at constant speed, hold (and land).
    Mission(Mission),
    /// Hold a point and a yaw.
    Hover(Hover),
}

impl ReferenceSpec {
    /// The reference as the closed loop samples it.
    pub fn as_reference(&self) -> &dyn Reference {
        match self {
            Self::Mission(m) => m,
            Self::Hover(h) => h,
        }
    }
}

/// The controller, built and ready to fly (each run flies a fresh copy).
#[derive(Debug, Clone)]
pub enum ControllerSpec {
    /// The paper's partial-feedback-linearization controller.
    Pfl(PflController),
    /// The geometric SE(3) baseline.
    Geometric(GeometricController),
    /// Geometric control of the load through the cable direction.
    LoadGeometric(LoadGeometricController),
    /// A replayed schedule of rotor commands.
    OpenLoop(OpenLoopController),
}

impl ControllerSpec {
    /// A fresh copy of the controller, boxed (each run flies its own).
    pub fn boxed(&self) -> Box<dyn Controller + Send + Sync> {
        match self {
            Self::Pfl(c) => Box::new(c.clone()),
            Self::Geometric(c) => Box::new(c.clone()),
            Self::LoadGeometric(c) => Box::new(c.clone()),
            Self::OpenLoop(c) => Box::new(c.clone()),
        }
    }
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
    /// The plant's loop (model, rotors, integrator, timing), calm: each run adds its gusts.
    pub(crate) closed_loop: ClosedLoop,
    pub(crate) field: FieldParams,
    pub(crate) forest: std::sync::Arc<Forest>,
    pub(crate) sensor: SensorParams,
    pub(crate) log: LogSettings,
    pub(crate) bodies: BodyGeometry,
    pub(crate) success: SuccessCriteria,
    pub(crate) wind: WindParams,
    pub(crate) lidar: Option<LidarParams>,
    pub(crate) release: Option<ReleaseSpec>,
    /// Several vehicles carrying the load (`[[vehicles]]`); the single-vehicle parts above then
    /// describe the team's first vehicle alone with the load, as its shared tables were checked.
    pub(crate) team: Option<std::sync::Arc<TeamSpec>>,
    pub(crate) source: String,
    /// The file it was read from and that file's text, kept through
    /// [`Scenario::with_overrides`] (whose `source` is the text re-serialised with the
    /// overrides): an error after overrides is located in the file the user wrote.
    pub(crate) origin: std::sync::Arc<Origin>,
}

/// Where a scenario was read from: the file as errors name it, and its text as written.
#[derive(Debug, Default)]
pub(crate) struct Origin {
    pub(crate) file: String,
    pub(crate) text: String,
}

impl Scenario {
    /// The same scenario with another default seed (the one [`Scenario::simulation`] starts from).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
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
        self.closed_loop.integrator()
    }

    /// Settings of the avoidance field.
    pub fn field(&self) -> &FieldParams {
        &self.field
    }

    /// Every obstacle (listed and generated), indexed for queries.
    pub fn forest(&self) -> &Forest {
        &self.forest
    }

    /// The forest, shared: what the observers and adapters of a run hold ([`FieldAdapter`](crate::run::field::FieldAdapter),
    /// [`crate::ContactStop`]).
    pub fn shared_forest(&self) -> &std::sync::Arc<Forest> {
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

    /// The load's release, if the scenario lets it go.
    pub fn release(&self) -> Option<&ReleaseSpec> {
        self.release.as_ref()
    }

    /// The team, for a scenario of several vehicles (`[[vehicles]]`): a run then flies it, and
    /// the single-vehicle accessors describe its first vehicle alone with the load.
    pub fn team(&self) -> Option<&TeamSpec> {
        self.team.as_deref()
    }

    /// The TOML text it came from (embedded in logs).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The ground, if modelled (`[ground]`).
    pub fn ground(&self) -> Option<slung_dynamics::GroundParams> {
        self.params.ground
    }

    /// Whether a run has cable, ground or fault events: its cable can go slack, it has a
    /// ground, or something breaks.
    pub fn has_cable_events(&self) -> bool {
        self.params.load.cable.can_go_slack() || self.params.ground.is_some() || !self.faults().is_empty()
    }

    /// What breaks during the run (`[[faults]]`).
    pub fn faults(&self) -> &[slung_control::InjectedFault] {
        match &self.team {
            Some(team) => team.closed_loop.faults(),
            None => self.closed_loop.faults(),
        }
    }

    /// Whether the mission lands at the target.
    pub fn lands(&self) -> bool {
        self.mission().is_some_and(|m| m.params().land)
    }
}
