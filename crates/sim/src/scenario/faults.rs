//! `[[faults]]`: what breaks during the run. Each table is checked here and turned into the
//! closed loop's [`InjectedFault`] (docs/scenario.md).

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_control::{FaultKind, FaultTrigger, InjectedFault, MissionParams};

use crate::scenario::problem::{Problem, problem};

/// One `[[faults]]` table as written.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFault {
    pub(crate) kind: String,
    pub(crate) vehicle: Option<String>,
    pub(crate) rotor: Option<i64>,
    pub(crate) force_factor: Option<f64>,
    pub(crate) ramp_s: Option<f64>,
    pub(crate) at_s: Option<f64>,
    pub(crate) at_x: Option<f64>,
    pub(crate) told: Option<bool>,
    pub(crate) speed: Option<f64>,
    pub(crate) direction_deg: Option<f64>,
    pub(crate) duration_s: Option<f64>,
}

/// What the faults need from the rest of the scenario.
pub(crate) struct FaultContext<'a> {
    /// A team's vehicle names, in order (none for one vehicle).
    pub(crate) names: Option<&'a [String]>,
    /// The mission as written, for `at_x`.
    pub(crate) mission: Option<&'a MissionParams>,
    pub(crate) physics_dt: f64,
    pub(crate) duration: f64,
    /// Whether any body has a drag area (a gust acts through drag only).
    pub(crate) has_drag: bool,
}

const KINDS: &str = "\"rotor\", \"cable_snap\", \"vehicle_stop\", \"gust\"";

/// The faults of `raw`, checked against the scenario.
pub(crate) fn build(raw: &[RawFault], context: &FaultContext<'_>) -> Result<Vec<InjectedFault>, Problem> {
    raw.iter().enumerate().map(|(i, fault)| one(i, fault, context)).collect()
}

fn one(i: usize, raw: &RawFault, context: &FaultContext<'_>) -> Result<InjectedFault, Problem> {
    let key = |field: &str| format!("faults[{i}].{field}");
    let refuse = |field: &str, given: bool, why: &str| {
        if given { Err(problem(key(field), format!("not a key of a {} fault: {why}", raw.kind))) } else { Ok(()) }
    };
    let is = |kind: &str| raw.kind == kind;
    if !["rotor", "cable_snap", "vehicle_stop", "gust"].contains(&raw.kind.as_str()) {
        return Err(problem(key("kind"), format!("unknown fault `{}` (known: {KINDS})", raw.kind)));
    }
    let vehicle = if is("gust") {
        refuse("vehicle", raw.vehicle.is_some(), "a gust blows on every body")?;
        0
    } else {
        match (context.names, &raw.vehicle) {
            (None, None) => 0,
            (None, Some(_)) => {
                return Err(problem(key("vehicle"), "one vehicle's fault names no vehicle: remove the key"));
            }
            (Some(_), None) => return Err(problem(key("vehicle"), "a team's fault names its vehicle")),
            (Some(names), Some(name)) => names.iter().position(|n| n == name).ok_or_else(|| {
                problem(key("vehicle"), format!("no vehicle is named `{name}` (the team's: {})", names.join(", ")))
            })?,
        }
    };
    if !is("rotor") {
        refuse("rotor", raw.rotor.is_some(), "only a rotor fault names a rotor")?;
        refuse("force_factor", raw.force_factor.is_some(), "only a rotor fault keeps a factor of its force")?;
        refuse("ramp_s", raw.ramp_s.is_some(), "only a rotor fault ramps")?;
    }
    if !is("gust") {
        refuse("speed", raw.speed.is_some(), "only a gust has a speed")?;
        refuse("direction_deg", raw.direction_deg.is_some(), "only a gust has a direction")?;
        refuse("duration_s", raw.duration_s.is_some(), "only a gust has a duration")?;
    }
    let kind = match raw.kind.as_str() {
        "rotor" => {
            let rotor = raw.rotor.ok_or_else(|| problem(key("rotor"), "a rotor fault names its rotor (0-3)"))?;
            if !(0..4).contains(&rotor) {
                return Err(problem(key("rotor"), format!("{rotor} is no rotor: 0-3, as in docs/model.md")));
            }
            let force_factor = raw.force_factor.ok_or_else(|| {
                problem(key("force_factor"), "a rotor fault says what is left of its force, in [0, 1]")
            })?;
            if !(0.0..=1.0).contains(&force_factor) {
                return Err(problem(key("force_factor"), format!("{force_factor} is invalid: must lie in [0, 1]")));
            }
            let ramp_s = raw.ramp_s.unwrap_or(0.0);
            if !(ramp_s.is_finite() && ramp_s >= 0.0) {
                return Err(problem(key("ramp_s"), format!("{ramp_s} is invalid: must be finite and >= 0 s")));
            }
            FaultKind::Rotor { vehicle, rotor: rotor as usize, force_factor, ramp_s }
        }
        "cable_snap" => FaultKind::CableSnap { vehicle },
        "vehicle_stop" => FaultKind::VehicleStop { vehicle },
        _ => {
            refuse("told", raw.told.is_some(), "wind is not something a controller is told of")?;
            let speed = raw.speed.ok_or_else(|| problem(key("speed"), "a gust has a speed (m/s)"))?;
            if !(speed.is_finite() && speed >= 0.0) {
                return Err(problem(key("speed"), format!("{speed} is invalid: must be finite and >= 0 m/s")));
            }
            let direction =
                raw.direction_deg.ok_or_else(|| problem(key("direction_deg"), "a gust has a direction (deg)"))?;
            if !direction.is_finite() {
                return Err(problem(key("direction_deg"), "must be finite"));
            }
            if let Some(d) = raw.duration_s.filter(|d| !(d.is_finite() && *d > 0.0)) {
                return Err(problem(key("duration_s"), format!("{d} is invalid: must be finite and > 0 s")));
            }
            if !context.has_drag {
                return Err(problem(
                    key("kind"),
                    "a gust pushes through drag, and no body has any: give vehicle.drag_area (a team's \
                     vehicles[].drag_area) or load.drag_area",
                ));
            }
            let (s, c) = slung_math::sin_cos(direction.to_radians());
            FaultKind::Gust { velocity: speed * Vector3::new(c, s, 0.0), duration_s: raw.duration_s }
        }
    };
    let trigger = match (raw.at_s, raw.at_x) {
        (Some(_), Some(_)) => return Err(problem(key("at_x"), "give either at_s or at_x, not both")),
        (None, None) => return Err(problem(key("at_s"), "a fault strikes at a time (at_s) or a place (at_x)")),
        (Some(t), None) => {
            if !(t.is_finite() && t >= 0.0 && t < context.duration) {
                return Err(problem(
                    key("at_s"),
                    format!("must lie in [0, {}) s, the run's duration", context.duration),
                ));
            }
            // At the physics step nearest: a time drawn at random in a batch need not be a
            // whole number of steps.
            FaultTrigger::AtStep((t / context.physics_dt).round() as u64)
        }
        (None, Some(x)) => {
            let mission =
                context.mission.ok_or_else(|| problem(key("at_x"), "a place along the mission needs a [mission]"))?;
            let line = mission.target - mission.start;
            let length = line.norm();
            if !(x.is_finite() && x >= 0.0 && x <= length) {
                return Err(problem(
                    key("at_x"),
                    format!("{x} m is invalid: must lie along the mission's line, in [0, {length}] m"),
                ));
            }
            let direction: Vector2<f64> = if length > 0.0 { line / length } else { Vector2::x() };
            FaultTrigger::Along { start: mission.start, direction, distance: x }
        }
    };
    // Nobody is told of the wind.
    let told = !matches!(kind, FaultKind::Gust { .. }) && raw.told.unwrap_or(true);
    Ok(InjectedFault { kind, trigger, told })
}
