//! Logs that cannot be trusted (issue #15): every reading command refuses a corrupt, truncated
//! or bit-flipped log with exit 2 and a message that names the file and what is wrong, and
//! writes nothing. The logs are made by the test from a real run.

use crate::common::{files_in, scenario_path, slung, temp_dir};

#[test]
fn corrupt_truncated_and_flipped_logs_are_refused_by_every_reader() {
    let dir = temp_dir();
    let d = dir.path();
    let run = slung(d, &["run", scenario_path("paper-exp2").to_str().unwrap(), "-o", "good.mcap", "-q"]);
    assert!(run.status.success());
    let good = std::fs::read(d.join("good.mcap")).unwrap();
    let summary_start = {
        let footer = &good[good.len() - 8 - 20..good.len() - 8];
        u64::from_le_bytes(footer[0..8].try_into().unwrap()) as usize
    };
    let flip = |at: usize| {
        let mut bytes = good.clone();
        bytes[at] ^= 0x40;
        bytes
    };
    let corpus: Vec<(&str, Vec<u8>, &str)> = vec![
        ("flipped-in-a-chunk.mcap", flip(good.len() / 3), "chunk"),
        ("flipped-in-the-summary.mcap", flip(summary_start + 40), "summary section: CRC mismatch"),
        ("truncated.mcap", good[..good.len() / 2].to_vec(), "truncated"),
        ("empty.mcap", Vec::new(), "not an MCAP file"),
        ("text.mcap", b"name = \"not a log\"\n".repeat(4), "not an MCAP file"),
    ];
    for (name, bytes, problem) in &corpus {
        std::fs::write(d.join(name), bytes).unwrap();
        for args in [
            vec!["export", name, "--csv", "out.csv", "--events", "events.csv"],
            vec!["inspect", name],
            vec!["plot", name, "-o", "figures"],
            vec!["compare", "good.mcap", name, "-o", "figures"],
        ] {
            let out = slung(d, &args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(stderr.contains(name) && stderr.contains(problem), "{args:?}: {stderr}");
            assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        }
    }
    // Nothing was written by the refused reads.
    let written: Vec<String> = files_in(d).into_iter().filter(|f| !f.ends_with(".mcap")).collect();
    assert!(written.is_empty(), "{written:?}");
    // The intact log still reads.
    assert!(slung(d, &["export", "good.mcap", "--csv", "out.csv"]).status.success());
}

/// A log whose chunks and CRCs are intact but whose state message is not a valid
/// `slung.State` (a double cut short, as a faulty writer would leave it): refused by the
/// readers that decode states, with exit 2, naming the message and the problem.
#[test]
fn a_malformed_state_message_is_refused_with_the_message_named() {
    let dir = temp_dir();
    let d = dir.path();
    let mut writer =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(d.join("bad.mcap")).unwrap())).unwrap();
    let schema = writer
        .add_schema(slung::sim::log::wire::STATE_SCHEMA_NAME, "protobuf", &slung::sim::StateMessage::protobuf_schema())
        .unwrap();
    let channel =
        writer.add_channel(schema, slung::sim::log::recorder::STATE_TOPIC, "protobuf", &Default::default()).unwrap();
    let header = mcap::records::MessageHeader { channel_id: channel, sequence: 1, log_time: 0, publish_time: 0 };
    // Field 1 (t) as a double, with only three of its eight bytes.
    writer.write_to_known_channel(&header, &[1 << 3 | 1, 0, 0, 0]).unwrap();
    let toml = std::fs::read_to_string(scenario_path("paper-exp2")).unwrap();
    let metadata = [("name", "paper-exp2"), ("seed", "0"), ("toml", toml.as_str())];
    let metadata = metadata.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    writer.write_metadata(&mcap::records::Metadata { name: "scenario".into(), metadata }).unwrap();
    writer.finish().unwrap();
    drop(writer);
    for args in [vec!["export", "bad.mcap", "--csv", "out.csv"], vec!["plot", "bad.mcap", "-o", "figures"]] {
        let out = slung(d, &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("bad.mcap") && stderr.contains("message 1 on /slung/state"), "{args:?}: {stderr}");
        assert!(stderr.contains("past the message"), "{args:?}: {stderr}");
    }
    assert_eq!(files_in(d), vec!["bad.mcap"]);
    // Without its embedded scenario, `plot` says so, as bad input.
    let file = std::io::BufWriter::new(std::fs::File::create(d.join("bare.mcap")).unwrap());
    mcap::Writer::new(file).unwrap().finish().unwrap();
    let out = slung(d, &["plot", "bare.mcap", "-o", "figures"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bare.mcap: the log does not embed its scenario"), "{stderr}");
}
