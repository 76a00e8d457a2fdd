//! Mission metrics, gathered step by step by the [`MissionMetrics`] observer: how the body the
//! mission is for (the vehicle; a team's load) followed the desired line (deviation, forward
//! speed, linearity of the cruise, time to target), how much the load swung, how far the
//! vehicles tilted and how long any vehicle's rotors saturated.
//!
//! The swing is the load's angle from the vertical below its vehicles: one vehicle's cable
//! from the vertical ([`State::swing_angle`](slung_dynamics::State::swing_angle)), a team's
//! load below its vehicles' centroid, while it hangs.

use std::ops::ControlFlow;

use nalgebra::{Vector2, Vector3};
use slung_control::{Mission, Observer, Reference, StepRecord};

use crate::run::summary::{MissionSummary, MotionSummary};

/// The straight line of a mission, as the metrics need it.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Start of the line (x, y), m.
    pub start: Vector2<f64>,
    /// Unit direction from start to target (x, y).
    pub direction: Vector2<f64>,
    /// The target at cruise height (arrival), m.
    pub target: Vector3<f64>,
    /// Where the mission ends: the target at the final height (after a landing, if any), m.
    pub end: Vector3<f64>,
    /// Start and end of the reference's constant-speed part, s.
    pub cruise_window: (f64, f64),
    /// When the reference starts along the line, s (passages before it are transients).
    pub line_start: f64,
    /// Distances along the line where the reference's constant-speed part starts and ends, m.
    pub cruise_span: (f64, f64),
    /// Forward speed of the cruise, m/s.
    pub speed: f64,
}

impl Line {
    /// The line of `mission`.
    pub fn of(mission: &Mission) -> Self {
        let p = mission.params();
        let along = |t: f64| (mission.sample(t).position.xy() - p.start).dot(&mission.direction());
        let cruise = mission.cruise_window();
        Self {
            start: p.start,
            direction: mission.direction(),
            target: Vector3::new(p.target.x, p.target.y, p.cruise_height),
            end: Vector3::new(p.target.x, p.target.y, mission.final_height()),
            cruise_window: cruise,
            line_start: mission.line_window().0,
            cruise_span: (along(cruise.0), along(cruise.1)),
            speed: mission.cruise_speed(),
        }
    }
}

/// Running sums for the cruise's linear fit of distance against time (offset to the first
/// sample to keep the sums well conditioned).
#[derive(Debug, Clone, Default)]
struct Fit {
    n: f64,
    t0: f64,
    s0: f64,
    st: f64,
    ss: f64,
    stt: f64,
    sss: f64,
    sts: f64,
}

impl Fit {
    fn add(&mut self, t: f64, s: f64) {
        if self.n == 0.0 {
            self.t0 = t;
            self.s0 = s;
        }
        let (x, y) = (t - self.t0, s - self.s0);
        self.n += 1.0;
        self.st += x;
        self.ss += y;
        self.stt += x * x;
        self.sss += y * y;
        self.sts += x * y;
    }

    fn r_squared(&self) -> Option<f64> {
        let n = self.n;
        let cov = n * self.sts - self.st * self.ss;
        let var_t = n * self.stt - self.st * self.st;
        let var_s = n * self.sss - self.ss * self.ss;
        (n > 2.0 && var_t > 0.0 && var_s > 0.0).then(|| cov * cov / (var_t * var_s))
    }
}

/// The metrics of one run so far.
#[derive(Debug, Clone)]
pub struct MissionMetrics {
    line: Option<Line>,
    arrival_tolerance: f64,
    physics_dt: f64,
    fit: Fit,
    /// First times the vehicle reached the start and the end of the cruise span, s.
    cruise_passage: (Option<f64>, Option<f64>),
    time_to_target: Option<f64>,
    max_left: f64,
    max_right: f64,
    peak_swing: f64,
    /// For each of [`SETTLING_THRESHOLDS_DEG`]: the time from which the swing has stayed
    /// below it (none while above it).
    settled_since: [Option<f64>; 2],
    sum_swing_squared: f64,
    swing_samples: u64,
    /// Smallest cosine of the tilt (its largest angle), taken as an angle at the end.
    lowest_tilt_cosine: f64,
    saturated_steps: u64,
    last_time: f64,
    last_position: Vector3<f64>,
    /// Largest distance of the vehicle behind the reference along the line, m.
    max_lag: f64,
    /// Horizontal path flown until arrival (or the end), m.
    path_length: f64,
    /// Largest acceleration across the line, m/s².
    peak_lateral_acceleration: f64,
}

/// Swing thresholds of the settling times, degrees.
pub const SETTLING_THRESHOLDS_DEG: [f64; 2] = [5.0, 2.0];

impl MissionMetrics {
    /// Metrics of a run along `line` (none for a hover), arriving within `arrival_tolerance`
    /// m, from `start` (m), with physics step `physics_dt` (s).
    pub fn new(line: Option<Line>, arrival_tolerance: f64, physics_dt: f64, start: Vector3<f64>) -> Self {
        Self {
            line,
            arrival_tolerance,
            physics_dt,
            fit: Fit::default(),
            cruise_passage: (None, None),
            time_to_target: None,
            max_left: 0.0,
            max_right: 0.0,
            peak_swing: 0.0,
            settled_since: [Some(0.0); 2],
            sum_swing_squared: 0.0,
            swing_samples: 0,
            lowest_tilt_cosine: 1.0,
            saturated_steps: 0,
            last_time: 0.0,
            last_position: start,
            max_lag: 0.0,
            path_length: 0.0,
            peak_lateral_acceleration: 0.0,
        }
    }

    /// The mission's line, if it has one.
    pub fn line(&self) -> Option<&Line> {
        self.line.as_ref()
    }

    /// Time of the last step seen, s.
    pub fn last_time(&self) -> f64 {
        self.last_time
    }

    /// Where the body the mission is for was at the last step seen, m.
    pub fn last_position(&self) -> Vector3<f64> {
        self.last_position
    }

    /// First time within the arrival tolerance of the target, s.
    pub fn time_to_target(&self) -> Option<f64> {
        self.time_to_target
    }

    /// Mean speed over the span the reference flies at constant speed, timed by the vehicle's
    /// own passage of its ends (a constant lag behind the reference cancels out), m/s.
    pub fn mean_forward_speed(&self) -> Option<f64> {
        match (&self.line, self.cruise_passage) {
            (Some(l), (Some(a), Some(b))) if b > a => Some((l.cruise_span.1 - l.cruise_span.0) / (b - a)),
            _ => None,
        }
    }

    /// R² of a linear fit of along-line position against time over the cruise.
    pub fn cruise_linearity_r2(&self) -> Option<f64> {
        self.line.as_ref().and(self.fit.r_squared())
    }

    /// Largest distances left and right of the line (both ≥ 0), m.
    pub fn max_deviation(&self) -> Option<(f64, f64)> {
        self.line.as_ref().map(|_| (self.max_left, self.max_right))
    }

    /// Largest swing of the cable from the vertical while taut, rad.
    pub fn peak_swing(&self) -> f64 {
        self.peak_swing
    }

    /// For each of [`SETTLING_THRESHOLDS_DEG`], the time from which the swing (taut) stayed
    /// below it to the end, s: 0 if it never reached it, none if it was above it at the end.
    /// The paper's load-stabilisation measure.
    pub fn swing_settled(&self) -> [Option<f64>; 2] {
        self.settled_since
    }

    /// RMS swing while taut, rad.
    pub fn rms_swing(&self) -> f64 {
        (self.sum_swing_squared / self.swing_samples.max(1) as f64).sqrt()
    }

    /// Largest tilt of any vehicle, rad.
    pub fn peak_tilt(&self) -> f64 {
        slung_math::acos(self.lowest_tilt_cosine.clamp(-1.0, 1.0))
    }

    /// Largest distance behind the reference along the line, m (a field that brakes the
    /// vehicle shows here even when the timed reference keeps the mean speed).
    pub fn max_lag(&self) -> Option<f64> {
        self.line.as_ref().map(|_| self.max_lag)
    }

    /// Horizontal path flown until arrival (or the end of the run) over the line's length.
    pub fn path_length_ratio(&self) -> Option<f64> {
        self.line.as_ref().map(|l| self.path_length / (l.target.xy() - l.start).norm())
    }

    /// Largest horizontal acceleration across the line, m/s².
    pub fn peak_lateral_acceleration(&self) -> Option<f64> {
        self.line.as_ref().map(|_| self.peak_lateral_acceleration)
    }

    /// Time with at least one rotor command of a vehicle clipped, s.
    pub fn rotor_saturation_s(&self) -> f64 {
        self.saturated_steps as f64 * self.physics_dt
    }

    /// The summary's mission section; a `collided` run has no speed figure (its cruise ended
    /// at the obstacle).
    pub fn mission_summary(&self, collided: bool) -> MissionSummary {
        let line = self.line();
        let mean_forward_speed = self.mean_forward_speed().filter(|_| !collided);
        let deviation = self.max_deviation();
        MissionSummary {
            time_to_target_s: self.time_to_target(),
            commanded_speed: line.map(|l| l.speed),
            mean_forward_speed,
            forward_speed_loss: mean_forward_speed.and_then(|v| line.map(|l| 1.0 - v / l.speed)),
            cruise_linearity_r2: self.cruise_linearity_r2(),
            max_deviation_left: deviation.map(|d| d.0),
            max_deviation_right: deviation.map(|d| d.1),
            max_lag_behind_reference: self.max_lag(),
            path_length_ratio: self.path_length_ratio(),
            peak_lateral_acceleration: self.peak_lateral_acceleration(),
        }
    }

    /// The summary's motion section.
    pub fn motion_summary(&self) -> MotionSummary {
        let settled = self.swing_settled();
        MotionSummary {
            peak_swing_deg: self.peak_swing().to_degrees(),
            rms_swing_deg: self.rms_swing().to_degrees(),
            swing_settled_5deg_s: settled[0],
            swing_settled_2deg_s: settled[1],
            peak_tilt_deg: self.peak_tilt().to_degrees(),
            rotor_saturation_s: self.rotor_saturation_s(),
        }
    }
}

/// Whether the load hangs from its vehicles at this step: a cable pulls it (one vehicle's taut
/// and not let go; any of a team's).
#[inline]
pub(crate) fn load_hangs(r: &StepRecord<'_>) -> bool {
    match r.vehicles {
        [one] => one.cable_pulls_load(),
        team => team.iter().any(|v| v.cable_pulls_load()),
    }
}

/// The load's swing, rad: its angle from the vertical below its vehicles (one vehicle's cable;
/// a team's load below the vehicles' centroid).
#[inline]
pub(crate) fn load_swing(r: &StepRecord<'_>) -> f64 {
    match r.vehicles {
        [one] => one.swing_angle(),
        team => swing_below(team, &r.load_position),
    }
}

/// The angle of `load` (m) from the vertical below the centroid of the vehicles of `team` its
/// cables still join (of all, once none does: a released load), rad.
#[inline(never)]
fn swing_below(team: &[slung_dynamics::State], load: &Vector3<f64>) -> f64 {
    let every = || team.iter().map(|v| v.position).sum::<Vector3<f64>>() / team.len() as f64;
    let centroid =
        if team.iter().all(|v| !v.load_released) { every() } else { joined_centroid(team).unwrap_or_else(every) };
    let below = load - centroid;
    slung_math::acos((-below.z / below.norm()).clamp(-1.0, 1.0))
}

/// The centroid of the vehicles of `team` a cable still joins to the load, if any.
#[cold]
fn joined_centroid(team: &[slung_dynamics::State]) -> Option<Vector3<f64>> {
    let joined: Vec<Vector3<f64>> = team.iter().filter(|v| !v.load_released).map(|v| v.position).collect();
    (!joined.is_empty()).then(|| joined.iter().sum::<Vector3<f64>>() / joined.len() as f64)
}

impl Observer for MissionMetrics {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        let position = r.tracked.position;
        if self.line.is_some() && self.time_to_target.is_none() {
            self.path_length += (position.xy() - self.last_position.xy()).norm();
        }
        self.last_time = r.time;
        self.last_position = *position;
        // A slack cable does not swing the load, nor does a released one: its angle says
        // where the load lies.
        if load_hangs(r) {
            let swing = load_swing(r);
            self.peak_swing = self.peak_swing.max(swing);
            for (since, threshold) in self.settled_since.iter_mut().zip(SETTLING_THRESHOLDS_DEG) {
                if swing >= threshold.to_radians() {
                    *since = None;
                } else if since.is_none() {
                    *since = Some(r.time);
                }
            }
            self.sum_swing_squared += swing * swing;
            self.swing_samples += 1;
        }
        // One vehicle's without a loop: this runs at every physics step.
        let (lowest, saturated) = match (r.vehicles, r.controls) {
            ([vehicle], [control]) => (vehicle.tilt_cosine(), control.saturated),
            (vehicles, controls) => {
                (vehicles.iter().map(|v| v.tilt_cosine()).fold(1.0, f64::min), controls.iter().any(|c| c.saturated))
            }
        };
        self.lowest_tilt_cosine = self.lowest_tilt_cosine.min(lowest);
        if saturated {
            self.saturated_steps += 1;
        }
        if let Some(line) = &self.line {
            let offset = position.xy() - line.start;
            let along = offset.dot(&line.direction);
            let across = line.direction.perp(&offset);
            self.max_left = self.max_left.max(across);
            self.max_right = self.max_right.max(-across);
            let reference_along = (r.reference.position.xy() - line.start).dot(&line.direction);
            self.max_lag = self.max_lag.max(reference_along - along);
            let lateral = line.direction.perp(&r.tracked.acceleration.xy());
            self.peak_lateral_acceleration = self.peak_lateral_acceleration.max(lateral.abs());
            if r.time >= line.cruise_window.0 && r.time <= line.cruise_window.1 {
                self.fit.add(r.time, along);
            }
            if self.cruise_passage.0.is_none() && along >= line.cruise_span.0 && r.time >= line.line_start {
                self.cruise_passage.0 = Some(r.time);
            }
            if self.cruise_passage.1.is_none() && along >= line.cruise_span.1 {
                self.cruise_passage.1 = Some(r.time);
            }
            if self.time_to_target.is_none() && (position - line.target).norm() <= self.arrival_tolerance {
                self.time_to_target = Some(r.time);
            }
        }
        ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_line_at_constant_speed_fits_perfectly_and_a_quadratic_does_not() {
        let mut line = Fit::default();
        let mut curve = Fit::default();
        for i in 0..100 {
            let t = 10.0 + 0.01 * f64::from(i);
            line.add(t, 3.0 + 0.3 * t);
            curve.add(t, (t - 10.0).powi(2));
        }
        assert!((line.r_squared().unwrap() - 1.0).abs() < 1e-12);
        let r2 = curve.r_squared().unwrap();
        // The analytic R² of y = x² sampled uniformly on [0, 1): 15/16 = 0.9375 (continuum).
        assert!((r2 - 0.9375).abs() < 0.005, "{r2}");
        assert_eq!(Fit::default().r_squared(), None);
    }
}
