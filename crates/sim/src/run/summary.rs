//! The mission summary printed after a run and written as JSON on request: a common part (the
//! run, its outcome and its end) and sections that the run's observers fill, each for what it
//! watched ([`MissionSummary`] and [`MotionSummary`]: the mission metrics; [`ClearanceSummary`]
//! and [`ContactSummary`]: the contact stop; the cable events, the planner, the release, a
//! team's vehicles). This module is data only: the observers import it, not the other way.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};
use slung_avoidance::Contact;

use crate::run::events::CableSummary;
use crate::run::outcome::Outcome;
use crate::run::release::ReleaseSummary;
use crate::run::team::TeamSummary;

/// What one run did. Distances in m, speeds in m/s, times in s, angles in degrees. `None`
/// where a metric does not apply (no mission, nothing within monitor range). The sections'
/// fields read as the summary's own in JSON (flattened). In a team's run the mission's figures
/// are of the load (its reference is the load's), the swing the load's below its vehicles, the
/// tilt and saturation any vehicle's, the clearances any vehicle's, cable's or the load's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed of the run.
    pub seed: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Why, in words (collision, divergence or interruption details).
    pub reason: Option<String>,
    /// Simulated time, s.
    pub simulated_time_s: f64,
    /// How the mission was flown.
    #[serde(flatten)]
    pub mission: MissionSummary,
    /// How close the bodies came to the obstacles and the ground.
    #[serde(flatten)]
    pub clearance: ClearanceSummary,
    /// How the load swung and the vehicles tilted and saturated.
    #[serde(flatten)]
    pub motion: MotionSummary,
    /// Distance from where the mission ends (the target, at the landing height if it lands) at
    /// the end, m.
    pub final_distance_to_target: Option<f64>,
    /// The first contact.
    #[serde(flatten)]
    pub contact: ContactSummary,
    /// Slack-cable and ground events, for runs whose model has them (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable: Option<CableSummary>,
    /// What the lattice planner did, for runs flown with it (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<PlannerSummary>,
    /// What the release did, for runs that let the load go (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<ReleaseSummary>,
    /// Each vehicle and cable of a team, for a team's runs (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub team: Option<TeamSummary>,
    /// Each fault and what followed it, for runs with `[[faults]]` (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<Vec<crate::run::faults::FaultSummary>>,
}

/// How the body the mission is for (the vehicle; a team's load) flew it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MissionSummary {
    /// First time within `arrival_tolerance` of the target, s.
    pub time_to_target_s: Option<f64>,
    /// Forward speed asked for during the cruise, m/s.
    pub commanded_speed: Option<f64>,
    /// Mean speed along the line over the stretch the reference flies at constant speed,
    /// timed by the body's own passage of its ends, m/s.
    pub mean_forward_speed: Option<f64>,
    /// 1 − mean / commanded, as a fraction.
    pub forward_speed_loss: Option<f64>,
    /// R² of a linear fit of along-line position against time over the cruise.
    pub cruise_linearity_r2: Option<f64>,
    /// Largest distance left of the line (positive), m.
    pub max_deviation_left: Option<f64>,
    /// Largest distance right of the line (positive), m.
    pub max_deviation_right: Option<f64>,
    /// Largest distance behind the reference along the line, m.
    pub max_lag_behind_reference: Option<f64>,
    /// Horizontal path flown until arrival (or the end) over the line's length.
    pub path_length_ratio: Option<f64>,
    /// Largest horizontal acceleration across the line, m/s².
    pub peak_lateral_acceleration: Option<f64>,
}

/// The smallest clearances of the run, m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ClearanceSummary {
    /// Smallest vehicle–obstacle clearance, m.
    pub min_clearance_vehicle: Option<f64>,
    /// Smallest load–obstacle clearance, m.
    pub min_clearance_load: Option<f64>,
    /// Smallest cable–obstacle clearance, m.
    pub min_clearance_cable: Option<f64>,
    /// Smallest load–ground clearance, m (`None` for a run that stopped before its first
    /// step was measured: a divergence at step 0).
    pub min_clearance_load_ground: Option<f64>,
}

/// How the load swung and the vehicles tilted.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotionSummary {
    /// Largest swing of the load from the vertical below its vehicles while it hangs, degrees.
    pub peak_swing_deg: f64,
    /// RMS swing over the run while it hangs, degrees.
    pub rms_swing_deg: f64,
    /// Time from which the swing stayed below 5° to the end, s (0: never above; none: above
    /// at the end).
    pub swing_settled_5deg_s: Option<f64>,
    /// The same for 2°, s.
    pub swing_settled_2deg_s: Option<f64>,
    /// Largest tilt of a vehicle, degrees.
    pub peak_tilt_deg: f64,
    /// Time with at least one rotor command of a vehicle clipped, s.
    pub rotor_saturation_s: f64,
}

/// The first contact of the run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactSummary {
    /// The first contact, if any.
    pub first_contact: Option<Contact>,
    /// The load's swing from the vertical at the first contact, degrees.
    pub swing_at_contact_deg: Option<f64>,
}

/// What the lattice planner did over a run (`avoidance.kind = "lattice_planner"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannerSummary {
    /// Replans.
    pub replans: u64,
    /// Replans where no candidate kept `min_clearance` and the planner flew the one that kept
    /// farthest away.
    pub blocked_replans: u64,
    /// Smallest rate κ along the nominal schedule at a control tick (1: on schedule, 0: stopped).
    pub slowest_rate: f64,
}

fn opt(value: Option<f64>, unit: &str, scale: f64, digits: usize) -> String {
    value.map_or("—".to_string(), |v| format!("{:.*} {unit}", digits, v * scale).trim_end().to_string())
}

impl Summary {
    /// The summary as an aligned two-column table.
    pub fn table(&self) -> String {
        let rows: Vec<(&str, String)> = vec![
            ("scenario", self.scenario.clone()),
            ("seed", self.seed.to_string()),
            ("outcome", self.outcome.as_str().to_string()),
            ("reason", self.reason.clone().unwrap_or_else(|| "—".into())),
            ("simulated time", format!("{:.3} s", self.simulated_time_s)),
            ("time to target", opt(self.mission.time_to_target_s, "s", 1.0, 2)),
            ("commanded forward speed", opt(self.mission.commanded_speed, "m/s", 1.0, 3)),
            ("mean forward speed", opt(self.mission.mean_forward_speed, "m/s", 1.0, 3)),
            ("forward speed loss", opt(self.mission.forward_speed_loss, "%", 100.0, 2)),
            ("cruise linearity R²", opt(self.mission.cruise_linearity_r2, "", 1.0, 5)),
            (
                "max deviation left / right",
                format!(
                    "{} / {}",
                    opt(self.mission.max_deviation_left, "m", 1.0, 3),
                    opt(self.mission.max_deviation_right, "m", 1.0, 3)
                ),
            ),
            ("max lag behind the reference", opt(self.mission.max_lag_behind_reference, "m", 1.0, 3)),
            ("path length / line length", opt(self.mission.path_length_ratio, "", 1.0, 4)),
            ("peak lateral acceleration", opt(self.mission.peak_lateral_acceleration, "m/s²", 1.0, 2)),
            ("min clearance vehicle", opt(self.clearance.min_clearance_vehicle, "m", 1.0, 3)),
            ("min clearance load", opt(self.clearance.min_clearance_load, "m", 1.0, 3)),
            ("min clearance cable", opt(self.clearance.min_clearance_cable, "m", 1.0, 3)),
            ("min load–ground clearance", opt(self.clearance.min_clearance_load_ground, "m", 1.0, 3)),
            (
                "peak / RMS load swing",
                format!("{:.2}° / {:.2}°", self.motion.peak_swing_deg, self.motion.rms_swing_deg),
            ),
            (
                "swing below 5° / 2° from",
                format!(
                    "{} / {}",
                    opt(self.motion.swing_settled_5deg_s, "s", 1.0, 3),
                    opt(self.motion.swing_settled_2deg_s, "s", 1.0, 3)
                ),
            ),
            ("peak tilt", format!("{:.2}°", self.motion.peak_tilt_deg)),
            ("rotor saturation time", format!("{:.3} s", self.motion.rotor_saturation_s)),
            ("final distance to target", opt(self.final_distance_to_target, "m", 1.0, 4)),
        ];
        let mut rows = rows;
        if let Some(c) = &self.cable {
            rows.push(("slack events / jerks", format!("{} / {}", c.slack_events, c.jerks)));
            rows.push(("peak jerk impulse", format!("{:.4} N·s", c.peak_jerk_impulse)));
            rows.push(("time slack", format!("{:.3} s", c.slack_s)));
            rows.push(("peak cable tension", format!("{:.3} N", c.peak_tension)));
            rows.push(("load lift-off", opt(c.lift_off_s, "s", 1.0, 3)));
            rows.push(("load set-down", opt(c.set_down_s, "s", 1.0, 3)));
            rows.push(("set-down distance to target", opt(c.set_down_distance_to_target, "m", 1.0, 3)));
        }
        if let Some(r) = &self.release {
            rows.push(("release", opt(r.time_s, "s", 1.0, 3)));
            rows.push(("vehicle height excursion", opt(r.vehicle_height_excursion_m, "m", 1.0, 4)));
            rows.push(("vehicle settled within 2 cm after", opt(r.vehicle_settle_s, "s", 1.0, 3)));
            rows.push(("loss detected after", opt(r.detection_delay_s, "s", 1.0, 3)));
            rows.push(("load touchdown", opt(r.touchdown_s, "s", 1.0, 3)));
            rows.push(("landing error", opt(r.landing_error_m, "m", 1.0, 3)));
            rows.push(("landing speed", opt(r.landing_speed_mps, "m/s", 1.0, 2)));
        }
        if let Some(p) = &self.planner {
            rows.push(("planner replans / blocked", format!("{} / {}", p.replans, p.blocked_replans)));
            rows.push(("planner slowest rate", format!("{:.3}", p.slowest_rate)));
        }
        let mut rows: Vec<(String, String)> = rows.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        if let Some(t) = &self.team {
            if let (Some(d), Some([a, b])) = (t.min_vehicle_distance_m, &t.closest_pair) {
                rows.push(("closest vehicles".into(), format!("{d:.3} m (`{a}`, `{b}`)")));
            }
            rows.push(("peak load tracking error".into(), format!("{:.4} m", t.peak_load_tracking_error_m)));
            for v in &t.vehicles {
                rows.push((
                    format!("`{}` tilt / saturation / tension / slack", v.name),
                    format!(
                        "{:.2}° / {:.3} s / {:.3}–{:.3} N / {:.3} s",
                        v.peak_tilt_deg, v.rotor_saturation_s, v.min_tension_n, v.max_tension_n, v.slack_s
                    ),
                ));
            }
        }
        for f in self.faults.iter().flatten() {
            let what = match (&f.vehicle, f.rotor) {
                (Some(v), Some(r)) => format!("`{v}` rotor {r}"),
                (Some(v), None) => format!("{} `{v}`", f.kind),
                (None, Some(r)) => format!("rotor {r}"),
                (None, None) => f.kind.clone(),
            };
            let noticed = match (f.told, f.noticed_s.zip(f.struck_s), &f.noticed_as) {
                (true, _, _) => "told".to_string(),
                (false, Some((noticed, struck)), Some(kind)) => {
                    format!("not told; noticed as {kind} {:.3} s later", noticed - struck)
                }
                _ => "not told; not noticed".to_string(),
            };
            rows.push((format!("fault: {what}"), format!("{} ({noticed})", opt(f.struck_s, "s", 1.0, 3))));
            rows.push((
                "  load excursion / vehicle tilt / spin".into(),
                format!(
                    "{} / {} / {}",
                    opt(f.load_max_excursion_m, "m", 1.0, 3),
                    f.vehicle_peak_tilt_deg.map_or("—".into(), |t| format!("{t:.2}°")),
                    opt(f.vehicle_peak_spin_rate, "rad/s", 1.0, 2)
                ),
            ));
            rows.push((
                "  vehicle / load down".into(),
                format!("{} / {}", opt(f.vehicle_down_s, "s", 1.0, 3), opt(f.load_down_s, "s", 1.0, 3)),
            ));
        }
        let width = rows.iter().map(|(k, _)| k.chars().count()).max().unwrap_or(0);
        let mut out = String::new();
        for (key, value) in rows {
            let pad = width - key.chars().count();
            let _ = writeln!(out, "  {key}{}  {value}", " ".repeat(pad));
        }
        out
    }

    /// Flat string map (for the log's `summary` metadata record).
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let json = serde_json::to_value(self).unwrap_or_default();
        let mut map = BTreeMap::new();
        if let serde_json::Value::Object(fields) = json {
            for (k, v) in fields {
                let text = match v {
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                map.insert(k, text);
            }
        }
        map
    }
}
