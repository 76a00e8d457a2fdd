//! What a release did: the [`ReleaseMetrics`] observer watches the vehicle's height after the
//! load is let go and the load's fall to the ground, for the summary's `release` block
//! ([`ReleaseSummary`]).

use std::ops::ControlFlow;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_control::{Observer, StepRecord};

/// The vehicle counts as settled back on its reference height within this, m.
pub const SETTLED_HEIGHT: f64 = 0.02;

/// The release of one run. Times in s from the start of the run unless named otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReleaseSummary {
    /// When the load was let go, s (none: the run ended first).
    pub time_s: Option<f64>,
    /// Largest |z − z_ref| of the vehicle from the release on, m.
    pub vehicle_height_excursion_m: Option<f64>,
    /// How long after the release the vehicle was back within 2 cm of its reference height
    /// for good, s (0: it never left; none: outside at the end).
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
}

/// Observer of a release (see the module docs).
#[derive(Debug, Clone)]
pub struct ReleaseMetrics {
    cable_length: f64,
    /// The load's centre height when it touches the ground, m.
    touchdown_height: f64,
    target: Option<Vector2<f64>>,
    informed: bool,
    released_at: Option<f64>,
    noticed_at: Option<f64>,
    peak_height_error: f64,
    /// The last time the vehicle was more than [`SETTLED_HEIGHT`] off its reference height.
    last_off_height: Option<f64>,
    off_height_now: bool,
    /// The load's velocity at the step before, m/s (its speed just before a touchdown).
    load_velocity_before: Vector3<f64>,
    touchdown: Option<(f64, Vector2<f64>, f64)>,
}

impl ReleaseMetrics {
    /// Metrics of a release to `target` (x–y, m; none: no landing error) of a load `cable_length` m below the vehicle
    /// whose centre is `touchdown_height` m up when it touches the ground; `informed` says
    /// whether the controller is told (then no detection delay is reported).
    pub fn new(cable_length: f64, touchdown_height: f64, target: Option<Vector2<f64>>, informed: bool) -> Self {
        Self {
            cable_length,
            touchdown_height,
            target,
            informed,
            released_at: None,
            noticed_at: None,
            peak_height_error: 0.0,
            last_off_height: None,
            off_height_now: false,
            load_velocity_before: Vector3::zeros(),
            touchdown: None,
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> ReleaseSummary {
        let released = self.released_at;
        let settle = released.and_then(|t0| match (self.off_height_now, self.last_off_height) {
            (true, _) => None,
            (false, Some(t)) => Some(t - t0),
            (false, None) => Some(0.0),
        });
        ReleaseSummary {
            time_s: released,
            vehicle_height_excursion_m: released.map(|_| self.peak_height_error),
            vehicle_settle_s: settle,
            detection_delay_s: if self.informed {
                None
            } else {
                self.noticed_at.zip(released).map(|(noticed, t0)| noticed - t0)
            },
            touchdown_s: self.touchdown.map(|(t, _, _)| t),
            landing_error_m: self.touchdown.zip(self.target).map(|((_, xy, _), target)| (xy - target).norm()),
            landing_speed_mps: self.touchdown.map(|(_, _, speed)| speed),
        }
    }
}

impl Observer for ReleaseMetrics {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        if r.released {
            self.released_at = Some(r.time);
        }
        if r.release_noticed {
            self.noticed_at.get_or_insert(r.time);
        }
        if self.released_at.is_none() {
            return ControlFlow::Continue(());
        }
        let height_error = (r.state.position.z - r.reference.position.z).abs();
        self.peak_height_error = self.peak_height_error.max(height_error);
        self.off_height_now = height_error > SETTLED_HEIGHT;
        if self.off_height_now {
            self.last_off_height = Some(r.time);
        }
        let load = r.state.load_position(self.cable_length);
        if self.touchdown.is_none() && load.z <= self.touchdown_height {
            self.touchdown = Some((r.time, load.xy(), self.load_velocity_before.norm()));
        }
        self.load_velocity_before = r.state.load_velocity(self.cable_length);
        ControlFlow::Continue(())
    }
}
