//! The paper as published and the ablation ladder (issue #14, docs/reproduction.md): the
//! literal scenarios run to their outcomes, the ladder's first point is the literal system,
//! its single runs give the docs' table, and its forest batch reproduces the committed
//! results on its first forests.

use std::collections::BTreeMap;

use slung::sim::Batch;
use slung::sim::batch::Point;
use slung::{Outcome, Summary};

use crate::common::{fly, load, root};

const SPEC: &str = "studies/ablation-ladder.toml";
const RESULTS: &str = "studies/results/ablation-ladder";

fn ladder() -> Batch {
    Batch::load(&root().join(SPEC)).unwrap()
}

fn with_point(name: &str, point: &Point) -> slung::Scenario {
    load(name).with_overrides(point.set.iter().map(|(k, v)| (k.as_str(), v.clone()))).unwrap()
}

fn literal(name: &str) -> Summary {
    let path = root().join("scenarios/literal").join(format!("{name}.toml"));
    fly(&slung::Scenario::from_path(path).unwrap())
}

/// The paper as published: outcomes as measured (whatever they are), and what makes them.
#[test]
fn the_literal_scenarios_run_to_their_outcomes() {
    let exp1 = literal("exp1");
    assert_eq!(exp1.outcome, Outcome::Delivered, "no obstacle: the published law delivers");
    let stabilisation = literal("load-stabilisation");
    assert_eq!(stabilisation.outcome, Outcome::Completed);
    for name in ["exp2", "exp3"] {
        // Pushed back along obstacle → vehicle, the vehicle stalls in front of the trunks
        // and never reaches the target; the load swings hard.
        let s = literal(name);
        assert_eq!(s.outcome, Outcome::TimedOut, "{name}: {:?}", s.reason);
        assert!(s.motion.peak_swing_deg > 40.0, "{name}: peak swing {}°", s.motion.peak_swing_deg);
    }
}

/// Point 0 is the literal system; point 1 spells it in slung's keys and adds the swing
/// feedback: without the swing feedback, the two are the same run.
#[test]
fn the_ladder_starts_from_the_literal_system() {
    let batch = ladder();
    let points = &batch.spec.points;
    assert_eq!(points.len(), 8);
    let same_name = |mut s: Summary| {
        s.scenario = String::new();
        s
    };
    for name in ["exp2", "exp3"] {
        let published = same_name(literal(name));
        let zero = same_name(fly(&with_point(&format!("paper-{name}"), &points[0])));
        assert_eq!(zero, published, "{name}: point 0");
        let mut spelled = points[1].clone();
        spelled.set.insert("controller.pfl.swing_feedback".into(), toml::Value::Boolean(false));
        let one_without_swing = same_name(fly(&with_point(&format!("paper-{name}"), &spelled)));
        assert_eq!(one_without_swing, published, "{name}: point 1 without swing feedback");
    }
}

fn cell(s: &Summary) -> String {
    let time = s.mission.time_to_target_s.map_or("–".to_string(), |t| format!("{t:.1} s"));
    let clearance = s.clearance.min_clearance_vehicle.map_or("–".to_string(), |c| format!("{c:.2} m"));
    format!("{} · {time} · {clearance} · {:.0}°", s.outcome.as_str(), s.motion.peak_swing_deg)
}

/// Every point flown on the paper's experiments 2 and 3 and Figure 2: the table in
/// docs/reproduction.md is this test's output, cell for cell.
#[test]
fn the_single_run_ladder_is_the_docs_table() {
    let batch = ladder();
    let mut table = String::from("| point | exp2 | exp3 | fig2 |\n|---|---|---|---|\n");
    for point in &batch.spec.points {
        let cells: Vec<String> = ["paper-exp2", "paper-exp3", "paper-fig2"]
            .iter()
            .map(|name| cell(&fly(&with_point(name, point))))
            .collect();
        table.push_str(&format!("| {} | {} |\n", point.name, cells.join(" | ")));
    }
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&table), "docs/reproduction.md should hold this table:\n{table}");
}

/// The forest batch: its first three forests per point reproduce the committed rows exactly
/// (the full 100 per point take half a minute in release: studies/run-all.sh), and the docs'
/// table is the committed aggregate.
#[test]
fn the_forest_ladder_reproduces_the_committed_results() {
    let batch = ladder();
    let committed = std::fs::read_to_string(root().join(RESULTS).join("runs.csv")).unwrap();
    let rows: BTreeMap<usize, &str> =
        committed.lines().skip(1).map(|line| (line.split(',').next().unwrap().parse().unwrap(), line)).collect();
    let per_point = batch.spec.runs_per_point;
    assert_eq!(rows.len(), batch.len());
    for point in 0..batch.spec.points.len() {
        for replicate in 0..3 {
            let index = point * per_point + replicate;
            let row = batch.run_one(index, None);
            assert_eq!(slung_cli::batch::csv_line(&row), rows[&index], "run {index}");
        }
    }
    let aggregate = std::fs::read_to_string(root().join(RESULTS).join("aggregate.md")).unwrap();
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    for line in aggregate.lines() {
        assert!(docs.contains(line), "docs/reproduction.md lacks the committed aggregate line:\n{line}");
    }
}

/// A load with drag as the damping the paper's experiments show? The 50 g polystyrene sphere of
/// about 10 cm: C_d A = 0.47 × π (0.05 m)² = 3.69e-3 m² (a smooth sphere's C_d at subcritical
/// Reynolds numbers; Re ≈ 7,000 at 1 m/s). With it the literal controller settles below 2° at
/// 12.47 s instead of 12.60 s (measured; each asserted to 0.03 s, so that a load whose drag is
/// ignored fails): air drag on the load is no substitute for the swing feedback, which takes
/// 2.20 s.
#[test]
fn the_papers_sphere_drag_does_not_settle_the_literal_controller() {
    let path = root().join("scenarios/literal/load-stabilisation.toml");
    let with_drag = |area: f64| {
        let scenario = slung::Scenario::from_path(&path).unwrap();
        let scenario = scenario.with_overrides([("load.drag_area", toml::Value::Float(area))]).unwrap();
        fly(&scenario).motion.swing_settled_2deg_s.unwrap()
    };
    let sphere = 0.47 * std::f64::consts::PI * 0.05f64.powi(2);
    let (still_air, dragged) = (with_drag(0.0), with_drag(sphere));
    assert!((still_air - 12.60).abs() < 0.03, "{still_air} s");
    assert!((dragged - 12.47).abs() < 0.03, "{dragged} s");
    let bought = still_air - dragged;
    assert!(bought > 0.06 && bought < 0.02 * still_air, "drag bought {bought} s");
}
