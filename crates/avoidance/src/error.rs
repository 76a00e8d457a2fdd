use thiserror::Error;

/// Everything that can go wrong in the avoidance crate.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum AvoidanceError {
    /// An obstacle has a non-finite or non-positive size or position.
    #[error("obstacle {index}: `{field}` = {value} is invalid ({reason})")]
    InvalidObstacle {
        /// Index of the obstacle as given.
        index: usize,
        /// Field name.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// Expected range.
        reason: &'static str,
    },
    /// A field parameter is out of range.
    #[error("field parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Field name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Expected range.
        reason: &'static str,
    },
}

impl AvoidanceError {
    /// The parameter at fault (`avoidance.influence_distance`, `lidar.range`) or, for an
    /// obstacle, its field (`radius`), as data.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::InvalidObstacle { field, .. } => Some(field),
            Self::InvalidParameter { name, .. } => Some(name),
        }
    }
}
