//! # slung-avoidance
//!
//! Obstacles, the repulsive fields that bend the vehicle's path around them (Pizetta et al.,
//! IEEE Access 2020, section V, eq. 21), and a monitor of the clearance of vehicle, load and
//! cable. Depends on nothing but geometry: the closed loop consumes the field's force.
//!
//! Units are SI (m, N, rad); the world is z up with the ground at z = 0, and every obstacle
//! stands on it. Main types:
//! - [`Obstacle`] ([`Trunk`], [`BoxObstacle`]) and [`Forest`], the obstacles with a spatial
//!   index (parry cylinders and cuboids inside, wrapped once in a private boundary module);
//! - [`RepulsiveField`] with [`FieldParams`]: the paper's field and the improved,
//!   anticipating one;
//! - [`LatticePlanner`] with [`PlannerParams`]: a local planner that offsets and slows the
//!   nominal path around the sensed obstacles, instead of a field;
//! - [`ClearanceMonitor`]: clearances and the first contact of vehicle, load and cable;
//! - [`Lidar`]: ray-cast sensing with occlusion and noise, building a local map.
//!
//! ```
//! use nalgebra::Vector2;
//! use slung_avoidance::{FieldParams, Forest, Obstacle, RepulsiveField, Trunk};
//!
//! let trunk = Trunk { centre: Vector2::new(0.0, 0.0), radius: 0.15, height: 10.0 };
//! let forest = Forest::try_new(vec![Obstacle::Trunk(trunk)], 3.0).unwrap();
//! let field = RepulsiveField::new(FieldParams::default());
//! // 1 m before the trunk, flying +x: pushed across the line, by the tie-break to the left.
//! let sample = field.sample(&forest, &Vector2::new(-1.0, 0.0), &Vector2::new(0.3, 0.0), &Vector2::x());
//! assert!(sample.force.x == 0.0 && sample.force.y > 0.0);
//! ```

mod cuboid;
mod cylinder;
mod error;
mod field;
mod forest;
mod generate;
mod lidar;
mod monitor;
mod obstacle;
mod parry_boundary;
mod planner;
mod quintic;
#[cfg(test)]
mod test_support;

pub use error::AvoidanceError;
pub use field::{
    DistanceMeasure, FieldKind, FieldParams, FieldSample, PaperDirection, PaperRear, RepulsiveField, Side,
};
pub use forest::Forest;
pub use generate::{ForestSpec, MAX_GENERATED_TRUNKS};
pub use lidar::{Hit, Lidar, LidarParams, merge_local_maps};
pub use monitor::{Body, BodyGeometry, ClearanceMonitor, Clearances, Contact, Touched};
pub use obstacle::{BoxObstacle, Obstacle, Trunk};
pub use planner::{Guided, LatticePlanner, PathPoint, PlannerParams, PlannerStats};
