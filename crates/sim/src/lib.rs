//! # slung-sim
//!
//! slung as a library, from scenario file to mission summary: what the `slung` command line
//! does, without the command line. Units are SI (m, s, kg, N, rad; the summary gives angles in
//! degrees, as its field names say); the world frame is z up.
//!
//! - [`Scenario`]: a TOML scenario parsed ([`schema`]: the raw layer, `deny_unknown_fields`)
//!   and validated once, holding what it built (forest, controller, mission). Errors are
//!   [`ScenarioError`]s naming file, line, column and key.
//! - [`Simulation`]: one run of a scenario, a builder (`.seed(7)`, `.log("run.mcap")`,
//!   `.observer(&mut mine)`) whose `run` returns the [`Summary`] with its [`Outcome`].
//! - The observers a run is made of, usable on their own: [`MissionMetrics`],
//!   [`CableEvents`], [`ContactStop`], and the [`McapRecorder`] log.
//! - [`StateMessage`]: the logged state, whose one definition gives the CSV columns too.
//! - [`Batch`]: many variations of a scenario in parallel, seeded per replicate ([`seeds`]).
//! - [`env`](mod@env): learning environments stepped one controller period at a time (the core of the
//!   Python package's Gymnasium environments), with a top-view [`render`].
//!
//! ```
//! let scenario = slung_sim::Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp2.toml"))?;
//! let summary = scenario.simulation().seed(7).run()?;
//! assert_eq!(summary.outcome, slung_sim::Outcome::Delivered);
//! assert!(summary.min_clearance_vehicle.unwrap() > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod batch;
mod clearance;
mod contact;
mod contact_cases;
pub mod env;
mod error;
mod events;
mod field;
mod location;
mod metrics;
mod outcome;
pub mod overrides;
mod reading;
mod recorder;
pub mod render;
mod scenario;
mod scene;
pub mod schema;
pub mod seeds;
mod simulation;
mod state;
mod summary;
mod trace;
mod validate;
mod wire;

pub use batch::{Batch, BatchSpec, Draw, POINT, Point, Row};
pub use clearance::{CLEARANCE_FIELDS, CLEARANCE_SCHEMA_NAME, CLEARANCE_TOPIC, ClearanceMessage};
pub use contact::{ContactStop, HARD_LANDING_SPEED, MONITOR_RANGE};
pub use contact_cases::{
    ContactCase, ContactKind, LATE_S, NARROW_GAP, Sample, WALL_AHEAD, WALL_COUNT, WALL_HALF_WIDTH, classify,
};
pub use error::{Location, ScenarioError, SimError};
pub use events::{CableEvents, CableSummary, EventDetector, EventKind, EventMessage};
pub use field::FieldAdapter;
pub use metrics::{Line, MissionMetrics, SETTLING_THRESHOLDS_DEG};
pub use outcome::{Delivery, LoopEnd, Outcome, judge};
pub use reading::{LogError, LogFile, Recovered, recover};
pub use recorder::{EVENT_TOPIC, McapRecorder, RecorderSetup, SCENE_TOPIC, STATE_TOPIC, TF_TOPIC, temporary_path};
pub use scenario::{ControllerSpec, ReferenceSpec, Scenario};
pub use scene::{MAX_DRAWN_OBSTACLES, nanos};
pub use schema::{ControllerKind, ControllerModel, LogCompression, LogEncoding, LogSettings, SuccessCriteria};
pub use simulation::{Run, Simulation};
pub use state::{
    STATE_COLUMN_COUNT, STATE_COLUMN_DOCS, STATE_COLUMNS, STATE_FIELD_NUMBERS, StateMessage, StateSample, steps_between,
};
pub use summary::{PlannerSummary, Summary};
pub use trace::Trace;
pub use wire::STATE_SCHEMA_NAME;
