//! Issue #26, delivery by release: the shipped release scenarios against their targets, the
//! release's events and scene in the log, the exact instant of a timed release, and the
//! committed spreads of the air drop and of the forest air drop.

use std::collections::BTreeMap;

use slung::sim::Batch;
use slung::sim::log::recorder::EVENT_TOPIC;
use slung::sim::run::events::{EventKind, EventMessage};
use slung::sim::run::release::ReleaseSummary;
use slung::{Outcome, Scenario, Summary};

use crate::common::{
    committed_rows_of, files_in, fly, load, load_edited, messages_on, root, run_logged, scenario_path, slung,
    states_of, temp_dir,
};

fn release_of(summary: &Summary) -> ReleaseSummary {
    assert_eq!(summary.outcome, Outcome::Delivered, "{}: {:?}", summary.scenario, summary.reason);
    summary.release.clone().expect("a release block")
}

/// Told at the release, the controller drops the load from its model at the same tick: the
/// vehicle does not move (measured excursion 0.03 mm; target 5 cm, asserted at 1 mm so that a
/// controller that kept compensating, 20 cm off, fails), and the load lands 1.3 cm from the
/// target (the residual swing of the hold), at 3.36 m/s after a 0.62 m fall (√(2 g h) = 3.49).
#[test]
fn an_informed_release_at_hover_leaves_the_vehicle_where_it_was() {
    let r = release_of(&fly(&load("release-hover")));
    let excursion = r.vehicle_height_excursion_m.unwrap();
    assert!(excursion < 1e-3, "excursion {excursion} m");
    assert_eq!(r.vehicle_settle_s, Some(0.0));
    assert_eq!(r.detection_delay_s, None);
    let (error, speed) = (r.landing_error_m.unwrap(), r.landing_speed_mps.unwrap());
    assert!((error - 0.013).abs() < 0.003, "landing error {error} m");
    assert!((speed - 3.36).abs() < 0.05, "landing speed {speed} m/s");
    // The fall from the release to the touchdown: h = 1.5 − 0.873 − 0.05 m, t = √(2h/g).
    let fall = r.touchdown_s.unwrap() - r.time_s.unwrap();
    let expected = (2.0 * (1.5 - 0.873 - 0.05) / 9.81_f64).sqrt();
    assert!((fall - expected).abs() < 0.01, "fall {fall} s, free fall {expected} s");
}

/// Uninformed, the controller notices the loss when the force it feels from the load has
/// been under half its weight for two ticks: measured 0.100 s (three ticks) and 19 mm of
/// climb (targets 0.15 s and 15 cm). The same release never noticed leaves the vehicle 0.20 m
/// up, the offset at which its height law balances the load it still compensates.
#[test]
fn an_uninformed_release_is_noticed_within_two_ticks_and_one_never_noticed_is_not_settled() {
    let r = release_of(&fly(&load("release-detected")));
    // Three ticks: 100 physics steps.
    let delay = r.detection_delay_s.unwrap();
    assert!((delay - 0.100).abs() < 1e-9, "detected after {delay} s");
    let excursion = r.vehicle_height_excursion_m.unwrap();
    assert!((excursion - 0.019).abs() < 0.002, "excursion {excursion} m");
    let never = load("release-detected").with_overrides([("release.detect", toml::Value::Boolean(false))]).unwrap();
    let r = release_of(&fly(&never));
    assert_eq!(r.detection_delay_s, None);
    assert_eq!(r.vehicle_settle_s, None, "never back within 2 cm");
    let offset = r.vehicle_height_excursion_m.unwrap();
    // Still adding the tension m_c (a + g) it believes in, the controller asks for
    // (m + m_c)(a + g) = m g at rest: a = −g m_c / (m + m_c), which its height law
    // 3 tanh(2 e) gives at e = atanh(x) / 2, x = g m_c / (3 (m + m_c)).
    let (m, m_c) = (0.38, 0.05);
    let x = 9.81 * m_c / (3.0 * (m + m_c));
    let balance = 0.25 * slung::math::ln((1.0 + x) / (1.0 - x));
    assert!((offset - balance).abs() < 0.01 * balance, "offset {offset} m, balance {balance} m");
}

/// The air drop at 1 m/s from 1.5 m, no noise: the load lands 1 mm from the target (target
/// 0.1 m); let go straight above it, it lands 0.32 m on, the throw of its fall at 1 m/s.
#[test]
fn an_air_drop_lands_on_the_target_and_a_drop_from_straight_above_overshoots_by_the_throw() {
    let r = release_of(&fly(&load("air-drop")));
    assert!(r.landing_error_m.unwrap() < 0.005, "{:?}", r.landing_error_m);
    let above = load("air-drop").with_overrides([("release.when", toml::Value::from("over_target"))]).unwrap();
    let summary = fly(&above);
    assert_eq!(summary.outcome, Outcome::TimedOut);
    let error = summary.release.unwrap().landing_error_m.unwrap();
    let throw = (2.0 * (1.5 - 0.873 - 0.05) / 9.81_f64).sqrt();
    assert!((error - throw).abs() < 0.05, "landing error {error} m, throw {throw} m");
}

/// The log holds the release and the touchdown as events, the falling load in the state, and
/// the scene draws no cable once the load is let go.
#[test]
fn the_log_shows_the_release_the_fall_and_the_touchdown() {
    let (summary, bytes) = run_logged(&load("release-hover"));
    let r = release_of(&summary);
    let events: Vec<EventMessage> = messages_on(&bytes, EVENT_TOPIC);
    let kinds: Vec<EventKind> = events.iter().map(|e| e.event).collect();
    let release = events.iter().find(|e| e.event == EventKind::Release).expect("a release event");
    assert_eq!(release.t, r.time_s.unwrap());
    assert!(kinds.contains(&EventKind::ReleaseNoticed), "{kinds:?}");
    let touchdown = events.iter().find(|e| e.event == EventKind::LoadTouchDown).expect("a touchdown");
    assert!((touchdown.t - r.touchdown_s.unwrap()).abs() <= 1e-3);
    let states = states_of(&bytes);
    let last = states.last().unwrap();
    assert!(last.load_z < 0.051 && (last.z - 1.5).abs() < 1e-3, "load at {} m, vehicle at {} m", last.load_z, last.z);
    let mut cables = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap().map(Result::unwrap) {
        if message.channel.topic == "/slung/scene" {
            let scene = <foxglove::schemas::SceneUpdate as prost::Message>::decode(message.data.as_ref()).unwrap();
            for entity in scene.entities.iter().filter(|e| e.id == "vehicle") {
                cables.insert(message.log_time, entity.lines.len());
            }
        }
    }
    let release_ns = (release.t * 1e9).round() as u64;
    assert!(cables.range(..release_ns).all(|(_, &n)| n == 1) && cables.range(release_ns..).all(|(_, &n)| n == 0));
    assert!(cables.range(release_ns..).count() > 10);
}

/// A timed release is at its physics step, wherever the vehicle is: here mid-line at
/// 0.3 m/s. The load then flies the parabola from where it was and as fast as it went (its
/// drag is nil): it lands where that parabola meets the ground, to the millimetre.
#[test]
fn a_timed_release_happens_at_its_step_and_the_load_flies_on_from_there() {
    let scenario = load_edited("release-hover", |t| t.replace("when = \"at_target\"", "when = { time_s = 10.25 }"));
    let (summary, bytes) = run_logged(&scenario);
    assert_eq!(summary.outcome, Outcome::TimedOut);
    let r = summary.release.unwrap();
    assert_eq!(r.time_s, Some(10.25));
    let states = states_of(&bytes);
    let k = states.iter().position(|s| s.t == 10.25).expect("a sample at the release");
    let (at, next) = (&states[k], &states[k + 1]);
    // The load's velocity at the release from the next sample, exact on a parabola.
    let (dt, g) = (next.t - at.t, 9.81);
    let (vx, vy) = ((next.load_x - at.load_x) / dt, (next.load_y - at.load_y) / dt);
    let vz = (next.load_z - at.load_z) / dt + 0.5 * g * dt;
    let height = at.load_z - 0.05;
    let fall = (vz + (vz * vz + 2.0 * g * height).sqrt()) / g;
    let landing = nalgebra::Vector2::new(at.load_x + vx * fall, at.load_y + vy * fall);
    let expected = (landing - nalgebra::Vector2::new(1.6, 0.0)).norm();
    let error = r.landing_error_m.unwrap();
    assert!((error - expected).abs() < 2e-3, "landing error {error} m, parabola {expected} m");
}

fn committed(study: &str) -> Vec<BTreeMap<String, String>> {
    committed_rows_of(&format!("studies/results/{study}"))
}

fn column(rows: &[&BTreeMap<String, String>], name: &str) -> Vec<f64> {
    rows.iter().filter_map(|r| r[name].parse().ok()).collect()
}

fn percentile(values: &[f64], p: f64) -> f64 {
    slung_cli::batch::percentile(values, p).unwrap()
}

/// The study's first `n` runs of each point re-flown: the committed rows exactly.
fn reflies(study: &str, n: usize) {
    let batch = Batch::load(&root().join("studies").join(format!("{study}.toml"))).unwrap();
    let text = std::fs::read_to_string(root().join("studies/results").join(study).join("runs.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    let per_point = batch.spec.runs_per_point;
    for point in 0..batch.len() / per_point {
        for replicate in 0..n {
            let index = point * per_point + replicate;
            assert_eq!(slung_cli::batch::csv_line(&batch.run_one(index, None)), rows[index], "{study} run {index}");
        }
    }
}

/// 100 seeded air drops with motion-capture noise and gusts (studies/air-drop.toml): aimed,
/// every load delivered and the landing error's 95th percentile 0.073 m (target 0.3 m); let go
/// straight above the target, none delivered, 0.33 m. The docs' table is this one.
#[test]
fn the_air_drop_spread_meets_its_targets_and_is_the_docs_table() {
    let rows = committed("air-drop");
    let mut table = String::from(
        "| release | runs | delivered | landing error p50 / p95 / max (m) | vehicle height excursion p95 (m) |\n|---|---|---|---|---|\n",
    );
    let mut p95 = Vec::new();
    for (point, name) in [
        ("air drop, aimed", "aimed (`air_drop`)"),
        ("released straight above the target", "straight above the target (`over_target`)"),
    ] {
        let of: Vec<&BTreeMap<String, String>> =
            rows.iter().filter(|r| r["parameters"] == format!("point=\"{point}\"")).collect();
        let errors = column(&of, "landing_error_m");
        let delivered = of.iter().filter(|r| r["outcome"] == "delivered").count();
        let max = errors.iter().cloned().fold(0.0, f64::max);
        table.push_str(&format!(
            "| {name} | {} | {delivered} | {:.3} / {:.3} / {max:.3} | {:.3} |\n",
            of.len(),
            percentile(&errors, 50.0),
            percentile(&errors, 95.0),
            percentile(&column(&of, "vehicle_height_excursion_m"), 95.0),
        ));
        p95.push((delivered, percentile(&errors, 95.0)));
    }
    assert_eq!(p95[0].0, 100);
    assert!(p95[0].1 <= 0.3 && p95[1].1 > 0.3, "{p95:?}");
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&table), "docs/reproduction.md should hold this table:\n{table}");
    reflies("air-drop", 2);
}

/// 100 seeded forests at 400 per hectare, the load dropped past the trees without stopping
/// (studies/forest-air-drop.toml): all delivered (target 95%), landing error p95 6 mm
/// (target 0.3 m).
#[test]
fn the_forest_air_drop_delivers_at_least_95_percent() {
    let rows = committed("forest-air-drop");
    let all: Vec<&BTreeMap<String, String>> = rows.iter().collect();
    let delivered = all.iter().filter(|r| r["outcome"] == "delivered").count();
    let errors = column(&all, "landing_error_m");
    let (p50, p95) = (percentile(&errors, 50.0), percentile(&errors, 95.0));
    assert!(all.len() == 100 && delivered >= 95 && p95 <= 0.3, "{delivered} delivered, p95 {p95} m");
    let line = format!("| forest air drop, lattice planner | {} | {delivered} | {p50:.3} / {p95:.3} |", all.len());
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&line), "docs/reproduction.md should hold this row:\n{line}");
    reflies("forest-air-drop", 2);
}

/// The release at hover, told, noticing and never noticing, for PFL and the geometric
/// baseline (studies/release-notice.toml, flown here in full: six deterministic runs): the
/// docs' table is this one.
#[test]
fn the_release_at_hover_table_is_the_docs_table() {
    let batch = Batch::load(&root().join("studies/release-notice.toml")).unwrap();
    let mut table = String::from(
        "| controller | learns of the release | vehicle height excursion (m) | back within 2 cm after (s) | noticed after (s) | landing error (m) |\n|---|---|---|---|---|---|\n",
    );
    let cell = |v: Option<f64>, digits: usize| v.map_or("—".to_string(), |v| format!("{v:.digits$}"));
    for index in 0..batch.len() {
        let row = batch.run_one(index, None);
        let r = release_of(row.summary.as_ref().unwrap());
        let controller = match row.parameters["controller.kind"].as_str() {
            Some("pfl") => "PFL",
            _ => "geometric baseline",
        };
        table.push_str(&format!(
            "| {controller} | {} | {} | {} | {} | {} |\n",
            row.parameters["point"].as_str().unwrap(),
            cell(r.vehicle_height_excursion_m, 3),
            cell(r.vehicle_settle_s, 2),
            cell(r.detection_delay_s, 3),
            cell(r.landing_error_m, 3),
        ));
    }
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&table), "docs/reproduction.md should hold this table:\n{table}");
}

/// The detector under motion-capture noise (1 cm, 2 cm/s) and an 80 ms motor lag, 100 seeded
/// runs per window (studies/release-detection.toml, committed): the docs' table is this one,
/// and the 0.3 s window notices every loss it is given, none early.
#[test]
fn the_detectors_window_trades_false_alarms_for_delay_and_is_the_docs_table() {
    let rows = committed("release-detection");
    let mut table = String::from(
        "| window (s) | runs | released (no false alarm before) | delivered | noticed after p50 / max (s) | vehicle height excursion p95 (m) |\n|---|---|---|---|---|---|\n",
    );
    let mut longest = None;
    for window in ["0.1", "0.2", "0.3"] {
        let of: Vec<&BTreeMap<String, String>> =
            rows.iter().filter(|r| r["parameters"].contains(&format!("release.detection_window_s={window}"))).collect();
        let released = of.iter().filter(|r| !r["release_s"].is_empty()).count();
        let delivered = of.iter().filter(|r| r["outcome"] == "delivered").count();
        let delays = column(&of, "detection_delay_s");
        let max = delays.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        table.push_str(&format!(
            "| {window} | {} | {released} | {delivered} | {:.3} / {max:.3} | {:.3} |\n",
            of.len(),
            percentile(&delays, 50.0),
            percentile(&column(&of, "vehicle_height_excursion_m"), 95.0),
        ));
        longest = Some((released, delays.iter().all(|d| *d > 0.0)));
    }
    let (released, none_early) = longest.unwrap();
    assert!(released >= 95 && none_early, "{released} released");
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&table), "docs/reproduction.md should hold this table:\n{table}");
    reflies("release-detection", 2);
}

/// The overrides of studies/air-drop.toml: motion-capture noise, a vehicle drag area and
/// Dryden gusts of 0.5 m/s.
fn noisy_gusty(scenario: &Scenario) -> Scenario {
    let gusts = toml::Value::Array(vec![0.5.into(), 0.5.into(), 0.2.into()]);
    scenario
        .with_overrides([
            ("sensor.position_std", toml::Value::from(0.01)),
            ("sensor.velocity_std", toml::Value::from(0.02)),
            ("vehicle.drag_area", toml::Value::from(0.03)),
            ("environment.wind.gust_std", gusts),
            ("environment.wind.gust_length", toml::Value::from(30.0)),
            ("environment.wind.gust_reference_speed", toml::Value::from(4.0)),
        ])
        .unwrap()
}

/// Issue #37: hovering after the take-off, this seed's measured velocity pointed across the
/// line at 1.40 s with the target abeam 3.2 m off, and the load was let go there (3.24 m
/// short). Now it is let go while cruising along the line, and delivered.
#[test]
fn an_air_drop_never_releases_during_the_take_off() {
    let scenario = noisy_gusty(&load("air-drop"));
    let (cruise_start, cruise_end) = scenario.mission().unwrap().cruise_window();
    let summary = scenario.simulation().seed(11_955_523_188_542_291_088).run().unwrap();
    let t = summary.release.as_ref().and_then(|r| r.time_s).unwrap();
    assert!(t > cruise_start && t < cruise_end, "released at {t} s, cruise from {cruise_start} to {cruise_end} s");
    let error = release_of(&summary).landing_error_m.unwrap();
    assert!(error < 0.1, "landing error {error} m");
}

/// Issue #37: the air-drop study flown in full under batch seed 424242 (the take-off
/// reproducer is its run 36; run 108, straight above, was let go at 2.40 s): every load, in
/// both modes, is let go while the vehicle cruises along the line.
#[test]
fn an_air_drop_study_under_another_batch_seed_releases_only_while_cruising() {
    let mut batch = Batch::load(&root().join("studies/air-drop.toml")).unwrap();
    batch.spec.seed = 424_242;
    let (cruise_start, cruise_end) = noisy_gusty(&load("air-drop")).mission().unwrap().cruise_window();
    let mut times = Vec::new();
    for index in 0..batch.len() {
        let row = batch.run_one(index, None);
        let summary = row.summary.as_ref().unwrap();
        let t = summary.release.as_ref().and_then(|r| r.time_s);
        assert!(t.is_some_and(|t| t > cruise_start && t < cruise_end), "run {index}: released at {t:?} s");
        times.push(t.unwrap());
    }
    assert_eq!(times.len(), 200);
}

/// An air drop into a 3 m/s head wind the vehicle knows (`wind_known`), no noise, with a
/// load of C_dA = 0.02 m²: the aim waits for the shorter throw and the load lands 0.06 mm
/// from the target (asserted at 1 cm); aimed for still air it lands 0.19 m short, the drift
/// the wind gives its 0.37 s fall, and aimed with the wind's sign flipped 0.29 m short.
#[test]
fn an_air_drop_aimed_with_a_known_head_wind_lands_on_the_target() {
    let windy = |known: bool| {
        load("air-drop")
            .with_overrides([
                ("environment.wind.mean", toml::Value::Array(vec![(-3.0).into(), 0.0.into(), 0.0.into()])),
                ("load.drag_area", toml::Value::from(0.02)),
                ("release.wind_known", toml::Value::Boolean(known)),
            ])
            .unwrap()
    };
    let known = fly(&windy(true));
    let error = known.release.unwrap().landing_error_m.unwrap();
    assert!(error < 0.01, "landing error {error} m");
    assert_eq!(known.outcome, Outcome::Delivered);
    let unknown = fly(&windy(false)).release.unwrap().landing_error_m.unwrap();
    assert!(unknown > 0.15, "aimed for still air: landing error {unknown} m");
}

/// Issue #37: `detection_window_s = 1e12` aborted the process on a 1.7 PB allocation, 1e300
/// panicked: both are bad input now (exit code 2), named by their key, and nothing runs.
#[test]
fn a_detection_window_of_1e12_s_is_bad_input_not_an_abort() {
    let dir = temp_dir();
    let path = scenario_path("release-detected");
    for window in ["1e12", "1e300"] {
        let set = format!("release.detection_window_s={window}");
        let out = slung(dir.path(), &["run", path.to_str().unwrap(), "--set", &set, "-o", "log.mcap", "-q"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{window}: {stderr}");
        assert!(stderr.contains("`release.detection_window_s`") && !stderr.contains("panicked"), "{window}: {stderr}");
        assert!(files_in(dir.path()).is_empty(), "{window}: {:?}", files_in(dir.path()));
    }
}
