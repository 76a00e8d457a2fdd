//! # slung-sim
//!
//! slung as a library, from scenario file to mission summary: what the `slung` command line
//! does, without the command line. Units are SI (m, s, kg, N, rad; the summary gives angles in
//! degrees, as its field names say); the world frame is z up.
//!
//! - [`Scenario`]: a TOML scenario parsed (the raw layer, [`scenario::schema`]:
//!   `deny_unknown_fields`) and validated once, holding what it built (forest, controller,
//!   mission). Errors are [`ScenarioError`]s naming file, line, column and key.
//! - [`Simulation`]: one run of a scenario, a builder (`.seed(7)`, `.log("run.mcap")`,
//!   `.observer(&mut mine)`) whose `run` returns the [`Summary`] with its [`Outcome`]; it flies
//!   a [`Run`], which a caller may also step itself.
//! - The observers a run is made of, usable on their own: [`MissionMetrics`],
//!   [`CableEvents`], [`ContactStop`], and the [`McapRecorder`] log, read back by [`LogFile`].
//! - [`StateMessage`]: the logged state, whose one definition gives the CSV columns too.
//! - [`Batch`]: many variations of a scenario in parallel, seeded per replicate
//!   ([`run::seeds`]).
//! - [`env`](mod@env): learning environments, a task's scenario flown one controller period
//!   at a time (the core of the Python package's Gymnasium environments).
//!
//! The modules group the rest by concern: [`scenario`] (the file, its validation, overrides),
//! [`run`] (the run, its observers, outcome rules and summary), [`log`] (recording, encoding,
//! reading), [`batch`], [`env`](mod@env), and [`contact_cases`] (why runs touch trunks).
//!
//! ```
//! let scenario = slung_sim::Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp2.toml"))?;
//! let summary = scenario.simulation().seed(7).run()?;
//! assert_eq!(summary.outcome, slung_sim::Outcome::Delivered);
//! assert!(summary.clearance.min_clearance_vehicle.unwrap() > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod batch;
pub mod contact_cases;
pub mod env;
mod error;
mod location;
pub mod log;
pub mod run;
pub mod scenario;
mod simulation;

pub use batch::{Batch, BatchSpec, Row};
pub use error::{Location, ScenarioError, SimError};
pub use log::reading::{LogError, LogFile, recover};
pub use log::recorder::McapRecorder;
pub use log::state::StateMessage;
pub use run::contact::ContactStop;
pub use run::events::CableEvents;
pub use run::flight::Run;
pub use run::metrics::MissionMetrics;
pub use run::outcome::Outcome;
pub use run::summary::Summary;
pub use scenario::Scenario;
pub use simulation::Simulation;
