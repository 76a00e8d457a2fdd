//! What a release did: the [`ReleaseMetrics`] observer watches every vehicle's height after
//! the load is let go and the load's fall to the ground, for the summary's `release` block
//! ([`ReleaseSummary`]).

use std::ops::ControlFlow;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_control::{Observer, StepRecord};

/// The vehicle counts as settled back on its reference height within this, m.
pub const SETTLED_HEIGHT: f64 = 0.02;

/// The release of one run. Times in s from the start of the run unless named otherwise. A
/// team's figures are its vehicles' worst, each vehicle's in `vehicles`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReleaseSummary {
    /// When the load was let go, s (none: the run ended first).
    pub time_s: Option<f64>,
    /// Largest |z − z_ref| of a vehicle from the release on, m.
    pub vehicle_height_excursion_m: Option<f64>,
    /// How long after the release the vehicles were back within 2 cm of their reference
    /// heights for good, s (0: they never left; none: one was outside at the end).
    pub vehicle_settle_s: Option<f64>,
    /// How long after the release an uninformed controller noticed the loss, s (none: informed,
    /// or it never noticed).
    pub detection_delay_s: Option<f64>,
    /// When the load touched the ground, s.
    pub touchdown_s: Option<f64>,
    /// Horizontal distance from the target of the load's touchdown, m.
    pub landing_error_m: Option<f64>,
    /// The load's speed as it touched the ground, m/s.
    pub landing_speed_mps: Option<f64>,
    /// A team's vehicles, in its order (absent for one vehicle).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vehicles: Vec<VehicleRelease>,
}

/// What one of a team's vehicles did after the release. Its reference height is its height at
/// the release, moved with the load's reference since.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleRelease {
    /// The vehicle's name.
    pub name: String,
    /// Largest |z − z_ref| from the release on, m.
    pub height_excursion_m: Option<f64>,
    /// How long after the release it was back within 2 cm of its reference height for good, s.
    pub settle_s: Option<f64>,
    /// How long after the release its detector noticed the loss, s (none: told, or never).
    pub detection_delay_s: Option<f64>,
}

/// One vehicle's height after the release.
#[derive(Debug, Clone, Default)]
struct Height {
    /// Its height and the reference's at the release (a team's vehicle), m.
    at_release: Option<(f64, f64)>,
    noticed_at: Option<f64>,
    peak_error: f64,
    /// The last time it was more than [`SETTLED_HEIGHT`] off its reference height.
    last_off: Option<f64>,
    off_now: bool,
}

impl Height {
    fn settle(&self, released: f64) -> Option<f64> {
        match (self.off_now, self.last_off) {
            (true, _) => None,
            (false, Some(t)) => Some(t - released),
            (false, None) => Some(0.0),
        }
    }
}

/// Observer of a release (see the module docs).
#[derive(Debug, Clone)]
pub struct ReleaseMetrics {
    /// The load's centre height when it touches the ground, m.
    touchdown_height: f64,
    target: Option<Vector2<f64>>,
    informed: bool,
    /// A team's vehicles' names (empty for one vehicle).
    names: Vec<String>,
    released_at: Option<f64>,
    noticed_at: Option<f64>,
    heights: Vec<Height>,
    /// The load's velocity at the step before, m/s (its speed just before a touchdown).
    load_velocity_before: Vector3<f64>,
    touchdown: Option<(f64, Vector2<f64>, f64)>,
}

impl ReleaseMetrics {
    /// Metrics of a release to `target` (x–y, m; none: no landing error) of a load whose
    /// centre is `touchdown_height` m up when it touches the ground; `informed` says whether
    /// the controller is told (then no detection delay is reported); `names` are a team's
    /// vehicles (empty for one vehicle, whose reference is its own).
    pub fn new(touchdown_height: f64, target: Option<Vector2<f64>>, informed: bool, names: &[String]) -> Self {
        Self {
            touchdown_height,
            target,
            informed,
            names: names.to_vec(),
            released_at: None,
            noticed_at: None,
            heights: vec![Height::default(); names.len().max(1)],
            load_velocity_before: Vector3::zeros(),
            touchdown: None,
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> ReleaseSummary {
        let released = self.released_at;
        let delay = |noticed: Option<f64>| {
            if self.informed { None } else { noticed.zip(released).map(|(noticed, t0)| noticed - t0) }
        };
        let settles: Vec<Option<f64>> = self.heights.iter().map(|h| released.and_then(|t0| h.settle(t0))).collect();
        let settle = settles.iter().copied().try_fold(0.0_f64, |worst, s| s.map(|s| worst.max(s)));
        let vehicles = self
            .names
            .iter()
            .zip(&self.heights)
            .zip(&settles)
            .map(|((name, h), settle)| VehicleRelease {
                name: name.clone(),
                height_excursion_m: released.map(|_| h.peak_error),
                settle_s: *settle,
                detection_delay_s: delay(h.noticed_at),
            })
            .collect();
        ReleaseSummary {
            time_s: released,
            vehicle_height_excursion_m: released.map(|_| self.heights.iter().map(|h| h.peak_error).fold(0.0, f64::max)),
            vehicle_settle_s: released.and(settle),
            detection_delay_s: delay(self.noticed_at),
            touchdown_s: self.touchdown.map(|(t, _, _)| t),
            landing_error_m: self.touchdown.zip(self.target).map(|((_, xy, _), target)| (xy - target).norm()),
            landing_speed_mps: self.touchdown.map(|(_, _, speed)| speed),
            vehicles,
        }
    }
}

impl Observer for ReleaseMetrics {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        let team = !self.names.is_empty();
        if r.released {
            self.released_at = Some(r.time);
            if team {
                for (h, vehicle) in self.heights.iter_mut().zip(r.vehicles) {
                    h.at_release = Some((vehicle.position.z, r.reference.position.z));
                }
            }
        }
        for (h, _) in self.heights.iter_mut().zip(r.release_noticed).filter(|(_, noticed)| **noticed) {
            h.noticed_at.get_or_insert(r.time);
            self.noticed_at.get_or_insert(r.time);
        }
        if self.released_at.is_none() {
            return ControlFlow::Continue(());
        }
        for (h, vehicle) in self.heights.iter_mut().zip(r.vehicles) {
            let reference = match h.at_release {
                Some((height, reference)) => height + (r.reference.position.z - reference),
                None => r.reference.position.z,
            };
            let height_error = (vehicle.position.z - reference).abs();
            h.peak_error = h.peak_error.max(height_error);
            h.off_now = height_error > SETTLED_HEIGHT;
            if h.off_now {
                h.last_off = Some(r.time);
            }
        }
        let load = &r.load_position;
        if self.touchdown.is_none() && load.z <= self.touchdown_height {
            self.touchdown = Some((r.time, load.xy(), self.load_velocity_before.norm()));
        }
        self.load_velocity_before = r.load_velocity;
        ControlFlow::Continue(())
    }
}
