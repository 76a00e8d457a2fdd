//! The repulsive fields flown in closed loop.

use nalgebra::Vector3;
use slung::sim::log::clearance::{CLEARANCE_TOPIC, ClearanceMessage};
use slung::{Outcome, Summary};

use crate::common::{fly, load, load_edited, replace, run_logged, states_of, trajectory, y_at_x};

/// `name` flown with `[avoidance]` keys set to `settings` (the rest as in the file).
fn with_field(name: &str, settings: &[(&str, &str)]) -> Summary {
    let overrides = settings.iter().map(|(key, value)| (*key, toml::Value::String(value.to_string())));
    fly(&load(name).with_overrides(overrides).unwrap())
}

#[test]
fn one_trunk_is_passed_on_one_side_without_contact_and_the_vehicle_returns_to_the_line() {
    let scenario = load("paper-exp2");
    let path = trajectory(&scenario);
    // Passing the trunk at x = 0: left (the tie-break side), beyond Δmin = 0.9 m.
    let passing = y_at_x(&path, 0.0);
    assert!(passing > 0.9, "y when passing the trunk: {passing}");
    assert!(path.iter().all(|(_, _, y)| *y > -0.05), "never on the right of the line");
    let (_, x, y) = *path.last().unwrap();
    // Measured at the last sample: 4.3 mm short of the target, 0.08 mm off the line; asserted
    // within 6 mm and 0.2 mm.
    assert!((x - 1.6).abs() < 0.006 && y.abs() < 2e-4, "back on the line at the target: ({x}, {y})");
    let s = fly(&scenario);
    assert_eq!(s.outcome, Outcome::Delivered);
    assert!(
        s.clearance.min_clearance_vehicle.unwrap() > 0.2
            && s.clearance.min_clearance_load.unwrap() > 0.2
            && s.clearance.min_clearance_cable.unwrap() > 0.2
    );
}

#[test]
fn a_pair_too_close_to_pass_between_is_passed_on_one_side() {
    let path = trajectory(&load("paper-fig2"));
    // The pair stands at x = 3.5, y = ±0.45 with radius 0.15; between them is |y| < 0.3.
    let y = y_at_x(&path, 3.5);
    assert!(y.abs() > 0.45 + 0.15 + 0.26, "y between the pair: {y}");
}

#[test]
fn without_avoidance_the_vehicle_hits_the_trunk() {
    let s = with_field("paper-exp2", &[("avoidance.kind", "none")]);
    assert_eq!(s.outcome, Outcome::Collided);
    assert!(s.reason.unwrap().contains("touched obstacle 0"));
}

#[test]
fn the_literal_away_reading_of_eq_21_fails_the_mission() {
    let s = with_field("paper-exp2", &[("avoidance.kind", "paper"), ("avoidance.paper_direction", "away")]);
    assert!(s.mission.forward_speed_loss.is_none_or(|l| l > 0.3), "loss {:?}", s.mission.forward_speed_loss);
    assert_ne!(s.outcome, Outcome::Delivered);
}

#[test]
fn the_anticipating_field_keeps_more_clearance_and_no_less_speed_than_the_paper_field() {
    for name in ["paper-exp2", "paper-exp3", "paper-fig2"] {
        let paper = with_field(name, &[("avoidance.kind", "paper")]);
        let improved = with_field(name, &[("avoidance.kind", "anticipating")]);
        let away = with_field(name, &[("avoidance.kind", "paper"), ("avoidance.paper_direction", "away")]);
        assert_eq!(improved.outcome, Outcome::Delivered, "{name}");
        let loss = |s: &Summary| s.mission.forward_speed_loss.unwrap_or(1.0);
        assert!(loss(&improved) <= loss(&paper) + 0.005, "{name}: loss {} vs {}", loss(&improved), loss(&paper));
        assert!(loss(&improved) + 0.2 < loss(&away), "{name}: loss {} vs away {}", loss(&improved), loss(&away));
        assert!(
            improved.clearance.min_clearance_vehicle.unwrap() > paper.clearance.min_clearance_vehicle.unwrap(),
            "{name}: clearance {:?} vs {:?}",
            improved.clearance.min_clearance_vehicle,
            paper.clearance.min_clearance_vehicle
        );
    }
}

#[test]
fn in_the_forest_at_1_m_per_s_only_the_anticipating_field_delivers() {
    // forest.toml flies the anticipating field; Δ_D = 1.1 m gives the paper field about 1 s of
    // warning at 1 m/s, too little to step aside at the saturated 1 m/s².
    let improved = fly(&load("forest"));
    assert_eq!(improved.outcome, Outcome::Delivered, "{:?}", improved.reason);
    assert!(improved.mission.forward_speed_loss.unwrap().abs() < 0.01);
    assert!(improved.clearance.min_clearance_vehicle.unwrap() > 0.2);
    let paper = fly(&load_edited("forest", |t| replace(t, "kind = \"anticipating\"", "kind = \"paper\"")));
    assert_eq!(paper.outcome, Outcome::Collided);
}

#[test]
fn a_lidar_local_map_is_enough_to_pass_the_paper_experiment_3() {
    // The field sees only the trunks a 720-beam, 8 m, 1 cm-noise scan detects at each tick.
    let lidared =
        fly(&load_edited("paper-exp3", |t| format!("{t}\n[lidar]\nrange = 8.0\nbeams = 720\nrange_std = 0.01\n")));
    assert_eq!(lidared.outcome, Outcome::Delivered, "{:?}", lidared.reason);
    let truth = fly(&load("paper-exp3"));
    // The estimated trunks sit within centimetres of the true ones: clearances agree closely.
    let (a, b) = (lidared.clearance.min_clearance_vehicle.unwrap(), truth.clearance.min_clearance_vehicle.unwrap());
    assert!((a - b).abs() < 0.1, "lidar {a} m vs true map {b} m");
}

#[test]
fn a_blind_lidar_sees_nothing_and_the_vehicle_hits_the_trunk() {
    // A 1° field of view pointing ahead misses the trunk until too late: the local map, not
    // the true forest, drives the field.
    let s =
        fly(&load_edited("paper-exp2", |t| format!("{t}\n[lidar]\nrange = 0.5\nfield_of_view_deg = 1.0\nbeams = 1\n")));
    assert_eq!(s.outcome, Outcome::Collided);
}

/// A position error moves a LIDAR's local map with the vehicle (the rays leave from the truth,
/// the trunks are placed relative to the estimate), so the field's push is unchanged; a
/// global map stays put and the push changes.
#[test]
fn a_lidar_map_moves_with_the_position_estimate_and_a_global_map_does_not() {
    use nalgebra::{Vector2, Vector3};
    use slung::avoidance::{Lidar, LidarParams, RepulsiveField};
    use slung::control::{ForceField, Viewpoint};
    use slung::sim::run::field::FieldAdapter;

    let scenario = load("paper-exp2");
    let forest = scenario.shared_forest();
    let field = || RepulsiveField::new(*scenario.field());
    let lidar = |noise| {
        let params = LidarParams { range_std: noise, beams: 2880, ..LidarParams::default() };
        vec![Lidar::new(params, 1)]
    };
    // 1 m from the trunk's centre, inside ΔD = 1.1 m; the estimate is 0.3 m closer.
    let truth = Vector3::new(-1.0, 0.05, 1.5);
    let error = Vector3::new(0.3, -0.05, 0.0);
    let (velocity, heading) = (Vector3::new(0.3, 0.0, 0.0), Vector2::x());
    let global = FieldAdapter::new(field(), forest.clone(), Vec::new());
    let local = FieldAdapter::new(field(), forest.clone(), lidar(0.0));
    let exact = global.force(&truth, &velocity, &heading);
    assert!(exact.norm() > 0.5, "the trunk pushes: {exact}");
    // The scan leaves from where the vehicle is; its trunks are placed where it thinks it is.
    local.sense(&[Viewpoint { measured: truth + error, truth }], &heading);
    let with_lidar = local.force(&(truth + error), &velocity, &heading);
    local.sense(&[Viewpoint { measured: truth, truth }], &heading);
    assert!((with_lidar - local.force(&truth, &velocity, &heading)).norm() < 1e-9);
    // The local map's trunk is a millimetre or two off (tested in its crate), which the steep
    // paper field between Δmin and ΔD turns into a few percent of the push.
    assert!((with_lidar - exact).norm() < 0.05 * exact.norm(), "LIDAR {with_lidar}, exact {exact}");
    let with_map = global.force(&(truth + error), &velocity, &heading);
    assert!((with_map - exact).norm() > exact.norm(), "global map {with_map}, exact {exact}");
}

/// The logged clearances are the exact distances at each sample, for every body: the same as
/// measuring every obstacle from the logged positions. Their minimum over the 20 Hz samples
/// lies just above the summary's, which is over every 1 ms step.
#[test]
fn logged_clearances_are_exact_and_their_minimum_meets_the_summarys() {
    let scenario = load("paper-exp3");
    let (summary, bytes) = run_logged(&scenario);
    let states = states_of(&bytes);
    let clearances: Vec<ClearanceMessage> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == CLEARANCE_TOPIC)
        .map(|m| ClearanceMessage::decode_protobuf(&m.data).unwrap())
        .collect();
    // With the scene, every fifth state sample.
    assert_eq!(clearances.len(), states.len().div_ceil(5));
    let (forest, bodies) = (scenario.forest(), scenario.bodies());
    let nearest = |f: &dyn Fn(usize) -> f64| (0..forest.obstacles().len()).map(f).fold(f64::INFINITY, f64::min);
    for (s, c) in states.iter().step_by(5).zip(&clearances) {
        assert_eq!(s.t, c.t);
        let (vehicle, load) = (Vector3::new(s.x, s.y, s.z), Vector3::new(s.load_x, s.load_y, s.load_z));
        assert_eq!(c.vehicle, nearest(&|i| forest.distance_to_sphere(i, &vehicle, bodies.vehicle_radius)));
        assert_eq!(c.load, nearest(&|i| forest.distance_to_sphere(i, &load, bodies.load_radius)));
        assert_eq!(c.cable, nearest(&|i| forest.distance_to_segment(i, &vehicle, &load)));
        assert_eq!(c.load_ground, s.load_z - bodies.load_radius);
    }
    let logged = clearances.iter().map(|c| c.vehicle).fold(f64::INFINITY, f64::min);
    let every_step = summary.clearance.min_clearance_vehicle.unwrap();
    // 50 ms between samples at under 0.35 m/s: at most 17.5 mm above.
    assert!(logged >= every_step && logged - every_step < 17.5e-3, "logged {logged} m, every step {every_step} m");
}

/// With a timed reference and a sideways push, the forward-speed figures cannot tell the
/// fields apart on experiment 2 (the same speed loss to every digit, R² within 1e-7); the
/// path length and the peak lateral acceleration can: measured 1.275 against 1.307 and
/// 0.73 against 1.18 m/s² (paper field against anticipating), asserted with 1% margins.
#[test]
fn path_length_and_lateral_acceleration_tell_the_fields_apart_where_speed_cannot() {
    let paper = with_field("paper-exp2", &[("avoidance.kind", "paper")]);
    let anticipating = with_field("paper-exp2", &[("avoidance.kind", "anticipating")]);
    assert_eq!(paper.mission.forward_speed_loss, anticipating.mission.forward_speed_loss);
    assert!(
        (paper.mission.cruise_linearity_r2.unwrap() - anticipating.mission.cruise_linearity_r2.unwrap()).abs() < 1e-7
    );
    let near = |got: Option<f64>, measured: f64| (got.unwrap() - measured).abs() < 0.01 * measured;
    assert!(near(paper.mission.path_length_ratio, 1.2746) && near(anticipating.mission.path_length_ratio, 1.3074));
    assert!(
        near(paper.mission.peak_lateral_acceleration, 0.727)
            && near(anticipating.mission.peak_lateral_acceleration, 1.181)
    );
    // The sideways push does not brake: neither lags the reference by more than 7 cm.
    assert!(
        paper.mission.max_lag_behind_reference.unwrap() < 0.07
            && anticipating.mission.max_lag_behind_reference.unwrap() < 0.07
    );
}

/// Experiment 3, who pushes when: at every logged sample the paper field is recomputed with
/// each obstacle group alone. The lab's close obstacles merge (surfaces under the 0.8 m
/// passage width apart): the first obstacle with the left one of the side pair, that one with
/// the right one, so {first, side pair} act as one group and the second obstacle alone. The
/// first leftward deviation is that group's, pushed by the first obstacle; the second
/// deviation, between x = 0 and the second obstacle, is the second obstacle's alone: the side
/// pair, 1.5 m away across the line, is farther than Δ_D and pushes nothing itself.
#[test]
fn experiment_3s_second_deviation_is_the_second_obstacles_not_the_side_pairs() {
    use slung_avoidance::{Forest, RepulsiveField};
    let scenario = load("paper-exp3");
    let (_, bytes) = run_logged(&scenario);
    let obstacles = scenario.forest().obstacles().to_vec();
    let field = RepulsiveField::new(*scenario.field());
    let of = |pick: &dyn Fn(&nalgebra::Vector2<f64>) -> bool| {
        let subset: Vec<_> = obstacles.iter().filter(|o| pick(&o.centre())).copied().collect();
        Forest::try_new(subset, 3.0).unwrap()
    };
    let second = of(&|c| (c.x - 0.75).abs() < 1e-9);
    let side_pair = of(&|c| (c.y + 1.0).abs() < 1e-9);
    let first = of(&|c| (c.x + 0.5).abs() < 1e-9);
    let all = of(&|_| true);
    let (mut second_pushes, mut side_pair_pushes, mut first_pushes, mut group_pushes) = (0, 0, 0, 0);
    for s in states_of(&bytes) {
        let (p, v) = (nalgebra::Vector2::new(s.x, s.y), nalgebra::Vector2::new(s.vx, s.vy));
        let reference_velocity = nalgebra::Vector2::new(s.ref_vx, s.ref_vy);
        if reference_velocity.norm() < 1e-6 {
            continue;
        }
        let heading = reference_velocity.normalize();
        let push = |forest: &Forest| field.sample(forest, &p, &v, &heading).force.norm();
        if (0.0..0.75).contains(&s.x) {
            side_pair_pushes += usize::from(push(&side_pair) > 0.0);
            second_pushes += usize::from(push(&second) > 0.0);
            // The whole field there is the second obstacle's: the merged group is out of reach.
            let whole = field.sample(&all, &p, &v, &heading).force;
            let alone = field.sample(&second, &p, &v, &heading).force;
            group_pushes += usize::from((whole - alone).norm() > 1e-12);
        }
        if s.x < -0.5 {
            first_pushes += usize::from(push(&first) > 0.0);
        }
    }
    assert!(first_pushes > 50, "the first obstacle pushes on the approach: {first_pushes} samples");
    assert!(second_pushes > 50, "the second obstacle pushes between x = 0 and 0.75: {second_pushes} samples");
    assert_eq!(side_pair_pushes, 0, "the side pair alone pushes at {side_pair_pushes} samples");
    assert_eq!(group_pushes, 0, "the merged group adds to the push at {group_pushes} samples");
}

/// Why the dense-forest runs fail (docs/avoidance.md): every collided run of
/// studies/forest-density.toml classified by the local geometry at its first contact
/// (`Scenario::contact_case`). 180 runs: run it in release,
/// `cargo test --release -p slung-cli --test e2e -- --ignored contact_classes`; it fails
/// unless the docs hold the table it computes.
#[test]
#[ignore = "180 forest runs: a study, run on demand"]
fn contact_classes_of_the_density_study_are_the_docs_table() {
    use slung::sim::Batch;
    use slung::sim::contact_cases::ContactKind;
    use std::collections::BTreeMap;
    let batch = Batch::load(&crate::common::root().join("studies/forest-density.toml")).unwrap();
    let mut table: BTreeMap<(String, u64), BTreeMap<ContactKind, usize>> = BTreeMap::new();
    for index in 0..batch.len() {
        let (seed, parameters, scenario) = batch.scenario(index);
        let scenario = scenario.unwrap();
        let field = parameters["avoidance.kind"].as_str().unwrap().to_string();
        let density = parameters["forest.density_per_ha"].as_float().unwrap() as u64;
        let counts = table.entry((field, density)).or_default();
        if let Some(case) = scenario.contact_case(seed).unwrap() {
            *counts.entry(case.kind).or_default() += 1;
        }
    }
    let kinds = [ContactKind::Behind, ContactKind::NarrowGap, ContactKind::Wall, ContactKind::Late, ContactKind::Other];
    let mut text = String::from(
        "| field | density | collided | behind | narrow gap | wall | late | other |\n|---|---|---|---|---|---|---|---|\n",
    );
    for field in ["paper", "anticipating"] {
        for density in [400, 700, 1000] {
            let counts = &table[&(field.to_string(), density)];
            let cells: Vec<String> = kinds.iter().map(|k| counts.get(k).copied().unwrap_or(0).to_string()).collect();
            text.push_str(&format!(
                "| {field} | {density}/ha | {} | {} |\n",
                counts.values().sum::<usize>(),
                cells.join(" | ")
            ));
        }
    }
    let docs = std::fs::read_to_string(crate::common::root().join("docs/avoidance.md")).unwrap();
    assert!(docs.contains(&text), "docs/avoidance.md should hold:\n{text}");
}
