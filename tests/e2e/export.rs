//! `slung export` writes exactly what was logged.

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
