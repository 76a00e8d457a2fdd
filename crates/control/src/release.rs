//! Letting the load go: when ([`ReleaseTrigger`]), and how the controller learns that it has
//! ([`Notice`]): told at the release, or noticing it itself from the force the cable no
//! longer pulls with ([`LoadLossDetector`]).
//!
//! **The air drop.** Released in passing, the load keeps the velocity it had and falls under
//! gravity and its drag, F = −½ ρ C_dA |v − w| (v − w), in the mean wind w the vehicle knows
//! (none if it does not). At each control tick [`DropAim`] predicts, from the measured state,
//! where a load let go now would touch the ground (an RK4 fall at 2 ms, the touchdown
//! interpolated within its last step). It assumes that until the release the load keeps its
//! present velocity, so that a release τ s later lands v τ further on; the release is the
//! physics step at which that landing point reaches the target along the direction of travel,
//! provided it passes within 0.5 m of the target there (a vehicle whose predicted landing
//! point does not pass over the target is not passing it). The vehicle flies its line through
//! the target at cruise speed, so that assumption holds to the swing of the load.
//!
//! **Noticing the loss.** With the cable's pull T n on the vehicle, m ξ̈ = f b₃ − m g e₃ + T n.
//! Over a window of control ticks the detector estimates the force the vehicle feels besides
//! its thrust and weight, F̂ = m (Δξ̇/Δt + g e₃) − mean(f b₃), from the measured velocity and
//! the thrust the motors give for what it commanded (through the first-order lag it believes
//! they have: a lagging thrust would otherwise read as a lost load in the take-off's climb),
//! and compares its vertical part with the load's weight: s = −F̂_z / (m_c g), about 1 while
//! the load hangs and 0 once it is gone. The load is noticed lost at the second tick in a row
//! with s below the threshold (one noisy window is no loss), once the detector has felt it
//! (s above the threshold at an earlier tick: a load resting on the ground at the start is
//! not a loss).

use std::collections::VecDeque;

use nalgebra::{Vector2, Vector3};
use slung_dynamics::{State, drag_force};

use crate::ControlError;

/// When the load is let go.
#[derive(Debug, Clone, PartialEq)]
pub enum ReleaseTrigger {
    /// At this physics step (at its start).
    AtStep(u64),
    /// At the first control tick from `after_s` (s) on with the measured vehicle within
    /// `tolerance` (m) of `position` (world, m): over the target, once the hold is over.
    Hovering {
        /// Earliest time, s.
        after_s: f64,
        /// Where the vehicle must be, m.
        position: Vector3<f64>,
        /// How close, m.
        tolerance: f64,
    },
    /// In passing, where the load is predicted to land on the target.
    InPassing(DropAim),
}

/// How the controller learns that the load is gone.
#[derive(Debug, Clone, PartialEq)]
pub enum Notice {
    /// Told at the release: it flies its next command without the load.
    Told,
    /// It must notice the loss from its own measurements: each vehicle's detector, with
    /// what that vehicle believes (one per vehicle, in the plant's order). A team's
    /// controller learns it from the first vehicle to notice.
    Detected(Vec<DetectorParams>),
    /// It never learns (for comparison): it goes on compensating a load that is not there.
    Never,
}

/// A release: its trigger and how the controller learns of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Release {
    /// When the load is let go.
    pub trigger: ReleaseTrigger,
    /// How the controller learns it.
    pub notice: Notice,
}

/// Settings of the load-loss detector (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorParams {
    /// The vehicle mass the controller believes, kg.
    pub vehicle_mass: f64,
    /// The load mass the controller believes, kg.
    pub load_mass: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// The load's share of its weight below which it is taken as gone.
    pub threshold: f64,
    /// The span of control ticks over which the force is estimated, s (rounded to whole
    /// ticks, at least one).
    pub window_s: f64,
    /// The motors' time constant the controller believes, s (0: thrust follows at once).
    pub motor_time_constant: f64,
}

/// The longest detection window, s. The detector notices a loss about (1 − threshold) of its
/// window after it (0.1 s: three ticks), while the vehicle climbs away on the thrust for a
/// load it no longer carries: a window over 10 s (a hundred times the default, over thirty
/// times the longest studied) is a detector too slow to matter, and one of 1e12 s asked its
/// history for 1.7 PB.
const LONGEST_WINDOW_S: f64 = 10.0;

/// The most control ticks a detector's window spans, whatever it is given: 10 s at 10 kHz
/// (its history 5.6 MB, summed at each tick). A window that `DetectorParams::validate`
/// accepts reaches it only with a controller faster than 10 kHz; the detector then averages
/// over its last 100,000 ticks rather than allocate from an unchecked number.
const MOST_WINDOW_TICKS: usize = 100_000;

impl DetectorParams {
    /// Checks the threshold in (0, 1), the window in (0, 10] s and the masses positive.
    pub fn validate(&self) -> Result<(), ControlError> {
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return Err(ControlError::InvalidSetting {
                name: "release.detection_threshold",
                value: self.threshold,
                reason: "must lie strictly between 0 and 1 (a share of the load's weight)",
            });
        }
        if !(self.window_s.is_finite() && self.window_s > 0.0 && self.window_s <= LONGEST_WINDOW_S) {
            return Err(ControlError::InvalidSetting {
                name: "release.detection_window_s",
                value: self.window_s,
                reason: "must be finite, > 0 s and at most 10 s (a detector slower than that is none)",
            });
        }
        if !(self.motor_time_constant.is_finite() && self.motor_time_constant >= 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "vehicle.motor_time_constant_s",
                value: self.motor_time_constant,
            });
        }
        for (name, value) in [("load.mass", self.load_mass), ("vehicle.mass", self.vehicle_mass)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ControlError::InvalidParameter { name, value });
            }
        }
        Ok(())
    }
}

/// What the vehicle knows of the load's fall for an air drop (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropAim {
    /// Where the load is to land, world x–y, m.
    pub target: Vector2<f64>,
    /// Height of the load's centre when it touches the ground (its radius), m.
    pub touchdown_height: f64,
    /// The cable length the controller believes, m (it locates the load from the measured
    /// cable direction).
    pub cable_length: f64,
    /// The load mass the controller believes, kg.
    pub load_mass: f64,
    /// The load's drag area C_d A the controller believes, m².
    pub drag_area: f64,
    /// Air density, kg/m³.
    pub air_density: f64,
    /// The mean wind the vehicle knows, world, m/s (zero if it knows none).
    pub wind: Vector3<f64>,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Whether to lead the target by the fall (`true`, the air drop) or release with the load
    /// straight above it (`false`, for comparison).
    pub lead: bool,
}

/// The prediction's integration step, s.
const FALL_STEP: f64 = 2e-3;

/// No fall lasts longer than this, s (a drop from 1 km in still air takes 14 s).
const LONGEST_FALL: f64 = 30.0;

/// Below this horizontal speed the vehicle is not passing anything, m/s.
const PASSING_SPEED: f64 = 0.05;

/// The farthest the target may lie from the track of the predicted landing point for the
/// vehicle to be passing it, m. On the line, gusts of 0.5 m/s on both bodies put that track
/// at most 0.16 m off the target at a release (studies/air-drop.toml under batch seeds 1–10,
/// 2,000 runs, where this was chosen; 0.10 m under its committed seed, 0.013 m in the forest
/// air drop). Hovering after the take-off, the noise in the measured velocity points
/// anywhere: across the line it put the target abeam, 3.2 m off the track, and the load was
/// let go there (issue #37).
const PASSING_DISTANCE: f64 = 0.5;

impl DropAim {
    /// Where a load at `position` (world, m) moving at `velocity` (m/s), let go now, touches
    /// the ground (x–y, m), and how long it falls (s); `None` if it is on the ground already
    /// or does not come down within 30 s.
    pub fn landing(&self, position: &Vector3<f64>, velocity: &Vector3<f64>) -> Option<(Vector2<f64>, f64)> {
        if position.z <= self.touchdown_height {
            return None;
        }
        let acceleration = |v: &Vector3<f64>| {
            let drag = if self.drag_area > 0.0 {
                drag_force(self.drag_area, self.air_density, &(v - self.wind)) / self.load_mass
            } else {
                Vector3::zeros()
            };
            drag - Vector3::new(0.0, 0.0, self.gravity)
        };
        let (mut p, mut v, mut t) = (*position, *velocity, 0.0);
        let h = FALL_STEP;
        while t < LONGEST_FALL {
            // RK4 on (p, v): ṗ = v, v̇ = a(v).
            let k1 = acceleration(&v);
            let k2 = acceleration(&(v + k1 * (0.5 * h)));
            let k3 = acceleration(&(v + k2 * (0.5 * h)));
            let k4 = acceleration(&(v + k3 * h));
            let next_p = p + (v * 6.0 + (k1 + k2 + k3) * h) * (h / 6.0);
            let next_v = v + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            if next_p.z <= self.touchdown_height {
                // Within the step, the touchdown of the motion at constant acceleration k1
                // (exact without drag): ½ a τ² + v_z τ + (z − z_t) = 0, the root in (0, h].
                let (a, b, c) = (0.5 * k1.z, v.z, p.z - self.touchdown_height);
                let tau =
                    if a.abs() < 1e-12 { -c / b } else { (-b - (b * b - 4.0 * a * c).max(0.0).sqrt()) / (2.0 * a) };
                let tau = tau.clamp(0.0, h);
                let at = p + v * tau + k1 * (0.5 * tau * tau);
                return Some((at.xy(), t + tau));
            }
            (p, v, t) = (next_p, next_v, t + h);
        }
        None
    }

    /// How long from now (s) the release should come for the load of the `measured` state to
    /// land on the target, if the vehicle is passing it (moving at 0.05 m/s or more, with the
    /// target within 0.5 m of the track its predicted landing point moves along); negative if
    /// that moment has passed.
    pub fn release_in(&self, measured: &State) -> Option<f64> {
        let position = measured.load_position(self.cable_length);
        let velocity = measured.load_velocity(self.cable_length);
        let (travel, speed) = (velocity.xy(), velocity.xy().norm());
        if speed < PASSING_SPEED {
            return None;
        }
        let landing = if self.lead { self.landing(&position, &velocity)?.0 } else { position.xy() };
        let wait = (self.target - landing).dot(&travel) / (speed * speed);
        // Released then, the load lands where its track passes closest to the target: the
        // wait alone is near zero whenever the target is abeam, however far off.
        let miss = (self.target - landing - travel * wait).norm();
        (miss <= PASSING_DISTANCE).then_some(wait)
    }
}

/// Estimates the force the load pulls the vehicle with, from measured velocities and
/// commanded thrusts, and says when it has gone (module docs).
#[derive(Debug, Clone)]
pub struct LoadLossDetector {
    params: DetectorParams,
    /// Ticks the window spans.
    ticks: usize,
    /// (time, measured velocity, mean thrust over the period from that tick, world frame),
    /// newest last.
    history: VecDeque<(f64, Vector3<f64>, Vector3<f64>)>,
    felt: bool,
    /// Ticks in a row with the share under the threshold.
    below: u8,
    last_share: Option<f64>,
    /// The thrust magnitude the motors give now, as the detector models them, N.
    motors: Option<f64>,
    control_period: f64,
}

/// The ticks a window of `window_s` spans at `control_period` (s): rounded, at least one and
/// at most `MOST_WINDOW_TICKS`, whatever the numbers (a NaN or a negative ratio is one tick).
fn window_ticks(window_s: f64, control_period: f64) -> usize {
    let ticks = (window_s / control_period).round();
    if ticks >= MOST_WINDOW_TICKS as f64 {
        MOST_WINDOW_TICKS
    } else if ticks >= 1.0 {
        // In [1, MOST_WINDOW_TICKS): a whole number that usize holds exactly.
        ticks as usize
    } else {
        1
    }
}

impl LoadLossDetector {
    /// A detector with `params`, for a controller ticking every `control_period` s. Its window
    /// spans at least one tick and at most 100,000, whether `params` were validated or not.
    pub fn new(params: DetectorParams, control_period: f64) -> Self {
        let ticks = window_ticks(params.window_s, control_period);
        Self {
            params,
            ticks,
            history: VecDeque::with_capacity(ticks + 1),
            felt: false,
            below: 0,
            last_share: None,
            motors: None,
            control_period,
        }
    }

    /// The load's share of its weight in the force the vehicle felt over the window ending
    /// at this tick (`time`, s; the `measured` state), if the window is full.
    pub fn share(&mut self, time: f64, measured: &State) -> Option<f64> {
        self.history.push_back((time, measured.velocity, Vector3::zeros()));
        if self.history.len() > self.ticks + 1 {
            self.history.pop_front();
        }
        if self.history.len() < self.ticks + 1 {
            return None;
        }
        let p = &self.params;
        let (t0, v0, _) = self.history[0];
        let span = time - t0;
        let thrust = self.history.iter().take(self.ticks).map(|(_, _, f)| f).sum::<Vector3<f64>>() / self.ticks as f64;
        let felt = p.vehicle_mass * ((measured.velocity.z - v0.z) / span + p.gravity) - thrust.z;
        self.last_share = Some(-felt / (p.load_mass * p.gravity));
        self.last_share
    }

    /// The share found at the latest full window, if any.
    pub fn last_share(&self) -> Option<f64> {
        self.last_share
    }

    /// Whether the load has gone by this tick (`time`, s; the `measured` state): its share
    /// is under the threshold for the second tick in a row, after it had been felt above it.
    pub fn lost(&mut self, time: f64, measured: &State) -> bool {
        let Some(share) = self.share(time, measured) else { return false };
        if share >= self.params.threshold {
            self.felt = true;
            self.below = 0;
            false
        } else {
            self.below = self.below.saturating_add(1);
            self.felt && self.below >= 2
        }
    }

    /// Records the thrust (N) commanded at this tick, held until the next: the mean thrust the
    /// motors give over the period, along the measured body axis.
    pub fn commanded(&mut self, thrust: f64, measured: &State) {
        let tau = self.params.motor_time_constant;
        let period = self.control_period;
        // The first command sets the motors (the closed loop starts them trimmed).
        let now = self.motors.unwrap_or(thrust);
        let (mean, next) = if tau > 0.0 {
            // f(t) = c + (f₀ − c) e^{−t/τ}: its mean over the period and its value at the end.
            let decay = slung_math::exp(-period / tau);
            (thrust + (now - thrust) * (tau / period) * (1.0 - decay), thrust + (now - thrust) * decay)
        } else {
            (thrust, thrust)
        };
        self.motors = Some(next);
        if let Some(last) = self.history.back_mut() {
            last.2 = mean * measured.body_z();
        }
    }
}

/// How many control periods late an air drop may still be made: the predicted moment moves
/// by a period per tick, plus its noise.
const LATE_TICKS: f64 = 3.0;

/// A release in progress over a run: what the closed loop keeps between steps.
#[derive(Debug, Clone)]
pub(crate) struct ReleaseProgress {
    release: Option<Release>,
    /// One per vehicle, for a release that must be noticed.
    detectors: Vec<LoadLossDetector>,
    /// The physics step the release is set for, once it is.
    scheduled: Option<u64>,
    /// Whether the load has been let go.
    released: bool,
    /// Which vehicles know (the controller knows once one does).
    vehicles_noticed: [bool; slung_dynamics::MAX_TEAM],
    control_period: f64,
}

impl ReleaseProgress {
    /// The progress of `release` (none: the load is carried throughout) for a controller
    /// ticking every `control_period` s.
    pub(crate) fn new(release: Option<&Release>, control_period: f64) -> Self {
        let detectors = match release.map(|r| &r.notice) {
            Some(Notice::Detected(params)) => {
                params.iter().map(|p| LoadLossDetector::new(*p, control_period)).collect()
            }
            _ => Vec::new(),
        };
        let scheduled = match release.map(|r| &r.trigger) {
            Some(ReleaseTrigger::AtStep(step)) => Some(*step),
            _ => None,
        };
        Self {
            release: release.cloned(),
            detectors,
            scheduled,
            released: false,
            vehicles_noticed: [false; slung_dynamics::MAX_TEAM],
            control_period,
        }
    }

    /// At a control tick (`step`, `time` s, `tracked` the measured state of the body the
    /// reference is for: the vehicle, or a team's load; physics step `dt` s): sets the release
    /// step when its trigger fires.
    pub(crate) fn at_tick(&mut self, step: u64, time: f64, tracked: &State, dt: f64) {
        if self.scheduled.is_some() {
            return;
        }
        let period = self.control_period;
        self.scheduled = match self.release.as_ref().map(|r| &r.trigger) {
            Some(ReleaseTrigger::Hovering { after_s, position, tolerance }) => {
                (time >= *after_s && (tracked.position - position).norm() <= *tolerance).then_some(step)
            }
            // A moment just missed is taken now (a noisy prediction may jump past a whole
            // tick); one long past is no drop.
            Some(ReleaseTrigger::InPassing(aim)) => aim
                .release_in(tracked)
                .filter(|&wait| wait < period && wait > -LATE_TICKS * period)
                .map(|wait| step + (wait.max(0.0) / dt).round() as u64),
            Some(ReleaseTrigger::AtStep(_)) | None => None,
        };
    }

    /// Whether the load is let go at the start of `step` (once).
    pub(crate) fn release_now(&mut self, step: u64) -> bool {
        let now = !self.released && self.scheduled == Some(step);
        self.released |= now;
        now
    }

    /// At a control tick, from each vehicle's `measured` state: which vehicles learn now that
    /// the load is gone (set in `noticed`, once each), and whether the controller learns it now
    /// (once: at the first vehicle's notice).
    pub(crate) fn notice(&mut self, time: f64, measured: &[State], noticed: &mut [bool]) -> bool {
        if self.release.is_none() {
            return false;
        }
        let controller_knew = self.vehicles_noticed.contains(&true);
        for (i, vehicle) in measured.iter().enumerate() {
            if self.vehicles_noticed[i] {
                continue;
            }
            let now = match self.release.as_ref().map(|r| &r.notice) {
                Some(Notice::Told) => self.released,
                Some(Notice::Detected(_)) => self.detectors.get_mut(i).is_some_and(|d| d.lost(time, vehicle)),
                Some(Notice::Never) | None => false,
            };
            self.vehicles_noticed[i] = now;
            noticed[i] = now;
        }
        !controller_knew && noticed.contains(&true)
    }

    /// At a control tick, after the command: the thrust commanded to vehicle `i` (N), for its
    /// detector.
    pub(crate) fn commanded(&mut self, i: usize, thrust: f64, measured: &State) {
        if let Some(detector) = self.detectors.get_mut(i) {
            detector.commanded(thrust, measured);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn aim(drag_area: f64, lead: bool) -> DropAim {
        DropAim {
            target: Vector2::new(2.0, 0.0),
            touchdown_height: 0.03,
            cable_length: 0.873,
            load_mass: 0.05,
            drag_area,
            air_density: 1.225,
            wind: Vector3::zeros(),
            gravity: 9.81,
            lead,
        }
    }

    /// Issue #37: hovering 3.6 m short of the target, with noise in the measured velocity
    /// pointing across the line, the target is abeam (the wait is 0) but 3.6 m off the
    /// predicted track: no release. On the line the track may pass up to 0.5 m off it.
    #[test]
    fn a_vehicle_with_the_target_abeam_far_off_its_track_is_not_passing_it() {
        let mut state = State::hover(Vector3::new(-1.6, 0.0, 1.5));
        state.velocity = Vector3::new(0.0, 0.06, 0.0);
        for lead in [true, false] {
            assert_eq!(aim(0.0, lead).release_in(&state), None, "lead {lead}");
        }
        // On the line at 1 m/s, the load straight above a point 0.4 m (0.6 m) beside the
        // target's: 0.2 s from it, passing (and not).
        state.velocity = Vector3::new(1.0, 0.0, 0.0);
        for (offset, passing) in [(0.4, true), (0.6, false), (-0.49, true)] {
            state.position = Vector3::new(1.8, offset, 1.5);
            let wait = aim(0.0, false).release_in(&state);
            assert_eq!(wait.is_some(), passing, "offset {offset} m: {wait:?}");
            if let Some(wait) = wait {
                assert_relative_eq!(wait, 0.2, epsilon = 1e-12);
            }
        }
    }

    /// Without drag the fall is the parabola: t = √(2 h / g), x = v t.
    #[test]
    fn the_predicted_landing_of_a_drag_free_load_is_the_parabola() {
        let (position, velocity) = (Vector3::new(0.0, 0.0, 0.63), Vector3::new(1.0, 0.2, 0.0));
        let (landing, fall) = aim(0.0, true).landing(&position, &velocity).unwrap();
        let expected = (2.0 * (0.63 - 0.03) / 9.81_f64).sqrt();
        assert_relative_eq!(fall, expected, epsilon = 1e-9);
        assert_relative_eq!(landing, Vector2::new(expected, 0.2 * expected), epsilon = 1e-9);
        // Drag shortens the throw; a tail wind the vehicle knows lengthens it again.
        let dragged = aim(0.02, true).landing(&position, &velocity).unwrap().0;
        assert!(dragged.x < expected - 1e-3, "{dragged}");
        let windy = DropAim { wind: Vector3::new(3.0, 0.0, 0.0), ..aim(0.02, true) };
        assert!(windy.landing(&position, &velocity).unwrap().0.x > expected + 1e-3);
    }

    #[test]
    fn the_release_leads_the_target_by_the_throw() {
        let mut state = State::hover(Vector3::new(0.0, 0.0, 1.5));
        state.velocity = Vector3::new(1.0, 0.0, 0.0);
        let fall = (2.0 * (1.5 - 0.873 - 0.03) / 9.81_f64).sqrt();
        assert_relative_eq!(aim(0.0, true).release_in(&state).unwrap(), 2.0 - fall, epsilon = 1e-9);
        assert_relative_eq!(aim(0.0, false).release_in(&state).unwrap(), 2.0, epsilon = 1e-12);
        state.velocity = Vector3::new(0.01, 0.0, 0.2);
        assert_eq!(aim(0.0, true).release_in(&state), None);
    }

    /// An AR.Drone's detector (0.38 kg) of a 50 g load: threshold 0.5, a 0.1 s window, no lag.
    fn ar_drone_detector() -> DetectorParams {
        DetectorParams {
            vehicle_mass: 0.38,
            load_mass: 0.05,
            gravity: 9.81,
            threshold: 0.5,
            window_s: 0.1,
            motor_time_constant: 0.0,
        }
    }

    /// The share is the load's weight over its weight while it hangs in hover, and none once
    /// the vehicle accelerates up at m_c g / m under the same thrust.
    #[test]
    fn the_detector_feels_the_load_and_its_loss() {
        let params = ar_drone_detector();
        let (m, m_c, g) = (params.vehicle_mass, params.load_mass, params.gravity);
        let period = 1.0 / 30.0;
        let mut detector = LoadLossDetector::new(params, period);
        let mut state = State::hover(Vector3::new(0.0, 0.0, 1.5));
        let thrust = (m + m_c) * g;
        for k in 0..4 {
            assert!(!detector.lost(f64::from(k) * period, &state));
            detector.commanded(thrust, &state);
        }
        assert!(detector.felt);
        // Released at tick 3: one tick later a third of the window has felt the loss (share
        // 2/3, still above half), two ticks later two thirds (under half), three ticks later
        // all of it: the second tick in a row under half.
        for (k, share) in [(4, 2.0 / 3.0), (5, 1.0 / 3.0), (6, 0.0)] {
            state.velocity.z += m_c * g / m * period;
            let lost = detector.lost(f64::from(k) * period, &state);
            detector.commanded(thrust, &state);
            assert_relative_eq!(detector.last_share().unwrap(), share, epsilon = 1e-9);
            assert_eq!(lost, k >= 6, "tick {k}");
        }
    }

    /// Motors that lag: a step in the commanded thrust reaches the vehicle through
    /// f(t) = c + (f₀ − c) e^{−t/τ}; the detector's mean over the period is that curve's.
    #[test]
    fn the_detector_models_the_motors_lag() {
        let params = DetectorParams {
            vehicle_mass: 0.38,
            load_mass: 0.05,
            gravity: 9.81,
            threshold: 0.5,
            window_s: 0.1,
            motor_time_constant: 0.05,
        };
        let period = 0.04;
        let mut detector = LoadLossDetector::new(params, period);
        let state = State::hover(Vector3::new(0.0, 0.0, 1.5));
        detector.share(0.0, &state);
        detector.commanded(4.0, &state);
        detector.share(period, &state);
        detector.commanded(5.0, &state);
        // The mean of 5 − e^{−t/τ} over [0, T]: 5 − (τ/T)(1 − e^{−T/τ}).
        let decay = slung_math::exp(-period / 0.05);
        let mean = 5.0 - (0.05 / period) * (1.0 - decay);
        assert_relative_eq!(detector.history.back().unwrap().2.z, mean, epsilon = 1e-12);
        assert_relative_eq!(detector.motors.unwrap(), 5.0 - decay, epsilon = 1e-12);
    }

    /// The fall in a known wind, against an independent integration of
    /// m v̇ = −½ ρ C_dA |v − w| (v − w) − m g e₃ (semi-implicit Euler at 10 µs, the touchdown
    /// interpolated linearly): a 50 g load with C_dA = 0.02 m² let go 3 m up in a
    /// (−3, 2, 0) m/s wind lands 1.26 m from where it would in still air. The prediction
    /// agrees to 8 µm (asserted at 0.1 mm); with the wind's sign flipped it is 2.29 m off.
    #[test]
    fn a_known_wind_moves_the_predicted_landing_as_an_independent_integration_does() {
        let wind = Vector3::new(-3.0, 2.0, 0.0);
        let (position, velocity) = (Vector3::new(0.5, -0.2, 3.0), Vector3::new(1.0, 0.5, 0.3));
        let windy = DropAim { wind, ..aim(0.02, true) };
        let independent = |wind: Vector3<f64>| {
            let (m, k, g, h) = (windy.load_mass, 0.5 * windy.air_density * windy.drag_area, windy.gravity, 1e-5);
            let (mut p, mut v, mut t) = (position, velocity, 0.0);
            loop {
                let u = v - wind;
                v += (-k * u.norm() * u / m - Vector3::new(0.0, 0.0, g)) * h;
                let next = p + v * h;
                if next.z <= windy.touchdown_height {
                    let s = (p.z - windy.touchdown_height) / (p.z - next.z);
                    return ((p + (next - p) * s).xy(), t + s * h);
                }
                (p, t) = (next, t + h);
            }
        };
        let (landing, fall) = windy.landing(&position, &velocity).unwrap();
        let (expected, expected_fall) = independent(wind);
        assert!((landing - expected).norm() < 1e-4, "predicted {landing}, integrated {expected}");
        assert_relative_eq!(fall, expected_fall, epsilon = 1e-4);
        // The wind matters here: still air and the flipped wind land far from it.
        let still = aim(0.02, true).landing(&position, &velocity).unwrap().0;
        assert!((still - expected).norm() > 1.0, "still air {still}, windy {expected}");
        assert!((independent(-wind).0 - expected).norm() > 2.0);
    }

    /// Issue #37: a detector that never felt the load (its share under the threshold from the
    /// start, as for a load resting on the ground under a vehicle that carries only itself)
    /// reports no loss however long the share stays low; one that felt the load and then
    /// lost it does.
    #[test]
    fn a_load_resting_on_the_ground_from_the_start_is_not_a_loss() {
        let params = ar_drone_detector();
        let (m, m_c, g) = (params.vehicle_mass, params.load_mass, params.gravity);
        let period = 1.0 / 30.0;
        let state = State::hover(Vector3::new(0.0, 0.0, 0.9));
        let mut resting = LoadLossDetector::new(params, period);
        let mut carried = LoadLossDetector::new(params, period);
        let (mut resting_lost, mut carried_lost) = (Vec::new(), Vec::new());
        for k in 0..20 {
            let t = f64::from(k) * period;
            // The vehicle hovers on its own weight: the resting load pulls nothing.
            resting_lost.push(resting.lost(t, &state));
            resting.commanded(m * g, &state);
            assert_relative_eq!(resting.last_share().unwrap_or(0.0), 0.0, epsilon = 1e-9);
            // The same hover, carrying the load for the first ten ticks and not after.
            carried_lost.push(carried.lost(t, &state));
            carried.commanded(if k < 10 { (m + m_c) * g } else { m * g }, &state);
        }
        assert!(resting_lost.iter().all(|lost| !lost), "{resting_lost:?}");
        assert_eq!(carried_lost.iter().position(|&lost| lost), Some(13), "{carried_lost:?}");
    }

    /// Issue #37: `detection_window_s = 1e12` asked for a 1.7 PB history (the process
    /// aborted) and 1e300 indexed past its end (a panic): validation refuses any window over
    /// 10 s, with the key and the number.
    #[test]
    fn a_detection_window_of_1e12_s_is_refused_with_its_key() {
        let params = |window_s| DetectorParams { window_s, ..ar_drone_detector() };
        for window_s in [1e12, 1e300, 10.000_001, f64::INFINITY, f64::NAN, 0.0, -0.1] {
            let error = params(window_s).validate().expect_err("refused");
            assert_eq!(error.key(), Some("release.detection_window_s"), "{window_s}: {error}");
        }
        for window_s in [1e-3, 0.1, 0.3, 10.0] {
            assert!(params(window_s).validate().is_ok(), "{window_s}");
        }
    }

    /// Issue #37: a detector built from a window nobody validated neither allocates from it
    /// nor indexes past its history: it spans at most 100,000 ticks, and at least one.
    #[test]
    fn a_detector_built_from_a_window_of_1e300_s_neither_aborts_nor_panics() {
        let state = State::hover(Vector3::new(0.0, 0.0, 1.5));
        for (window_s, ticks) in [
            (1e300, MOST_WINDOW_TICKS),
            (1e12, MOST_WINDOW_TICKS),
            (f64::INFINITY, MOST_WINDOW_TICKS),
            (f64::NAN, 1),
            (-1.0, 1),
            (0.0, 1),
            (0.1, 3),
        ] {
            let params = DetectorParams { window_s, ..ar_drone_detector() };
            let mut detector = LoadLossDetector::new(params, 1.0 / 30.0);
            assert_eq!(detector.ticks, ticks, "{window_s}");
            assert!(detector.history.capacity() <= MOST_WINDOW_TICKS + 1 + 64);
            for k in 0..5 {
                assert!(!detector.lost(f64::from(k) / 30.0, &state));
                detector.commanded(4.0, &state);
            }
        }
    }
}
