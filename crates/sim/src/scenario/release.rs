//! `[release]`: the load let go during the run. The file's table is checked here and turned
//! into the closed loop's [`Release`] (its trigger and how the controller learns of it) and
//! the [`ReleaseSpec`] the summary and the outcome rules read.
//!
//! An air drop (`"air_drop"`, or `"over_target"` for comparison) is made in passing: the
//! vehicle's line runs on through the target at cruise speed for one second and only then
//! slows to a stop ([`overflown`]), so that the load is let go at full speed.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_control::{DetectorParams, DropAim, Mission, MissionParams, Notice, Release, ReleaseTrigger};
use slung_dynamics::{SystemParams, WindParams};

use crate::scenario::problem::{Problem, problem};
use crate::scenario::schema::{RawRelease, RawReleaseWhen, SuccessCriteria};

/// When the load is let go.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReleaseWhen {
    /// Hovering over the target, once the mission's hold is over.
    AtTarget,
    /// At this time, s.
    AtTime(f64),
    /// In passing, where the load is predicted to land on the target.
    AirDrop,
    /// In passing, with the load straight above the target (no lead: for comparison).
    OverTarget,
}

impl ReleaseWhen {
    /// Whether the release is made in passing (the vehicle flies on through the target).
    pub fn in_passing(self) -> bool {
        matches!(self, Self::AirDrop | Self::OverTarget)
    }
}

/// The release as the summary and the outcome rules see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReleaseSpec {
    /// When.
    pub when: ReleaseWhen,
    /// Whether the controller is told at the release (else it must notice).
    pub informed: bool,
    /// Where the load is to come to rest, x–y, m: the mission's target (none for a hover:
    /// a timed release with nowhere to deliver).
    pub target: Option<Vector2<f64>>,
}

/// Time the vehicle's line runs on past the target at cruise speed in an air drop, s.
pub const OVERFLY_S: f64 = 1.0;

/// The mission `params` with its line run on through the target: one second at the forward
/// speed and the distance the smoothstep needs to slow down from it (V T / 2 with
/// T = 1.5 V / a).
pub fn overflown(params: &MissionParams) -> MissionParams {
    let v = params.forward_speed;
    let ramp_distance = 0.75 * v * v / params.forward_acceleration;
    let line = params.target - params.start;
    let direction = line / line.norm().max(1e-12);
    MissionParams { target: params.target + direction * (v * OVERFLY_S + ramp_distance), ..params.clone() }
}

impl RawRelease {
    /// What `when` asks for.
    pub(crate) fn when(&self) -> Result<ReleaseWhen, Problem> {
        match &self.when {
            RawReleaseWhen::Named(name) => match name.as_str() {
                "at_target" => Ok(ReleaseWhen::AtTarget),
                "air_drop" => Ok(ReleaseWhen::AirDrop),
                "over_target" => Ok(ReleaseWhen::OverTarget),
                other => Err(problem(
                    "release.when",
                    format!(
                        "unknown release `{other}` (known: \"at_target\", \"air_drop\", \"over_target\", {{ time_s = T }})"
                    ),
                )),
            },
            RawReleaseWhen::At(t) => Ok(ReleaseWhen::AtTime(*t)),
        }
    }
}

/// What the release needs from the rest of the scenario.
pub(crate) struct ReleaseContext<'a> {
    pub(crate) plant: &'a SystemParams,
    pub(crate) believed: &'a SystemParams,
    /// The mission as flown (for an air drop, overflown) and the target as written.
    pub(crate) mission: Option<(&'a Mission, Vector2<f64>)>,
    pub(crate) physics_dt: f64,
    pub(crate) duration: f64,
    pub(crate) wind: &'a WindParams,
    pub(crate) success: &'a SuccessCriteria,
    /// The load's radius: its centre's height when it touches the ground, m.
    pub(crate) load_radius: f64,
}

/// The detector's defaults (`docs/scenario.md`): half the load's weight, over 0.1 s.
const DETECTION_THRESHOLD: f64 = 0.5;
const DETECTION_WINDOW_S: f64 = 0.1;

/// The release of `raw` (`when` as [`RawRelease::when`] read it), checked against the
/// scenario: the detector's window within the run here, its other ranges by the closed loop
/// that takes the release.
pub(crate) fn build(
    raw: &RawRelease,
    when: ReleaseWhen,
    context: &ReleaseContext<'_>,
) -> Result<(ReleaseSpec, Release), Problem> {
    if context.plant.ground.is_none() {
        return Err(problem("release", "a released load falls to the ground: the scenario needs a [ground]"));
    }
    if raw.informed {
        let given = [
            ("release.detect", raw.detect.is_some()),
            ("release.detection_threshold", raw.detection_threshold.is_some()),
            ("release.detection_window_s", raw.detection_window_s.is_some()),
        ];
        if let Some((key, _)) = given.iter().find(|(_, given)| *given) {
            return Err(problem(*key, "only an uninformed controller (release.informed = false) detects the loss"));
        }
    }
    if raw.detect == Some(false) {
        let given = [
            ("release.detection_threshold", "threshold", raw.detection_threshold.is_some()),
            ("release.detection_window_s", "window", raw.detection_window_s.is_some()),
        ];
        if let Some((key, what, _)) = given.iter().find(|(_, _, given)| *given) {
            return Err(problem(
                *key,
                format!(
                    "a {what} for the loss detector, but with release.detect = false no detector runs: remove it, \
                     or set detect = true"
                ),
            ));
        }
    }
    // The detector keeps the window's ticks: a window longer than the run never fills (and an
    // absurd one, 1e12 s, would be an allocation of petabytes).
    if let Some(window) = raw.detection_window_s
        && !(window.is_finite() && window > 0.0 && window <= context.duration)
    {
        let window = if window.abs() < 1e6 { window.to_string() } else { format!("{window:e}") };
        return Err(problem(
            "release.detection_window_s",
            format!(
                "{window} s is invalid: must be finite, > 0 and at most the run's duration ({} s): the force is \
                 estimated over the window, and a window longer than the run never fills",
                context.duration
            ),
        ));
    }
    let notice = match (raw.informed, raw.detect) {
        (true, _) => Notice::Told,
        (false, Some(false)) => Notice::Never,
        (false, Some(true) | None) => Notice::Detected(vec![DetectorParams {
            vehicle_mass: context.believed.vehicle.mass,
            load_mass: context.believed.load.mass,
            gravity: context.believed.gravity,
            threshold: raw.detection_threshold.unwrap_or(DETECTION_THRESHOLD),
            window_s: raw.detection_window_s.unwrap_or(DETECTION_WINDOW_S),
            motor_time_constant: context.believed.vehicle.motor_time_constant,
        }]),
    };
    if raw.wind_known && !when.in_passing() {
        return Err(problem("release.wind_known", "only an air drop aims with the wind"));
    }
    let mission = context.mission;
    let trigger = match when {
        ReleaseWhen::AtTime(t) => {
            let dt = context.physics_dt;
            let steps = t / dt;
            if !(t.is_finite() && t >= 0.0 && t < context.duration) {
                return Err(problem(
                    "release.when.time_s",
                    format!("must lie in [0, {}) s, the run's duration", context.duration),
                ));
            }
            if (steps - steps.round()).abs() > 1e-6 {
                return Err(problem(
                    "release.when.time_s",
                    format!(
                        "{t} s is not a whole number of physics steps (physics.dt = {dt} s): the release is at a step"
                    ),
                ));
            }
            ReleaseTrigger::AtStep(steps.round() as u64)
        }
        ReleaseWhen::AtTarget => {
            let (mission, target) =
                mission.ok_or_else(|| problem("release.when", "\"at_target\" needs a [mission]"))?;
            let p = mission.params();
            ReleaseTrigger::Hovering {
                after_s: mission.arrival_time() + p.hold_s,
                position: Vector3::new(target.x, target.y, p.cruise_height),
                tolerance: context.success.arrival_tolerance,
            }
        }
        ReleaseWhen::AirDrop | ReleaseWhen::OverTarget => {
            let (_, target) = mission.ok_or_else(|| problem("release.when", "an air drop needs a [mission]"))?;
            let b = context.believed;
            ReleaseTrigger::InPassing(DropAim {
                target,
                touchdown_height: context.load_radius,
                cable_length: b.load.cable_length,
                load_mass: b.load.mass,
                drag_area: b.drag.load_drag_area,
                air_density: b.drag.air_density,
                wind: if raw.wind_known { context.wind.mean } else { Vector3::zeros() },
                gravity: b.gravity,
                lead: when == ReleaseWhen::AirDrop,
            })
        }
    };
    let target = mission.map(|(_, target)| target);
    Ok((ReleaseSpec { when, informed: raw.informed, target }, Release { trigger, notice }))
}

#[cfg(test)]
mod tests {
    use crate::Scenario;

    const BASE: &str = "name = \"r\"\n[mission]\nstart = [-1.6, 0.0]\ntarget = [1.6, 0.0]\n\
                        [initial]\nposition = [-1.6, 0.0, 1.1]\n";

    fn error(text: &str) -> crate::ScenarioError {
        Scenario::from_toml_named(text, "r.toml").expect_err("invalid")
    }

    #[test]
    fn a_release_is_checked_against_the_scenario_with_located_errors() {
        let e = error(&format!("{BASE}[release]\nwhen = \"at_target\"\n"));
        assert_eq!(e.key.as_deref(), Some("release"), "{e}");
        assert!(e.message.contains("[ground]"), "{e}");
        let grounded = format!("{BASE}[ground]\n");
        let e = error(&format!("{grounded}[release]\nwhen = \"at_once\"\n"));
        assert_eq!((e.key.as_deref(), e.location.map(|l| l.line)), (Some("release.when"), Some(9)), "{e}");
        let e = error(&format!("{grounded}[release]\nwhen = {{ time_s = 2.0005 }}\n"));
        assert_eq!(e.key.as_deref(), Some("release.when.time_s"), "{e}");
        assert!(e.message.contains("whole number of physics steps"), "{e}");
        let e = error(&format!("{grounded}[release]\nwhen = {{ time_s = 500.0 }}\n"));
        assert!(e.message.contains("duration"), "{e}");
        let e = error(&format!("{grounded}[release]\nwhen = \"at_target\"\ndetect = false\n"));
        assert_eq!(e.key.as_deref(), Some("release.detect"), "{e}");
        let e =
            error(&format!("{grounded}[release]\nwhen = \"at_target\"\ninformed = false\ndetection_threshold = 1.5\n"));
        assert_eq!(e.key.as_deref(), Some("release.detection_threshold"), "{e}");
        let e = error(&format!("{grounded}[release]\nwhen = \"at_target\"\nwind_known = true\n"));
        assert_eq!(e.key.as_deref(), Some("release.wind_known"), "{e}");
        let scenario = Scenario::from_toml(&format!("{grounded}[release]\nwhen = \"air_drop\"\n")).unwrap();
        // The vehicle flies on through the target: 1 s at 0.3 m/s and 0.225 m to stop.
        let m = scenario.mission().unwrap();
        approx::assert_relative_eq!(m.params().target.x, 1.6 + 0.3 + 0.225, epsilon = 1e-12);
        assert_eq!(scenario.release().unwrap().target, Some(nalgebra::Vector2::new(1.6, 0.0)));
    }

    /// Issue #37: `detection_threshold = 5.0` with `detect = false` was accepted and ignored (a
    /// threshold for a detector that does not run); so was a window.
    #[test]
    fn a_detector_setting_with_detect_false_is_refused() {
        let grounded = format!("{BASE}[ground]\n");
        for setting in ["detection_threshold = 5.0", "detection_window_s = 0.2"] {
            let e = error(&format!(
                "{grounded}[release]\nwhen = \"at_target\"\ninformed = false\ndetect = false\n{setting}\n"
            ));
            let key = format!("release.{}", setting.split(' ').next().unwrap());
            assert_eq!((e.key.as_deref(), e.location.map(|l| l.line)), (Some(key.as_str()), Some(12)), "{e}");
            assert!(e.message.contains("no detector runs"), "{e}");
        }
    }

    /// Issue #37: a detection window of 1e12 s aborted the run (an allocation of 1.7 PB) and
    /// one of 1e300 s panicked, and `slung check` said ok to both: a window must be finite,
    /// > 0 and within the run.
    #[test]
    fn a_detection_window_longer_than_the_run_is_refused() {
        let text = format!("duration_s = 5.0\n{BASE}[ground]\n");
        for window in ["1e12", "1e300", "inf", "nan", "0.0", "-0.1", "5.001"] {
            let e = error(&format!(
                "{text}[release]\nwhen = \"at_target\"\ninformed = false\ndetection_window_s = {window}\n"
            ));
            assert_eq!(
                (e.key.as_deref(), e.location.map(|l| l.line)),
                (Some("release.detection_window_s"), Some(12)),
                "{e}"
            );
            assert!(e.message.contains("at most the run's duration (5 s)"), "{e}");
        }
        Scenario::from_toml(&format!(
            "{text}[release]\nwhen = {{ time_s = 2.0 }}\ninformed = false\ndetection_window_s = 5.0\n"
        ))
        .unwrap();
    }

    /// A hover has nowhere to deliver: a timed release there completes the run, with no
    /// landing error (it was once judged against the origin).
    #[test]
    fn a_timed_release_in_a_hover_completes_with_no_landing_error() {
        let text = "name = \"h\"\nduration_s = 4.0\n[hover]\nposition = [0.3, 0.0, 1.5]\n[ground]\n\
                    [release]\nwhen = { time_s = 1.0 }\n";
        let summary = Scenario::from_toml(text).unwrap().simulation().run().unwrap();
        assert_eq!(summary.outcome, crate::Outcome::Completed, "{:?}", summary.reason);
        let release = summary.release.unwrap();
        assert_eq!((release.time_s, release.landing_error_m), (Some(1.0), None));
        assert!(release.touchdown_s.is_some());
    }
}
