//! The environments' tests: reproducibility, the physics of each action interface, the
//! rewards' ranking of outcomes, an episode as the run of its scenario, a task as its
//! scenario file plus overrides.

use crate::env::action::ActionInterface;
use crate::env::episode::{EnvCore, StepInfo};
use crate::env::error::EnvError;
use crate::env::task::{EnvConfig, LINE_OVERHANG, Task};
use crate::run::flight::Run;
use crate::run::outcome::Outcome;

fn rollout(env: &mut EnvCore, seed: u64, steps: usize) -> Vec<(Vec<f32>, f64)> {
    env.reset(Some(seed)).unwrap();
    (0..steps)
        .map_while(|k| {
            let a = [slung_math::sin(k as f64 * 0.37), slung_math::cos(k as f64 * 0.11) * 0.5, 0.1];
            env.step(&a).ok().map(|r| (r.observation, r.reward))
        })
        .collect()
}

#[test]
fn episodes_are_reproducible_per_seed_and_differ_between_seeds() {
    let mut env = EnvCore::new(EnvConfig::forest()).unwrap();
    let a = rollout(&mut env, 5, 200);
    assert_eq!(a, rollout(&mut env, 5, 200));
    assert_ne!(a, rollout(&mut env, 6, 200));
    // Unseeded resets go on from the last seed: the same sequence of forests again.
    env.reset(Some(9)).unwrap();
    let first: Vec<usize> = (0..3)
        .map(|_| {
            env.reset(None).unwrap();
            env.forest().len()
        })
        .collect();
    env.reset(Some(9)).unwrap();
    let again: Vec<usize> = (0..3)
        .map(|_| {
            env.reset(None).unwrap();
            env.forest().len()
        })
        .collect();
    assert_eq!(first, again);
}

#[test]
fn the_controller_realises_the_commanded_acceleration() {
    // No trunks: full forward action (3 m/s²). Once the attitude has tilted (a few tenths
    // of a second), the vehicle accelerates at the command exactly, load or no load.
    let mut config = EnvConfig::forest();
    config.set("density_per_ha", 0.0).unwrap();
    let mut env = EnvCore::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut speed_at = Vec::new();
    for _ in 0..45 {
        env.step(&[1.0, 0.0, 0.0]).unwrap();
        speed_at.push(env.state().velocity);
    }
    // From 0.5 s (step 15) to 1.5 s (step 45): 1 s at 3 m/s². Measured 2.934 m/s: 2.2% is
    // lost to the 30 Hz hold of the rotor forces while the swinging load's pull changes
    // (the cancellation is exact at the ticks only). Asserted to 3%.
    let gained = speed_at[44].x - speed_at[14].x;
    assert!((gained - 3.0).abs() < 0.09, "gained {gained} m/s in 1 s");
    // No sideways speed; the vertical drifts a little (0.054 m/s measured) with nothing to
    // hold the height but the policy: the command is an acceleration, not a position.
    let v = speed_at[44];
    assert!(v.y.abs() < 1e-9 && v.z.abs() < 0.08, "sideways or vertical speed: {v}");
}

#[test]
fn a_finished_episode_refuses_steps_and_bad_settings_are_named() {
    let mut config = EnvConfig::hover();
    config.set("time_limit_s", 0.1).unwrap();
    let mut env = EnvCore::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut last = env.step(&[0.0; 3]).unwrap();
    while !last.truncated {
        assert!(!last.terminated);
        last = env.step(&[0.0; 3]).unwrap();
    }
    assert_eq!(env.step(&[0.0; 3]).unwrap_err(), EnvError::Finished);
    assert!(env.step(&[f64::NAN, 0.0, 0.0]).is_err());
    let mut config = EnvConfig::forest();
    let unknown = config.set("lenght", 3.0).unwrap_err().to_string();
    assert!(unknown.starts_with("`lenght`: unknown setting (the forest task's: action, "), "{unknown}");
    assert!(unknown.contains(", length, "), "the known settings are listed: {unknown}");
    let other = EnvConfig::hover().set("length", 20.0).unwrap_err().to_string();
    assert_eq!(other, "`length`: a setting of the forest task, not of the hover task");
    let kind = config.set("action", 2.0).unwrap_err().to_string();
    assert_eq!(kind, "`action`: = 2.0: one of acceleration, attitude, rotor_forces, scenario");
    // The load would start below the ground: the scenario's rule, at the keyword as given.
    config.set("cruise_height", 0.4).unwrap();
    let low = EnvCore::new(config).err().unwrap().to_string();
    assert!(low.contains("cruise_height=0.4: `initial.position`: the load would start"), "{low}");
}

/// A forest that cannot be grown is an error naming the density and how many trunks
/// fitted, never an empty forest (issue #24).
#[test]
fn a_forest_too_dense_to_grow_is_an_error_not_an_empty_forest() {
    let mut config = EnvConfig::forest();
    config.set("density_per_ha", 20_000.0).unwrap();
    let message = EnvCore::new(config).err().unwrap().to_string();
    assert!(message.contains("forest.density_per_ha"), "{message}");
    assert!(message.contains("20000 trunks/ha") && message.contains("fitted"), "{message}");
}

/// An episode is a `slung run` of the task's scenario: flown by the scenario's controller,
/// it ends as the run does, in the same state to the bit and with the same summary. Forest
/// episodes collide with a trunk (no avoidance) at the same step; a hover episode runs the
/// whole duration and is truncated where the run completes.
#[test]
fn an_episode_is_the_run_of_its_scenario_to_the_bit() {
    let mut dense = EnvConfig::forest();
    dense.set("density_per_ha", 1000.0).unwrap();
    dense.set("time_limit_s", 30.0).unwrap();
    let mut hover = EnvConfig::hover();
    hover.set("time_limit_s", 8.0).unwrap();
    for (mut config, seed, collides) in [(dense, 3, true), (hover, 4, false)] {
        config.set("action", "scenario").unwrap();
        let mut env = EnvCore::new(config).unwrap();
        env.reset(Some(seed)).unwrap();
        let mut last = env.step(&[]).unwrap();
        while !(last.terminated || last.truncated) {
            last = env.step(&[]).unwrap();
        }
        assert_eq!(last.info.collided, collides, "{:?} {:?}", last.info, env.summary().reason);
        assert_eq!(last.truncated, !collides);
        let summary = env.scenario().simulation().seed(env.seed()).run().unwrap();
        assert_eq!(summary, env.summary());
        // `Simulation::run` is this run flown to its end.
        let mut run: Run = Run::new(env.scenario(), env.seed()).unwrap();
        run.fly_to_end(&mut (), &mut ());
        let (episode, run) = (env.state(), run.stepper().physics().state());
        assert_eq!(episode.position.map(f64::to_bits), run.position.map(f64::to_bits));
        assert_eq!(episode.cable_direction.map(f64::to_bits), run.cable_direction.map(f64::to_bits));
        assert_eq!(episode.world_from_body.coords.map(f64::to_bits), run.world_from_body.coords.map(f64::to_bits));
    }
}

/// An episode's return and how it ended, flown by `policy` from the observation-free
/// state.
fn episode(env: &mut EnvCore, seed: u64, policy: &dyn Fn(&EnvCore) -> Vec<f64>) -> (f64, StepInfo) {
    env.reset(Some(seed)).unwrap();
    let mut total = 0.0;
    loop {
        let action = policy(env);
        let step = env.step(&action).unwrap();
        total += step.reward;
        if step.terminated || step.truncated {
            return (total, step.info);
        }
    }
}

/// Flies straight along the line at the task's speed and stops at the target, holding the
/// line and the height with a PD law, blind to the trunks.
fn fly_straight(env: &EnvCore) -> Vec<f64> {
    let (s, scales) = (env.state(), env.config().settings.scales);
    let line = env.scenario().mission().unwrap().params();
    let (kp, kd) = (2.0, 2.5);
    let to_go = env.line().1.x - s.position.x;
    let ax = 2.0 * (line.forward_speed.min(0.5 * to_go) - s.velocity.x);
    let ay = -kp * s.position.y - kd * s.velocity.y;
    let az = -kp * (s.position.z - line.cruise_height) - kd * s.velocity.z;
    let (h, v) = (scales.max_horizontal_acceleration, scales.max_vertical_acceleration);
    vec![ax / h, ay / h, az / v]
}

/// The rewards rank outcomes as a user does (issue #27), on scripted policies over seeded
/// 400/ha forests: every delivered episode (the scenario's PFL with the anticipating
/// field) above every one that crashes (flying straight, blind), and staying in place
/// (the zero action) above crashing too. The bounds of the module doc hold for each.
#[test]
fn rewards_rank_delivery_above_safety_above_crashing() {
    let seeds = 0..8;
    let mut delivering = EnvConfig::forest();
    delivering.set("action", "scenario").unwrap();
    delivering.set("avoidance", "anticipating").unwrap();
    let mut delivering = EnvCore::new(delivering).unwrap();
    let mut env = EnvCore::new(EnvConfig::forest()).unwrap();
    let (mut delivered, mut crashed, mut safe) = (Vec::new(), Vec::new(), Vec::new());
    for seed in seeds.clone() {
        let (total, info) = episode(&mut delivering, seed, &|_| Vec::new());
        if info.delivered {
            delivered.push(total);
        }
        let (total, info) = episode(&mut env, seed, &fly_straight);
        if info.collided || info.out_of_bounds {
            crashed.push(total);
        } else if info.delivered {
            delivered.push(total);
        }
        let (total, info) = episode(&mut env, seed, &|_| vec![0.0; 3]);
        assert!(!(info.collided || info.out_of_bounds || info.diverged), "zero action, seed {seed}: {info:?}");
        safe.push(total);
    }
    println!("delivered {delivered:?}\ncrashed {crashed:?}\nsafe {safe:?}");
    // Not vacuous: most forests are delivered by the field, and half are crashed into blind.
    assert!(delivered.len() >= 8 && crashed.len() >= 3, "{} delivered, {} crashed", delivered.len(), crashed.len());
    let worst = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let best = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(worst(&delivered) > best(&crashed) && worst(&safe) > best(&crashed));
    assert!(worst(&delivered) >= 163.0 && best(&crashed) <= -86.0 && worst(&safe) >= -35.0);
}

/// Hover: holding the point scores above crashing into the ground, whatever the swing.
#[test]
fn hover_rewards_holding_above_crashing() {
    let mut env = EnvCore::new(EnvConfig::hover()).unwrap();
    for seed in 0..3 {
        let (held, info) = episode(&mut env, seed, &|_| vec![0.0; 3]);
        assert!(!info.collided, "{info:?}");
        let (dropped, info) = episode(&mut env, seed, &|_| vec![0.0, 0.0, -1.0]);
        assert!(info.collided, "{info:?}");
        assert!(held >= -15.0 && dropped <= -100.0 && held > dropped, "held {held}, dropped {dropped}");
    }
}

/// Each action interface hovers, near enough, on the zero action: after 2 s the vehicle is
/// within 0.3 m of its start and the episode still runs.
#[test]
fn every_interface_hovers_on_the_zero_action() {
    for (name, interface) in ActionInterface::NAMES {
        let mut config = EnvConfig::hover();
        config.settings.initial_swing_deg = 0.0;
        config.set("action", name).unwrap();
        let mut env = EnvCore::new(config).unwrap();
        env.reset(Some(0)).unwrap();
        let start = env.state().position;
        for _ in 0..60 {
            let step = env.step(&vec![0.0; interface.size()]).unwrap();
            assert!(!step.terminated, "{name}: {:?}", step.info);
        }
        let moved = (env.state().position - start).norm();
        assert!(moved < 0.3, "{name}: moved {moved} m");
    }
}

/// Rotor forces: all four at hovering force × 1.5 lift vehicle and hanging load together
/// at g/2 (total thrust 1.5 (m + m_c) g against the weight (m + m_c) g).
#[test]
fn full_rotor_forces_climb_at_half_g() {
    let mut config = EnvConfig::hover();
    config.settings.initial_swing_deg = 0.0;
    config.set("action", "rotor_forces").unwrap();
    let mut env = EnvCore::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    for _ in 0..15 {
        env.step(&[1.0; 4]).unwrap();
    }
    let g = env.scenario().params().gravity;
    let climb = env.state().velocity.z;
    assert!((climb - 0.5 * g * 0.5).abs() < 1e-6, "climbing at {climb} m/s after 0.5 s");
}

/// Attitude: a roll setpoint of 10° (0.4 of 25°) is reached by the onboard loop, and the
/// tilted thrust pushes the vehicle towards −y (a positive roll tilts body z to −y).
#[test]
fn the_attitude_interface_flies_through_the_onboard_loop() {
    let mut config = EnvConfig::hover();
    config.settings.initial_swing_deg = 0.0;
    config.set("action", "attitude").unwrap();
    let mut env = EnvCore::new(config).unwrap();
    assert!(env.scenario().source().contains("[controller.attitude_loop]"));
    env.reset(Some(0)).unwrap();
    for _ in 0..15 {
        env.step(&[0.0, 0.4, 0.0, 0.0]).unwrap();
    }
    let roll = env.state().euler_angles().x.to_degrees();
    assert!((roll - 10.0).abs() < 0.5, "roll {roll}°");
    assert!(env.state().velocity.y < -0.3, "{}", env.state().velocity);
}

/// Regression (issue #37): an episode that ended on delivery had a summary saying
/// "interrupted": the environment ended it by a delivery rule of its own at every step, the
/// run still in flight. The run now judges (`Run::end_if_delivered`, the rules of `judge`) and
/// ends there: the summary says delivered, as does the step's info, and the run of the
/// episode's scenario with the episode's length as its duration delivers in the same state,
/// to the bit.
#[test]
fn a_delivered_episodes_summary_says_delivered_not_interrupted() {
    let mut config = EnvConfig::forest();
    config.set("action", "scenario").unwrap();
    config.set("avoidance", "anticipating").unwrap();
    let mut env = EnvCore::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut last = env.step(&[]).unwrap();
    while !(last.terminated || last.truncated) {
        last = env.step(&[]).unwrap();
    }
    assert!(last.terminated && last.info.delivered, "{:?}", last.info);
    let summary = env.summary();
    assert_eq!((summary.outcome, summary.reason.as_deref()), (Outcome::Delivered, None));
    let length = last.info.time;
    assert!(length < 45.0, "delivered at {length} s, well before the 60 s limit");
    // The run of the episode's scenario to that instant: delivered, in the same state.
    let scenario = env.scenario().with_overrides([("duration_s", length.into())]).unwrap();
    let mut run: Run = Run::new(&scenario, env.seed()).unwrap();
    run.fly_to_end(&mut (), &mut ());
    let ran = run.summary(&scenario);
    assert_eq!((ran.outcome, ran.final_distance_to_target), (Outcome::Delivered, summary.final_distance_to_target));
    assert_eq!(run.stepper().physics().state().position.map(f64::to_bits), env.state().position.map(f64::to_bits));
    // An episode whose time limit ends at that instant is that run: delivered, not truncated.
    config.set("time_limit_s", length).unwrap();
    let mut env = EnvCore::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut last = env.step(&[]).unwrap();
    while !(last.terminated || last.truncated) {
        last = env.step(&[]).unwrap();
    }
    assert!(last.terminated && !last.truncated && last.info.delivered, "{:?}", last.info);
    assert_eq!(env.summary(), ran);
}

/// Regression (issue #37): the reward's clearance was looked for within a reach of the default
/// bodies and the configuration's cable, not the task scenario's bodies and the plant's cable:
/// a trunk within the margin of a larger vehicle, or of a load swung out on a longer cable,
/// was not seen (clearance ∞, no penalty). A trunk's surface lies 1.9 m beside the vehicle's
/// centre (cruising at 3 m, clear of the ground); the default reach is 0.26 + 0.873 + 0.05 +
/// 0.5 = 1.68 m.
#[test]
fn the_rewards_clearance_uses_the_scenarios_bodies_and_cable() {
    let mut trunk = toml::Table::new();
    trunk.insert("shape".into(), "trunk".into());
    trunk.insert("centre".into(), toml::Value::Array(vec![(-3.0).into(), 2.1.into()]));
    trunk.insert("radius".into(), 0.2.into());
    trunk.insert("height".into(), 15.0.into());
    let first_step = |settings: &[(&str, toml::Value)]| {
        let mut config = EnvConfig::forest();
        config.set("density_per_ha", 0.0).unwrap();
        config.set("cruise_height", 3.0).unwrap();
        config.set("obstacles", toml::Value::Array(vec![trunk.clone().into()])).unwrap();
        for (key, value) in settings {
            config.set(key, value.clone()).unwrap();
        }
        let mut env = EnvCore::new(config).unwrap();
        env.reset(Some(0)).unwrap();
        let step = env.step(&[0.0; 3]).unwrap();
        assert!(!step.terminated, "{:?}", step.info);
        (step, *env.state())
    };
    // A vehicle of radius 1.5 m (the scenario's `bodies.vehicle_radius`): 0.4 m from the trunk,
    // within the 0.5 m margin, and the reward pays 20 (1 − 0.4/0.5) / 1800 for it.
    let (step, _) = first_step(&[("bodies.vehicle_radius", 1.5.into())]);
    assert!((step.info.clearance - 0.4).abs() < 0.01, "{:?}", step.info);
    let clearance_term = 20.0 * (1.0 - step.info.clearance / 0.5) / 1800.0;
    assert!(step.reward < -0.9 * clearance_term, "reward {}", step.reward);
    // The load swung 60° towards the trunk on a 2 m cable: 1.73 m out, 0.12 m from it.
    let swung = [
        ("cable_length", 2.0.into()),
        ("initial.load_angles_deg", toml::Value::Array(vec![0.0.into(), (-60.0).into()])),
    ];
    let (step, state) = first_step(&swung);
    let load = state.load_position(2.0);
    assert!(load.y > 1.7, "{load}");
    assert!((step.info.clearance - (1.9 - load.y - 0.05)).abs() < 1e-9, "{:?} load {load}", step.info);
    // Neither: the default vehicle, its load hanging, is 1.64 m from the trunk.
    assert_eq!(first_step(&[]).0.info.clearance, f64::INFINITY);
}

/// A task is its scenario file plus overrides: the defaults fly the file as it stands, and
/// each keyword sets the scenario keys of `Task::keywords`, which the file has (so a keyword
/// edits the file's value, never adds a table of defaults beside it).
#[test]
fn a_task_is_its_scenario_file_plus_overrides() {
    for (_, task) in Task::NAMES {
        let file = task.scenario().unwrap();
        let env = EnvCore::new(EnvConfig::new(task)).unwrap();
        let table: toml::Table = toml::from_str(task.scenario_text()).unwrap();
        assert_eq!(env.scenario().params(), file.params());
        assert_eq!(env.scenario().timing(), file.timing());
        for (keyword, keys) in task.keywords() {
            for (key, _) in keys {
                let mut value = Some(&table);
                let mut parts = key.split('.').peekable();
                while let Some(part) = parts.next() {
                    let (name, index) = part.split_once('[').map_or((part, None), |(n, i)| (n, i.strip_suffix(']')));
                    let item = value.and_then(|t| t.get(name));
                    let item = match index {
                        Some(i) => item.and_then(|a| a.as_array()).and_then(|a| a.get(i.parse::<usize>().unwrap())),
                        None => item,
                    };
                    assert!(item.is_some(), "{}: `{keyword}` sets `{key}`, which the file lacks", task.file());
                    value = if parts.peek().is_some() { item.and_then(toml::Value::as_table) } else { None };
                }
            }
        }
    }
    // The forest task's line overhangs its forest by LINE_OVERHANG at both ends, as `length` keeps it.
    let forest: toml::Table = toml::from_str(Task::Forest.scenario_text()).unwrap();
    let x = |key: &str, table: &str| forest[table][key][0].as_float().unwrap();
    assert_eq!(x("start", "mission"), x("area_min", "forest") - LINE_OVERHANG);
    assert_eq!(x("target", "mission"), x("area_max", "forest") + LINE_OVERHANG);

    let mut config = EnvConfig::forest();
    for (keyword, value) in [
        ("load_mass", toml::Value::from(0.1)),
        ("length", 20.into()),
        ("width", 8.0.into()),
        ("cruise_height", 2.0.into()),
        ("time_limit_s", 5.0.into()),
        ("control_rate_hz", 50.0.into()),
        ("swing_damping", 1.into()),
        ("mission.forward_acceleration", 0.4.into()),
    ] {
        config.set(keyword, value).unwrap();
    }
    let env = EnvCore::new(config).unwrap();
    let s = env.scenario();
    let line = s.mission().unwrap().params();
    assert_eq!((s.params().load.mass, line.target.x, line.cruise_height), (0.1, 23.0, 2.0));
    assert_eq!((s.initial().position.z, line.forward_acceleration), (2.0, 0.4));
    assert_eq!((s.timing().duration, s.timing().control_period), (5.0, 1.0 / 50.0));
    assert!(s.source().contains("swing_feedback = true"), "{}", s.source());
    assert!(env.forest().obstacles().iter().all(|o| o.centre().x <= 20.0 && o.centre().y.abs() <= 4.0));
    assert!(!env.forest().is_empty());
}

/// A setting that the scenario refuses is the scenario's located error, at the keyword as
/// given; one that makes another key wrong names the settings; one of the environment's own
/// names its keyword.
#[test]
fn a_bad_setting_is_the_scenarios_error_at_the_keyword_given() {
    let error = |settings: &[(&str, toml::Value)]| {
        let mut config = EnvConfig::forest();
        for (keyword, value) in settings {
            config.set(keyword, value.clone()).unwrap();
        }
        EnvCore::new(config).err().unwrap()
    };
    let nan = error(&[("load_mass", f64::NAN.into())]);
    assert!(matches!(&nan, EnvError::Scenario(e) if e.key.as_deref() == Some("load.mass")), "{nan:?}");
    assert_eq!(
        nan.to_string(),
        "<forest task: scenarios/tasks/forest.toml>: load_mass=nan: `load.mass`: NaN is invalid: must be finite and > 0"
    );
    let kind = error(&[("avoidance", "antcipating".into())]).to_string();
    assert!(kind.contains("avoidance=\"antcipating\": `avoidance.kind`: unknown variant `antcipating`"), "{kind}");
    // The physics step stays 1 ms: longer than a 2 kHz controller's period, at physics.dt.
    let fast = error(&[("forward_speed", 2.0.into()), ("control_rate_hz", 2000.0.into())]).to_string();
    assert!(fast.contains("with forward_speed=2.0, control_rate_hz=2000.0: `physics.dt`:"), "{fast}");
    assert_eq!(
        error(&[("thrust_range", 1.5.into())]).to_string(),
        "`thrust_range`: = 1.5: at most 1 (no negative thrust)"
    );
    let pfl = error(&[("controller.kind", "geometric".into())]).to_string();
    assert!(pfl.starts_with("`action`: the acceleration interface is realised by the PFL controller"), "{pfl}");
}
