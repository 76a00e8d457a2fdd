//! Physics checks of the coupled model: each asserts a number with a tolerance that a sign
//! error or a missing coupling term would break.

use approx::assert_relative_eq;
use nalgebra::Vector3;
use slung_dynamics::{
    Actuation, CABLE_LENGTH_L1, CABLE_LENGTH_L2, Dynamics, ExternalForces, Integrator, LoadAngles, SlungLoadModel,
    State, SystemParams,
};

fn model(cable_length: f64) -> (SystemParams, SlungLoadModel) {
    let params = SystemParams::ardrone_paper(cable_length);
    (params.clone(), SlungLoadModel::new(params))
}

fn centre_of_mass(params: &SystemParams, state: &State) -> Vector3<f64> {
    let (m, m_c) = (params.vehicle.mass, params.load.mass);
    (m * state.position + m_c * state.load_position(params.load.cable_length)) / (m + m_c)
}

#[test]
fn hover_equilibrium_holds_for_60_s() {
    let (params, model) = model(CABLE_LENGTH_L1);
    let start = State::hover(Vector3::new(0.3, -0.2, 1.5));
    let mut state = start;
    let hover = Actuation::hover(&params);
    for _ in 0..60_000 {
        state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &hover), &state, 1e-3).unwrap();
    }
    assert!((state.position - start.position).norm() < 1e-10, "drifted {:?}", state.position - start.position);
    assert!((state.cable_direction + Vector3::z()).norm() < 1e-12);
    assert_relative_eq!(
        model.evaluate(&state, &hover).cable_tension,
        params.load.mass * params.gravity,
        epsilon = 1e-10
    );
}

/// Zero crossings of the load's x offset from the vehicle: the mean period over ~10 swings.
fn measured_swing_period(cable_length: f64) -> (f64, f64) {
    let (params, model) = model(cable_length);
    let dt = 1e-3;
    let mut state =
        State::hover(Vector3::new(0.0, 0.0, 2.0)).with_load_angles(LoadAngles { theta: 2f64.to_radians(), phi: 0.0 });
    let com_start = centre_of_mass(&params, &state);
    let hover = Actuation::hover(&params);
    let mut crossings = Vec::new();
    let mut max_com_drift: f64 = 0.0;
    let mut previous = state.cable_direction.x;
    for step in 1..=20_000 {
        state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &hover), &state, dt).unwrap();
        let now = state.cable_direction.x;
        if previous.signum() != now.signum() {
            let fraction = previous / (previous - now);
            crossings.push((step as f64 - 1.0 + fraction) * dt);
        }
        previous = now;
        max_com_drift = max_com_drift.max((centre_of_mass(&params, &state) - com_start).norm());
    }
    let half_periods = (crossings.len() - 1) as f64;
    (2.0 * (crossings.last().unwrap() - crossings[0]) / half_periods, max_com_drift)
}

#[test]
fn swing_period_matches_coupled_small_oscillation_theory_for_both_cables() {
    for cable_length in [CABLE_LENGTH_L1, CABLE_LENGTH_L2] {
        let params = SystemParams::ardrone_paper(cable_length);
        // ω² = g (m + m_c) / (m l): the vehicle recoils, so the swing is faster than √(g/l).
        let analytic = 2.0 * std::f64::consts::PI / params.swing_angular_frequency();
        let fixed_pivot = 2.0 * std::f64::consts::PI * (cable_length / params.gravity).sqrt();
        let (measured, com_drift) = measured_swing_period(cable_length);
        assert_relative_eq!(measured, analytic, max_relative = 5e-4);
        // The fixed-pivot pendulum is 6% slower: the test tells the two apart.
        assert!((measured - fixed_pivot).abs() / fixed_pivot > 0.05);
        // No external horizontal force and thrust = weight: the centre of mass stays put.
        assert!(com_drift < 1e-9, "centre of mass moved {com_drift} m");
    }
}

#[test]
fn work_done_by_thrust_and_torques_equals_change_in_mechanical_energy() {
    let (params, model) = model(CABLE_LENGTH_L2);
    let dt = 1e-4;
    let mut state = State::hover(Vector3::new(0.0, 0.0, 1.0)).with_load_angles(LoadAngles { theta: 0.3, phi: -0.2 });
    let energy_start = model.mechanical_energy(&state);
    let mut work = 0.0;
    let weight = params.total_mass() * params.gravity;
    for step in 0..50_000 {
        let t = step as f64 * dt;
        let input = Actuation {
            thrust: weight * (1.0 + 0.3 * slung_math::sin(2.0 * t)),
            torque_body: Vector3::new(2e-4 * slung_math::cos(3.0 * t), -1.5e-4 * slung_math::sin(t), 3e-4),
            external: ExternalForces {
                on_vehicle: Vector3::new(0.05, 0.0, 0.0),
                on_load: Vector3::new(0.0, 0.02, 0.0),
            },
            ..Actuation::default()
        };
        let next = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &input), &state, dt).unwrap();
        work += 0.5 * dt * (model.input_power(&state, &input) + model.input_power(&next, &input));
        state = next;
    }
    let gained = model.mechanical_energy(&state) - energy_start;
    assert!(work.abs() > 1.0, "the test must do real work, did {work} J");
    assert_relative_eq!(gained, work, max_relative = 1e-6);
}

#[test]
fn constraint_drift_stays_at_round_off_over_60_s() {
    let (params, model) = model(CABLE_LENGTH_L1);
    let mut state = State::hover(Vector3::new(0.0, 0.0, 2.0)).with_load_angles(LoadAngles { theta: 0.5, phi: 0.4 });
    state.cable_direction_rate = Vector3::new(0.0, 0.0, 0.0);
    state.angular_velocity_body = Vector3::new(0.3, -0.2, 0.5);
    let input = Actuation::hover(&params);
    let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..60_000 {
        state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &input), &state, 1e-3).unwrap();
        // Measured from the two positions, the length carries the round-off of subtracting
        // two large coordinates: scale its bound by the distance flown.
        let length = (state.load_position(params.load.cable_length) - state.position).norm();
        let scale = 1.0 + state.position.norm();
        worst.0 = worst.0.max((length - params.load.cable_length).abs() / scale);
        worst.3 = worst.3.max((state.cable_direction.norm() - 1.0).abs());
        worst.1 = worst.1.max((state.world_from_body.coords.norm() - 1.0).abs());
        worst.2 = worst.2.max(state.cable_direction.dot(&state.cable_direction_rate).abs());
    }
    assert!(worst.0 < 1e-14, "cable length drift {} m per m flown", worst.0);
    assert!(worst.3 < 1e-15, "cable direction norm drift {}", worst.3);
    assert!(worst.1 < 1e-14, "quaternion norm drift {}", worst.1);
    assert!(worst.2 < 1e-13, "n·ṅ drift {}", worst.2);
}

/// A demanding 1 s manoeuvre: tilted, spinning, load swinging, time-constant input.
fn manoeuvre(integrator: Integrator, dt: f64) -> State {
    let (params, model) = model(CABLE_LENGTH_L2);
    let mut state = State::hover(Vector3::zeros()).with_load_angles(LoadAngles { theta: 0.6, phi: -0.4 });
    state.world_from_body = slung_math::rotation::from_euler_angles(0.2, -0.1, 0.3);
    state.angular_velocity_body = Vector3::new(0.5, -0.3, 0.8);
    state.velocity = Vector3::new(0.5, 0.2, -0.1);
    let input = Actuation {
        thrust: 1.1 * params.total_mass() * params.gravity,
        torque_body: Vector3::new(1e-3, -2e-3, 5e-4),
        ..Actuation::default()
    };
    let steps = (1.0 / dt).round() as usize;
    for _ in 0..steps {
        state = integrator.step(|s, out| *out = model.derivative(s, &input), &state, dt).unwrap();
    }
    state
}

fn distance(a: &State, b: &State) -> f64 {
    (a.position - b.position).norm()
        + (a.velocity - b.velocity).norm()
        + (a.cable_direction - b.cable_direction).norm()
        + (a.cable_direction_rate - b.cable_direction_rate).norm()
        + a.world_from_body.angle_to(&b.world_from_body)
}

#[test]
fn convergence_orders_are_4_for_rk4_2_for_heun_1_for_euler() {
    let reference = manoeuvre(Integrator::DormandPrince(Default::default()), 0.01);
    let ratio = |integrator, coarse| {
        let e1 = distance(&manoeuvre(integrator, coarse), &reference);
        let e2 = distance(&manoeuvre(integrator, coarse / 2.0), &reference);
        e1 / e2
    };
    let rk4 = ratio(Integrator::Rk4, 0.02);
    assert!((13.0..19.0).contains(&rk4), "RK4 halving ratio {rk4}, expected ≈ 16");
    let heun = ratio(Integrator::Heun, 0.01);
    assert!((3.3..4.7).contains(&heun), "Heun halving ratio {heun}, expected ≈ 4");
    let euler = ratio(Integrator::Euler, 0.001);
    assert!((1.8..2.2).contains(&euler), "Euler halving ratio {euler}, expected ≈ 2");
}

#[test]
fn dormand_prince_and_fine_rk4_agree() {
    let reference = manoeuvre(Integrator::DormandPrince(Default::default()), 0.01);
    let fine = manoeuvre(Integrator::Rk4, 1e-3);
    assert!(distance(&fine, &reference) < 1e-9);
}

#[test]
fn torque_free_body_conserves_world_angular_momentum() {
    let (params, model) = model(CABLE_LENGTH_L1);
    let j = params.vehicle.inertia;
    let mut state = State::hover(Vector3::zeros());
    // Spin near the intermediate axis: the body tumbles, so only a correct Euler equation
    // (with the gyroscopic term Ω × JΩ) keeps R J Ω constant.
    state.angular_velocity_body = Vector3::new(0.1, 3.0, 0.2);
    let momentum = |s: &State| s.world_from_body * (j * s.angular_velocity_body);
    let start = momentum(&state);
    let free = Actuation::default();
    let mut max_deviation: f64 = 0.0;
    let mut min_y_rate = f64::INFINITY;
    for _ in 0..10_000 {
        state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &free), &state, 1e-3).unwrap();
        max_deviation = max_deviation.max((momentum(&state) - start).norm() / start.norm());
        min_y_rate = min_y_rate.min(state.angular_velocity_body.y);
    }
    assert!(min_y_rate < 0.0, "the intermediate-axis spin should flip within 10 s");
    assert!(max_deviation < 1e-8, "angular momentum changed by {max_deviation} (relative)");
}

#[test]
fn constant_yaw_torque_gives_closed_form_yaw() {
    let (params, model) = model(CABLE_LENGTH_L1);
    let torque = 1e-3;
    let input = Actuation { torque_body: Vector3::new(0.0, 0.0, torque), ..Actuation::hover(&params) };
    let mut state = State::hover(Vector3::new(0.0, 0.0, 1.0));
    for _ in 0..2_000 {
        state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &input), &state, 1e-3).unwrap();
    }
    let expected = 0.5 * torque / params.vehicle.inertia[(2, 2)] * 2.0 * 2.0;
    assert_relative_eq!(state.euler_angles().z, expected, epsilon = 1e-12);
    assert!((state.position.z - 1.0).abs() < 1e-12, "yaw must not change the height: z = {}", state.position.z);
}

#[test]
fn drag_gives_the_analytic_terminal_speed_of_the_falling_pair() {
    // Zero thrust: vehicle and load fall together at (m + m_c) g = ½ ρ (C_dA_v + C_dA_c) v².
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    params.drag = slung_dynamics::DragParams { vehicle_drag_area: 0.05, load_drag_area: 0.002, air_density: 1.225 };
    let model = SlungLoadModel::new(params.clone());
    let mut state = State::hover(Vector3::new(0.0, 0.0, 1000.0));
    for _ in 0..20_000 {
        state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &Actuation::default()), &state, 1e-3).unwrap();
    }
    let d = &params.drag;
    let terminal = (2.0 * params.total_mass() * params.gravity
        / (d.air_density * (d.vehicle_drag_area + d.load_drag_area)))
        .sqrt();
    assert_relative_eq!(-state.velocity.z, terminal, max_relative = 1e-4);
    assert_relative_eq!(state.cable_direction, -Vector3::z(), epsilon = 1e-6);
}

#[test]
fn drag_and_wind_keep_the_work_energy_balance() {
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L2);
    params.drag = slung_dynamics::DragParams { vehicle_drag_area: 0.05, load_drag_area: 0.004, air_density: 1.225 };
    let model = SlungLoadModel::new(params.clone());
    let dt = 1e-4;
    let mut state = State::hover(Vector3::new(0.0, 0.0, 1.0)).with_load_angles(LoadAngles { theta: 0.3, phi: 0.1 });
    let start = model.mechanical_energy(&state);
    let mut work = 0.0;
    let input = Actuation {
        thrust: 1.05 * params.total_mass() * params.gravity,
        air: slung_dynamics::AirVelocity {
            at_vehicle: Vector3::new(3.0, -1.0, 0.0),
            at_load: Vector3::new(2.0, -0.5, 0.0),
        },
        ..Actuation::default()
    };
    for _ in 0..30_000 {
        let next = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &input), &state, dt).unwrap();
        work += 0.5 * dt * (model.input_power(&state, &input) + model.input_power(&next, &input));
        state = next;
    }
    // The wind blows the pair downwind.
    assert!(state.velocity.x > 0.5 && state.velocity.y < -0.1, "{:?}", state.velocity);
    assert_relative_eq!(model.mechanical_energy(&state) - start, work, max_relative = 1e-6);
}
