use thiserror::Error;

/// Everything that can go wrong in the control crate.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A setting is outside its range.
    #[error("`{name}` = {value} is invalid")]
    InvalidParameter {
        /// Dotted key of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A setting is missing or outside its range, with the reason.
    #[error("`{name}` = {value} is invalid: {reason}")]
    InvalidSetting {
        /// Dotted key of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What was expected.
        reason: &'static str,
    },
    /// An open-loop schedule entry is malformed.
    #[error("open-loop schedule entry {index}: {reason}")]
    BadSchedule {
        /// Index of the entry.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// The timing of the loop is inconsistent.
    #[error("timing: {0}")]
    Timing(String),
    /// The plant diverged.
    #[error(transparent)]
    Dynamics(#[from] slung_dynamics::DynamicsError),
}
