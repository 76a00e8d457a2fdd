//! Trust under bad input, numerical trouble and faults: message snapshots, a bounded fuzz of
//! parse + validate, divergence detection, and a killed run.

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use slung::Scenario;

use crate::common::{files_in, scenario_path, slung, states_of, temp_dir};

/// Every bad-input message, snapshotted so that they stay good (paths made relative).
#[test]
fn bad_input_messages_stay_good() {
    let root = crate::common::root();
    let dir = root.join("tests").join("bad");
    let mut report = String::new();
    for name in files_in(&dir) {
        let out = slung(&root, &["check", &format!("tests/bad/{name}")]);
        report.push_str(String::from_utf8_lossy(&out.stderr).trim());
        report.push('\n');
    }
    insta::assert_snapshot!(report);
}

/// Scenario text mutated at random: it must parse or fail with a located error, never panic.
#[test]
fn fuzzed_scenarios_never_panic_and_errors_are_located() {
    let valid = std::fs::read_to_string(scenario_path("paper-exp3")).unwrap();
    let lines: Vec<String> = valid.lines().map(String::from).collect();
    // Deterministic: the same cases on every run; 2,000 in CI, more with
    // `SLUNG_FUZZ_CASES=200000 cargo test --release --test e2e fuzzed`.
    let cases = std::env::var("SLUNG_FUZZ_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(2_000);
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let edit = (0..lines.len(), 0usize..6, "[ -~]{0,12}", any::<f64>());
    runner
        .run(&proptest::collection::vec(edit, 1..6), |edits| {
            let mut lines = lines.clone();
            for (index, kind, text, number) in edits {
                let i = index % lines.len();
                match kind {
                    0 if lines.len() > 1 => drop(lines.remove(i)),
                    0 => lines.clear(),
                    1 => lines[i].push_str(&text),
                    2 => lines.insert(i, text),
                    3 => lines[i] = lines[i].replace(|c: char| c.is_ascii_digit(), &format!("{number}")),
                    4 => lines[i] = lines[i].replacen('=', &format!("= {number} #"), 1),
                    _ => {
                        let next = (i + 1) % lines.len();
                        lines.swap(i, next);
                    }
                }
            }
            let text = lines.join("\n");
            if let Err(e) = Scenario::from_toml_named(&text, "fuzz.toml") {
                prop_assert!(e.location.is_some_and(|l| l.line >= 1 && l.column >= 1), "unlocated error: {e}");
            }
            Ok(())
        })
        .unwrap();
}

fn diverging(dir: &Path, name: &str, body: &str) -> (Option<i32>, String) {
    std::fs::write(dir.join(format!("{name}.toml")), format!("name = \"{name}\"\n{body}")).unwrap();
    let out = slung(dir, &["run", &format!("{name}.toml"), "-o", &format!("{name}.mcap"), "-q"]);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn logged_states_are_finite_and_outcome_is(dir: &Path, log: &str, outcome: &str) {
    let bytes = std::fs::read(dir.join(log)).unwrap();
    let states = states_of(&bytes);
    assert!(states.iter().all(|s| s.values().iter().all(|v| v.is_finite())));
    let inspect = slung(dir, &["inspect", log]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains(&format!("outcome: {outcome}")), "{text}");
}

#[test]
fn a_cable_that_would_go_slack_stops_the_run_as_diverged() {
    // Upside down with full thrust: the vehicle accelerates down faster than gravity, so the
    // rigid cable would have to push the load.
    let dir = temp_dir();
    let (code, stderr) = diverging(
        dir.path(),
        "slack",
        "duration_s = 2.0\n[initial]\nposition = [0.0, 0.0, 5.0]\nattitude_deg = [180.0, 0.0, 0.0]\n\
         [controller]\nkind = \"open_loop\"\n[[controller.schedule]]\nstart_s = 0.0\nthrust = 6.0\ntorque = [0.0, 0.0, 0.0]\n",
    );
    assert_eq!(code, Some(4), "{stderr}");
    logged_states_are_finite_and_outcome_is(dir.path(), "slack.mcap", "diverged");
    let inspect = String::from_utf8_lossy(&slung(dir.path(), &["inspect", "slack.mcap"]).stdout).into_owned();
    assert!(inspect.contains("cable tension") && inspect.contains("step 0"), "{inspect}");
}

#[test]
fn a_runaway_spin_stops_the_run_as_diverged_with_quantity_time_and_step() {
    let dir = temp_dir();
    let (code, stderr) = diverging(
        dir.path(),
        "spin",
        // Rotors 1 and 3 only, with an exaggerated yaw moment (k2 = 5 m): 19 N·m of yaw torque
        // spins the level body up at ~740 rad/s² past 10³ rad/s within 1.4 s, while the
        // slightly short thrust lets it sink a few metres.
        "duration_s = 10.0\n[vehicle]\nyaw_moment_per_thrust = 5.0\n[initial]\nposition = [0.0, 0.0, 100.0]\n\
         [controller]\nkind = \"open_loop\"\n[[controller.schedule]]\nstart_s = 0.0\nrotor_forces = [1.9, 0.0, 1.9, 0.0]\n",
    );
    assert_eq!(code, Some(4), "{stderr}");
    logged_states_are_finite_and_outcome_is(dir.path(), "spin.mcap", "diverged");
    let inspect = String::from_utf8_lossy(&slung(dir.path(), &["inspect", "spin.mcap"]).stdout).into_owned();
    assert!(inspect.contains("angular speed") && inspect.contains("diverged at t ="), "{inspect}");
}

#[test]
fn a_killed_run_leaves_no_file_at_the_requested_path() {
    let dir = temp_dir();
    let mut child = crate::common::spawn_long_run(dir.path());
    std::thread::sleep(std::time::Duration::from_millis(600));
    child.kill().unwrap();
    child.wait().unwrap();
    let files = files_in(dir.path());
    assert!(!files.contains(&"long.mcap".to_string()), "{files:?}");
    assert!(files.iter().filter(|f| f.ends_with(".tmp")).count() <= 1, "{files:?}");
}

/// A run killed hard (SIGKILL) leaves its temporary file; `slung recover` keeps every complete
/// chunk of it as a log that reads, and says how much was lost (issue #15).
#[test]
fn a_killed_runs_temporary_file_is_recovered_up_to_its_last_complete_chunk() {
    let dir = temp_dir();
    let mut child = crate::common::spawn_long_run(dir.path());
    std::thread::sleep(std::time::Duration::from_millis(2500));
    child.kill().unwrap();
    child.wait().unwrap();
    let temp = files_in(dir.path()).into_iter().find(|f| f.ends_with(".tmp")).expect("the killed run's temporary file");
    let out = slung(dir.path(), &["recover", &temp, "-o", "recovered.mcap"]);
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{said}");
    assert!(said.contains("recovered") && said.contains("lost about"), "{said}");
    let export = slung(dir.path(), &["export", "recovered.mcap", "--csv", "state.csv"]);
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    let csv = std::fs::read_to_string(dir.path().join("state.csv")).unwrap();
    let times: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    // Some simulated seconds were kept, sample after sample at the log's 100 Hz from t = 0.
    assert!(times.len() > 100, "{} samples kept", times.len());
    for (i, t) in times.iter().enumerate() {
        assert!((t - 0.01 * i as f64).abs() < 1e-9, "sample {i} at t = {t}");
    }
    let inspect = slung(dir.path(), &["inspect", "recovered.mcap"]);
    assert!(String::from_utf8_lossy(&inspect.stdout).contains("scenario: long-hover"));
    // Not a log at all: refused as bad input.
    std::fs::write(dir.path().join("junk.tmp"), "junk").unwrap();
    assert_eq!(slung(dir.path(), &["recover", "junk.tmp", "-o", "x.mcap"]).status.code(), Some(2));
}
