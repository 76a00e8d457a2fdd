//! Obstacles standing on the ground (z = 0): vertical tree trunks and square-section boxes.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::AvoidanceError;

/// A vertical tree trunk: a cylinder standing on the ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trunk {
    /// Axis position (x, y), m.
    pub centre: Vector2<f64>,
    /// Radius, m.
    pub radius: f64,
    /// Height above the ground, m.
    pub height: f64,
}

/// A box standing on the ground (the paper's lab obstacles had a square section).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxObstacle {
    /// Centre of the footprint (x, y), m.
    pub centre: Vector2<f64>,
    /// Half the footprint's sides along its own axes, m.
    pub half_size: Vector2<f64>,
    /// Rotation of the footprint about world z, rad.
    pub yaw: f64,
    /// Height, m.
    pub height: f64,
}

/// Any obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Obstacle {
    /// A cylinder.
    Trunk(Trunk),
    /// A box.
    Box(BoxObstacle),
}

impl Obstacle {
    /// The same obstacle moved by `offset` in the horizontal plane, m.
    pub fn translated(&self, offset: &Vector2<f64>) -> Self {
        match *self {
            Self::Trunk(t) => Self::Trunk(Trunk { centre: t.centre + offset, ..t }),
            Self::Box(b) => Self::Box(BoxObstacle { centre: b.centre + offset, ..b }),
        }
    }

    /// Centre of the footprint, m.
    pub fn centre(&self) -> Vector2<f64> {
        match self {
            Self::Trunk(t) => t.centre,
            Self::Box(b) => b.centre,
        }
    }

    /// Radius of the circle that encloses the footprint, m (the paper models its square
    /// obstacles by their circumscribed circle).
    pub fn footprint_radius(&self) -> f64 {
        match self {
            Self::Trunk(t) => t.radius,
            Self::Box(b) => b.half_size.norm(),
        }
    }

    /// Height, m.
    pub fn height(&self) -> f64 {
        match self {
            Self::Trunk(t) => t.height,
            Self::Box(b) => b.height,
        }
    }

    /// Checks sizes and position; `index` names the obstacle in the error. Positions beyond
    /// ±10,000 km and sizes beyond 10 km are rejected as absurd.
    pub fn validate(&self, index: usize) -> Result<(), AvoidanceError> {
        let check = |field, value: f64, positive: bool| {
            let limit = if positive { 1e4 } else { 1e7 };
            let ok = value.is_finite() && (!positive || value > 0.0) && value.abs() <= limit;
            if ok {
                Ok(())
            } else {
                Err(AvoidanceError::InvalidObstacle {
                    index,
                    field,
                    value,
                    reason: if positive {
                        "must be finite, > 0 and at most 1e4 m"
                    } else {
                        "must be finite and within ±1e7 m"
                    },
                })
            }
        };
        let c = self.centre();
        check("centre.x", c.x, false)?;
        check("centre.y", c.y, false)?;
        check("height", self.height(), true)?;
        match self {
            Self::Trunk(t) => check("radius", t.radius, true),
            Self::Box(b) => {
                check("half_size.x", b.half_size.x, true)?;
                check("half_size.y", b.half_size.y, true)?;
                check("yaw", b.yaw, false)
            }
        }
    }
}
