//! Avoidance seen through the control crate's interfaces: the repulsive fields as a
//! [`ForceField`], the lattice planner as [`Guidance`], each over the true obstacles or over
//! the local map of the vehicles' LIDARs (a team's scans merged into one map).

use std::sync::{Arc, Mutex};

use nalgebra::{Vector2, Vector3};
use slung_avoidance::{Forest, LatticePlanner, Lidar, Obstacle, PathPoint, RepulsiveField, merge_local_maps};
use slung_control::{ForceField, Guidance, Reference, ReferenceSample, Viewpoint};
use slung_dynamics::State;

use crate::run::summary::PlannerSummary;

/// A [`RepulsiveField`] over a [`Forest`], optionally seen through LIDARs.
pub struct FieldAdapter {
    field: RepulsiveField,
    forest: Arc<Forest>,
    /// With LIDARs (one per vehicle), the field sees the local map of the tick's scans instead
    /// of the true obstacles (behind a lock because a scan draws noise, behind the trait's
    /// `&self`; never contended: one run, one thread).
    lidars: Mutex<Vec<Lidar>>,
    /// The local map of the latest scans.
    local: Mutex<Forest>,
}

impl FieldAdapter {
    /// `field` over the true obstacles of `forest` (no `lidars`), or over what the `lidars`
    /// (one per vehicle) detect of them.
    pub fn new(field: RepulsiveField, forest: Arc<Forest>, lidars: Vec<Lidar>) -> Self {
        Self { field, forest, lidars: Mutex::new(lidars), local: Mutex::new(Forest::empty()) }
    }
}

/// A lock whose holder panicked means a scan panicked on this run's thread: the run is already
/// lost, and what the lock holds is as good as any.
fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl ForceField for FieldAdapter {
    fn sense(&self, viewpoints: &[Viewpoint], heading: &Vector2<f64>) {
        let mut lidars = lock(&self.lidars);
        if lidars.is_empty() {
            return;
        }
        let map = local_map(&mut lidars, &self.forest, viewpoints, heading);
        // An estimate that fails validation (never seen) leaves the map empty.
        *lock(&self.local) = Forest::try_new(map, self.field.params.sensing_range).unwrap_or_else(|_| Forest::empty());
    }

    fn force(&self, position: &Vector3<f64>, velocity: &Vector3<f64>, heading: &Vector2<f64>) -> Vector2<f64> {
        if lock(&self.lidars).is_empty() {
            self.field.sample(&self.forest, &position.xy(), &velocity.xy(), heading).force
        } else {
            self.field.sample(&lock(&self.local), &position.xy(), &velocity.xy(), heading).force
        }
    }
}

/// The local map of one scan of each LIDAR from its viewpoint, merged. The rays leave from
/// where each vehicle is; the trunks they find are placed relative to where it thinks it is, so
/// a position error moves them with it.
fn local_map(lidars: &mut [Lidar], forest: &Forest, viewpoints: &[Viewpoint], heading: &Vector2<f64>) -> Vec<Obstacle> {
    let maps = lidars
        .iter_mut()
        .zip(viewpoints)
        .map(|(lidar, at)| {
            let scan = lidar.scan(forest, &at.truth, heading);
            let estimate_error = at.measured.xy() - at.truth.xy();
            lidar.local_map(&scan, &at.truth).iter().map(|o| o.translated(&estimate_error)).collect()
        })
        .collect();
    merge_local_maps(maps)
}

/// A [`LatticePlanner`] flying the nominal reference around what the vehicles sense: the true
/// obstacles within `sensing_range` of the measured position of the body it plans for, or the
/// local map of the vehicles' LIDARs.
pub struct PlannerGuidance {
    planner: LatticePlanner,
    forest: Arc<Forest>,
    lidars: Vec<Lidar>,
    sensing_range: f64,
    /// Direction the LIDARs face: the yaw of the latest guided reference.
    heading: Vector2<f64>,
    slowest_rate: f64,
    scratch: Vec<usize>,
}

impl PlannerGuidance {
    /// `planner` over the true obstacles of `forest` within `sensing_range` (m) (no
    /// `lidars`), or over what the `lidars` (one per vehicle) detect of them.
    pub fn new(planner: LatticePlanner, forest: Arc<Forest>, lidars: Vec<Lidar>, sensing_range: f64) -> Self {
        Self { planner, forest, lidars, sensing_range, heading: Vector2::x(), slowest_rate: 1.0, scratch: Vec::new() }
    }

    /// What the planner did so far.
    pub fn summary(&self) -> PlannerSummary {
        let stats = self.planner.stats();
        PlannerSummary { replans: stats.replans, blocked_replans: stats.blocked, slowest_rate: self.slowest_rate }
    }

    fn sense(&mut self, position: &Vector3<f64>, viewpoints: &[Viewpoint]) -> Vec<Obstacle> {
        if self.lidars.is_empty() {
            self.forest.near(&position.xy(), self.sensing_range, &mut self.scratch);
            self.scratch.iter().map(|&i| self.forest.obstacles()[i]).collect()
        } else {
            local_map(&mut self.lidars, &self.forest, viewpoints, &self.heading)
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
        viewpoints: &[Viewpoint],
    ) -> ReferenceSample {
        if self.planner.due(time) {
            let obstacles = self.sense(&measured.position, viewpoints);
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
