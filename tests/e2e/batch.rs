//! Batches: independent of threads and shards, partial failures reported.

use crate::common::{scenario_path, slung, temp_dir};

fn write_spec(dir: &std::path::Path, grid_masses: &str) {
    let spec = format!(
        "base = {:?}\nseed = 7\nruns_per_point = 3\n[grid]\n\"load.mass\" = {grid_masses}\n\
         [random]\n\"load.cable_length\" = {{ uniform = [0.45, 0.9] }}\n\"sensor.position_std\" = {{ uniform = [0.0, 0.004] }}\n",
        scenario_path("paper-exp2").to_str().unwrap()
    );
    std::fs::write(dir.join("spec.toml"), spec).unwrap();
}

fn read(dir: &std::path::Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap()
}

#[test]
fn results_do_not_depend_on_threads_or_shards() {
    let dir = temp_dir();
    let d = dir.path();
    write_spec(d, "[0.04, 0.06]");
    let ok = |args: &[&str]| {
        let out = slung(d, args);
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    ok(&["batch", "spec.toml", "-o", "one", "--threads", "1", "-q"]);
    ok(&["batch", "spec.toml", "-o", "two", "--threads", "2", "-q"]);
    ok(&["batch", "spec.toml", "-o", "s1", "--shard", "1/3", "-q"]);
    ok(&["batch", "spec.toml", "-o", "s3", "--shard", "3/3", "-q"]);
    ok(&["batch", "spec.toml", "-o", "s2", "--shard", "2/3", "-q"]);
    ok(&["merge", "s3", "s1", "s2", "-o", "merged"]);
    let one = read(d, "one/runs.csv");
    assert_eq!(one.lines().count(), 1 + 6, "header and 2 × 3 runs");
    assert_eq!(one, read(d, "two/runs.csv"));
    assert_eq!(one, read(d, "merged/runs.csv"));
    assert_eq!(read(d, "one/runs.jsonl"), read(d, "merged/runs.jsonl"));
    assert_eq!(read(d, "one/aggregate.txt"), read(d, "merged/aggregate.txt"));
    // Replicate r's seed comes from (batch seed, r): three distinct draws, the same three at
    // both grid points (a paired comparison).
    let lengths: Vec<&str> =
        one.lines().skip(1).map(|l| l.split("load.cable_length=").nth(1).unwrap().split(';').next().unwrap()).collect();
    assert_eq!(lengths.iter().collect::<std::collections::BTreeSet<_>>().len(), 3);
    assert_eq!(lengths[..3], lengths[3..]);
}

#[test]
fn a_failing_run_is_reported_with_its_seed_and_the_others_complete() {
    let dir = temp_dir();
    let d = dir.path();
    write_spec(d, "[0.05, -1.0]");
    let out = slung(d, &["batch", "spec.toml", "-o", "r", "-q"]);
    assert_eq!(out.status.code(), Some(5), "partial");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("run 3 (seed ") && stderr.contains("load.mass"), "{stderr}");
    let csv = read(d, "r/runs.csv");
    let outcomes: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').nth(3).unwrap()).collect();
    assert_eq!(outcomes, vec!["delivered", "delivered", "delivered", "error", "error", "error"]);
}

#[test]
fn a_bad_shard_or_spec_is_bad_input() {
    let dir = temp_dir();
    let d = dir.path();
    write_spec(d, "[0.05]");
    assert_eq!(slung(d, &["batch", "spec.toml", "--shard", "4/3"]).status.code(), Some(2));
    std::fs::write(d.join("bad.toml"), "base = \"nowhere.toml\"\n").unwrap();
    let out = slung(d, &["batch", "bad.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nowhere.toml"));
}

#[test]
fn per_run_logs_are_written_when_asked() {
    let dir = temp_dir();
    let d = dir.path();
    write_spec(d, "[0.05]");
    let spec = read(d, "spec.toml").replace("runs_per_point = 3", "runs_per_point = 2\nlogs = true");
    std::fs::write(d.join("spec.toml"), spec).unwrap();
    assert!(slung(d, &["batch", "spec.toml", "-o", "r", "-q"]).status.success());
    assert_eq!(crate::common::files_in(&d.join("r/logs")), vec!["run-000000.mcap", "run-000001.mcap"]);
    let inspect = slung(d, &["inspect", "r/logs/run-000001.mcap"]);
    assert!(String::from_utf8_lossy(&inspect.stdout).contains("outcome: delivered"));
}

/// The studies behind `docs/reproduction.md` must keep loading as the schema grows.
#[test]
fn every_shipped_study_loads_with_its_base_scenario() {
    let dir = crate::common::root().join("studies");
    let mut studies = 0;
    for name in crate::common::files_in(&dir) {
        let path = dir.join(&name);
        let Some(stem) = name.strip_suffix(".toml") else { continue };
        if stem.ends_with("-base") {
            slung::Scenario::from_path(&path).unwrap_or_else(|e| panic!("{e}"));
            continue;
        }
        let batch = slung::sim::Batch::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for index in 0..batch.len().min(4) {
            let (_, _, scenario) = batch.scenario(index);
            scenario.unwrap_or_else(|e| panic!("{name} run {index}: {e}"));
        }
        studies += 1;
    }
    assert!(studies >= 9, "{studies} studies");
}

/// Issue #24: a diverged run's reason is in runs.csv's `error` column (it was only in
/// runs.jsonl and on stderr), and `slung merge -q` prints nothing but the failures. Also the
/// regression found on the way: `merge` refused the runs.jsonl of a run that diverged at step
/// 0 (its load–ground clearance was ∞, which JSON writes as null).
#[test]
fn a_diverged_run_says_why_in_runs_csv_and_merge_can_be_quiet() {
    let dir = temp_dir();
    let d = dir.path();
    // Upside down at full thrust: the rigid cable would have to push (diverged at step 0).
    let base = "name = \"flip\"\nduration_s = 0.5\n[initial]\nposition = [0.0, 0.0, 5.0]\n\
                attitude_deg = [0.0, 0.0, 0.0]\n[controller]\nkind = \"open_loop\"\n\
                [[controller.schedule]]\nstart_s = 0.0\nthrust = 6.0\ntorque = [0.0, 0.0, 0.0]\n";
    std::fs::write(d.join("flip.toml"), base).unwrap();
    std::fs::write(
        d.join("spec.toml"),
        "base = \"flip.toml\"\nseed = 1\nruns_per_point = 1\n[grid]\n\"initial.attitude_deg\" = [[0.0, 0.0, 0.0], [180.0, 0.0, 0.0]]\n",
    )
    .unwrap();
    let out = slung(d, &["batch", "spec.toml", "-o", "r", "-q"]);
    assert_eq!(out.status.code(), Some(5), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = read(d, "r/runs.csv");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows[0].contains(",completed,,"), "a completed run has no error: {}", rows[0]);
    assert!(rows[1].contains(",diverged,\"diverged at t = 0.0000 s (step 0): cable tension"), "{}", rows[1]);
    let merged = slung(d, &["merge", "r", "-o", "m", "-q"]);
    assert_eq!(merged.status.code(), Some(0));
    assert!(merged.stdout.is_empty(), "{}", String::from_utf8_lossy(&merged.stdout));
    assert!(String::from_utf8_lossy(&merged.stderr).contains("run 1"), "the failure is still reported");
    assert_eq!(csv, read(d, "m/runs.csv"));
}

/// Issue #24: `slung run --set KEY=VALUE` varies a scenario as batches and Python do, with
/// the same dotted keys and located errors.
#[test]
fn run_takes_overrides_with_located_errors() {
    let dir = temp_dir();
    let d = dir.path();
    let exp2 = scenario_path("paper-exp2");
    let exp2 = exp2.to_str().unwrap();
    let out =
        slung(d, &["run", exp2, "--set", "duration_s=3.0", "--set", "avoidance.kind=none", "--summary", "s.json"]);
    assert_eq!(out.status.code(), Some(3), "timed out after 3 s: {}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&read(d, "s.json")).unwrap();
    assert_eq!(summary["simulated_time_s"].as_f64(), Some(3.0));
    let bad = slung(d, &["run", exp2, "--set", "load.mass=-1.0"]);
    assert_eq!(bad.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(stderr.contains("`load.mass`") && stderr.contains("-1 is invalid"), "{stderr}");
    let malformed = slung(d, &["run", exp2, "--set", "load.mass"]);
    assert_eq!(malformed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&malformed.stderr).contains("not KEY=VALUE"));
}
