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
