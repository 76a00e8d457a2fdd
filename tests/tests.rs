//! End-to-end tests of the workspace, one module per area:
//!
//! - `scenarios`: every shipped scenario runs and meets its success criteria; the paper's
//!   claims on our runs; logs open with the `mcap` reader;
//! - `avoidance`: the fields in closed loop (one side, back to the line, pairs not split,
//!   improved field against the paper field);
//! - `batch`: batches independent of threads and shards, partial failures reported;
//! - `cable`: the slack cable and the ground: lift-off, set-down, events, taut runs unchanged;
//! - `bad_input`: the corpus of broken scenarios in `tests/bad/` and bad output paths;
//! - `export`: CSV equals what was logged, a team's events name their vehicle; `inspect` of a
//!   team's log;
//! - `load_geometric`: the field's standard load controller beside PFL and the SE(3) baseline;
//! - `planner`: the lattice planner's dense-forest study and its targets, on a LIDAR map, on
//!   the paper's experiments;
//! - `plots`: `plot` and `compare` write SVG and PNG figures, a single vehicle's and a team's,
//!   each series the logged one;
//! - `release`: delivery by release: at hover told or noticing, the air drop, their log and
//!   the committed spreads;
//! - `team`: several vehicles carrying one load: the shipped teams, an open-loop equilibrium,
//!   what a team's run refuses;
//! - `team_features`: every single-vehicle feature flies a team: motor lag, the floor, the
//!   release, sensors, LIDAR, the controller's beliefs, Ctrl-C;
//! - `determinism`: same scenario and seed, same bytes; obstacle order does not matter;
//! - `corrupt_logs`: corrupt, truncated and bit-flipped logs refused by every reader;
//! - `faults`: a cable that snaps, a rotor that fails, a gust; what followed; bad faults;
//! - `embedding`: a crate that depends on `slung` alone gets no command-line crate;
//! - `trust`: error-message snapshots, a bounded fuzz of parse + validate, divergence
//!   detection, a killed run.

#[path = "e2e/common.rs"]
mod common;

#[path = "e2e/avoidance.rs"]
mod avoidance;
#[path = "e2e/bad_input.rs"]
mod bad_input;
#[path = "e2e/batch.rs"]
mod batch;
#[path = "e2e/cable.rs"]
mod cable;
#[path = "e2e/corrupt_logs.rs"]
mod corrupt_logs;
#[path = "e2e/determinism.rs"]
mod determinism;
#[path = "e2e/embedding.rs"]
mod embedding;
#[path = "e2e/export.rs"]
mod export;
#[path = "e2e/faults.rs"]
mod faults;
#[path = "e2e/ladder.rs"]
mod ladder;
#[path = "e2e/load_geometric.rs"]
mod load_geometric;
#[path = "e2e/planner.rs"]
mod planner;
#[path = "e2e/plots.rs"]
mod plots;
#[path = "e2e/release.rs"]
mod release;
#[path = "e2e/scenarios.rs"]
mod scenarios;
#[path = "e2e/team.rs"]
mod team;
#[path = "e2e/team_features.rs"]
mod team_features;
#[path = "e2e/trust.rs"]
mod trust;
