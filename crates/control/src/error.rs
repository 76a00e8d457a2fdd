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
    #[error("timing: {reason}")]
    Timing {
        /// Dotted key of the setting at fault.
        name: &'static str,
        /// What is inconsistent, with the numbers.
        reason: String,
    },
    /// Settings that contradict each other (the key is data: the message is the reason).
    #[error("{reason}")]
    Inconsistent {
        /// Dotted key of the setting at fault.
        name: &'static str,
        /// What contradicts what.
        reason: &'static str,
    },
    /// The plant diverged.
    #[error(transparent)]
    Dynamics(#[from] slung_dynamics::DynamicsError),
}

impl ControlError {
    /// The dotted key of the setting at fault (`mission.forward_speed`, `timing.duration`),
    /// as data, so that callers can point at it without reading the message.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::InvalidParameter { name, .. }
            | Self::InvalidSetting { name, .. }
            | Self::Timing { name, .. }
            | Self::Inconsistent { name, .. } => Some(name),
            Self::BadSchedule { .. } => Some("controller.schedule"),
            Self::Dynamics(e) => e.key(),
        }
    }
}
