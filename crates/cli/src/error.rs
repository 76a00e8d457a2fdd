//! The errors that choose the exit code (see the README's table), and the one way logs are
//! opened, so that an unreadable or corrupt one is always bad input.

use std::path::Path;

use slung_sim::{LogError, LogFile, Outcome, ScenarioError, SimError};

/// Bad input: the scenario, an argument, an output path, a log that cannot be read. Exit 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// A log that cannot be read, fails its CRCs or does not decode.
impl From<LogError> for BadInput {
    fn from(e: LogError) -> Self {
        Self(e.to_string())
    }
}

impl From<ScenarioError> for BadInput {
    fn from(e: ScenarioError) -> Self {
        Self(e.to_string())
    }
}

/// A run error as the command line reports it: a log that cannot be created is bad input
/// (exit 2), anything else an error (exit 1).
pub fn from_sim(error: SimError) -> anyhow::Error {
    match error {
        SimError::CreateLog { .. } | SimError::Live { .. } | SimError::OtherPlant { .. } => {
            BadInput(error.to_string()).into()
        }
        other => other.into(),
    }
}

/// Opens a log for reading: one that cannot be read, or whose CRCs do not check out, is bad
/// input (exit 2).
pub fn read_log(path: &Path) -> anyhow::Result<LogFile> {
    Ok(LogFile::open(path).map_err(BadInput::from)?)
}

/// A run that finished with an outcome other than success; carries its exit code.
#[derive(Debug, thiserror::Error)]
#[error("run ended: {}", outcome.as_str())]
pub struct RunFailed {
    /// How it ended.
    pub outcome: Outcome,
}

/// A batch in which some runs could not run or diverged. Exit code 5.
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {total} runs failed")]
pub struct BatchPartial {
    /// Failed runs.
    pub failed: usize,
    /// All runs.
    pub total: usize,
}

/// The exit code for `error`.
pub fn exit_code(error: &anyhow::Error) -> u8 {
    if let Some(failed) = error.downcast_ref::<RunFailed>() {
        failed.outcome.exit_code()
    } else if error.downcast_ref::<BatchPartial>().is_some() {
        5
    } else if error.downcast_ref::<BadInput>().is_some() {
        2
    } else {
        1
    }
}
