//! Avoidance seen through the control crate's interfaces: the repulsive fields as a
//! [`ForceField`], the lattice planner as [`Guidance`], each over the true obstacles or over
//! the local map of a LIDAR.

use std::sync::{Arc, Mutex};

use nalgebra::{Vector2, Vector3};
use slung_avoidance::{Forest, LatticePlanner, Lidar, Obstacle, PathPoint, RepulsiveField};
use slung_control::{ForceField, Guidance, Reference, ReferenceSample};
use slung_dynamics::State;

use crate::run::summary::PlannerSummary;

/// A [`RepulsiveField`] over a [`Forest`], optionally seen through a [`Lidar`].
pub struct FieldAdapter {
    field: RepulsiveField,
    forest: Arc<Forest>,
    /// With a LIDAR, the field sees the local map of each scan instead of the true obstacles
    /// (behind a lock because a scan draws noise, behind the trait's `&self`; never contended:
    /// one run, one thread).
    lidar: Option<Mutex<Lidar>>,
}

impl FieldAdapter {
    /// `field` over the true obstacles of `forest`, or over what `lidar` detects of them.
    pub fn new(field: RepulsiveField, forest: Arc<Forest>, lidar: Option<Lidar>) -> Self {
        Self { field, forest, lidar: lidar.map(Mutex::new) }
    }
}

impl ForceField for FieldAdapter {
    fn force(
        &self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        heading: &Vector2<f64>,
        true_position: &Vector3<f64>,
    ) -> Vector2<f64> {
        match &self.lidar {
            None => self.field.sample(&self.forest, &position.xy(), &velocity.xy(), heading).force,
            Some(lidar) => {
                // A poisoned lock means a scan panicked on this run's thread: the run is already lost.
                let mut lidar = lidar.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                let map = lidar_map(&mut lidar, &self.forest, position, true_position, heading);
                // An estimate that fails validation (never seen) leaves the map empty.
                let local = Forest::try_new(map, self.field.params.sensing_range).unwrap_or_else(|_| Forest::empty());
                self.field.sample(&local, &position.xy(), &velocity.xy(), heading).force
            }
        }
    }
}

/// One LIDAR scan's local map. The rays leave from where the vehicle is; the trunks they find
/// are placed relative to where it thinks it is (`position`), so a position error moves them
/// with it.
fn lidar_map(
    lidar: &mut Lidar,
    forest: &Forest,
    position: &Vector3<f64>,
    true_position: &Vector3<f64>,
    heading: &Vector2<f64>,
) -> Vec<Obstacle> {
    let scan = lidar.scan(forest, true_position, heading);
    let estimate_error = position.xy() - true_position.xy();
    lidar.local_map(&scan, true_position).iter().map(|o| o.translated(&estimate_error)).collect()
}

/// A [`LatticePlanner`] flying the nominal reference around what the vehicle senses: the true
/// obstacles within `sensing_range` of its measured position, or the local map of a LIDAR.
pub struct PlannerGuidance {
    planner: LatticePlanner,
    forest: Arc<Forest>,
    lidar: Option<Lidar>,
    sensing_range: f64,
    /// Direction the LIDAR faces: the yaw of the latest guided reference.
    heading: Vector2<f64>,
    slowest_rate: f64,
    scratch: Vec<usize>,
}

impl PlannerGuidance {
    /// `planner` over the true obstacles of `forest` within `sensing_range` (m), or over what
    /// `lidar` detects of them.
    pub fn new(planner: LatticePlanner, forest: Arc<Forest>, lidar: Option<Lidar>, sensing_range: f64) -> Self {
        Self { planner, forest, lidar, sensing_range, heading: Vector2::x(), slowest_rate: 1.0, scratch: Vec::new() }
    }

    /// What the planner did so far.
    pub fn summary(&self) -> PlannerSummary {
        let stats = self.planner.stats();
        PlannerSummary { replans: stats.replans, blocked_replans: stats.blocked, slowest_rate: self.slowest_rate }
    }

    fn sense(&mut self, position: &Vector3<f64>, true_position: &Vector3<f64>) -> Vec<Obstacle> {
        match &mut self.lidar {
            None => {
                self.forest.near(&position.xy(), self.sensing_range, &mut self.scratch);
                self.scratch.iter().map(|&i| self.forest.obstacles()[i]).collect()
            }
            Some(lidar) => lidar_map(lidar, &self.forest, position, true_position, &self.heading),
        }
    }
}

/// The horizontal part of a nominal reference sample, for the planner. Its heading is the
/// direction of travel, the yaw's only where the path stands still: the planner reads it only
/// there, and samples the path some 165 times a replan (a cosine and a sine each time were 2%
/// of coop-forest's instructions).
fn path_point(r: &ReferenceSample) -> PathPoint {
    let velocity = r.velocity.xy();
    let speed = velocity.norm();
    let heading = if speed > PathPoint::STILL {
        velocity / speed
    } else {
        Vector2::new(slung_math::cos(r.yaw), slung_math::sin(r.yaw))
    };
    PathPoint { position: r.position.xy(), velocity, acceleration: r.acceleration.xy(), heading }
}

impl Guidance for PlannerGuidance {
    fn guide(
        &mut self,
        time: f64,
        nominal: &dyn Reference,
        measured: &State,
        true_position: &Vector3<f64>,
    ) -> ReferenceSample {
        if self.planner.due(time) {
            let obstacles = self.sense(&measured.position, true_position);
            self.planner.replan(time, &mut |tau| path_point(&nominal.sample(tau)), &obstacles);
        }
        // `sample` reads the nominal reference once, at the plan's path time τ: keep that
        // sample, whose height and yaw (slowed by κ) the guided reference takes.
        let mut at_tau = ReferenceSample::default();
        let guided = self.planner.sample(time, &mut |tau| {
            at_tau = nominal.sample(tau);
            path_point(&at_tau)
        });
        let r = at_tau;
        let (kappa, kappa_dot) = (guided.rate, guided.rate_derivative);
        self.slowest_rate = self.slowest_rate.min(kappa);
        self.heading = Vector2::new(slung_math::cos(r.yaw), slung_math::sin(r.yaw));
        ReferenceSample {
            position: Vector3::new(guided.position.x, guided.position.y, r.position.z),
            velocity: Vector3::new(guided.velocity.x, guided.velocity.y, kappa * r.velocity.z),
            acceleration: Vector3::new(
                guided.acceleration.x,
                guided.acceleration.y,
                kappa * kappa * r.acceleration.z + kappa_dot * r.velocity.z,
            ),
            yaw: r.yaw,
            yaw_rate: kappa * r.yaw_rate,
            yaw_acceleration: kappa * kappa * r.yaw_acceleration + kappa_dot * r.yaw_rate,
        }
    }
}
