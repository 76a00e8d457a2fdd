//! Helpers shared by the end-to-end tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use slung::sim::StateMessage;
use slung::sim::log::recorder::STATE_TOPIC;
use slung::{Scenario, Summary};

/// The workspace root (the tests are built as slung-cli's, two levels below it).
pub fn root() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    root.canonicalize().unwrap_or(root)
}

/// Path of a shipped scenario.
pub fn scenario_path(name: &str) -> PathBuf {
    root().join("scenarios").join(format!("{name}.toml"))
}

/// Loads a shipped scenario.
pub fn load(name: &str) -> Scenario {
    Scenario::from_path(scenario_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Replaces `from` by `to` in `text`, failing the test when `from` is not there: an edit that
/// silently does nothing would test the unedited scenario.
pub fn replace(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the scenario text has no `{from}` to replace");
    text.replace(from, to)
}

/// Loads a shipped scenario with its text changed by `edit` first.
pub fn load_edited(name: &str, edit: impl Fn(&str) -> String) -> Scenario {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    let edited = edit(&text);
    assert_ne!(edited, text, "the edit of {name} changed nothing");
    Scenario::from_toml_named(&edited, name).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a scenario in-process with its own seed.
pub fn fly(scenario: &Scenario) -> Summary {
    scenario.simulation().run().unwrap()
}

/// The `slung` binary with `args`, run in `dir`.
pub fn slung(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slung")).args(args).current_dir(dir).output().expect("slung runs")
}

/// A fresh temporary directory.
pub fn temp_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Names of the files in `dir`.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// Runs `scenario` in-process with a log; returns the summary and the log's bytes.
pub fn run_logged(scenario: &Scenario) -> (Summary, Vec<u8>) {
    let dir = temp_dir();
    let path = dir.path().join("run.mcap");
    let summary = scenario.simulation().log(&path).run().unwrap();
    (summary, std::fs::read(&path).unwrap())
}

/// The JSON messages (events) on `topic` of a log, decoded, in log order.
pub fn messages_on<T: serde::de::DeserializeOwned>(bytes: &[u8], topic: &str) -> Vec<T> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect()
}

/// The protobuf messages on `topic` of a log, decoded, in log order.
pub fn protobuf_messages_on<T: prost::Message + Default>(bytes: &[u8], topic: &str) -> Vec<T> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .map(|m| T::decode(m.data.as_ref()).unwrap())
        .collect()
}

/// The state samples of a log, decoded from their channel's encoding, in log order.
pub fn states_of(bytes: &[u8]) -> Vec<StateMessage> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == STATE_TOPIC)
        .map(|m| StateMessage::decode(&m.channel.message_encoding, &m.data).unwrap())
        .collect()
}

/// The vehicle's (t, x, y) at every logged state sample of an in-process run of `scenario`.
pub fn trajectory(scenario: &Scenario) -> Vec<(f64, f64, f64)> {
    let (_, bytes) = run_logged(scenario);
    let states = states_of(&bytes);
    states.iter().map(|s| (s.t, s.x, s.y)).collect()
}

/// y at the first sample with x ≥ `x`.
pub fn y_at_x(trajectory: &[(f64, f64, f64)], x: f64) -> f64 {
    trajectory.iter().find(|(_, px, _)| *px >= x).map(|(_, _, y)| *y).expect("the vehicle reaches x")
}

/// Starts `slung run` on a 100,000 s hover in `dir`, logging to `long.mcap`.
pub fn spawn_long_run(dir: &Path) -> std::process::Child {
    std::fs::write(
        dir.join("long.toml"),
        "name = \"long-hover\"\nduration_s = 100000.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n",
    )
    .unwrap();
    Command::new(env!("CARGO_BIN_EXE_slung"))
        .args(["run", "long.toml", "-o", "long.mcap", "--quiet"])
        .current_dir(dir)
        .spawn()
        .expect("slung starts")
}

/// Splits a CSV line on the commas outside double quotes (the batch's own quoting).
pub fn csv_fields(line: &str) -> Vec<String> {
    let (mut out, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut field)),
            c => field.push(c),
        }
    }
    out.push(field);
    out
}

/// The committed rows of a study's results (`studies/results/NAME` or any directory under the
/// root holding a runs.csv), each as column → value.
pub fn committed_rows_of(results: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(root().join(results).join("runs.csv")).unwrap();
    let mut lines = text.lines();
    let header = csv_fields(lines.next().unwrap());
    lines.map(|line| header.iter().cloned().zip(csv_fields(line)).collect()).collect()
}
