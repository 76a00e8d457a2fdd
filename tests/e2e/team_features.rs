//! Every single-vehicle feature flies a team, through the one loop: each vehicle's motor lag,
//! the ground (a take-off from the floor and a set-down), a release told or noticed by each
//! vehicle's detector, each vehicle's sensor, every vehicle's LIDAR, what the team's
//! controller believes (`[controller.model]`), and Ctrl-C.

use std::ops::ControlFlow;

use slung::control::{StepRecord, Watch};
use slung::sim::run::events::EventKind;
use slung::{Outcome, Scenario, Summary};

use crate::common::{fly, load, replace, scenario_path, slung, temp_dir};

/// `name`'s text with `extra` after each `[[vehicles]]` entry's `cable_length = 0.873` line.
fn with_vehicle_key(name: &str, extra: &str) -> String {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    replace(&text, "cable_length = 0.873\n", &format!("cable_length = 0.873\n{extra}\n"))
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_named(text, "team.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// coop-three-line over the floor on elastic cables (k = 2·10⁴ N/m), with `tables` added.
fn grounded_line(tables: &str) -> Scenario {
    let text = std::fs::read_to_string(scenario_path("coop-three-line")).unwrap();
    let elastic = "[cable]\nmodel = \"elastic\"\nstiffness = 2.0e4\ndamping = 2.0\n\n[ground]\n\n";
    scenario(&replace(&text, "[mission]", &format!("{elastic}{tables}\n[mission]")))
}

/// Each vehicle's motors lag its commands as one vehicle's do: from one step to the next the
/// applied force moves towards the command held over the step by e^{−Δt/τ} of the way left,
/// exactly (the discrete law of `MotorLag`), for every rotor of every vehicle; and a lag makes
/// another run. (Before the one loop, a team ignored `motor_time_constant_s`: the same bytes.)
#[test]
fn every_vehicle_of_a_team_flies_its_motor_lag() {
    let tau = 0.03;
    let lagged = scenario(&with_vehicle_key("coop-two-exp3", &format!("motor_time_constant_s = {tau}")));
    let decay = slung_math::exp(-1e-3 / tau);
    // Each vehicle's applied and commanded rotor forces at the step before.
    type Forces = Vec<[f64; 4]>;
    let mut previous: Option<(Forces, Forces)> = None;
    let (mut checked, mut worst, mut lagging): (usize, f64, f64) = (0, 0.0, 0.0);
    let mut watch = Watch(|r: &StepRecord<'_>| {
        let applied: Vec<[f64; 4]> = r.applied_rotor_forces.iter().map(|f| f.0.into()).collect();
        let commanded: Vec<[f64; 4]> = r.controls.iter().map(|c| c.rotor_forces.0.into()).collect();
        if let Some((applied_before, commanded_before)) = &previous
            && r.step > 1
        {
            for i in 0..applied.len() {
                for k in 0..4 {
                    let expected = commanded_before[i][k] + (applied_before[i][k] - commanded_before[i][k]) * decay;
                    worst = worst.max((applied[i][k] - expected).abs());
                    lagging = lagging.max((applied[i][k] - commanded[i][k]).abs());
                    checked += 1;
                }
            }
        }
        previous = Some((applied, commanded));
        ControlFlow::Continue(())
    });
    let summary = lagged.simulation().observer(&mut watch).run().unwrap();
    assert_eq!(summary.outcome, Outcome::Delivered, "{:?}", summary.reason);
    assert!(checked > 100_000, "{checked} rotor steps");
    assert!(worst < 1e-12, "the applied force strays {worst} N from the lag's law");
    assert!(lagging > 0.01, "the motors never lag their commands: {lagging} N");
    let unlagged = fly(&load("coop-two-exp3"));
    assert_ne!(summary.motion, unlagged.motion, "the lag changes the run");
}

/// coop-ground-set-down: the team stands on the floor with the load, every cable slack; each
/// vehicle lifts off, each cable goes taut before the load leaves the floor, the load is
/// carried and set down within 0.1 m of the target, and the team hovers over it with every
/// cable slack (the vehicles 0.6 m and more up), having touched nothing.
#[test]
fn a_team_takes_its_load_off_the_floor_and_sets_it_down_at_the_target() {
    let scenario = load("coop-ground-set-down");
    let mut trace = scenario.trace();
    let mut last: Option<(Vec<f64>, Vec<f64>)> = None;
    let mut watch = Watch(|r: &StepRecord<'_>| {
        last = Some((r.vehicles.iter().map(|v| v.position.z).collect(), r.tensions.to_vec()));
        ControlFlow::Continue(())
    });
    let summary = scenario.simulation().observer(&mut trace).observer(&mut watch).run().unwrap();
    assert_eq!(summary.outcome, Outcome::Delivered, "{:?}", summary.reason);
    let cable = summary.cable.unwrap();
    let (lift_off, set_down) = (cable.lift_off_s.unwrap(), cable.set_down_s.unwrap());
    assert!(cable.set_down_distance_to_target.unwrap() < 0.1, "{cable:?}");
    let events = &trace.event_log;
    for vehicle in 0..3 {
        let at = |kind: EventKind| events.iter().find(|e| e.event == kind && e.vehicle == Some(vehicle)).map(|e| e.t);
        let (up, taut) = (at(EventKind::VehicleLiftOff).unwrap(), at(EventKind::Taut).unwrap());
        assert!(up < taut && taut < lift_off, "vehicle {vehicle}: lift-off {up} s, taut {taut} s, load {lift_off} s");
    }
    let (heights, tensions) = last.unwrap();
    assert!(heights.iter().all(|&z| z > 0.6), "hovering over the load: {heights:?}");
    assert!(tensions.iter().all(|&t| t == 0.0), "every cable slack at the end: {tensions:?}");
    assert!(set_down > lift_off + 15.0 && summary.contact.first_contact.is_none(), "{summary:?}");
    // A rigid team over the floor is refused where it says so.
    let text = std::fs::read_to_string(scenario_path("coop-ground-set-down")).unwrap();
    let rigid = replace(&text, "model = \"elastic\"", "model = \"rigid\"");
    let rigid = replace(&rigid, "stiffness = 2.0e4     # N/m\ndamping = 2.0         # N·s/m\n", "");
    let e = Scenario::from_toml_named(&rigid, "rigid.toml").unwrap_err();
    assert_eq!(e.key.as_deref(), Some("ground"), "{e}");
    assert!(e.message.contains("elastic"), "{e}");
}

/// Released over the target once the hold is over, told: the load falls to the floor within
/// the arrival tolerance of the target and every vehicle holds its height (each within 5 cm,
/// back within 2 cm); not told, each vehicle's detector notices the loss from its own thrust
/// and velocity, within 0.5 s, and the team's controller learns it from the first.
#[test]
fn a_team_lets_its_load_go_over_the_target_told_or_noticing() {
    let told = fly(&grounded_line("[release]\nwhen = \"at_target\"\n"));
    assert_eq!(told.outcome, Outcome::Delivered, "{:?}", told.reason);
    let release = told.release.as_ref().unwrap();
    assert!(release.landing_error_m.unwrap() < 0.1, "{release:?}");
    assert_eq!(release.vehicles.len(), 3);
    for v in &release.vehicles {
        assert!(v.height_excursion_m.unwrap() < 0.05, "{v:?}");
        assert!(v.settle_s.is_some() && v.detection_delay_s.is_none(), "{v:?}");
    }
    let noticed = fly(&grounded_line("[release]\nwhen = \"at_target\"\ninformed = false\n"));
    assert_eq!(noticed.outcome, Outcome::Delivered, "{:?}", noticed.reason);
    let release = noticed.release.as_ref().unwrap();
    let delays: Vec<f64> = release.vehicles.iter().map(|v| v.detection_delay_s.unwrap()).collect();
    assert!(delays.iter().all(|&d| d > 0.0 && d < 0.5), "{delays:?}");
    let first = delays.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(release.detection_delay_s, Some(first), "the controller learns it from the first vehicle");
}

/// Each vehicle measures itself through its own sensor on its own random stream: a noisy
/// team delivers, differs from the ideal team, and flies the same run for the same seed and
/// another for another seed; a latency alone changes the run too.
#[test]
fn each_vehicle_of_a_team_measures_through_its_own_sensor() {
    let noisy = |sensor: &str, seed: u64| -> Summary {
        let text = std::fs::read_to_string(scenario_path("coop-three-line")).unwrap();
        let s = scenario(&replace(&text, "[mission]", &format!("[sensor]\n{sensor}\n\n[mission]")));
        s.simulation().seed(seed).run().unwrap()
    };
    let ideal = fly(&load("coop-three-line"));
    let a = noisy("position_std = 0.003\nvelocity_std = 0.01", 1);
    assert_eq!(a.outcome, Outcome::Delivered, "{:?}", a.reason);
    assert_ne!(a.motion, ideal.motion);
    assert_eq!(a, noisy("position_std = 0.003\nvelocity_std = 0.01", 1));
    assert_ne!(a.motion, noisy("position_std = 0.003\nvelocity_std = 0.01", 2).motion);
    let late = noisy("latency_s = 0.02", 1);
    assert_eq!(late.outcome, Outcome::Delivered, "{:?}", late.reason);
    assert_ne!(late.motion, ideal.motion);
}

/// coop-forest's team sees the forest through its vehicles' LIDARs (their scans merged into
/// one map) and still delivers, on another path than over the true obstacles.
#[test]
fn a_team_flies_the_forest_on_its_vehicles_merged_lidar_map() {
    let text = std::fs::read_to_string(scenario_path("coop-forest")).unwrap();
    let lidar = scenario(&replace(&text, "[avoidance]", "[lidar]\n\n[avoidance]"));
    let summary = fly(&lidar);
    assert_eq!(summary.outcome, Outcome::Delivered, "{:?}", summary.reason);
    let truth = fly(&load("coop-forest"));
    assert_ne!(summary.mission.max_deviation_left, truth.mission.max_deviation_left);
    assert!(summary.clearance.min_clearance_vehicle.unwrap() > 0.0);
}

/// The team's controller believes a heavier load than the plant's 0.3 kg: in a hover its
/// feed-forward lifts Δm g too much, which its position loop balances with the load held
/// above its reference, to leading order g Δm / k_x (0.049 m per 10 g with k_x = 2 N/m; the
/// cables' direction loop takes a share of the balance). Measured: 10 and 20 g believed too
/// much hold the load 0.055 and 0.110 m up, in proportion to 2%, within 15% of the leading
/// order; believing the plant, within 1 mm of the reference.
#[test]
fn a_teams_controller_flies_what_it_believes() {
    let text = std::fs::read_to_string(scenario_path("coop-three-line")).unwrap();
    // Its mission's table made a hover at the load's start, 1 m up.
    let (head, rest) = text.split_at(text.find("[mission]").unwrap());
    let tail = &rest[rest.find("[initial]").unwrap()..];
    let text = format!("duration_s = 25.0\n{head}[hover]\nposition = [-1.6, 0.0, 1.0]\n\n{tail}");
    let offset = |model: &str| {
        let text = replace(&text, "[controller.load_geometric]", &format!("{model}\n[controller.load_geometric]"));
        let mut z = 0.0;
        let mut watch = Watch(|r: &StepRecord<'_>| {
            z = r.load_position.z;
            ControlFlow::Continue(())
        });
        scenario(&text).simulation().observer(&mut watch).run().unwrap();
        z - 1.0
    };
    let (small, large) =
        (offset("[controller.model]\nload_mass = 0.31\n"), offset("[controller.model]\nload_mass = 0.32\n"));
    let leading = 9.81 * 0.01 / 2.0;
    assert!((small - leading).abs() < 0.15 * leading, "10 g: {small} m, leading order {leading} m");
    assert!((large / small - 2.0).abs() < 0.04, "20 g: {large} m against 10 g's {small} m");
    let plant = offset("");
    assert!(plant.abs() < 1e-3, "believing the plant, the load hovers {plant} m off");
}

/// Ctrl-C reaches a team's run: it ends interrupted (exit code 130) with its log finished.
#[test]
fn ctrl_c_ends_a_teams_run_with_its_log_finished() {
    let dir = temp_dir();
    let text = std::fs::read_to_string(scenario_path("coop-two-exp3")).unwrap();
    let long = format!("duration_s = 100000.0\n{text}");
    std::fs::write(dir.path().join("long.toml"), long).unwrap();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_slung"))
        .args(["run", "long.toml", "-o", "long.mcap", "--quiet"])
        .current_dir(dir.path())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let mut child = child;
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let inspect = slung(dir.path(), &["inspect", "long.mcap"]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("outcome: interrupted"), "{text}");
}

/// The team as flown, floor to floor (`studies/coop-forest-ground.toml`: coop-forest-ground
/// through 100 forests of batch seed 2021; tuned on seed 11's). Committed: 96 delivered, each
/// set down within 5 mm of the target and lifted once every cable is taut, with no jerk; none
/// touches a trunk, and no two vehicles come within 0.5 m. The four others were stopped by the
/// planner (κ → 0), their team's footprint finding no way through on the LIDAR map.
#[test]
fn the_team_as_flown_meets_the_forest_target_on_the_committed_study() {
    let text =
        std::fs::read_to_string(crate::common::root().join("studies/results/coop-forest-ground/runs.jsonl")).unwrap();
    let rows: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 100);
    let mut delivered = 0;
    for row in &rows {
        let (run, s) = (&row["run"], &row["summary"]);
        assert!(s["first_contact"].is_null(), "run {run}: {}", s["first_contact"]);
        assert!(s["team"]["min_vehicle_distance_m"].as_f64().unwrap() > 0.5, "run {run}");
        assert!(s["min_clearance_vehicle"].as_f64().unwrap() > 0.1, "run {run}");
        match s["outcome"].as_str().unwrap() {
            "delivered" => {
                delivered += 1;
                let cable = &s["cable"];
                assert!(cable["set_down_distance_to_target"].as_f64().unwrap() < 0.005, "run {run}: {cable}");
                assert_eq!(cable["jerks"], 0, "run {run}");
                assert!(cable["lift_off_s"].as_f64().unwrap() > 3.0, "run {run}: {cable}");
            }
            "timed_out" => assert!(s["planner"]["slowest_rate"].as_f64().unwrap() < 0.01, "run {run}: {s}"),
            other => panic!("run {run}: {other}"),
        }
    }
    assert_eq!(delivered, 96);
}

/// CI's share of that study: a delivered forest and a stopped one, flown again, give the
/// committed rows exactly.
#[test]
fn the_coop_forest_ground_study_reproduces_its_committed_rows() {
    let root = crate::common::root();
    let batch = slung::sim::Batch::load(&root.join("studies/coop-forest-ground.toml")).unwrap();
    let text = std::fs::read_to_string(root.join("studies/results/coop-forest-ground/runs.csv")).unwrap();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), batch.len());
    for index in [0, 8] {
        assert_eq!(slung_cli::batch::csv_line(&batch.run_one(index, None)), rows[index], "run {index}");
    }
}
