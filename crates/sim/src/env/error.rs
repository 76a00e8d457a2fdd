//! Why an environment could not be built, reset or stepped: shared by the task, the action
//! interface and the episode (a leaf, so that each imports it without importing the others).

use crate::error::ScenarioError;

/// Why an environment could not be built, reset or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EnvError {
    /// A setting is unknown, of the wrong kind, or out of range (the environment's own
    /// settings: the action interface and its scales, the reward's weights, the observed
    /// trunks, the initial swing).
    #[error("`{key}`: {message}")]
    Setting {
        /// The setting's keyword, as given.
        key: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The task's scenario with the settings does not validate (a forest too dense to grow,
    /// a mass that is not finite, …): the scenario's error, at the keyword that set the key
    /// (`load_mass=nan: `load.mass`: …`).
    #[error(transparent)]
    Scenario(#[from] Box<ScenarioError>),
    /// A step after the episode ended.
    #[error("the episode has ended: call reset() first")]
    Finished,
    /// A non-finite action.
    #[error("the action {0:?} is not finite")]
    Action(Vec<f64>),
}

impl From<ScenarioError> for EnvError {
    fn from(error: ScenarioError) -> Self {
        Self::Scenario(Box::new(error))
    }
}

/// An error in the setting `key`.
pub(crate) fn setting(key: &str, message: impl Into<String>) -> EnvError {
    EnvError::Setting { key: key.to_string(), message: message.into() }
}
