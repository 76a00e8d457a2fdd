//! One replan of the lattice planner in a forest of 1,000 trunks per hectare (the densest of
//! issue #17's), from points spread over its middle, flying +x at 1 m/s with the default 3 m
//! of sensing. Run: `cargo bench -p slung-avoidance --bench planner`.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector2;
use slung_avoidance::{Forest, ForestSpec, LatticePlanner, Obstacle, PathPoint, PlannerParams};
use std::hint::black_box;

const SENSING_RANGE: f64 = 3.0;

fn bench(c: &mut Criterion) {
    let spec = ForestSpec {
        seed: 3,
        area_min: Vector2::new(0.0, -8.0),
        area_max: Vector2::new(100.0, 8.0),
        density_per_ha: 1000.0,
        min_gap: 1.0,
        keep_clear: vec![],
        ..ForestSpec::default()
    };
    let forest = Forest::try_new(spec.generate().unwrap(), SENSING_RANGE).unwrap();
    // Start points along the line, each with what is sensed from it.
    let cases: Vec<(f64, Vec<Obstacle>)> = (0..64)
        .map(|i| {
            let x = 20.0 + i as f64;
            let mut near = Vec::new();
            forest.near(&Vector2::new(x, 0.0), SENSING_RANGE, &mut near);
            (x, near.iter().map(|&j| forest.obstacles()[j]).collect())
        })
        .collect();
    let sensed: usize = cases.iter().map(|c| c.1.len()).sum();
    eprintln!("trunks sensed per replan: {:.1} on average", sensed as f64 / cases.len() as f64);
    let mut i = 0;
    c.bench_function("planner_replan_1000_per_ha", |b| {
        b.iter(|| {
            i = (i + 1) % cases.len();
            let (x0, obstacles) = &cases[i];
            let mut path = |tau: f64| PathPoint {
                position: Vector2::new(x0 + tau, 0.0),
                velocity: Vector2::x(),
                acceleration: Vector2::zeros(),
                heading: Vector2::x(),
            };
            let mut planner = LatticePlanner::new(PlannerParams::default(), 0.26, SENSING_RANGE);
            planner.replan(0.0, &mut path, black_box(obstacles));
            planner.sample(0.05, &mut path)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
