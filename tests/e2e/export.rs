//! `slung export` writes exactly what was logged, and `slung inspect` says what a log holds:
//! a single vehicle's and a team's.

use slung::sim::LogFile;

use crate::common::{scenario_path, slung, states_of, temp_dir};

#[test]
fn csv_values_equal_the_logged_values() {
    let dir = temp_dir();
    let run = slung(dir.path(), &["run", scenario_path("paper-exp2").to_str().unwrap(), "-o", "run.mcap", "-q"]);
    assert!(run.status.success());
    let export = slung(dir.path(), &["export", "run.mcap", "--csv", "run.csv"]);
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    let csv = std::fs::read_to_string(dir.path().join("run.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), slung::sim::log::state::STATE_COLUMNS.join(","));
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let states = states_of(&bytes);
    for (rows, logged) in states.iter().enumerate() {
        let row: Vec<f64> =
            lines.next().expect("one row per state message").split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(row, logged.values().to_vec(), "row {rows}");
        assert!(row.iter().all(|v| v.is_finite()));
    }
    assert!(lines.next().is_none());
    assert!(states.len() > 1000);
}

/// The protobuf log (the default) and a JSON log of the same run export the same CSV, byte for
/// byte: the binary encoding changes nothing a reader sees. The protobuf log is the smaller.
#[test]
fn protobuf_and_json_logs_export_the_same_csv() {
    let dir = temp_dir();
    let text = std::fs::read_to_string(scenario_path("paper-exp2")).unwrap();
    assert!(!text.contains("[log]"));
    std::fs::write(dir.path().join("json.toml"), format!("{text}\n[log]\nencoding = \"json\"\n")).unwrap();
    let path = scenario_path("paper-exp2");
    for (scenario, log) in [(path.to_str().unwrap(), "protobuf.mcap"), ("json.toml", "json.mcap")] {
        assert!(slung(dir.path(), &["run", scenario, "-o", log, "-q"]).status.success());
        let csv = log.replace(".mcap", ".csv");
        let export = slung(dir.path(), &["export", log, "--csv", &csv]);
        assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    }
    let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert_eq!(read("protobuf.csv"), read("json.csv"));
    let (protobuf, json) = (read("protobuf.mcap").len(), read("json.mcap").len());
    assert!(protobuf < json, "protobuf log {protobuf} B, JSON log {json} B");
}

/// Flies coop-three-line on elastic cables (k = 2·10⁴ N/m, c = 2 N·s/m: each cable starts
/// unstretched and pulls after the first step, a `taut` event per vehicle) into `elastic.mcap`
/// in `dir`, with its summary in `elastic.json`.
fn fly_elastic_team(dir: &std::path::Path) {
    let scenario = scenario_path("coop-three-line");
    let set = ["cable.model=\"elastic\"", "cable.stiffness=2e4", "cable.damping=2.0"];
    let mut args = vec!["run", scenario.to_str().unwrap(), "-o", "elastic.mcap", "--summary", "elastic.json", "-q"];
    args.extend(set.iter().flat_map(|s| ["--set", *s]));
    let out = slung(dir, &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `slung export --events` of a team's log: the single vehicle's columns and a column
/// `vehicle` naming the vehicle of each event, row by row the log's events (on elastic
/// cables, one `taut` per vehicle after the first step).
#[test]
fn a_teams_events_csv_names_the_vehicle_of_each_event() {
    let dir = temp_dir();
    fly_elastic_team(dir.path());
    let out = slung(dir.path(), &["export", "elastic.mcap", "--csv", "elastic.csv", "--events", "events.csv"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = LogFile::open(dir.path().join("elastic.mcap")).unwrap();
    let names = log.team_rows().unwrap().expect("a team's log").names();
    assert_eq!(names, ["ahead", "left", "right"]);
    let logged = log.events().unwrap();
    let csv = std::fs::read_to_string(dir.path().join("events.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,event,impulse,closing_speed,vehicle"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), logged.len(), "{csv}");
    for (row, event) in rows.iter().zip(&logged) {
        let vehicle = event.vehicle.expect("a cable's event is its vehicle's");
        assert_eq!(row[0].parse::<f64>().unwrap(), event.t, "{csv}");
        assert_eq!(row[1], event.event.as_str());
        assert_eq!(
            (row[2].parse::<f64>().unwrap(), row[3].parse::<f64>().unwrap()),
            (event.impulse, event.closing_speed)
        );
        assert_eq!(row[4], names[vehicle], "{csv}");
    }
    let named: Vec<&str> = rows.iter().map(|r| r[4]).collect();
    assert_eq!(named, names, "each cable's first pull, in the team's order: {csv}");
    assert!(rows.iter().all(|r| r[1] == "taut" && (r[0].parse::<f64>().unwrap() - 0.001).abs() < 1e-12), "{csv}");
}

/// `slung inspect` of a team's log says it is a team's, names its vehicles, counts each topic's
/// messages (a `/slung/team` row per logged sample, the three events), gives the duration, the
/// outcome and each vehicle's figures from the summary; a single vehicle's log says nothing
/// of a team.
#[test]
fn inspect_says_a_teams_log_is_one_and_names_its_vehicles() {
    let dir = temp_dir();
    fly_elastic_team(dir.path());
    let out = slung(dir.path(), &["inspect", "elastic.mcap"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let log = LogFile::open(dir.path().join("elastic.mcap")).unwrap();
    let rows = log.team_rows().unwrap().unwrap();
    let last = rows.rows.last().unwrap()[0];
    let first = text.lines().next().unwrap();
    assert!(first.starts_with("elastic.mcap: a team's log, "), "{text}");
    assert!(first.ends_with(&format!(" messages, {last:.3} s of simulated time")), "{text}");
    let count = |topic: &str| {
        let line = text.lines().find(|l| l.trim_start().starts_with(&format!("{topic} "))).expect(topic);
        line.split_whitespace().nth(1).unwrap().parse::<usize>().unwrap()
    };
    assert_eq!(count("/slung/team"), rows.rows.len(), "{text}");
    assert_eq!(count("/slung/events"), 3, "{text}");
    assert_eq!(count("/slung/clearance"), log.clearances().unwrap().len(), "{text}");
    assert!(text.contains("\nteam: 3 vehicles: ahead, left, right\n"), "{text}");
    assert!(text.contains("\noutcome: delivered\n"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("elastic.json")).unwrap()).unwrap();
    for v in summary["team"]["vehicles"].as_array().unwrap() {
        let (min, max) = (v["min_tension_n"].as_f64().unwrap(), v["max_tension_n"].as_f64().unwrap());
        let line = format!("  {}: tension {min:.3} to {max:.3} N, ", v["name"].as_str().unwrap());
        assert!(text.contains(&line), "{line} in {text}");
    }
    let single = scenario_path("paper-exp1");
    assert!(slung(dir.path(), &["run", single.to_str().unwrap(), "-o", "one.mcap", "-q"]).status.success());
    let out = slung(dir.path(), &["inspect", "one.mcap"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("one.mcap: ") && !text.contains("team"), "{text}");
}
