//! Every shipped scenario, and the paper's claims on our runs of its experiments.

use std::collections::BTreeSet;

use slung::Outcome;

use crate::common::{files_in, fly, load, load_edited, replace, scenario_path, slung, temp_dir, trajectory, y_at_x};

#[test]
fn every_shipped_scenario_meets_its_success_criteria() {
    let dir = crate::common::root().join("scenarios");
    let names: Vec<String> =
        files_in(&dir).into_iter().filter_map(|f| f.strip_suffix(".toml").map(String::from)).collect();
    assert!(names.len() >= 6, "shipped scenarios: {names:?}");
    for name in names {
        let summary = fly(&load(&name));
        assert!(
            matches!(summary.outcome, Outcome::Delivered | Outcome::Completed),
            "{name}: {:?} ({:?})",
            summary.outcome,
            summary.reason
        );
        assert!(summary.contact.first_contact.is_none(), "{name}: contact {:?}", summary.contact.first_contact);
        // The peak tilt as measured, within 10%: far below the 25° limit the controller
        // enforces (which a bound at the limit could not fail).
        let measured = PEAK_TILT_DEG.iter().find(|(n, _)| *n == name).map(|(_, t)| *t);
        let measured = measured.unwrap_or_else(|| panic!("{name}: no measured peak tilt"));
        assert!(
            (summary.motion.peak_tilt_deg - measured).abs() <= 0.1 * measured,
            "{name}: tilt {}",
            summary.motion.peak_tilt_deg
        );
    }
}

/// Peak tilt of each shipped scenario, degrees, as measured (`slung run … --summary`).
const PEAK_TILT_DEG: [(&str, f64); 22] = [
    ("air-drop", 3.77),
    ("coop-forest", 14.22),
    ("coop-forest-ground", 21.06),
    ("coop-ground-set-down", 10.08),
    ("coop-three-line", 9.74),
    ("coop-three-trunks", 12.93),
    ("coop-two-exp3", 9.45),
    ("fault-gust", 10.29),
    ("fault-rotor-team", 14.01),
    ("fault-snap", 14.01),
    ("fault-vehicle-loss", 11.97),
    ("forest-air-drop", 3.75),
    ("forest-wind", 9.523),
    ("forest", 9.490),
    ("ground-take-off-set-down", 10.252),
    ("paper-exp1", 1.724),
    ("paper-exp2", 3.926),
    ("paper-exp3", 4.117),
    ("paper-fig2", 3.841),
    ("paper-load-stabilisation", 13.469),
    ("release-detected", 1.724),
    ("release-hover", 1.724),
];

#[test]
fn paper_exp1_flies_the_line_at_constant_speed_with_little_swing() {
    let s = fly(&load("paper-exp1"));
    assert_eq!(s.outcome, Outcome::Delivered);
    // Measured: R² 0.99922, speed loss −2.49% (the ramps' share), peak swing 2.53°, 7 mm from
    // the target; asserted within 1e-4, 10%, 10% and 30%.
    assert!((s.mission.cruise_linearity_r2.unwrap() - 0.99922).abs() < 1e-4);
    assert!(
        (s.mission.forward_speed_loss.unwrap() + 0.0249).abs() < 0.1 * 0.0249,
        "{:?}",
        s.mission.forward_speed_loss
    );
    assert!((s.motion.peak_swing_deg - 2.53).abs() < 0.1 * 2.53, "peak swing {}", s.motion.peak_swing_deg);
    assert!(s.final_distance_to_target.unwrap() < 1.3 * 0.0070, "{:?}", s.final_distance_to_target);
}

#[test]
fn paper_exp3_deviates_left_of_the_first_obstacle_again_near_the_side_pair_then_returns() {
    let scenario = load("paper-exp3");
    let path = trajectory(&scenario);
    // Left (+y) of the first obstacle at x = −0.5 by more than the paper's Δmin …
    let at_first = y_at_x(&path, -0.5);
    assert!(at_first > 0.8, "y at the first obstacle: {at_first}");
    // … still left of the line near the side pair (x = −0.25 … 0.25) and at the second obstacle …
    assert!(y_at_x(&path, 0.0) > 0.3);
    assert!(y_at_x(&path, 0.75) > 0.8, "y at the second obstacle: {}", y_at_x(&path, 0.75));
    // … then back on the line at the target.
    let (_, x, y) = *path.last().unwrap();
    // Measured at the last sample: 0.33 mm short, 0.03 mm off the line; asserted within 1 mm
    // and 0.1 mm.
    assert!((x - 1.6).abs() < 0.001 && y.abs() < 1e-4, "end at ({x}, {y})");
    let s = fly(&scenario);
    // Measured 6.22° / 1.81° and R² 0.99971; asserted within 10% and 1e-4.
    let near = |got: f64, measured: f64| (got - measured).abs() < 0.1 * measured;
    assert!(
        near(s.motion.peak_swing_deg, 6.22) && near(s.motion.rms_swing_deg, 1.81),
        "swing {} / {}",
        s.motion.peak_swing_deg,
        s.motion.rms_swing_deg
    );
    assert!((s.mission.cruise_linearity_r2.unwrap() - 0.99971).abs() < 1e-4);
}

#[test]
fn cable_length_does_not_change_the_outcome_of_experiments_2_and_3() {
    for name in ["paper-exp2", "paper-exp3"] {
        for length in [0.873, 0.505] {
            let scenario = load(name).with_overrides([("load.cable_length", toml::Value::Float(length))]).unwrap();
            assert_eq!(scenario.params().load.cable_length, length);
            let s = fly(&scenario);
            assert_eq!(s.outcome, Outcome::Delivered, "{name} with l = {length}: {:?}", s.reason);
        }
    }
}

#[test]
fn load_stabilisation_brings_the_load_back_under_the_vehicle() {
    // The paper's own measure: how long the load released from 30° takes to settle.
    let settling = |scenario: &slung::Scenario| {
        let mut trace = scenario.trace();
        let summary = scenario.simulation().observer(&mut trace).run().unwrap();
        assert_eq!(summary.outcome, Outcome::Completed);
        let below = |degrees: f64| {
            let last_above = trace.states.iter().rposition(|s| s.swing.to_degrees() > degrees);
            last_above.map_or(0.0, |i| trace.states.get(i + 1).map_or(f64::INFINITY, |s| s.t))
        };
        // The summary's settling times, at every 1 ms step, fall within the 10 ms between
        // logged samples before the ones read off the samples.
        for (summary_time, sampled) in
            [(summary.motion.swing_settled_5deg_s, below(5.0)), (summary.motion.swing_settled_2deg_s, below(2.0))]
        {
            let summary_time = summary_time.unwrap_or(f64::INFINITY);
            assert!(summary_time <= sampled && sampled - summary_time < 0.0101, "{summary_time} s against {sampled} s");
        }
        (trace.states[0].swing.to_degrees(), below(5.0), below(2.0))
    };
    let (start, to_5, to_2) = settling(&load("paper-load-stabilisation"));
    assert!((start - 30.0).abs() < 1e-9, "released from {start}°");
    // Measured 2.03 s and 2.21 s; asserted with 20% margin.
    assert!(to_5 < 2.45 && to_2 < 2.65, "settled below 5° at {to_5} s, below 2° at {to_2} s");
    // One change at a time from the default, each measured (below 5°, below 2°) and asserted
    // within 10%: the swing feedback settles the load; cancelling the cable's pull (full
    // compensation) buys the last degrees. The paper's law as published has no swing feedback.
    let edited = |table: &str| {
        let (_, to_5, to_2) =
            settling(&load_edited("paper-load-stabilisation", |t| format!("{t}\n[controller.pfl]\n{table}\n")));
        (to_5, to_2)
    };
    let near =
        |(to_5, to_2): (f64, f64), (m5, m2): (f64, f64)| (to_5 - m5).abs() <= 0.1 * m5 && (to_2 - m2).abs() <= 0.1 * m2;
    let cases = [
        ("load_compensation = \"static_weight\"", (2.04, 4.50)),
        ("swing_feedback = false", (8.71, 12.61)),
        ("swing_feedback = false\nload_compensation = \"static_weight\"", (8.85, 13.93)),
        ("variant = \"paper\"", (8.71, 12.61)),
    ];
    for (table, measured) in cases {
        let got = edited(table);
        assert!(near(got, measured), "{table}: below 5° at {} s, below 2° at {} s", got.0, got.1);
    }
    // The paper variant is exactly slung's law without swing feedback and saturation (no
    // obstacle here, so the saturation never acts).
    assert_eq!(edited("variant = \"paper\""), edited("swing_feedback = false"));
}

#[test]
fn logs_open_with_the_mcap_reader_and_hold_the_documented_topics() {
    let dir = temp_dir();
    let out = slung(dir.path(), &["run", scenario_path("paper-exp3").to_str().unwrap(), "-o", "exp3.mcap", "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(crate::common::files_in(dir.path()), vec!["exp3.mcap"], "only the log is left behind");
    let bytes = std::fs::read(dir.path().join("exp3.mcap")).unwrap();
    let mut topics = BTreeSet::new();
    let mut states = 0;
    let mut last_time = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        topics.insert(message.channel.topic.clone());
        if message.channel.topic == "/slung/scene" {
            // Entities carry the simulation time of their message (the static scene: 0).
            let scene = <foxglove::schemas::SceneUpdate as prost::Message>::decode(message.data.as_ref()).unwrap();
            for entity in &scene.entities {
                let ns = entity.timestamp.unwrap().total_nanos();
                let expected = if entity.id == "vehicle" { message.log_time } else { 0 };
                assert_eq!(ns, expected, "{} in a message at {} ns", entity.id, message.log_time);
            }
        }
        if message.channel.topic == "/slung/state" {
            states += 1;
            assert_eq!(message.channel.message_encoding, "protobuf");
            assert_eq!(message.channel.schema.as_ref().unwrap().name, slung::sim::log::wire::STATE_SCHEMA_NAME);
            assert!(message.log_time >= last_time, "log time runs forward");
            last_time = message.log_time;
        }
    }
    let expected = ["/slung/state", "/slung/scene", "/tf", "/slung/clearance"];
    assert_eq!(topics, expected.iter().map(|t| t.to_string()).collect::<BTreeSet<_>>());
    let scenario = load("paper-exp3");
    // 100 Hz: every 10th physics step of 1 ms, the first included.
    assert_eq!(states, scenario.timing().steps() as usize / 10 + 1);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let names: Vec<String> =
        summary.metadata_indexes.iter().map(|i| mcap::read::metadata(&bytes, i).unwrap().name).collect();
    assert_eq!(names, vec!["scenario", "summary"]);
    assert_eq!(summary.attachment_indexes.len(), 1);
    let inspect = slung(dir.path(), &["inspect", "exp3.mcap"]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("outcome: delivered") && text.contains("scenario: paper-exp3"), "{text}");
}

#[test]
fn run_without_a_file_flies_the_embedded_paper_exp3() {
    let dir = temp_dir();
    let out = slung(dir.path(), &["run"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("paper-exp3") && text.contains("delivered"), "{text}");
    assert!(crate::common::files_in(dir.path()).is_empty(), "nothing written without -o");
}

#[test]
fn ctrl_c_finalizes_the_log_as_interrupted() {
    let dir = temp_dir();
    let child = crate::common::spawn_long_run(dir.path());
    std::thread::sleep(std::time::Duration::from_millis(800));
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let mut child = child;
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert_eq!(crate::common::files_in(dir.path()), vec!["long.mcap", "long.toml"], "no temporary file left");
    let inspect = slung(dir.path(), &["inspect", "long.mcap"]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("outcome: interrupted"), "{text}");
}

#[test]
fn an_open_loop_schedule_replays_thrust_and_torques() {
    // Hover thrust, then a constant yaw torque from t = 1 s: ψ(3 s) = ½ (τ/I_zz) (2 s)².
    let dir = temp_dir();
    let weight = 0.43 * 9.81;
    std::fs::write(
        dir.path().join("open.toml"),
        format!(
            "name = \"open-loop\"\nduration_s = 3.0\n[initial]\nposition = [0.0, 0.0, 1.5]\n\
             [controller]\nkind = \"open_loop\"\n\
             [[controller.schedule]]\nstart_s = 0.0\nthrust = {weight}\ntorque = [0.0, 0.0, 0.0]\n\
             [[controller.schedule]]\nstart_s = 1.0\nthrust = {weight}\ntorque = [0.0, 0.0, 0.001]\n"
        ),
    )
    .unwrap();
    let out = slung(dir.path(), &["run", "open.toml", "-o", "open.mcap", "-q"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(dir.path().join("open.mcap")).unwrap();
    let last = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/slung/state")
        .last()
        .unwrap();
    let state = slung::sim::StateMessage::decode(&last.channel.message_encoding, &last.data).unwrap();
    assert!((state.t - 3.0).abs() < 1e-9);
    let expected = 0.5 * 0.001 / 25.55e-3 * 4.0;
    // The command changes at a 30 Hz tick: t = 1.0 s falls on tick 30 exactly.
    assert!((state.yaw - expected).abs() < 1e-6, "yaw {} vs {expected}", state.yaw);
    assert!((state.z - 1.5).abs() < 1e-9 && state.x.abs() < 1e-12, "hovered in place");
}

#[test]
fn the_canopy_shelters_the_vehicle_from_the_wind() {
    // 4 m/s crosswind and 1.5 m/s gusts: at 1.5 m under a 15 m canopy about 10% reaches the
    // vehicle and it delivers; in the open the drag exceeds what the saturated position law can
    // hold (no integral action) and it is blown off the line.
    let sheltered = fly(&load("forest-wind"));
    assert_eq!(sheltered.outcome, Outcome::Delivered, "{:?}", sheltered.reason);
    let open = fly(&load_edited("forest-wind", |t| replace(t, "canopy_height = 15.0", "canopy_height = 0.0")));
    assert_ne!(open.outcome, Outcome::Delivered);
    assert!(
        open.mission.max_deviation_left.unwrap() > 5.0,
        "blown {} m aside",
        open.mission.max_deviation_left.unwrap()
    );
}

#[test]
fn a_mission_that_lands_is_delivered_where_it_lands() {
    let s = fly(&load_edited("paper-exp1", |t| replace(t, "hold_s = 4.0", "hold_s = 4.0\nland = true")));
    assert_eq!(s.outcome, Outcome::Delivered, "{:?}", s.reason);
    // It ends at the start height below the target, not at the cruise height.
    // Measured 2.4 mm; asserted within 5 mm (at the cruise height it would be 1.5 m off).
    assert!(s.final_distance_to_target.unwrap() < 0.005, "{:?}", s.final_distance_to_target);
}

/// The Foxglove layout in docs/ names only topics and fields that a log has: every plotted
/// `/topic.field` is a channel of a real log whose schema has that field, the 3D panel's
/// topics are channels, and the frame it follows is the one `/tf` publishes.
#[test]
fn the_foxglove_layout_names_only_what_a_log_holds() {
    let layout: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(crate::common::root().join("docs/foxglove-layout.json")).unwrap(),
    )
    .unwrap();
    let (_, bytes) = crate::common::run_logged(&load("paper-exp3"));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let fields_of = |topic: &str| -> Option<Vec<String>> {
        let channel = summary.channels.values().find(|c| c.topic == topic)?;
        let schema = channel.schema.as_ref()?;
        let set = <prost_types::FileDescriptorSet as prost::Message>::decode(schema.data.as_ref()).ok()?;
        Some(set.file[0].message_type[0].field.iter().map(|f| f.name().to_string()).collect())
    };
    let panels = layout["configById"].as_object().unwrap();
    let mut plotted = 0;
    for (id, config) in panels {
        for path in config["paths"].as_array().into_iter().flatten() {
            let value = path["value"].as_str().unwrap();
            let (topic, field) = value.split_once('.').unwrap();
            let fields = fields_of(topic).unwrap_or_else(|| panic!("{id}: no protobuf channel {topic}"));
            assert!(fields.iter().any(|f| f == field), "{id}: {topic} has no field {field}");
            plotted += 1;
        }
    }
    assert!(plotted >= 11, "swing, clearances, tension and rotor forces: {plotted} series");
    let three_d = &panels["3D!slung"];
    for topic in three_d["topics"].as_object().unwrap().keys() {
        assert!(summary.channels.values().any(|c| &c.topic == topic), "3D panel: no channel {topic}");
    }
    assert_eq!(three_d["followTf"], "body");
    // Every panel in the tree is configured, and every configured panel is in the tree.
    fn leaves(node: &serde_json::Value, out: &mut Vec<String>) {
        match node {
            serde_json::Value::String(id) => out.push(id.clone()),
            _ => ["first", "second"].iter().for_each(|k| leaves(&node[*k], out)),
        }
    }
    let mut ids = Vec::new();
    leaves(&layout["layout"], &mut ids);
    ids.sort();
    let mut configured: Vec<String> = panels.keys().cloned().collect();
    configured.sort();
    assert_eq!(ids, configured);
}

/// `[controller.model]`: a controller that believes the vehicle 10% heavier, or the load 30%
/// heavier, than it is hovers above its reference by what the z law's saturated PD must
/// cancel. It asks the rotors for (m̂ + m̂_c)(a_z + g) (the cable's pull estimated with m̂_c),
/// which carries (m + m_c) g when K3 tanh(K4 z̃) = a_z = g ((m + m_c)/(m̂ + m̂_c) − 1): no
/// integral action. The exact model hovers on the reference.
#[test]
fn a_controller_that_misjudges_the_masses_hovers_off_by_the_analytic_offset() {
    let base = "name = \"mismatch\"\nduration_s = 30.0\n[load]\nmass = 0.05\ncable_length = 0.873\n\
                [hover]\nposition = [0.0, 0.0, 1.5]\n[initial]\nposition = [0.0, 0.0, 1.5]\n";
    let final_height = |model: &str| {
        let scenario =
            slung::Scenario::from_toml_named(&format!("{base}[controller.model]\n{model}\n"), "mismatch").unwrap();
        let mut trace = scenario.trace();
        scenario.simulation().observer(&mut trace).run().unwrap();
        trace.states.last().unwrap().z
    };
    let params = load("paper-load-stabilisation").params().clone();
    let (m, m_c, g) = (params.vehicle.mass, params.load.mass, params.gravity);
    let z_gains = slung_control::PflGains::default().z;
    let offset = |believed_m: f64, believed_m_c: f64| {
        let needed = g * ((m + m_c) / (believed_m + believed_m_c) - 1.0);
        -(needed / z_gains.k3).atanh() / z_gains.k4
    };
    assert!((final_height("") - 1.5).abs() < 1e-9);
    let heavy_vehicle = final_height(&format!("vehicle_mass = {}", 1.1 * m)) - 1.5;
    assert!((heavy_vehicle - offset(1.1 * m, m_c)).abs() < 1e-6, "{heavy_vehicle} m against {}", offset(1.1 * m, m_c));
    assert!(heavy_vehicle > 0.1, "10% too heavy: {heavy_vehicle} m high");
    let heavy_load = final_height(&format!("load_mass = {}", 1.3 * m_c)) - 1.5;
    assert!((heavy_load - offset(m, 1.3 * m_c)).abs() < 1e-6, "{heavy_load} m against {}", offset(m, 1.3 * m_c));
    // A belief that is not a mass is refused with its key.
    let error = slung::Scenario::from_toml_named(&format!("{base}[controller.model]\nload_mass = -1.0\n"), "bad")
        .err()
        .unwrap();
    assert_eq!(error.key.as_deref(), Some("controller.model.load_mass"));
}

/// The drone as flown (`[controller.attitude_loop]`): the PFL at 30 Hz commands thrust and
/// attitude, the onboard loop at 200 Hz the torques. Experiment 3 is delivered either way, and
/// where an 80 ms motor lag makes the 30 Hz torque-level law diverge (the load swinging past
/// 100°), the onboard loop still delivers with the swing under 6° (measured 5.6°); 120 ms is
/// too much for both.
#[test]
fn the_onboard_attitude_loop_flies_experiment_3_through_an_80_ms_motor_lag() {
    let fly_with = |lag: f64, onboard: bool| {
        let mut overrides = vec![("vehicle.motor_time_constant_s", toml::Value::Float(lag))];
        if onboard {
            overrides.push(("controller.attitude_loop.rate_hz", toml::Value::Float(200.0)));
        }
        fly(&load("paper-exp3").with_overrides(overrides).unwrap())
    };
    let onboard = fly_with(0.0, true);
    assert_eq!(onboard.outcome, Outcome::Delivered);
    assert!(onboard.clearance.min_clearance_vehicle.unwrap() > 0.35, "{:?}", onboard.clearance.min_clearance_vehicle);
    let lagged = fly_with(0.08, true);
    assert_eq!(lagged.outcome, Outcome::Delivered, "{:?}", lagged.reason);
    assert!(lagged.motion.peak_swing_deg < 6.0, "{}°", lagged.motion.peak_swing_deg);
    let torque_level = fly_with(0.08, false);
    assert_ne!(torque_level.outcome, Outcome::Delivered);
    assert!(torque_level.motion.peak_swing_deg > 100.0, "{}°", torque_level.motion.peak_swing_deg);
    assert_ne!(fly_with(0.12, true).outcome, Outcome::Delivered);
    // An open-loop schedule has no attitude setpoint for the onboard loop.
    let open = "name = \"o\"\nduration_s = 1.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n[controller]\nkind = \"open_loop\"\n\
                [[controller.schedule]]\nstart_s = 0.0\nthrust = 4.0\ntorque = [0.0, 0.0, 0.0]\n[controller.attitude_loop]\nrate_hz = 200.0\n";
    let error = slung::Scenario::from_toml_named(open, "o").err().unwrap();
    assert_eq!(error.key.as_deref(), Some("controller.attitude_loop"));
}
