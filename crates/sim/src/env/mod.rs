//! Learning environments: a policy flies the vehicle one controller period at a time while
//! the physics runs at its own step below. This is the stepping core of the Python package's
//! Gymnasium environments (`slung/Forest-v0`, `slung/Hover-v0`), in Rust so that one step
//! costs microseconds; a Rust learner can use it directly.
//!
//! The environment is a thin layer over a scenario. A [`task`] is a scenario file
//! (`scenarios/tasks/forest.toml`, `hover.toml`, embedded) plus the settings, each a scenario
//! override by dotted key through [`Scenario::with_overrides`](crate::Scenario::with_overrides)
//! (`load_mass` sets `load.mass`: [`Task::keywords`]) or one of the environment's own
//! ([`EnvSettings`]); each episode is a [`Run`](crate::run::flight::Run) of it with the
//! episode's draws (a new forest or initial swing), and the run's rules end it: the contact
//! stop, divergence, the duration, and delivery as [`judge`](crate::run::outcome::judge) has
//! it ([`episode`]). The [`action`] interface is a controller that the policy's action sets
//! before each control period; the [`observation`] and the [`reward`] read the run's state.
//!
//! A team (`slung/TeamHover-v0`, `slung/TeamTransport-v0`, and PettingZoo's parallel
//! environments over them) is the same layer over a team's scenario: a [`team_task`] is a
//! `[[vehicles]]` scenario file plus the settings and a start drawn per episode, each episode
//! a `Run` of the team's plant through the same loop ([`TeamEnvCore`]), every vehicle an
//! agent acting through one vehicle's interfaces ([`team_action`]), observing itself, its
//! cable, the load, the others and the target ([`team_observation`]), rewarded by one team
//! reward of the single vehicle's terms ([`team`]).
//!
//! ```
//! use slung_sim::env::{EnvConfig, EnvCore};
//!
//! let mut config = EnvConfig::forest();
//! config.set("load_mass", 0.1).unwrap(); // the scenario's load.mass
//! let mut env = EnvCore::new(config).unwrap();
//! assert_eq!(env.scenario().params().load.mass, 0.1);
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

pub mod action;
pub mod episode;
pub mod error;
pub mod observation;
pub mod render;
pub mod reward;
pub mod task;
pub mod team;
pub mod team_action;
pub mod team_observation;
pub mod team_task;

pub use action::{ActionInterface, ActionScales};
pub use episode::{EnvCore, StepInfo, StepResult};
pub use error::EnvError;
pub use reward::RewardWeights;
pub use task::{EnvConfig, EnvSettings, ScenarioSetting, Task};
pub use team::{TeamEnvCore, TeamStepInfo, TeamStepResult};
pub use team_task::{TeamEnvConfig, TeamMembers, TeamStart, TeamTask};

#[cfg(test)]
mod team_tests;
#[cfg(test)]
mod tests;
