//! A run of a scenario and what it is made of: [`flight`] assembles it and steps it (a
//! [`Run`](flight::Run) owns its parts), the observers that watch every step ([`metrics`],
//! [`events`], [`contact`], [`release`], [`faults`]), a team's run ([`team`]), the adapters that hand the avoidance crate's field and planner
//! to the closed loop ([`field`]), the outcome rules ([`outcome`]), the [`summary`] and the
//! seeds of every random stream ([`seeds`]). It knows nothing of the log: a log is one more
//! observer, handed to [`Run::step`](flight::Run::step) ([`crate::Simulation`] does).

pub mod contact;
pub mod events;
pub mod faults;
pub mod field;
pub mod flight;
pub mod metrics;
pub mod outcome;
pub mod release;
pub mod seeds;
pub mod summary;
pub mod team;
