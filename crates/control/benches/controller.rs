//! One PFL controller step. Run: `cargo bench -p slung-control --bench controller`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector2, Vector3};
use slung_control::{Controller, GeometricController, GeometricGains, PflController, PflGains, ReferenceSample};
use slung_dynamics::{CABLE_LENGTH_L1, LoadAngles, State, SystemParams};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let state = State::hover(Vector3::new(0.1, -0.2, 1.4)).with_load_angles(LoadAngles { theta: 0.1, phi: -0.05 });
    let reference = ReferenceSample {
        position: Vector3::new(0.0, 0.0, 1.5),
        velocity: Vector3::new(0.3, 0.0, 0.0),
        ..Default::default()
    };
    let force = Vector2::new(0.0, 0.8);
    let mut pfl = PflController::try_new(params.clone(), PflGains::default()).unwrap();
    c.bench_function("pfl_command", |b| {
        b.iter(|| pfl.command(0.0, black_box(&state), black_box(&reference), black_box(&force)))
    });
    let mut geometric = GeometricController::try_new(params, GeometricGains::default()).unwrap();
    c.bench_function("geometric_command", |b| {
        b.iter(|| geometric.command(0.0, black_box(&state), black_box(&reference), black_box(&force)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
