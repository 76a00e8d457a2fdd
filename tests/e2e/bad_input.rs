//! Broken scenarios (`tests/bad/`): exit code 2, a message naming file, line, column and key,
//! no panic, and nothing written.

use crate::common::{files_in, scenario_path, slung, temp_dir};

fn corpus() -> Vec<(String, String, Option<String>)> {
    let dir = crate::common::root().join("tests").join("bad");
    files_in(&dir)
        .into_iter()
        .map(|name| {
            let path = dir.join(&name);
            let text = std::fs::read_to_string(&path).unwrap();
            let key = text.lines().find_map(|l| l.strip_prefix("# expect-key: ")).map(str::trim).filter(|k| *k != "-");
            (path.to_string_lossy().into_owned(), name, key.map(String::from))
        })
        .collect()
}

#[test]
fn every_broken_scenario_is_rejected_with_file_line_column_and_key() {
    let corpus = corpus();
    assert!(corpus.len() >= 30, "corpus of {} files", corpus.len());
    for (path, name, key) in corpus {
        let dir = temp_dir();
        let out = slung(dir.path(), &["run", &path, "-o", "log.mcap", "--summary", "summary.json"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        let located = stderr.strip_prefix("error: ").and_then(|rest| rest.strip_prefix(path.as_str())).unwrap_or("");
        let mut fields = located.splitn(4, ':');
        let (_, line, column) = (fields.next(), fields.next(), fields.next());
        assert!(
            line.is_some_and(|l| l.parse::<usize>().is_ok_and(|l| l > 0))
                && column.is_some_and(|c| c.parse::<usize>().is_ok_and(|c| c > 0)),
            "{name}: no line:column in {stderr}"
        );
        if let Some(key) = key {
            assert!(stderr.contains(&format!("`{key}`")), "{name}: key `{key}` not named in {stderr}");
        }
        assert!(files_in(dir.path()).is_empty(), "{name}: left {:?}", files_in(dir.path()));
    }
}

#[test]
fn errors_point_at_the_offending_line() {
    let dir = crate::common::root().join("tests").join("bad");
    for (file, line) in
        [("negative_cable_length.toml", 8), ("misspelled_load_key.toml", 7), ("overlapping_trunks.toml", 26)]
    {
        let path = dir.join(file);
        let out = slung(&dir, &["check", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(&format!("{}:{line}:", path.display())), "{file}: {stderr}");
    }
}

#[test]
fn an_unwritable_output_path_is_bad_input_and_nothing_runs() {
    let dir = temp_dir();
    let out = slung(dir.path(), &["run", scenario_path("paper-exp1").to_str().unwrap(), "-o", "no/such/dir/log.mcap"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/dir/log.mcap"));
    assert!(out.stdout.is_empty(), "nothing ran");
}

#[test]
fn a_file_that_is_not_mcap_is_bad_input_for_export_and_inspect() {
    let dir = temp_dir();
    std::fs::write(dir.path().join("not.mcap"), "hello").unwrap();
    for args in [vec!["export", "not.mcap", "--csv", "out.csv"], vec!["inspect", "not.mcap"]] {
        let out = slung(dir.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("not.mcap: not an MCAP file"));
    }
    assert_eq!(files_in(dir.path()), vec!["not.mcap"]);
}

/// `slung check tests/bad/{file}` from the root: exit 2, the message at `file:line:` and naming
/// `key`. Returns the message.
fn refused_at(file: &str, line: usize, key: &str) -> String {
    let out = slung(&crate::common::root(), &["check", &format!("tests/bad/{file}")]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{file}: {stderr}");
    assert!(stderr.starts_with(&format!("error: tests/bad/{file}:{line}:")), "{file}: not at line {line}: {stderr}");
    assert!(stderr.contains(&format!(": `{key}`: ")), "{file}: not at `{key}`: {stderr}");
    stderr
}

/// Issue #37: a team's load of no mass was reported at `vehicles[0].mass`.
#[test]
fn team_load_mass_zero_is_reported_at_load_mass() {
    refused_at("team_load_mass_zero_reported_at_load_mass.toml", 6, "load.mass");
}

/// Issue #37: a team's load mass set to NaN was reported at `vehicles[0].mass`.
#[test]
fn team_load_mass_set_to_nan_is_reported_at_load_mass() {
    let root = crate::common::root();
    let out = slung(&root, &["run", "scenarios/coop-two-exp3.toml", "--set", "load.mass=nan"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("`load.mass`: NaN is invalid"), "{stderr}");
    assert!(!stderr.contains("vehicles["), "{stderr}");
}

/// Issue #37: a team's negative gravity was reported at `load.mass`.
#[test]
fn team_negative_gravity_is_reported_at_environment_gravity() {
    refused_at("team_negative_gravity_reported_at_environment_gravity.toml", 9, "environment.gravity");
}

/// Issue #37: a team's vehicle's negative motor lag was reported at
/// `vehicles[1].motor_time_constant` (no such key), on the `[[vehicles]]` header's line.
#[test]
fn team_vehicle_motor_time_constant_is_reported_at_its_key_and_line() {
    refused_at("team_vehicle_motor_time_constant_reported_at_its_key.toml", 27, "vehicles[1].motor_time_constant_s");
}

/// Issue #37: a team's vehicle below the load was reported at
/// `controller.formation.spread_deg`, a key the file does not have, with no limit.
#[test]
fn team_vehicle_below_the_load_is_reported_at_its_position_with_the_limit() {
    let message =
        refused_at("team_vehicle_below_the_load_reported_at_its_position.toml", 29, "vehicles[1].initial.position");
    assert!(message.contains("below the load") && message.contains("75°"), "{message}");
}

/// Issue #37: `[release] detection_threshold = 5.0` with `detect = false` was accepted and
/// ignored (no detector runs to use it); so was a detection window.
#[test]
fn release_detector_settings_without_a_detector_are_refused() {
    for (file, key) in [
        ("release_detection_threshold_without_a_detector.toml", "release.detection_threshold"),
        ("release_detection_window_without_a_detector.toml", "release.detection_window_s"),
    ] {
        let message = refused_at(file, 13, key);
        assert!(message.contains("no detector runs"), "{message}");
    }
}

/// Issue #37: `vehicles = []` silently flew the single vehicle.
#[test]
fn an_empty_team_is_refused_not_flown_as_a_single_vehicle() {
    let message = refused_at("team_of_no_vehicles.toml", 5, "vehicles");
    assert!(message.contains("a team of no vehicles"), "{message}");
}

/// Issue #37: an error after `--set` named "NAME (with overrides)" and a line of the
/// re-serialised TOML. It names the user's file and the override as typed; an error at a key
/// no override set, the file's line.
#[test]
fn an_error_after_set_names_the_file_and_the_override_not_the_reserialised_text() {
    let root = crate::common::root();
    let out = slung(&root, &["run", "scenarios/coop-two-exp3.toml", "--set", "load.mass=nan"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "error: scenarios/coop-two-exp3.toml: --set load.mass=nan: `load.mass`: NaN is invalid: must be finite and > 0\n"
    );
    let dir = temp_dir();
    std::fs::write(
        dir.path().join("hover.toml"),
        "name = \"h\"\nduration_s = 1.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n[log]\nrate_hz = 100.0\n",
    )
    .unwrap();
    let out = slung(dir.path(), &["run", "hover.toml", "--set", "physics.dt = 0.003"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.starts_with("error: hover.toml:6:11: `log.rate_hz`: 100 Hz does not divide"), "{stderr}");
    let out = slung(dir.path(), &["run", "hover.toml", "--set", "physics.dt = 0.003", "--set", "log.rate_hz=7"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.starts_with("error: hover.toml: --set log.rate_hz=7: `log.rate_hz`: 7 Hz does not divide"),
        "{stderr}"
    );
}

/// Issue #37: `[release] detection_window_s = 1e12` aborted the run (an allocation of 1.7 PB)
/// and `1e300` panicked, while `slung check` said ok to both.
#[test]
fn release_detection_windows_of_1e12_and_1e300_s_are_refused_by_check() {
    for file in ["release_detection_window_of_1e12_s.toml", "release_detection_window_of_1e300_s.toml"] {
        let message = refused_at(file, 12, "release.detection_window_s");
        assert!(message.contains("at most the run's duration (5 s)"), "{message}");
    }
}
