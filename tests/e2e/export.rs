//! `slung export` writes exactly what was logged.

use crate::common::{messages_on, scenario_path, slung, temp_dir};

#[test]
fn csv_values_equal_the_logged_values() {
    let dir = temp_dir();
    let run = slung(dir.path(), &["run", scenario_path("paper-exp2").to_str().unwrap(), "-o", "run.mcap", "-q"]);
    assert!(run.status.success());
    let export = slung(dir.path(), &["export", "run.mcap", "--csv", "run.csv"]);
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    let csv = std::fs::read_to_string(dir.path().join("run.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), slung::sim::STATE_COLUMNS.join(","));
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let states: Vec<slung::sim::StateMessage> = messages_on(&bytes, slung::sim::STATE_TOPIC);
    for (rows, logged) in states.iter().enumerate() {
        let row: Vec<f64> =
            lines.next().expect("one row per state message").split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(row, logged.values().to_vec(), "row {rows}");
        assert!(row.iter().all(|v| v.is_finite()));
    }
    assert!(lines.next().is_none());
    assert!(states.len() > 1000);
}
