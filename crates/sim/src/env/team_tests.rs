//! The team environments' tests: an episode as the run of its scenario (the team law's, and
//! the rotor forces of the actions replayed as the scenario's open-loop schedules, to the
//! bit), reproducibility, the observation's layout, the reward's ranking of outcomes, the
//! zero action's hover, bad settings and actions as errors.

use nalgebra::Vector3;
use slung_dynamics::TeamState;

use crate::env::error::EnvError;
use crate::env::team::{TeamEnvCore, TeamStepInfo};
use crate::env::team_observation::{OWN, PER_OTHER};
use crate::env::team_task::TeamEnvConfig;
use crate::run::flight::Run;

fn config(mut config: TeamEnvConfig, settings: &[(&str, toml::Value)]) -> TeamEnvConfig {
    for (k, v) in settings {
        config.set(k, v.clone()).unwrap();
    }
    config
}

fn bits(state: &TeamState) -> Vec<u64> {
    let mut out: Vec<u64> = state.load_position.iter().chain(state.load_velocity.iter()).map(|x| x.to_bits()).collect();
    for m in &state.members {
        out.extend(m.world_from_body.coords.iter().map(|x| x.to_bits()));
        out.extend(m.angular_velocity_body.iter().map(|x| x.to_bits()));
        out.extend(m.cable_direction.iter().chain(m.cable_direction_rate.iter()).map(|x| x.to_bits()));
    }
    out
}

/// A varying action of `size` numbers for each of `n` agents at step `k`, up to `amplitude`.
fn wobble(k: usize, n: usize, size: usize, amplitude: f64) -> Vec<f64> {
    (0..n * size).map(|j| amplitude * slung_math::sin(0.21 * k as f64 + 1.3 * j as f64)).collect()
}

#[test]
fn an_episode_flown_by_the_team_law_is_the_run_of_its_scenario_to_the_bit() {
    for (task, seed) in [(TeamEnvConfig::hover(), 3), (TeamEnvConfig::transport(), 4)] {
        let settings = [("action", "scenario".into()), ("time_limit_s", 4.0.into())];
        let mut env = TeamEnvCore::new(config(task, &settings)).unwrap();
        env.reset(Some(seed)).unwrap();
        let mut last = env.step(&[]).unwrap();
        while !(last.terminated || last.truncated) {
            last = env.step(&[]).unwrap();
        }
        assert!(last.truncated, "{:?}", last.info);
        let summary = env.scenario().simulation().seed(env.seed()).run().unwrap();
        assert_eq!(summary, env.summary());
        let mut run: Run<slung_dynamics::TeamModel> = Run::new(env.scenario(), env.seed()).unwrap();
        run.fly_to_end(&mut (), &mut ());
        assert_eq!(bits(env.state()), bits(run.stepper().physics().state()));
    }
}

/// The rotor forces a rotor-force action commands (`team_action`'s module doc): a quarter of
/// each vehicle's hover thrust in the cone at the start, times 1 + 0.5 a.
fn rotor_forces(env: &TeamEnvCore, actions: &[f64]) -> Vec<[f64; 4]> {
    let team = env.scenario().team().unwrap();
    let params = team.params();
    let n = params.vehicles.len() as f64;
    let tension = params.load_mass * params.gravity / (n * slung_math::cos(30f64.to_radians()));
    params
        .vehicles
        .iter()
        .zip(&team.initial().members)
        .enumerate()
        .map(|(i, (v, m))| {
            let hover = (Vector3::new(0.0, 0.0, v.mass * params.gravity) - tension * m.cable_direction).norm();
            let force = |k: usize| {
                (0.25 * hover * (1.0 + 0.5 * actions[4 * i + k].clamp(-1.0, 1.0))).clamp(0.0, v.rotor_force_max)
            };
            std::array::from_fn(force)
        })
        .collect()
}

#[test]
fn an_episode_is_the_slung_run_of_its_scenario_with_the_same_actions_to_the_bit() {
    // The episode's rotor-force actions, written into its scenario as every vehicle's
    // open-loop schedule (each entry from half a period before its tick, so that no tick's
    // time sits on an entry's start), fly the same run: the same loop, model and start.
    let settings = [("action", "rotor_forces".into()), ("time_limit_s", 2.0.into()), ("vehicles", 3.into())];
    let mut env = TeamEnvCore::new(config(TeamEnvConfig::hover(), &settings)).unwrap();
    env.reset(Some(11)).unwrap();
    let period = env.scenario().timing().control_period;
    let n = env.agents().len();
    let mut schedules: Vec<Vec<toml::Value>> = vec![Vec::new(); n];
    let mut k = 0;
    loop {
        let actions = wobble(k, n, 4, 0.02);
        for (schedule, forces) in schedules.iter_mut().zip(rotor_forces(&env, &actions)) {
            let mut entry = toml::Table::new();
            entry.insert("start_s".into(), if k == 0 { 0.0 } else { (k as f64 - 0.5) * period }.into());
            entry.insert("rotor_forces".into(), toml::Value::Array(forces.iter().map(|&f| f.into()).collect()));
            schedule.push(toml::Value::Table(entry));
        }
        let step = env.step(&actions).unwrap();
        k += 1;
        if step.terminated || step.truncated {
            // Open-loop rotor forces hold no team for long: the episode ends at the contact
            // of two vehicles, which the run must stop at too.
            assert!(step.truncated || step.info.collided, "{:?}", step.info);
            break;
        }
    }
    let keys: Vec<String> = (0..n).map(|i| format!("vehicles[{i}].controller")).collect();
    let open_loop = env
        .scenario()
        .with_overrides(keys.iter().zip(schedules).map(|(key, schedule)| {
            let mut controller = toml::Table::new();
            controller.insert("kind".into(), "open_loop".into());
            controller.insert("schedule".into(), toml::Value::Array(schedule));
            (key.as_str(), toml::Value::Table(controller))
        }))
        .unwrap();
    // What `slung run` flies: the simulation of the scenario with the episode's seed.
    let mut run: Run<slung_dynamics::TeamModel> = Run::new(&open_loop, env.seed()).unwrap();
    run.fly_to_end(&mut (), &mut ());
    assert_eq!(bits(env.state()), bits(run.stepper().physics().state()));
    let summary = open_loop.simulation().seed(env.seed()).run().unwrap();
    assert_eq!(summary.simulated_time_s, env.summary().simulated_time_s);
}

fn rollout(env: &mut TeamEnvCore, seed: u64, steps: usize) -> Vec<(Vec<Vec<f32>>, f64)> {
    let n = env.agents().len();
    env.reset(Some(seed)).unwrap();
    (0..steps).map_while(|k| env.step(&wobble(k, n, 3, 0.1)).ok().map(|r| (r.observations, r.reward))).collect()
}

#[test]
fn team_episodes_are_reproducible_per_seed_and_differ_between_seeds() {
    for task in [TeamEnvConfig::hover(), TeamEnvConfig::transport()] {
        let mut env = TeamEnvCore::new(task).unwrap();
        let a = rollout(&mut env, 5, 60);
        assert_eq!(a.len(), 60);
        assert_eq!(a, rollout(&mut env, 5, 60));
        assert_ne!(a, rollout(&mut env, 6, 60));
    }
}

#[test]
fn each_agents_observation_is_laid_out_as_documented() {
    for n in [2, 3, 6] {
        let settings = [("vehicles", (n as i64).into()), ("nearest_trunks", 2.into())];
        let mut env = TeamEnvCore::new(config(TeamEnvConfig::transport(), &settings)).unwrap();
        let observations = env.reset(Some(2)).unwrap();
        assert_eq!(env.observation_size(), 25 + 6 * (n - 1) + 8);
        let s = env.state().clone();
        let lengths = env.scenario().team().unwrap().params().cable_lengths.clone();
        let vehicle = |i: usize| s.vehicle_state(i, lengths[i]);
        let close = |a: &[f32], b: &[f64]| a.iter().zip(b).all(|(x, y)| (f64::from(*x) - y).abs() < 1e-5);
        for (i, o) in observations.iter().enumerate() {
            let v = vehicle(i);
            assert_eq!(o.len(), env.observation_size());
            assert!(close(&o[0..1], &[v.position.z]));
            assert!(close(&o[4..7], v.euler_angles().as_slice()));
            assert!(close(&o[10..13], v.cable_direction.as_slice()));
            assert!(close(&o[16..19], (s.load_position - v.position).as_slice()));
            assert!(close(&o[22..25], (env.target() - s.load_position).as_slice()));
            for k in 0..n - 1 {
                let other = vehicle((i + 1 + k) % n);
                let at = OWN + PER_OTHER * k;
                assert!(close(&o[at..at + 3], (other.position - v.position).as_slice()), "agent {i}, other {k}");
            }
            // The trunks, as one vehicle at this vehicle's place observes them: the first's
            // surface distance is at most the sensing range.
            let trunks = OWN + PER_OTHER * (n - 1);
            assert!(o[trunks + 2] <= 5.0 && o[trunks + 3] >= 0.0);
        }
        // The agents are the scenario's vehicles.
        assert_eq!(env.agents(), (0..n).map(|i| format!("uav{i}")).collect::<Vec<_>>());
    }
    // The task file's own team keeps its names.
    let env = TeamEnvCore::new(TeamEnvConfig::hover()).unwrap();
    assert_eq!(env.agents(), ["ahead", "left", "right"]);
}

#[test]
fn every_interface_holds_the_team_in_its_cone_on_the_zero_action() {
    // From the nominal start, at rest in the cone, the zero action hovers: the acceleration
    // interface's controllers model each cable's pull as the formation's share, m_L g / (N cos
    // θ) (with m_L g / N the team sinks by decimetres in these 2 s); the attitude and rotor-force
    // interfaces hold each vehicle's hover thrust and tilt.
    for (interface, size, sizes) in
        [("acceleration", 3, &[2, 3, 4, 5, 6][..]), ("attitude", 4, &[3][..]), ("rotor_forces", 4, &[3][..])]
    {
        for &n in sizes {
            let settings = [
                ("action", interface.into()),
                ("vehicles", (n as i64).into()),
                ("initial_offset", 0.0.into()),
                ("initial_swing_deg", 0.0.into()),
                ("time_limit_s", 2.0.into()),
            ];
            let mut env = TeamEnvCore::new(config(TeamEnvConfig::hover(), &settings)).unwrap();
            env.reset(Some(1)).unwrap();
            let zero = vec![0.0; size * n];
            let mut last = env.step(&zero).unwrap();
            while !last.truncated {
                assert!(!last.terminated, "{interface}, {n} vehicles: {:?}", last.info);
                last = env.step(&zero).unwrap();
            }
            let (distance, swing) = (last.info.target_distance, last.info.swing_deg);
            assert!(distance < 0.02 && swing < 0.5, "{interface}, {n} vehicles: {distance} m, {swing}°");
        }
    }
}

/// An episode's return and its last info, every agent flying `policy`'s actions.
fn episode(env: &mut TeamEnvCore, seed: u64, policy: &dyn Fn(&TeamEnvCore) -> Vec<f64>) -> (f64, TeamStepInfo) {
    env.reset(Some(seed)).unwrap();
    let mut total = 0.0;
    loop {
        let step = env.step(&policy(env)).unwrap();
        total += step.reward;
        if step.terminated || step.truncated {
            return (total, step.info);
        }
    }
}

#[test]
fn team_rewards_rank_delivery_above_safety_above_crashing() {
    let settings = [("density_per_ha", 0.0.into()), ("length", 6.0.into()), ("time_limit_s", 30.0.into())];
    let base = config(TeamEnvConfig::transport(), &settings);
    let mut law = TeamEnvCore::new(config(base.clone(), &[("action", "scenario".into())])).unwrap();
    let (delivered, info) = episode(&mut law, 1, &|_| Vec::new());
    assert!(info.delivered, "{info:?}");
    let mut env = TeamEnvCore::new(base).unwrap();
    let n = env.agents().len();
    let (safe, info) = episode(&mut env, 1, &|_| vec![0.0; 3 * n]);
    assert!(!info.collided && !info.delivered, "{info:?}");
    // Every vehicle diving: the load reaches the ground.
    let (crashed, info) = episode(&mut env, 1, &|_| [0.0, 0.0, -1.0].repeat(n));
    assert!(info.collided, "{info:?}");
    assert!(delivered > 163.0 && safe > -35.0 && crashed < -86.0, "{delivered} {safe} {crashed}");
    assert!(delivered > safe && safe > crashed);

    let mut hover = TeamEnvCore::new(TeamEnvConfig::hover()).unwrap();
    let mut law = TeamEnvCore::new(config(TeamEnvConfig::hover(), &[("action", "scenario".into())])).unwrap();
    let (held, info) = episode(&mut law, 2, &|_| Vec::new());
    assert!(info.safe(), "{info:?}");
    let (crashed, info) = episode(&mut hover, 2, &|_| [0.0, 0.0, -1.0].repeat(3));
    assert!(info.collided, "{info:?}");
    assert!(held > 90.0 && crashed < -100.0, "{held} {crashed}");
}

impl TeamStepInfo {
    fn safe(&self) -> bool {
        !(self.collided || self.out_of_bounds || self.diverged)
    }
}

#[test]
fn bad_settings_and_actions_are_errors_that_name_them() {
    let mut c = TeamEnvConfig::hover();
    for bad in [toml::Value::from(1), 7.into(), "three".into(), toml::Value::Array(vec![1.into(), 2.into()])] {
        let e = c.set("vehicles", bad.clone()).unwrap_err();
        assert!(e.to_string().starts_with("`vehicles`: ") && e.to_string().contains("2 to 6"), "{bad}: {e}");
    }
    let e = c.set("no_such_thing", 1.0).unwrap_err().to_string();
    assert!(e.contains("unknown setting") && e.contains("vehicles"), "{e}");
    let e = c.set("density_per_ha", 1.0).unwrap_err().to_string();
    assert!(e.contains("team_transport task, not of the team_hover"), "{e}");
    let new = |settings: &[(&str, toml::Value)]| TeamEnvCore::new(config(TeamEnvConfig::hover(), settings)).err();
    let e = new(&[("initial_swing_deg", 60.0.into())]).unwrap().to_string();
    assert!(e.contains("initial_swing_deg") && e.contains("90°"), "{e}");
    let e = new(&[("cable_length", (-1.0).into())]).unwrap().to_string();
    assert!(e.contains("cable_length"), "{e}");
    let e = new(&[("initial_offset", f64::NAN.into())]).unwrap().to_string();
    assert!(e.contains("initial_offset"), "{e}");
    match new(&[("load_mass", f64::NAN.into())]) {
        Some(EnvError::Scenario(e)) => {
            assert!(e.to_string().contains("load_mass=nan") && e.to_string().contains("load.mass"))
        }
        other => panic!("{other:?}"),
    }
    // A value of the wrong kind is the scenario's own error, at its key.
    match new(&[("load.mass", "heavy".into())]) {
        Some(EnvError::Scenario(e)) => assert!(e.to_string().contains("load.mass=\"heavy\""), "{e}"),
        other => panic!("{other:?}"),
    }
    let mut env = TeamEnvCore::new(TeamEnvConfig::hover()).unwrap();
    let e = env.step(&[0.0; 4]).unwrap_err().to_string();
    assert!(e.contains("9 numbers (3 agents × 3), not 4"), "{e}");
    assert!(matches!(env.step(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), Err(EnvError::Action(_))));
    // A whole team from tables: its names, its cables.
    let tables: Vec<toml::Value> = ["a", "b"]
        .iter()
        .map(|name| {
            let mut t = toml::Table::new();
            t.insert("name".into(), (*name).into());
            t.insert("cable_length".into(), 1.2.into());
            toml::Value::Table(t)
        })
        .collect();
    let env = TeamEnvCore::new(config(TeamEnvConfig::hover(), &[("vehicles", toml::Value::Array(tables))])).unwrap();
    assert_eq!(env.agents(), ["a", "b"]);
    assert_eq!(env.scenario().team().unwrap().params().cable_lengths, [1.2, 1.2]);
    // Any team scenario file's [[vehicles]], by its path (three Crazyflies: their 10 g load).
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/coop-three-trunks.toml");
    let settings = [("vehicles", file.into()), ("load_mass", 0.01.into())];
    let env = TeamEnvCore::new(config(TeamEnvConfig::hover(), &settings)).unwrap();
    let names = crate::Scenario::from_path(file).unwrap().team().unwrap().names().to_vec();
    assert_eq!(env.agents(), names);
    let e = TeamEnvConfig::hover().set("vehicles", "no/such/file.toml").unwrap_err().to_string();
    assert!(e.starts_with("`vehicles`: = \"no/such/file.toml\": "), "{e}");
    // The drawn start: the load within 1 m of the point, every vehicle on its cable.
    let s = env.state();
    assert!((s.load_position - Vector3::new(0.0, 0.0, 1.5)).norm() <= 1.0);
}

#[test]
fn the_team_reward_is_the_single_vehicles_terms_read_off_the_team() {
    // Each step's reward is RewardWeights::step of the team's swing, tilt and the load's
    // distance from the point (hover), with each step's share 1/N: what the module doc says.
    use crate::env::reward::{RewardWeights, StepEnd, TaskTerm};
    let mut env = TeamEnvCore::new(TeamEnvConfig::hover()).unwrap();
    env.reset(Some(4)).unwrap();
    let share = 1.0 / (15.0 * 30.0);
    for k in 0..20 {
        let step = env.step(&wobble(k, 3, 3, 0.2)).unwrap();
        let i = step.info;
        let term = TaskTerm::Position { distance: i.target_distance, radius: 10.0 };
        let end = StepEnd { failed: false, delivered: false };
        assert_eq!(step.reward, RewardWeights::default().step(share, i.swing_deg, i.tilt_deg, term, end));
        // The swing is each cable's angle from the vertical less the cone's, the largest.
        let s = env.state();
        let swing = s
            .members
            .iter()
            .map(|m| (slung_math::acos(-m.cable_direction.z) - 30f64.to_radians()).abs())
            .fold(0.0, f64::max);
        approx::assert_relative_eq!(i.swing_deg, swing.to_degrees(), epsilon = 1e-9);
    }
}
