//! The lattice planner (issue #17): the committed dense-forest study, re-flown in part, its
//! table in the docs and the issue's targets on it; the planner through a LIDAR; the paper's
//! experiments flown with it.

use std::collections::BTreeMap;

use slung::Outcome;
use slung::sim::Batch;

use crate::common::{committed_rows_of, fly, load_edited, replace, root};

const SPEC: &str = "studies/forest-planner.toml";
const RESULTS: &str = "studies/results/forest-planner";

/// The committed rows, each as column → value.
fn committed_rows() -> Vec<BTreeMap<String, String>> {
    committed_rows_of(RESULTS)
}

/// The aggregate tables' percentile.
fn percentile(values: &[f64], p: f64) -> f64 {
    slung_cli::batch::percentile(values, p).unwrap()
}

/// One point of the study: what the issue's targets are about.
struct Point {
    runs: usize,
    delivered: usize,
    collided: usize,
    /// Delivered runs whose load or cable touched (came within 0 m of) a trunk.
    load_or_cable_contacts: usize,
    swing_p50: f64,
    swing_p95: f64,
    /// Smallest mean forward speed of a delivered run over the commanded speed.
    slowest_speed_ratio: f64,
    time_to_target_p50: f64,
    clearance_p5: f64,
}

fn points() -> BTreeMap<(String, u64), Point> {
    let mut grouped: BTreeMap<(String, u64), Vec<BTreeMap<String, String>>> = BTreeMap::new();
    for row in committed_rows() {
        let parameters = &row["parameters"];
        let kind = parameters.split("avoidance.kind=\"").nth(1).unwrap().split('"').next().unwrap().to_string();
        let density: f64 = parameters.split("forest.density_per_ha=").nth(1).unwrap().parse().unwrap();
        grouped.entry((kind, density as u64)).or_default().push(row);
    }
    let number = |row: &BTreeMap<String, String>, key: &str| row[key].parse::<f64>().ok();
    grouped
        .into_iter()
        .map(|(key, rows)| {
            let delivered: Vec<_> = rows.iter().filter(|r| r["outcome"] == "delivered").collect();
            let swings: Vec<f64> = rows.iter().filter_map(|r| number(r, "peak_swing_deg")).collect();
            let times: Vec<f64> = delivered.iter().filter_map(|r| number(r, "time_to_target_s")).collect();
            let clearances: Vec<f64> = rows.iter().filter_map(|r| number(r, "min_clearance_vehicle")).collect();
            let point = Point {
                runs: rows.len(),
                delivered: delivered.len(),
                collided: rows.iter().filter(|r| r["outcome"] == "collided").count(),
                load_or_cable_contacts: delivered
                    .iter()
                    .filter(|r| {
                        number(r, "min_clearance_load").unwrap() <= 0.0
                            || number(r, "min_clearance_cable").unwrap() <= 0.0
                    })
                    .count(),
                swing_p50: percentile(&swings, 50.0),
                swing_p95: percentile(&swings, 95.0),
                // The forest is flown at 1 m/s commanded.
                slowest_speed_ratio: delivered
                    .iter()
                    .map(|r| number(r, "mean_forward_speed").unwrap())
                    .fold(f64::INFINITY, f64::min),
                time_to_target_p50: percentile(&times, 50.0),
                clearance_p5: percentile(&clearances, 5.0),
            };
            (key, point)
        })
        .collect()
}

/// Issue #17's targets, on the committed 100 forests per density (batch seed 2020, not tuned
/// on): delivered ≥ 99% at 400/ha and ≥ 95% at 1,000/ha, no load or cable contact in a
/// delivered run, peak swing ≤ 15° at the 95th percentile, mean speed ≥ 80% of the commanded.
/// And the docs' table is this study's.
#[test]
fn the_planner_meets_issue_17s_targets_on_the_committed_study_and_the_docs_hold_it() {
    let points = points();
    let mut table = String::from(
        "| avoidance | density | delivered | collided | load or cable contact | peak swing p50 / p95 | slowest mean speed | time to target p50 | vehicle clearance p5 |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for kind in ["anticipating", "lattice_planner"] {
        for density in [400, 700, 1000] {
            let p = &points[&(kind.to_string(), density)];
            assert_eq!(p.runs, 100, "{kind} at {density}/ha");
            table.push_str(&format!(
                "| {kind} | {density}/ha | {}% | {}% | {} | {:.1}° / {:.1}° | {:.0}% | {:.1} s | {:.2} m |\n",
                p.delivered,
                p.collided,
                p.load_or_cable_contacts,
                p.swing_p50,
                p.swing_p95,
                100.0 * p.slowest_speed_ratio,
                p.time_to_target_p50,
                p.clearance_p5
            ));
        }
    }
    let docs = std::fs::read_to_string(root().join("docs/reproduction.md")).unwrap();
    assert!(docs.contains(&table), "docs/reproduction.md should hold:\n{table}");
    let planner = |density: u64| &points[&("lattice_planner".to_string(), density)];
    assert!(planner(400).delivered >= 99, "{}% at 400/ha", planner(400).delivered);
    assert!(planner(1000).delivered >= 95, "{}% at 1,000/ha", planner(1000).delivered);
    for density in [400, 700, 1000] {
        let p = planner(density);
        assert_eq!(p.load_or_cable_contacts, 0, "{density}/ha");
        assert!(p.swing_p95 <= 15.0, "{density}/ha: swing p95 {}°", p.swing_p95);
        assert!(p.slowest_speed_ratio >= 0.8, "{density}/ha: slowest mean speed {}", p.slowest_speed_ratio);
    }
}

/// CI's share of the study: the first forests of every point, flown again, give the committed
/// rows exactly (the whole study takes 23 s in release on 2 cores: studies/run-all.sh).
#[test]
fn the_planner_study_reproduces_its_committed_rows() {
    let batch = Batch::load(&root().join(SPEC)).unwrap();
    let text = std::fs::read_to_string(root().join(RESULTS).join("runs.csv")).unwrap();
    let rows: BTreeMap<usize, &str> =
        text.lines().skip(1).map(|line| (line.split(',').next().unwrap().parse().unwrap(), line)).collect();
    assert_eq!(rows.len(), batch.len());
    let per_point = batch.spec.runs_per_point;
    let points = batch.len() / per_point;
    for point in 0..points {
        for replicate in 0..2 {
            let index = point * per_point + replicate;
            let row = batch.run_one(index, None);
            assert_eq!(slung_cli::batch::csv_line(&row), rows[&index], "run {index}");
        }
    }
}

/// The paper's experiments 2 and 3 flown with the planner: delivered, on the paper's side of
/// the trunks, with the clearance it prefers.
#[test]
fn the_planner_delivers_the_papers_obstacle_experiments() {
    for name in ["paper-exp2", "paper-exp3"] {
        let scenario = load_edited(name, |t| replace(t, "kind = \"paper\"", "kind = \"lattice_planner\""));
        let s = fly(&scenario);
        assert_eq!(s.outcome, Outcome::Delivered, "{name}: {:?}", s.reason);
        let clearance = s.clearance.min_clearance_vehicle.unwrap();
        assert!(clearance > 0.3, "{name}: clearance {clearance} m");
        let planner = s.planner.unwrap();
        assert_eq!(planner.blocked_replans, 0, "{name}");
    }
}

/// Through a LIDAR's local map instead of the true trunks: the planner still delivers the
/// dense forest, and what it sees is what changes the run.
#[test]
fn the_planner_flies_on_a_lidar_map() {
    let edit = |t: &str| {
        let t = replace(t, "kind = \"anticipating\"", "kind = \"lattice_planner\"");
        let t = replace(&t, "density_per_ha = 400.0", "density_per_ha = 1000.0");
        format!("{t}\n[lidar]\nbeams = 720\nrange = 4.0\nrange_std = 0.01\n")
    };
    let with_lidar = fly(&load_edited("forest", edit));
    assert_eq!(with_lidar.outcome, Outcome::Delivered, "{:?}", with_lidar.reason);
    let truth = fly(&load_edited("forest", |t| {
        let t = replace(t, "kind = \"anticipating\"", "kind = \"lattice_planner\"");
        replace(&t, "density_per_ha = 400.0", "density_per_ha = 1000.0")
    }));
    assert_eq!(truth.outcome, Outcome::Delivered);
    assert_ne!(with_lidar.motion.peak_swing_deg, truth.motion.peak_swing_deg, "the LIDAR map should change the run");
}

/// Issue #24: the drone as flown through a dense forest, less ideal in every way at once (the
/// onboard attitude loop over a 30 ms motor lag, the planner on a LIDAR map, motion-capture
/// noise, a gusty 3 m/s crosswind with drag) loses no run at the start. Before, the lagged
/// motors started at rest: the vehicle fell at t = 0, the rigid cable's tension went negative,
/// and 13 of 30 such runs diverged at step 0. The first 2 s of 30 seeded forests.
#[test]
fn the_windy_lagged_drone_as_flown_starts_trimmed_in_every_forest() {
    let base = crate::common::load("forest");
    let float = toml::Value::Float;
    let triple = |v: [f64; 3]| toml::Value::Array(v.map(toml::Value::Float).to_vec());
    let mut lost = Vec::new();
    for seed in 0..30 {
        let scenario = base
            .with_overrides([
                ("duration_s", float(2.0)),
                ("forest.seed", toml::Value::Integer(seed)),
                ("forest.density_per_ha", float(1000.0)),
                ("avoidance.kind", toml::Value::String("lattice_planner".into())),
                ("controller.attitude_loop.rate_hz", float(200.0)),
                ("vehicle.motor_time_constant_s", float(0.03)),
                ("lidar.beams", toml::Value::Integer(720)),
                ("lidar.range_std", float(0.01)),
                ("sensor.position_std", float(0.01)),
                ("sensor.velocity_std", float(0.02)),
                ("vehicle.drag_area", float(0.004)),
                ("load.drag_area", float(0.03)),
                ("environment.wind.mean", triple([0.0, 3.0, 0.0])),
                ("environment.wind.gust_std", triple([1.0, 1.0, 0.4])),
            ])
            .unwrap();
        let summary = scenario.simulation().seed(seed as u64).run().unwrap();
        if summary.outcome == Outcome::Diverged {
            lost.push((seed, summary.reason));
        }
    }
    assert!(lost.is_empty(), "runs lost: {lost:?}");
}

/// Issue #24: the dense-forest targets on forests flown here and now, not only on the
/// committed study: 20 forests at 1,000/ha from batch seed 24 (not the study's 2020, and not
/// tuned on). Bounds from that count's spread: at the 95% the issue asks for (the committed
/// study delivers 100%), 20 forests give 17 or more with probability 0.984 (binomial); 16 or
/// fewer points at a real regression.
#[test]
fn the_planner_meets_the_dense_forest_targets_on_fresh_forests() {
    let dir = crate::common::temp_dir();
    let spec = dir.path().join("fresh.toml");
    let base = root().join("scenarios/forest.toml");
    std::fs::write(
        &spec,
        format!(
            "base = {:?}\nseed = 24\nruns_per_point = 20\n[grid]\n\"forest.density_per_ha\" = [1000.0]\n\
             \"avoidance.kind\" = [\"lattice_planner\"]\n",
            base.to_str().unwrap()
        ),
    )
    .unwrap();
    let batch = Batch::load(&spec).unwrap();
    let rows: Vec<_> = (0..batch.len()).map(|i| batch.run_one(i, None)).collect();
    let summaries: Vec<_> = rows.iter().map(|r| r.summary.as_ref().expect("every run runs")).collect();
    let delivered: Vec<_> = summaries.iter().filter(|s| s.outcome == Outcome::Delivered).collect();
    let touched = |s: &slung::Summary| {
        s.clearance.min_clearance_load.is_some_and(|c| c <= 0.0)
            || s.clearance.min_clearance_cable.is_some_and(|c| c <= 0.0)
    };
    let mut swings: Vec<f64> = delivered.iter().map(|s| s.motion.peak_swing_deg).collect();
    swings.sort_by(f64::total_cmp);
    let swing_p95 = percentile(&swings, 95.0);
    // Measured: 20 of 20 delivered, swing p95 8.9°.
    assert!(delivered.len() >= 17, "{} of 20 delivered", delivered.len());
    assert_eq!(delivered.iter().filter(|s| touched(s)).count(), 0, "a delivered run's load or cable touched a trunk");
    assert!(swing_p95 <= 15.0, "swing p95 {swing_p95}°");
}
