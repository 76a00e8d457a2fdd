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
    /// A random forest could not be grown: its trunks do not fit with their gap.
    #[error(
        "a forest of {density_per_ha} trunks/ha needs {wanted} trunks here, but only {placed} fitted \
         with min_gap = {min_gap} m: lower the density or the gap"
    )]
    ForestTooDense {
        /// Trunks per hectare asked for.
        density_per_ha: f64,
        /// Trunks the area needs at that density.
        wanted: usize,
        /// Trunks that fitted.
        placed: usize,
        /// Smallest gap between trunk surfaces, m.
        min_gap: f64,
    },
}

impl AvoidanceError {
    /// The parameter at fault (`avoidance.influence_distance`, `lidar.range`) or, for an
    /// obstacle, its field (`radius`), as data.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::InvalidObstacle { field, .. } => Some(field),
            Self::InvalidParameter { name, .. } => Some(name),
            Self::ForestTooDense { .. } => Some("forest.density_per_ha"),
        }
    }
}
