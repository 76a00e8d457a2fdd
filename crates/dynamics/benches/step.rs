//! One RK4 step of the coupled model, and 10 s simulated at 1 kHz; one step of the hybrid
//! cable while slack and one with a located jerk; one RK4 step of a team of one and of three
//! (issue #25's target: three vehicles within 3.5× one).
//! Run: `cargo bench -p slung-dynamics --bench step`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use slung_dynamics::{
    Actuation, CABLE_LENGTH_L2, CableModel, Dynamics, Integrator, LoadAngles, Member, SlungLoadModel, State,
    SystemParams, TeamInput, TeamModel, TeamParams, TeamState, VehicleParams,
};
use std::hint::black_box;

fn swinging_state() -> State {
    let mut state = State::hover(Vector3::new(0.0, 0.0, 1.0)).with_load_angles(LoadAngles { theta: 0.3, phi: -0.2 });
    state.world_from_body = slung_math::rotation::from_euler_angles(0.1, -0.05, 0.3);
    state.angular_velocity_body = Vector3::new(0.2, -0.1, 0.05);
    state
}

fn bench(c: &mut Criterion) {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L2);
    let model = SlungLoadModel::new(params.clone());
    let input = Actuation { torque_body: Vector3::new(1e-4, 0.0, 0.0), ..Actuation::hover(&params) };
    let state = swinging_state();
    c.bench_function("rk4_step", |b| {
        b.iter(|| Integrator::Rk4.step(|s, out| *out = model.derivative(s, black_box(&input)), black_box(&state), 1e-3))
    });
    c.bench_function("rk4_10s_at_1khz", |b| {
        b.iter(|| {
            let mut s = state;
            for _ in 0..10_000 {
                s = Integrator::Rk4.step(|s, out| *out = model.derivative(s, black_box(&input)), &s, 1e-3).unwrap();
            }
            s
        })
    });
    let mut hybrid_params = params.clone();
    hybrid_params.load.cable = CableModel::Hybrid;
    let hybrid = SlungLoadModel::new(hybrid_params);
    let l = params.load.cable_length;
    let vehicle = Vector3::new(0.0, 0.0, 2.0);
    // Slack by 0.2 m and falling: free flight; 0.5 mm short and closing at 1 m/s: the cable
    // straightens inside the step.
    let slack = State::hover(vehicle).with_load_at(vehicle - Vector3::z() * (l - 0.2), Vector3::zeros(), l);
    let straightening = State::hover(vehicle).with_load_at(vehicle - Vector3::z() * (l - 5e-4), -Vector3::z(), l);
    assert!(hybrid.step(&Integrator::Rk4, &straightening, &input, 1e-3).unwrap().jerk.is_some());
    c.bench_function("hybrid_slack_step", |b| {
        b.iter(|| hybrid.step(&Integrator::Rk4, black_box(&slack), black_box(&input), 1e-3))
    });
    c.bench_function("hybrid_jerk_step", |b| {
        b.iter(|| hybrid.step(&Integrator::Rk4, black_box(&straightening), black_box(&input), 1e-3))
    });
}

/// A team of `n` vehicles spread evenly around the load, cables 30° from the vertical, each
/// thrust holding its share.
fn team(n: usize) -> (TeamModel, TeamState, TeamInput) {
    let model = TeamModel::try_new(TeamParams {
        vehicles: vec![VehicleParams::ardrone(); n],
        cable_lengths: vec![CABLE_LENGTH_L2; n],
        load_mass: 0.1,
        gravity: 9.81,
    })
    .unwrap();
    let tilt = if n == 1 { 0.0 } else { 0.5 };
    let members = (0..n)
        .map(|i| {
            let (s, c) = slung_math::sin_cos(std::f64::consts::TAU * i as f64 / n as f64);
            let (st, ct) = slung_math::sin_cos(tilt);
            Member {
                world_from_body: slung_math::rotation::from_euler_angles(0.05, -0.03, 0.1),
                angular_velocity_body: Vector3::new(0.2, -0.1, 0.05),
                cable_direction: Vector3::new(-st * c, -st * s, -ct),
                cable_direction_rate: Vector3::new(0.1 * s, -0.1 * c, 0.0),
                cable_extension: 0.0,
                cable_extension_rate: 0.0,
            }
        })
        .collect();
    let state = TeamState::new(Vector3::new(0.0, 0.0, 1.0), Vector3::zeros(), members).projected();
    let mut input = TeamInput::none(n);
    input.thrusts = vec![(VehicleParams::ardrone().mass + 0.1 / n as f64) * 9.81; n];
    (model, state, input)
}

fn bench_team(c: &mut Criterion) {
    for n in [1, 3] {
        let (model, state, input) = team(n);
        c.bench_function(&format!("team_of_{n}_rk4_step"), |b| {
            b.iter(|| model.step(&Integrator::Rk4, black_box(&state), black_box(&input), 1e-3))
        });
    }
}

criterion_group!(benches, bench, bench_team);
criterion_main!(benches);
