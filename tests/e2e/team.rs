//! Several vehicles carrying one load (issue #25), through the scenario file: the shipped
//! teams delivered with their vehicles apart, a team hanging still on open-loop schedules at
//! its closed-form equilibrium, the team's summary, and what a team's run does not do yet.

use std::ops::ControlFlow;

use slung::control::{StepRecord, Watch};
use slung::{Outcome, Scenario};

use crate::common::{fly, load, replace, scenario_path, slung, temp_dir};

/// The shipped teams as measured (`slung run scenarios/NAME.toml`): delivered without contact,
/// the vehicles never within 0.55 m of each other (two `bodies.vehicle_radius` are 0.52 m);
/// the closest distance, the load's peak swing below the vehicles' centroid and the time to
/// the target within 2%.
#[test]
fn the_shipped_teams_deliver_with_their_vehicles_apart() {
    // (scenario, closest vehicles m, peak swing °, time to target s)
    let measured = [
        ("coop-two-exp3", 0.581, 5.83, 15.30),
        ("coop-three-line", 0.606, 2.39, 14.49),
        ("coop-forest", 0.606, 8.92, 111.39),
    ];
    for (name, closest, swing, time) in measured {
        let s = fly(&load(name));
        assert_eq!(s.outcome, Outcome::Delivered, "{name}: {:?}", s.reason);
        let team = s.team.as_ref().expect("a team's summary");
        let distance = team.min_vehicle_distance_m.unwrap();
        assert!(distance > 0.55, "{name}: {distance}");
        let near = |a: f64, b: f64| (a - b).abs() <= 0.02 * b;
        assert!(near(distance, closest), "{name}: closest {distance}");
        assert!(near(s.motion.peak_swing_deg, swing), "{name}: swing {}", s.motion.peak_swing_deg);
        assert!(near(s.mission.time_to_target_s.unwrap(), time), "{name}: time {:?}", s.mission.time_to_target_s);
        assert_eq!(team.vehicles.len(), if name == "coop-two-exp3" { 2 } else { 3 });
        if name == "coop-forest" {
            // The lattice planner guided it (1,174 replans, measured); it slowed the team to 70%
            // of its schedule at most, and never stopped it.
            let planner = s.planner.as_ref().expect("the planner's summary");
            assert!(planner.replans > 1000 && planner.slowest_rate > 0.6, "{planner:?}");
        }
    }
}

/// Through experiment 3's obstacles the team keeps every vehicle, cable and the load clear, as
/// measured: vehicle 0.236 m, cable 0.450 m, load 0.558 m (within 5%). Without the field it
/// flies into the first obstacle.
#[test]
fn the_field_takes_two_vehicles_around_experiment_3s_obstacles() {
    let s = fly(&load("coop-two-exp3"));
    let near = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() <= 0.05 * b);
    assert!(near(s.clearance.min_clearance_vehicle, 0.236), "{:?}", s.clearance.min_clearance_vehicle);
    assert!(near(s.clearance.min_clearance_cable, 0.450), "{:?}", s.clearance.min_clearance_cable);
    assert!(near(s.clearance.min_clearance_load, 0.558), "{:?}", s.clearance.min_clearance_load);
    let text = std::fs::read_to_string(scenario_path("coop-two-exp3")).unwrap();
    let blind = slung::Scenario::from_toml(&crate::common::replace(&text, "kind = \"paper\"", "kind = \"none\""));
    let s = fly(&blind.unwrap());
    assert_eq!(s.outcome, Outcome::Collided);
    assert!(s.reason.as_deref().is_some_and(|r| r.contains("obstacle 0")), "{:?}", s.reason);
}

/// Two vehicles of different masses 30° out on 0.8 m cables, each tilted so that its thrust
/// holds its weight and its cable's pull T = m_L g / (2 cos 30°), flying open-loop schedules
/// of that thrust: the load stays within 10⁻⁹ m and both tensions are T to 10⁻⁹. Each vehicle
/// flies its own schedule: with the other's thrust, the load leaves.
#[test]
fn a_team_on_open_loop_schedules_hangs_still_at_its_closed_form_equilibrium() {
    let (m_l, l, g) = (0.2, 0.8, 9.81);
    let theta = 30f64.to_radians();
    let (sin, cos) = slung::math::sin_cos(theta);
    let tension = m_l * g / (2.0 * cos);
    let (x, z) = (l * sin, 1.0 + l * cos);
    let vehicle = |name: &str, m: f64, sign: f64| {
        // Its weight plus the pull along its cable, towards the load.
        let (fx, fz) = (sign * tension * sin, m * g + tension * cos);
        let (thrust, pitch) = ((fx * fx + fz * fz).sqrt(), slung::math::atan2(fx, fz).to_degrees());
        format!(
            "[[vehicles]]\nname = \"{name}\"\ncable_length = {l}\nmass = {m}\n[vehicles.initial]\n\
             position = [{}, 0.0, {z}]\nattitude_deg = [0.0, {pitch}, 0.0]\n[vehicles.controller]\n\
             kind = \"open_loop\"\n[[vehicles.controller.schedule]]\nstart_s = 0.0\nthrust = {thrust}\n\
             torque = [0.0, 0.0, 0.0]\n",
            sign * x
        )
    };
    let text = format!(
        "name = \"still\"\nduration_s = 2.0\n[load]\nmass = {m_l}\n[initial]\nload_position = [0.0, 0.0, 1.0]\n{}{}",
        vehicle("front", 0.38, 1.0),
        vehicle("back", 0.45, -1.0)
    );
    let scenario = slung::Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{e}"));
    let mut drift: f64 = 0.0;
    let mut observe = Watch(|r: &StepRecord<'_>| {
        drift = drift.max((r.load_position - nalgebra::Vector3::new(0.0, 0.0, 1.0)).norm());
        ControlFlow::Continue(())
    });
    let s = scenario.simulation().observer(&mut observe).run().unwrap();
    assert_eq!(s.outcome, Outcome::Completed, "{:?}", s.reason);
    assert!(drift < 1e-9, "the load moved {drift} m");
    for v in &s.team.unwrap().vehicles {
        assert!((v.min_tension_n - tension).abs() < 1e-9 * tension, "{}: {}", v.name, v.min_tension_n);
        assert!((v.max_tension_n - tension).abs() < 1e-9 * tension, "{}: {}", v.name, v.max_tension_n);
    }
}

/// A team's MCAP log (`slung run -o`): its `/slung/team` rows are the in-memory trace's, bit
/// for bit; its scene draws both vehicles and cables and `/tf` names each vehicle's frame;
/// `slung export --csv` writes the team's columns; two runs write identical bytes.
#[test]
fn a_teams_log_holds_every_vehicle_and_exports_its_columns() {
    let dir = temp_dir();
    let path = scenario_path("coop-two-exp3");
    for name in ["a.mcap", "b.mcap"] {
        let out = slung(dir.path(), &["run", path.to_str().unwrap(), "-o", name, "-q"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let bytes = std::fs::read(dir.path().join("a.mcap")).unwrap();
    assert_eq!(bytes, std::fs::read(dir.path().join("b.mcap")).unwrap(), "same scenario, same bytes");
    let log = slung::sim::log::reading::LogFile::open(dir.path().join("a.mcap")).unwrap();
    let logged = log.team_rows().unwrap().expect("a team's log");
    let scenario = load("coop-two-exp3");
    let mut trace = scenario.trace();
    scenario.simulation().observer(&mut trace).run().unwrap();
    let trace = trace.team.expect("a team's trace");
    assert_eq!(logged.columns, trace.columns);
    assert_eq!(logged.rows.len(), trace.rows.len());
    let bits = |rows: &[Vec<f64>]| rows.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert!(bits(&logged.rows) == bits(&trace.rows), "the log's rows are the trace's");
    assert!(log.states().unwrap().is_empty(), "a team's state is on /slung/team");
    // The clearances of every vehicle, cable and the load, at the scene's rate: their minimum
    // over the samples bounds the run's from above.
    let clearances = log.clearances().unwrap();
    let summary = fly(&scenario);
    let logged_min = clearances.iter().map(|c| c.vehicle).fold(f64::INFINITY, f64::min);
    let run_min = summary.clearance.min_clearance_vehicle.unwrap();
    assert!(logged_min >= run_min && logged_min < run_min + 0.01, "logged {logged_min} m, run {run_min} m");
    let scenes: Vec<foxglove::schemas::SceneUpdate> = crate::common::protobuf_messages_on(&bytes, "/slung/scene");
    let team = scenes.last().unwrap().entities.iter().find(|e| e.id == "team").expect("the team's entity");
    assert_eq!((team.cubes.len(), team.lines.len()), (2, 2), "two vehicles, two cables");
    let tf: Vec<foxglove::schemas::FrameTransforms> = crate::common::protobuf_messages_on(&bytes, "/tf");
    let frames: Vec<&str> = tf[0].transforms.iter().map(|t| t.child_frame_id.as_str()).collect();
    assert_eq!(frames, ["front", "back"]);
    let out = slung(dir.path(), &["export", "a.mcap", "--csv", "a.csv"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("a.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t,load_x,load_y,load_z,"), "{header}");
    assert!(header.ends_with("back_roll,back_pitch,back_yaw,back_tension"), "{header}");
    assert_eq!(csv.lines().count(), trace.rows.len() + 1);

    // Its Foxglove layout names only the team's columns and a frame `/tf` publishes.
    let out = slung(dir.path(), &["export", "a.mcap", "--layout", "layout.json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("layout.json")).unwrap()).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let mut plotted = 0;
    for (id, config) in panels {
        for path in config["paths"].as_array().into_iter().flatten() {
            let column = path["value"].as_str().unwrap().strip_prefix("/slung/team.").unwrap();
            assert!(trace.columns.iter().any(|c| c == column), "{id}: no column {column}");
            plotted += 1;
        }
    }
    assert_eq!(plotted, 3 + 2 + 2 + 4, "load x, y, z; two tensions, two heights, two rolls and pitches");
    assert!(frames.contains(&layout["configById"]["3D!team"]["followTf"].as_str().unwrap()));
    // A single vehicle's log has the shipped layout: asking for one is bad input.
    let single = scenario_path("paper-exp1");
    assert!(slung(dir.path(), &["run", single.to_str().unwrap(), "-o", "one.mcap", "-q"]).status.success());
    let out = slung(dir.path(), &["export", "one.mcap", "--layout", "one.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("docs/foxglove-layout.json"));
}

/// Flown through the onboard attitude loop at 200 Hz, both shipped teams still deliver with
/// their vehicles more than 0.55 m apart.
#[test]
fn the_shipped_teams_deliver_through_the_onboard_attitude_loop() {
    for name in ["coop-two-exp3", "coop-three-line"] {
        let scenario =
            load(name).with_overrides([("controller.attitude_loop.rate_hz", toml::Value::Float(200.0))]).unwrap();
        let s = fly(&scenario);
        assert_eq!(s.outcome, Outcome::Delivered, "{name}: {:?}", s.reason);
        let closest = s.team.unwrap().min_vehicle_distance_m.unwrap();
        assert!(closest > 0.55, "{name}: {closest}");
    }
}

/// The PFL team of ref. [27] (`--set controller.kind=\"pfl\"`) flies both shipped teams, with
/// and without the onboard attitude loop: delivered without contact, the vehicles never within
/// 0.55 m; the closest distance, the peak swing and the time to the target as measured (2%).
/// Through experiment 3 it keeps every vehicle, cable and the load clear.
#[test]
fn the_pfl_team_flies_the_shipped_teams_with_its_vehicles_apart() {
    // (scenario, attitude loop, closest vehicles m, peak swing °, time to target s)
    let measured = [
        ("coop-two-exp3", false, 0.568, 6.40, 16.32),
        ("coop-two-exp3", true, 0.584, 5.52, 16.65),
        ("coop-three-line", false, 0.557, 2.37, 14.48),
        ("coop-three-line", true, 0.595, 2.29, 14.49),
    ];
    for (name, onboard, closest, swing, time) in measured {
        let mut set = vec![("controller.kind", toml::Value::String("pfl".into()))];
        if onboard {
            set.push(("controller.attitude_loop.rate_hz", toml::Value::Float(200.0)));
        }
        let s = fly(&load(name).with_overrides(set).unwrap());
        assert_eq!(s.outcome, Outcome::Delivered, "{name} {onboard}: {:?}", s.reason);
        let distance = s.team.as_ref().unwrap().min_vehicle_distance_m.unwrap();
        assert!(distance > 0.55, "{name} {onboard}: {distance}");
        let near = |a: f64, b: f64| (a - b).abs() <= 0.02 * b;
        assert!(near(distance, closest), "{name} {onboard}: closest {distance}");
        assert!(near(s.motion.peak_swing_deg, swing), "{name} {onboard}: swing {}", s.motion.peak_swing_deg);
        assert!(
            near(s.mission.time_to_target_s.unwrap(), time),
            "{name} {onboard}: time {:?}",
            s.mission.time_to_target_s
        );
        if name == "coop-two-exp3" {
            let clear =
                [s.clearance.min_clearance_vehicle, s.clearance.min_clearance_cable, s.clearance.min_clearance_load];
            assert!(clear.iter().all(|c| c.is_some_and(|c| c > 0.2)), "{name} {onboard}: {clear:?}");
        }
    }
}

/// coop-three-trunks (after coltrans-planning's forest_3robots): the fan flies in file through
/// 0.5 m gaps with both laws, with and without the onboard loop, its vehicles never within
/// 0.5 m of each other. The figures are `slung run scenarios/coop-three-trunks.toml` with
/// `--set 'controller.kind="…"'` (and `--set controller.attitude_loop.rate_hz=200`).
#[test]
fn the_fan_carries_the_load_between_the_nine_trunks_with_both_laws() {
    // (law, attitude loop, closest vehicles m, vehicle clearance m, peak swing °, time to target s)
    let measured = [
        ("load_geometric", false, 0.535, 0.037, 2.53, 15.58),
        ("load_geometric", true, 0.535, 0.037, 2.93, 15.57),
        ("pfl", false, 0.533, 0.035, 14.93, 15.60),
        ("pfl", true, 0.535, 0.055, 9.99, 15.61),
    ];
    for (law, onboard, closest, clearance, swing, time) in measured {
        let mut set = vec![("controller.kind", toml::Value::String(law.into()))];
        if onboard {
            set.push(("controller.attitude_loop.rate_hz", toml::Value::Float(200.0)));
        }
        let s = fly(&load("coop-three-trunks").with_overrides(set).unwrap());
        assert_eq!(s.outcome, Outcome::Delivered, "{law} {onboard}: {:?}", s.reason);
        let distance = s.team.as_ref().unwrap().min_vehicle_distance_m.unwrap();
        assert!(distance > 0.5, "{law} {onboard}: {distance}");
        let near = |a: f64, b: f64, within: f64| (a - b).abs() <= within * b;
        assert!(near(distance, closest, 0.01), "{law} {onboard}: closest {distance}");
        let vehicle = s.clearance.min_clearance_vehicle.unwrap();
        assert!(near(vehicle, clearance, 0.1), "{law} {onboard}: vehicle clearance {vehicle}");
        assert!(near(s.motion.peak_swing_deg, swing, 0.02), "{law} {onboard}: swing {}", s.motion.peak_swing_deg);
        assert!(
            near(s.mission.time_to_target_s.unwrap(), time, 0.02),
            "{law} {onboard}: time {:?}",
            s.mission.time_to_target_s
        );
    }
}

/// A team of one: the vehicle straight above its load, which holds its hover to 0.1 mm, and a
/// summary with no closest pair.
#[test]
fn a_team_of_one_hovers_and_has_no_closest_pair() {
    let text = "name = \"one\"\nduration_s = 3.0\n[load]\nmass = 0.1\n[hover]\nposition = [0.0, 0.0, 1.0]\n\
                [initial]\nload_position = [0.0, 0.0, 1.0]\n[controller]\nkind = \"load_geometric\"\n\
                [[vehicles]]\nname = \"solo\"\ncable_length = 0.5\n[vehicles.initial]\nposition = [0.0, 0.0, 1.5]\n";
    let s = fly(&slung::Scenario::from_toml(text).unwrap());
    assert_eq!(s.outcome, Outcome::Completed, "{:?}", s.reason);
    let team = s.team.unwrap();
    assert_eq!((team.min_vehicle_distance_m, team.closest_pair), (None, None));
    assert!(team.peak_load_tracking_error_m < 1e-4, "{}", team.peak_load_tracking_error_m);
}

/// A steady 2 m/s crosswind acts on the team through its bodies' drag: coop-three-line with
/// drag areas still delivers, its load pushed further from its reference than in still air
/// (measured 0.1085 m against 0.0360 m, within 5%). Without drag areas the wind is refused at
/// its table, naming the vehicles' key.
#[test]
fn a_crosswind_pushes_a_team_through_its_drag() {
    let text = std::fs::read_to_string(scenario_path("coop-three-line")).unwrap();
    let windy = crate::common::replace(&text, "cable_length = 0.873\n", "cable_length = 0.873\ndrag_area = 0.03\n");
    let windy = crate::common::replace(
        &windy,
        "mass = 0.3            # kg\n",
        "mass = 0.3            # kg\ndrag_area = 0.01\n\n[environment.wind]\nmean = [0.0, 2.0, 0.0]\n",
    );
    let s = fly(&slung::Scenario::from_toml(&windy).unwrap());
    assert_eq!(s.outcome, Outcome::Delivered, "{:?}", s.reason);
    let error = s.team.unwrap().peak_load_tracking_error_m;
    assert!((error - 0.1085).abs() < 0.05 * 0.1085, "{error}");
    let calm = fly(&load("coop-three-line")).team.unwrap().peak_load_tracking_error_m;
    assert!((calm - 0.0360).abs() < 0.05 * 0.0360, "{calm}");
    let dragless = windy.replace("drag_area = 0.03\n", "").replace("drag_area = 0.01\n", "");
    let e = slung::Scenario::from_toml(&dragless).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("environment.wind"), "{e}");
    assert!(e.message.contains("vehicles[].drag_area"), "{e}");
}

/// The committed coop-forest study (`studies/coop-forest.toml`, batch seed 2020, forests not
/// tuned on): the load-geometric team delivers at least 95 of the 100 forests, neither law
/// touches a trunk or diverges in any, and no two vehicles ever come within 0.5 m. Every run
/// that is not delivered was stopped by the planner (its rate κ brought to 0, the team's
/// footprint finding no way through), and the same five forests stop both.
#[test]
fn the_team_meets_the_forest_target_on_the_committed_study() {
    let text = std::fs::read_to_string(crate::common::root().join("studies/results/coop-forest/runs.jsonl")).unwrap();
    let rows: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 200);
    let mut delivered = std::collections::BTreeMap::<String, usize>::new();
    let mut stopped = std::collections::BTreeMap::<String, Vec<u64>>::new();
    for row in &rows {
        let s = &row["summary"];
        let (group, outcome) = (row["group"].as_str().unwrap(), s["outcome"].as_str().unwrap());
        assert!(outcome == "delivered" || outcome == "timed_out", "run {}: {outcome}", row["run"]);
        let closest = s["team"]["min_vehicle_distance_m"].as_f64().unwrap();
        assert!(closest > 0.5, "run {}: vehicles {closest} m apart", row["run"]);
        if outcome == "delivered" {
            *delivered.entry(group.to_string()).or_default() += 1;
        } else {
            assert!(s["planner"]["slowest_rate"].as_f64().unwrap() < 0.01, "run {}: {s}", row["run"]);
            stopped.entry(group.to_string()).or_default().push(row["run"].as_u64().unwrap() % 100);
        }
    }
    assert_eq!(delivered["controller.kind=\"load_geometric\""], 95);
    assert_eq!(delivered["controller.kind=\"pfl\""], 95);
    assert_eq!(stopped["controller.kind=\"load_geometric\""], stopped["controller.kind=\"pfl\""]);
}

/// CI's share of the study: the first two forests of each law, flown again, give the
/// committed rows exactly; every row's closest vehicles are over 0.5 m apart.
#[test]
fn the_coop_forest_study_reproduces_its_committed_rows() {
    let root = crate::common::root();
    let batch = slung::sim::Batch::load(&root.join("studies/coop-forest.toml")).unwrap();
    let text = std::fs::read_to_string(root.join("studies/results/coop-forest/runs.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), batch.len());
    for index in [0, 1, 100, 101] {
        let row = batch.run_one(index, None);
        assert_eq!(slung_cli::batch::csv_line(&row), rows[index], "run {index}");
    }
    // The team's columns are filled: its closest vehicles, as in runs.jsonl.
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|c| *c == "min_vehicle_distance_m").unwrap();
    for line in &rows {
        let closest: f64 = line.split(',').nth(column).unwrap().parse().unwrap();
        assert!(closest > 0.5, "{line}");
    }
}

/// coop-three-line on elastic cables (k = 2·10⁴ N/m, c = 2 N·s/m): the cables start
/// unstretched, so the load drops onto them and the first peak tension approaches twice the
/// hover's m_L g / (3 cos 25°), a suddenly applied load's bound (the damping keeps it under);
/// thereafter the team flies as on rigid cables (time to target and swing within 1%) and only
/// the first step is slack. A vehicle 1 mm off its cable's sphere starts it stretched.
#[test]
fn a_team_on_elastic_cables_flies_as_on_rigid_ones_after_the_drop() {
    let rigid = fly(&load("coop-three-line"));
    let elastic_overrides = || {
        vec![
            ("cable.model", toml::Value::String("elastic".into())),
            ("cable.stiffness", toml::Value::Float(2e4)),
            ("cable.damping", toml::Value::Float(2.0)),
        ]
    };
    let elastic = fly(&load("coop-three-line").with_overrides(elastic_overrides()).unwrap());
    assert_eq!(elastic.outcome, Outcome::Delivered, "{:?}", elastic.reason);
    let near = |a: f64, b: f64| (a - b).abs() <= 0.01 * b;
    assert!(near(elastic.mission.time_to_target_s.unwrap(), rigid.mission.time_to_target_s.unwrap()));
    assert!(
        near(elastic.motion.peak_swing_deg, rigid.motion.peak_swing_deg),
        "{} vs {}",
        elastic.motion.peak_swing_deg,
        rigid.motion.peak_swing_deg
    );
    let hover = 0.3 * 9.81 / (3.0 * slung_math::cos(25f64.to_radians()));
    for v in &elastic.team.as_ref().unwrap().vehicles {
        let ratio = v.max_tension_n / hover;
        assert!(ratio > 1.7 && ratio <= 2.0, "{}: peak {ratio} × the hover's tension", v.name);
        assert!(v.slack_s <= 0.001 + 1e-12, "{}: slack {} s", v.name, v.slack_s);
    }
    for v in &rigid.team.as_ref().unwrap().vehicles {
        assert_eq!(v.slack_s, 0.0, "a rigid cable is never slack");
    }
    let text = std::fs::read_to_string(scenario_path("coop-three-line")).unwrap();
    let first = "position = [-1.2310542575003693, 0.0, 1.0912066980829953]";
    let stretched = replace(&text, first, "position = [-1.2310542575003693, 0.0, 1.0922066980829953]");
    let elastic_table = "[cable]\nmodel = \"elastic\"\nstiffness = 2.0e4\n\n[mission]";
    let refused = Scenario::from_toml_named(&stretched, "stretched").unwrap_err().to_string();
    assert!(refused.contains("vehicles[0].initial.position"), "{refused}");
    let stretched = Scenario::from_toml_named(&replace(&stretched, "[mission]", elastic_table), "stretched");
    assert!(stretched.is_ok(), "an elastic cable may start stretched: {:?}", stretched.err());
}
