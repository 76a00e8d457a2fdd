use thiserror::Error;

/// Everything that can go wrong in the dynamics crate.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A parameter is outside its physical range.
    #[error("parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Field name of the parameter.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What range was expected.
        reason: &'static str,
    },
    /// The integrator produced a non-finite state.
    #[error("state became non-finite ({quantity}) during a step of {dt} s")]
    NonFinite {
        /// Which part of the state went bad.
        quantity: &'static str,
        /// The step size in s.
        dt: f64,
    },
    /// The adaptive integrator could not meet its tolerance.
    #[error("adaptive step size fell to {step} s, below the minimum {min_step} s")]
    StepSizeUnderflow {
        /// Step size reached, s.
        step: f64,
        /// Minimum allowed, s.
        min_step: f64,
    },
}

impl DynamicsError {
    /// The parameter at fault (`vehicle.mass`, `load.cable_length`), as data.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::InvalidParameter { name, .. } => Some(name),
            Self::NonFinite { .. } | Self::StepSizeUnderflow { .. } => None,
        }
    }
}
