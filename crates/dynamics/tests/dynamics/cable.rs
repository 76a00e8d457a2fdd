//! Checks of the slack-capable cables and the ground against closed-form results: free flight
//! between events, momentum and energy at the jerk, axial spring frequency and decay, the
//! resting load's sinkage and the lift-off time.

use approx::assert_relative_eq;
use nalgebra::Vector3;
use slung_dynamics::{
    Actuation, CABLE_LENGTH_L1, CableModel, Dynamics, GroundParams, Integrator, LoadAngles, SlungLoadModel, State,
    SystemParams, jerk_taut,
};

fn params_with(cable: CableModel) -> SystemParams {
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    params.load.cable = cable;
    params
}

fn momentum(params: &SystemParams, state: &State) -> Vector3<f64> {
    params.vehicle.mass * state.velocity + params.load.mass * state.load_velocity(params.load.cable_length)
}

/// Thrust that holds the vehicle alone against gravity (the slack load pulls nothing).
fn vehicle_only_hover(params: &SystemParams) -> Actuation {
    Actuation { thrust: params.vehicle.mass * params.gravity, ..Actuation::default() }
}

#[test]
fn slack_load_flies_a_parabola_and_the_jerk_lands_at_the_analytic_time() {
    for integrator in [Integrator::Rk4, Integrator::DormandPrince(Default::default())] {
        parabola_then_jerk(integrator);
    }
}

fn parabola_then_jerk(integrator: Integrator) {
    let params = params_with(CableModel::Hybrid);
    let model = SlungLoadModel::new(params.clone());
    let (l, g) = (params.load.cable_length, params.gravity);
    let (m, m_c) = (params.vehicle.mass, params.load.mass);
    // Vehicle floating at rest; load 0.4 m closer than the cable length, thrown sideways.
    let vehicle = Vector3::new(0.0, 0.0, 3.0);
    let load0 = vehicle + Vector3::new(0.0, 0.0, -(l - 0.4));
    let throw = Vector3::new(0.5, -0.2, 0.0);
    let mut state = State::hover(vehicle).with_load_at(load0, throw, l);
    assert!(state.cable_slack());
    let input = vehicle_only_hover(&params);
    let dt = 1e-3;
    // Free fall until |ξ_c − ξ| = l: |(0.5 t, −0.2 t, −(l − 0.4) − g t²/2)| = l.
    let distance = |t: f64| {
        let r: Vector3<f64> = load0 - vehicle + throw * t - Vector3::z() * 0.5 * g * t * t;
        r.norm() - l
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if distance(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    let t_jerk = hi;
    let mut t = 0.0;
    let mut jerk = None;
    while jerk.is_none() {
        let before = state;
        let stepped = model.step(&integrator, &state, &input, dt).unwrap();
        state = stepped.state;
        if let Some(j) = stepped.jerk {
            jerk = Some((t + j.time_in_step, j, before));
        } else {
            t += dt;
            let parabola = load0 + throw * t - Vector3::z() * 0.5 * g * t * t;
            assert!((state.load_position(l) - parabola).norm() < 1e-9, "off the parabola at t = {t}");
            assert!((state.position - vehicle).norm() < 1e-12, "the slack cable pulled the vehicle");
        }
        assert!(t < 1.0, "the cable never straightened");
    }
    let (time, jerk, before) = jerk.unwrap();
    assert!((time - t_jerk).abs() < 1e-8, "{integrator:?}: jerk at {time}, analytic {t_jerk}");
    // The impulse: closing speed is the load's speed along the cable at the jerk.
    let r = (load0 - vehicle + throw * t_jerk - Vector3::z() * 0.5 * g * t_jerk * t_jerk).normalize();
    let closing = (throw - Vector3::z() * g * t_jerk).dot(&r);
    let reduced = m * m_c / (m + m_c);
    assert_relative_eq!(jerk.closing_speed, closing, max_relative = 1e-6);
    assert_relative_eq!(jerk.impulse, reduced * closing, max_relative = 1e-6);
    // Over the step the only net external force is the load's weight (thrust holds the
    // vehicle): the jerk itself must not change the total momentum.
    let change = momentum(&params, &state) - momentum(&params, &before);
    assert!((change - Vector3::new(0.0, 0.0, -m_c * g * dt)).norm() < 1e-10, "momentum changed by {change}");
    assert!(state.cable_on_taut_manifold());
}

#[test]
fn jerk_keeps_momentum_and_loses_the_reduced_mass_energy() {
    let params = params_with(CableModel::Hybrid);
    let model = SlungLoadModel::new(params.clone());
    let (m, m_c, l) = (params.vehicle.mass, params.load.mass, params.load.cable_length);
    let mut state = State::hover(Vector3::new(1.0, 2.0, 3.0));
    state.velocity = Vector3::new(0.3, -0.1, 0.2);
    let direction = Vector3::new(0.3, -0.4, -0.866).normalize();
    // Load exactly at the cable's length, moving away from the vehicle at 0.7 m/s relative
    // plus a tangential 0.5 m/s.
    let tangent = direction.cross(&Vector3::x()).normalize();
    let load_velocity = state.velocity + 0.7 * direction + 0.5 * tangent;
    state = state.with_load_at(state.position + l * direction, load_velocity, l);
    let (after, jerk) = jerk_taut(&state, m, m_c);
    assert_relative_eq!(momentum(&params, &after), momentum(&params, &state), epsilon = 1e-15);
    assert_eq!(after.cable_extension_rate, 0.0);
    let reduced = m * m_c / (m + m_c);
    let lost = model.mechanical_energy(&state) - model.mechanical_energy(&after);
    assert_relative_eq!(lost, 0.5 * reduced * 0.7 * 0.7, max_relative = 1e-9);
    assert_relative_eq!(jerk.energy_lost, lost, max_relative = 1e-9);
    // The tangential relative velocity (the swing) is untouched.
    let relative = |s: &State| s.load_velocity(l) - s.velocity;
    assert_relative_eq!(relative(&after), 0.5 * tangent, epsilon = 1e-12);
}

#[test]
fn hybrid_cable_is_bit_identical_to_the_rigid_one_while_taut() {
    let rigid = SlungLoadModel::new(params_with(CableModel::Rigid));
    let hybrid = SlungLoadModel::new(params_with(CableModel::Hybrid));
    let params = rigid.params().clone();
    let mut a = State::hover(Vector3::new(0.0, 0.0, 2.0)).with_load_angles(LoadAngles { theta: 0.3, phi: -0.2 });
    let mut b = a;
    let input = Actuation { thrust: params.total_mass() * params.gravity * 1.05, ..Actuation::default() };
    for _ in 0..5000 {
        a = rigid.step(&Integrator::Rk4, &a, &input, 1e-3).unwrap().state;
        b = hybrid.step(&Integrator::Rk4, &b, &input, 1e-3).unwrap().state;
    }
    assert_eq!(a, b);
    assert!(b.cable_on_taut_manifold());
}

#[test]
fn hybrid_cable_goes_slack_where_the_rigid_one_would_push() {
    // The load held still above the vehicle's horizon: a rigid cable would have to push it.
    let rigid = SlungLoadModel::new(params_with(CableModel::Rigid));
    let hybrid = SlungLoadModel::new(params_with(CableModel::Hybrid));
    let params = hybrid.params().clone();
    let l = params.load.cable_length;
    let mut state = State::hover(Vector3::new(0.0, 0.0, 3.0)).with_load_angles(LoadAngles { theta: 2.0, phi: 0.0 });
    let input = Actuation::hover(&params);
    assert!(rigid.derivative(&state, &input).cable_tension < -0.1);
    let d = hybrid.derivative(&state, &input);
    assert_eq!(d.cable_tension, 0.0);
    assert!(d.cable_extension_acceleration < 0.0);
    let load0 = state.load_position(l);
    for _ in 0..100 {
        state = hybrid.step(&Integrator::Rk4, &state, &input, 1e-3).unwrap().state;
    }
    assert!(state.cable_slack());
    // Released from rest: free fall for 0.1 s.
    let fallen = load0 - Vector3::z() * 0.5 * params.gravity * 0.01;
    assert!((state.load_position(l) - fallen).norm() < 1e-9);
}

#[test]
fn elastic_cable_oscillates_at_the_reduced_mass_frequency_and_decays_at_c_over_2_mu() {
    let (k, c) = (400.0, 0.05);
    let params = params_with(CableModel::Elastic { stiffness: k, damping: c });
    let model = SlungLoadModel::new(params.clone());
    let (m, m_c, l, g) = (params.vehicle.mass, params.load.mass, params.load.cable_length, params.gravity);
    let reduced = m * m_c / (m + m_c);
    // Thrust holding the total weight: the pair floats and the static stretch is e* = m_c g / k.
    let input = Actuation { thrust: (m + m_c) * g, ..Actuation::default() };
    let static_stretch = m_c * g / k;
    let vehicle = Vector3::new(0.0, 0.0, 3.0);
    let mut state =
        State::hover(vehicle).with_load_at(vehicle - Vector3::z() * (l + static_stretch + 0.0005), Vector3::zeros(), l);
    let dt = 2e-4;
    let mut peaks = Vec::new();
    let mut previous = (state.cable_extension, state.cable_extension);
    for step in 0..20_000 {
        state = model.step(&Integrator::Rk4, &state, &input, dt).unwrap().state;
        let e = state.cable_extension;
        if previous.1 > previous.0 && previous.1 > e {
            peaks.push((step as f64 * dt, previous.1 - static_stretch));
        }
        previous = (previous.1, e);
    }
    let omega = (k / reduced).sqrt();
    let damped = (omega * omega - (c / (2.0 * reduced)).powi(2)).sqrt();
    let period = (peaks.last().unwrap().0 - peaks[0].0) / (peaks.len() - 1) as f64;
    assert_relative_eq!(period, 2.0 * std::f64::consts::PI / damped, max_relative = 2e-3);
    let decay = slung_math::ln(peaks[0].1 / peaks.last().unwrap().1) / (peaks.last().unwrap().0 - peaks[0].0);
    assert_relative_eq!(decay, c / (2.0 * reduced), max_relative = 2e-2);
}

#[test]
fn elastic_cable_without_damping_conserves_energy() {
    let params = params_with(CableModel::Elastic { stiffness: 300.0, damping: 0.0 });
    let model = SlungLoadModel::new(params.clone());
    let l = params.load.cable_length;
    let vehicle = Vector3::new(0.0, 0.0, 5.0);
    // Thrown so that it goes slack and snaps taut again, many times.
    let mut state =
        State::hover(vehicle).with_load_at(vehicle + Vector3::new(0.3, 0.0, -l), Vector3::new(0.0, 1.0, -0.5), l);
    let input = Actuation::default();
    let start = model.mechanical_energy(&state);
    let mut slack_seen = false;
    for _ in 0..20_000 {
        state = model.step(&Integrator::Rk4, &state, &input, 1e-4).unwrap().state;
        slack_seen |= state.cable_slack();
    }
    assert!(slack_seen);
    assert_relative_eq!(model.mechanical_energy(&state), start, max_relative = 1e-6);
}

#[test]
fn resting_load_sinks_by_its_weight_over_the_stiffness_and_lifts_off_when_the_cable_straightens() {
    let mut params = params_with(CableModel::Hybrid);
    let ground = GroundParams::default();
    params.ground = Some(ground);
    let model = SlungLoadModel::new(params.clone());
    let (m, m_c, l, g) = (params.vehicle.mass, params.load.mass, params.load.cable_length, params.gravity);
    // Vehicle 0.5 m up, load on the ground below it: slack by l − 0.5.
    let height = 0.5;
    let mut state = State::hover(Vector3::new(0.0, 0.0, height)).with_load_at(Vector3::zeros(), Vector3::zeros(), l);
    let hold = vehicle_only_hover(&params);
    for _ in 0..2000 {
        state = model.step(&Integrator::Rk4, &state, &hold, 1e-3).unwrap().state;
    }
    let sink = m_c * g / ground.stiffness;
    assert_relative_eq!(state.load_position(l).z, -sink, max_relative = 1e-6);
    assert!(state.cable_slack());
    // Climb at a constant acceleration a: taut when z − z_load = l, at t = √(2 (l − sink − h) / a).
    let a = 2.0;
    let climb = Actuation { thrust: m * (g + a), ..Actuation::default() };
    let t_taut = (2.0 * (l - sink - height) / a).sqrt();
    let (mut t, dt) = (0.0, 1e-3);
    let (mut jerk_time, mut lift_off) = (None, None);
    while lift_off.is_none() && t < 2.0 {
        let stepped = model.step(&Integrator::Rk4, &state, &climb, dt).unwrap();
        if let Some(j) = stepped.jerk
            && jerk_time.is_none()
        {
            jerk_time = Some(t + j.time_in_step);
        }
        state = stepped.state;
        t += dt;
        if jerk_time.is_some() && state.load_position(l).z > 0.0 {
            lift_off = Some(t);
        }
    }
    let jerk_time = jerk_time.expect("the cable never straightened");
    assert!((jerk_time - t_taut).abs() < 1e-6, "taut at {jerk_time}, analytic {t_taut}");
    // The jerk throws the load upwards at once: it clears the ground within a few steps.
    let lift_off = lift_off.expect("the load never lifted off");
    assert!(lift_off - jerk_time < 5e-3, "lift-off {lift_off} s, jerk {jerk_time} s");
}

proptest::proptest! {
    // Deterministic: the same 64 cases on every run.
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 64,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2020),
        ..Default::default()
    })]

    /// Any straightening in any direction: over the step the total momentum changes by the
    /// external impulse alone (thrust and gravity, held), so the jerk's internal impulse
    /// cancels, and the cable ends taut.
    #[test]
    fn a_jerk_in_any_configuration_keeps_the_momentum_balance(
        theta in -1.4f64..1.4,
        phi in -1.4f64..1.4,
        closing in 0.2f64..2.0,
        fraction_of_step in 0.05f64..0.6,
        tangential in -1.0f64..1.0,
        roll in -0.3f64..0.3,
        pitch in -0.3f64..0.3,
        thrust in 0.0f64..8.0,
    ) {
        let params = params_with(CableModel::Hybrid);
        let model = SlungLoadModel::new(params.clone());
        let (m, m_c, l, g) = (params.vehicle.mass, params.load.mass, params.load.cable_length, params.gravity);
        let direction = LoadAngles { theta, phi }.cable_direction();
        let tangent = direction.cross(&Vector3::new(0.3, 0.5, 0.8)).normalize();
        let mut state = State::hover(Vector3::new(0.0, 0.0, 5.0));
        state.world_from_body = slung_math::rotation::from_euler_angles(roll, pitch, 0.0);
        state.velocity = Vector3::new(0.1, -0.2, 0.3);
        let load_velocity = state.velocity + closing * direction + tangential * tangent;
        // Short of the length by what the closing speed covers in part of the step.
        let dt = 1e-3;
        let short_by = fraction_of_step * closing * dt;
        state = state.with_load_at(state.position + (l - short_by) * direction, load_velocity, l);
        let input = Actuation { thrust, ..Actuation::default() };
        let stepped = model.step(&Integrator::Rk4, &state, &input, dt).unwrap();
        let jerk = stepped.jerk.expect("the cable straightens within the step");
        proptest::prop_assert!(jerk.impulse > 0.0 && jerk.time_in_step < dt);
        let body_z = state.world_from_body * Vector3::z();
        let external = (thrust * body_z - Vector3::z() * (m + m_c) * g) * dt;
        let change = momentum(&params, &stepped.state) - momentum(&params, &state);
        proptest::prop_assert!((change - external).norm() < 1e-9, "momentum off by {}", (change - external).norm());
        let after = stepped.state;
        proptest::prop_assert!(after.cable_on_taut_manifold() || after.cable_slack());
    }
}

/// A load shaken over the vehicle's horizon: a sideways force of `force` N at `hz` Hz shakes
/// the hovering vehicle (held on a 1 ms grid, so that every step size sees the same input),
/// the rigid tension reaches zero, the load flies slack and the cable jerks taut again, cycle
/// after cycle. Returns the load's position after 5 s at step `dt` and the events, in time
/// order: (slack onset or jerk, time).
fn shaken(force: f64, hz: f64, dt: f64) -> (Vector3<f64>, Vec<(&'static str, f64)>) {
    let params = params_with(CableModel::Hybrid);
    let model = SlungLoadModel::new(params.clone());
    let hover = Actuation { thrust: (params.vehicle.mass + params.load.mass) * params.gravity, ..Actuation::default() };
    let mut state = State::hover(Vector3::new(0.0, 0.0, 10.0));
    let mut events = Vec::new();
    for k in 0..(5.0 / dt).round() as u64 {
        let t0 = k as f64 * dt;
        let held = (t0 / 1e-3 + 1e-9).floor() * 1e-3;
        let mut input = hover;
        input.external.on_vehicle = Vector3::new(force * slung_math::sin(std::f64::consts::TAU * hz * held), 0.0, 0.0);
        let stepped = model.step(&Integrator::Rk4, &state, &input, dt).unwrap();
        let mut step_events: Vec<_> = stepped.slack_onset.map(|s| ("slack", t0 + s)).into_iter().collect();
        step_events.extend(stepped.jerk.map(|j| ("jerk", t0 + j.time_in_step)));
        step_events.sort_by(|a, b| a.1.total_cmp(&b.1));
        events.extend(step_events);
        state = stepped.state;
    }
    (state.load_position(params.load.cable_length), events)
}

/// Through five slack phases and five jerks in 5 s, the located events keep RK4's accuracy:
/// at 1 ms the load ends 1.7e-10 m from the reference (1/64 ms) and every event lies within
/// 1.5e-11 s of the reference's. Measured with the slack onset taken at the end of its step
/// (before it was located), the same run was 4.2e-7 m off.
#[test]
fn located_slack_onsets_keep_the_accuracy_of_a_taut_run() {
    let (reference, reference_events) = shaken(6.0, 1.7, 1e-3 / 64.0);
    let (load, events) = shaken(6.0, 1.7, 1e-3);
    let kinds = |e: &[(&'static str, f64)]| e.iter().map(|e| e.0).collect::<Vec<_>>();
    assert_eq!(kinds(&events), ["slack", "jerk"].repeat(5));
    assert_eq!(kinds(&events), kinds(&reference_events));
    let worst = events.iter().zip(&reference_events).map(|(a, b)| (a.1 - b.1).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-10, "event times {worst:e} s from the reference (measured 1.5e-11)");
    let error = (load - reference).norm();
    assert!(error < 3e-10, "load {error:e} m from the reference (measured 1.7e-10)");
}

/// Six slack phases and six jerks in 5 s, shaken harder: the error falls 16-fold per halving of
/// the step (measured 16.6, 16.4, 16.5), RK4's fourth order, as on a taut run. With the slack
/// onset at the end of its step the ratios were 64, 0.25 and 27: no order at all.
#[test]
fn the_hybrid_cable_converges_at_fourth_order_through_slack_and_jerks() {
    let (reference, reference_events) = shaken(8.0, 1.2, 1e-3 / 64.0);
    assert_eq!(reference_events.iter().filter(|e| e.0 == "slack").count(), 6);
    assert_eq!(reference_events.iter().filter(|e| e.0 == "jerk").count(), 6);
    let errors: Vec<f64> =
        [1.0, 2.0, 4.0, 8.0].iter().map(|k| (shaken(8.0, 1.2, 1e-3 / k).0 - reference).norm()).collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!((14.0..19.0).contains(&ratio), "errors {errors:?}: ratio {ratio}");
    }
}
