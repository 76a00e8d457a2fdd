//! A team's closed-loop step against one vehicle's: one simulated second (1,000 physics
//! steps, 30 controller ticks) of a hover under the load-geometric law, for one vehicle and for
//! three, each on its [`ClosedLoop`]. Run: `cargo bench -p slung-control --bench team`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use slung_control::{
    ClosedLoop, Flight, Hover, LoadGeometricController, LoadGeometricGains, TeamFormation, TeamLoadGeometric, Timing,
};
use slung_dynamics::{CABLE_LENGTH_L1, SlungLoadModel, State, SystemParams, TeamModel, TeamParams, VehicleParams};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let timing = Timing { duration: 1.0, ..Timing::default() };
    let hover = Hover { position: Vector3::new(0.0, 0.0, 1.5), yaw: 0.0 };

    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let single = ClosedLoop::new(SlungLoadModel::new(params.clone()), timing).unwrap();
    let mut controller = LoadGeometricController::try_new(params, LoadGeometricGains::default()).unwrap();
    let start = State::hover(hover.position);
    c.bench_function("closed_loop_1s_single", |b| {
        b.iter(|| single.run(Flight::new(&mut controller, &hover, black_box(start))).unwrap())
    });

    let team = TeamParams {
        vehicles: vec![VehicleParams::ardrone(); 3],
        cable_lengths: vec![0.5; 3],
        load_mass: 0.3,
        gravity: 9.81,
    };
    let formation = TeamFormation::even(3, 40f64.to_radians(), 0.0);
    let start = formation.hover_state(&team, Vector3::new(0.0, 0.0, 1.0));
    let team_loop = ClosedLoop::new(TeamModel::try_new(team.clone()).unwrap(), timing).unwrap();
    let mut controller = TeamLoadGeometric::try_new(team, LoadGeometricGains::default(), formation).unwrap();
    c.bench_function("closed_loop_1s_team_of_3", |b| {
        b.iter(|| team_loop.run(Flight::new(&mut controller, &hover, black_box(start.clone()))).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
