//! Same scenario and seed, same output.

use crate::common::{fly, load, load_edited, replace, run_logged, scenario_path, slung, states_of, temp_dir};

#[test]
fn same_scenario_and_seed_give_byte_identical_logs_and_summaries() {
    let dir = temp_dir();
    let path = scenario_path("paper-exp3");
    for out in ["a", "b"] {
        let run = slung(
            dir.path(),
            &["run", path.to_str().unwrap(), "-o", &format!("{out}.mcap"), "--summary", &format!("{out}.json"), "-q"],
        );
        assert!(run.status.success());
    }
    let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    assert_eq!(read("a.mcap"), read("b.mcap"));
    assert_eq!(read("a.json"), read("b.json"));
}

#[test]
fn the_seed_drives_sensor_noise_and_nothing_else() {
    let noisy = |seed: u64| {
        let s = load_edited("paper-exp2", |t| {
            replace(t, "[controller]", "[sensor]\nposition_std = 0.003\nvelocity_std = 0.01\n\n[controller]")
        });
        s.simulation().seed(seed).run().unwrap()
    };
    assert_eq!(noisy(1), noisy(1));
    assert_ne!(noisy(1), noisy(2));
    // An ideal sensor ignores the seed.
    let a = load("paper-exp2");
    let b = fly(&a);
    let mut c = a.simulation().seed(99).run().unwrap();
    c.seed = b.seed;
    assert_eq!(b, c);
}

#[test]
fn the_order_of_the_obstacles_does_not_change_the_result() {
    let forward = fly(&load("paper-exp3"));
    let reversed = fly(&load_edited("paper-exp3", |text| {
        let (head, obstacles) = text.split_at(text.find("[[obstacles]]").unwrap());
        let mut blocks: Vec<&str> = obstacles.split("[[obstacles]]").filter(|b| !b.trim().is_empty()).collect();
        blocks.reverse();
        format!("{head}{}", blocks.iter().map(|b| format!("[[obstacles]]{b}")).collect::<String>())
    }));
    // Obstacle indices in the summary refer to the file's order; none is touched here.
    assert_eq!(forward, reversed);
}

/// FNV-1a, 64 bit: a stable hash with no dependency.
fn fnv1a(hash: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *hash ^= u64::from(*b);
        *hash = hash.wrapping_mul(0x0000_0100_0000_01B3);
    }
}

/// Hash of every logged state value and of the summary of a shipped scenario. Each state is
/// hashed as its JSON text (shortest round-trip floats), whatever its encoding in the log, so
/// the hashes stayed put when the log moved from JSON to protobuf: the binary encoding
/// carries every value bit for bit.
fn golden_hash(name: &str) -> u64 {
    let (summary, bytes) = run_logged(&load(name));
    let mut hash = 0xcbf2_9ce4_8422_2325;
    for state in states_of(&bytes) {
        fnv1a(&mut hash, serde_json::to_string(&state).unwrap().as_bytes());
    }
    fnv1a(&mut hash, serde_json::to_string(&summary).unwrap().as_bytes());
    hash
}

/// Recorded from a release build. Physics changes change these: update them deliberately,
/// saying why in the commit. The test runs in the dev profile in CI, so agreement also shows
/// that debug and release builds compute the same bits. CI runs it once more with the
/// platform's transcendental functions made to abort (`.ci/no-platform-math.c`): these runs
/// touch no platform libm, so their bits are those of every platform.
const GOLDEN: [(&str, u64); 13] = [
    ("air-drop", 0xf71193dad53ec8de),
    ("fault-gust", 0x6ecab012de47d88f),
    ("forest", 0x70133531cbc82ef4),
    ("forest-air-drop", 0xfc6e951296682744),
    ("forest-wind", 0xace75ad17193d90e),
    ("ground-take-off-set-down", 0x28d6fd466b712e04),
    ("paper-exp1", 0xde50230477c74d7c),
    ("paper-exp2", 0x808f9ebc1773ce1e),
    ("paper-exp3", 0x2b9cdc1ada6ecf7a),
    ("paper-fig2", 0x5a9a40b274f3c8c2),
    ("paper-load-stabilisation", 0x1d329202ff57c2a7),
    ("release-detected", 0x12d3ada6a25a876a),
    ("release-hover", 0xda95c4f3b8282c12),
];

/// Hash of a shipped team's state every 10 ms (the bits of every coordinate) and of its
/// summary (the model's own coordinates: the log's bytes are checked run against run in `tests/e2e/team.rs`).
fn team_golden_hash(name: &str) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325;
    let mut observe = slung::control::Watch(|r: &slung::control::StepRecord<'_>| {
        if r.step.is_multiple_of(10) {
            let mut values: Vec<f64> = r.load_position.iter().chain(r.load_velocity.iter()).copied().collect();
            for v in r.vehicles {
                values.extend(v.world_from_body.coords.iter());
                values.extend(v.angular_velocity_body.iter());
                values.extend(v.cable_direction.iter().chain(v.cable_direction_rate.iter()));
            }
            values.iter().for_each(|v| fnv1a(&mut hash, &v.to_le_bytes()));
        }
        std::ops::ControlFlow::Continue(())
    });
    let summary = load(name).simulation().observer(&mut observe).run().unwrap();
    fnv1a(&mut hash, serde_json::to_string(&summary).unwrap().as_bytes());
    hash
}

/// The shipped teams' hashes, recorded as [`GOLDEN`]'s are.
const TEAM_GOLDEN: [(&str, u64); 9] = [
    ("coop-forest", 0x892c14d402046605),
    ("coop-forest-ground", 0x7c7c0ead837a0a78),
    ("coop-ground-set-down", 0xe29598c2a9f880c1),
    ("coop-three-line", 0xeb165f8ced1c9108),
    ("coop-three-trunks", 0x62355ac8bb4b34fa),
    ("coop-two-exp3", 0x6373665981a13ec3),
    ("fault-rotor-team", 0x060990e80f791328),
    ("fault-snap", 0xbe64203f98688fb8),
    ("fault-vehicle-loss", 0x176fafd1c261d312),
];

#[test]
fn shipped_teams_match_their_golden_hashes() {
    let actual: Vec<(&str, u64)> = TEAM_GOLDEN.iter().map(|(name, _)| (*name, team_golden_hash(name))).collect();
    let table: String = actual.iter().map(|(n, h)| format!("(\"{n}\", 0x{h:016x}), ")).collect();
    assert_eq!(actual.to_vec(), TEAM_GOLDEN.to_vec(), "new hashes:\n{table}");
}

#[test]
fn shipped_scenarios_match_their_golden_hashes() {
    let actual: Vec<(&str, u64)> = GOLDEN.iter().map(|(name, _)| (*name, golden_hash(name))).collect();
    let table: String = actual.iter().map(|(n, h)| format!("    (\"{n}\", 0x{h:016x}),\n")).collect();
    assert_eq!(actual.to_vec(), GOLDEN.to_vec(), "new hashes:\n{table}");
}
