//! Issue #25's comparison on one vehicle: the field's standard load controller
//! (`load_geometric`, Sreenath, Lee & Kumar) beside the paper's PFL and the SE(3) baseline on
//! the paper's scenarios. Its gains were chosen on paper-exp1 and the load stabilisation test.

use slung::{Outcome, Summary};

use crate::common::{fly, load};

/// Each configuration: its name in the table and its overrides.
const CONTROLLERS: [(&str, &[(&str, &str)]); 4] = [
    ("PFL (the paper's, slung's defaults)", &[("controller.kind", "pfl")]),
    ("geometric SE(3) baseline", &[("controller.kind", "geometric")]),
    ("load-geometric (Sreenath–Lee–Kumar)", &[("controller.kind", "load_geometric")]),
    (
        "load-geometric, onboard attitude loop at 200 Hz",
        &[("controller.kind", "load_geometric"), ("controller.attitude_loop.rate_hz", "200.0")],
    ),
];

const SCENARIOS: [(&str, &str); 5] = [
    ("paper-exp1", "exp1"),
    ("paper-exp2", "exp2"),
    ("paper-exp3", "exp3"),
    ("paper-fig2", "fig2"),
    ("paper-load-stabilisation", "load stabilisation"),
];

fn flown(scenario: &str, overrides: &[(&str, &str)]) -> Summary {
    let values = overrides.iter().map(|(k, v)| (*k, v.parse::<toml::Value>().unwrap_or(toml::Value::from(*v))));
    fly(&load(scenario).with_overrides(values).unwrap())
}

/// The docs' table is these runs, and load-geometric delivers experiment 1 with a peak swing
/// within 25% of the PFL's (measured 3.1° against 2.5°) and settles the load stabilisation.
#[test]
fn load_geometric_beside_pfl_and_the_se3_baseline_is_the_docs_table() {
    let mut table = String::from(
        "| scenario | controller | outcome | time to target (s) | peak swing | swing below 2° from (s) | min clearance vehicle (m) |\n|---|---|---|---|---|---|---|\n",
    );
    let cell = |v: Option<f64>, digits: usize| v.map_or("—".to_string(), |v| format!("{v:.digits$}"));
    for (scenario, short) in SCENARIOS {
        for (name, overrides) in CONTROLLERS {
            let s = flown(scenario, overrides);
            table.push_str(&format!(
                "| {short} | {name} | {} | {} | {:.1}° | {} | {} |\n",
                s.outcome.as_str(),
                cell(s.mission.time_to_target_s, 1),
                s.motion.peak_swing_deg,
                cell(s.motion.swing_settled_2deg_s, 2),
                cell(s.clearance.min_clearance_vehicle, 2),
            ));
            if name.starts_with("load-geometric (") && scenario == "paper-exp1" {
                assert_eq!(s.outcome, Outcome::Delivered);
                assert!(s.motion.peak_swing_deg < 1.25 * 2.53, "peak swing {}", s.motion.peak_swing_deg);
            }
            if name.starts_with("load-geometric (") && scenario == "paper-load-stabilisation" {
                assert!(s.motion.swing_settled_2deg_s.is_some(), "{:?}", s.motion.swing_settled_2deg_s);
            }
        }
    }
    let docs = std::fs::read_to_string(crate::common::root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&table), "docs/reproduction.md should hold this table:\n{table}");
}

/// Why it has attitude gains of its own (docs/control.md): with the SE(3) baseline's, whose
/// attitude loop is 8 rad/s, the cable law's tilt commands lag and the swing grows on
/// experiment 1 until the load hits the ground.
#[test]
fn load_geometric_with_the_se3_baselines_attitude_gains_lets_the_swing_grow() {
    let s = flown(
        "paper-exp1",
        &[
            ("controller.kind", "load_geometric"),
            ("controller.load_geometric.attitude", "0.6"),
            ("controller.load_geometric.angular_rate", "0.11"),
        ],
    );
    assert_eq!(s.outcome, Outcome::Collided, "{:?}", s.reason);
    assert!(s.reason.as_deref().is_some_and(|r| r.contains("load touched the ground")), "{:?}", s.reason);
    assert!(s.motion.peak_swing_deg > 10.0, "peak swing {}", s.motion.peak_swing_deg);
}
