#![doc = include_str!("../README.md")]
//!
//! ## This crate
//!
//! The root crate re-exports the workspace's library crates, so that one dependency brings
//! all of them: [`sim`] (scenarios, runs, summaries, logs, batches), [`dynamics`] (model,
//! parameters, integrators), [`control`] (controllers, references, the closed loop) and
//! [`avoidance`] (obstacles, fields, clearance monitor), and [`math`] (the platform-independent
//! transcendental functions, rotation conversions and normal draws they all use). The main types of [`sim`] are also at
//! the root. It depends on no command-line crate: the `slung` binary is `slung-cli`'s.

pub use slung_avoidance as avoidance;
pub use slung_control as control;
pub use slung_dynamics as dynamics;
pub use slung_math as math;
pub use slung_sim as sim;
pub use slung_sim::{Outcome, Scenario, ScenarioError, SimError, Simulation, Summary};
