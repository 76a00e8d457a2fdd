//! # slung-python
//!
//! The Rust half of the `slung` Python package (`import slung`): scenarios, runs returned as
//! numpy arrays, batches on Rust threads with the GIL released, and the bindings of the
//! learning environments of `slung_sim::env`. The Python half (`python/slung`) registers the
//! Gymnasium environments and wraps them in Gymnasium's classes.
//!
//! Everything here is a thin layer over `slung-sim`: a run from Python is the same run, to
//! the bit, as `slung run` (`crates/python/tests` compares them). This crate's tests are
//! pytest's: it is an extension module that links against the interpreter that loads it.
//!
//! ```python
//! import slung
//! run = slung.Scenario.from_path("scenarios/paper-exp3.toml").run(seed=7)
//! assert run.outcome == "delivered"
//! assert len(run.state["t"]) == 2066
//! ```

mod python;

pub use python::_slung;
