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
