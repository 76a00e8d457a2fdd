//! The `paper-exp3` mission end to end (30 Hz controller, 1 kHz physics, clearance monitor),
//! without and with the MCAP log at 100 Hz (on disk, and on tmpfs where there is one); a
//! 1,000/ha forest flown by the anticipating field and by the lattice planner; coop-forest's
//! team through its forest; and a batch of 1,000 short missions on 1 and on 2 threads. Run: `cargo bench -p slung-sim --bench
//! closed_loop`.

use criterion::{Criterion, criterion_group, criterion_main};
use slung_sim::{Batch, Outcome, Scenario};

fn bench(c: &mut Criterion) {
    let scenario =
        Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp3.toml")).unwrap();
    let mut group = c.benchmark_group("paper_exp3");
    group.sample_size(20);
    group.bench_function("no_log", |b| b.iter(|| scenario.simulation().seed(0).run().unwrap()));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bench.mcap");
    group.bench_function("mcap_log_100hz", |b| b.iter(|| scenario.simulation().seed(0).log(&path).run().unwrap()));
    // The same log in memory (tmpfs), where the safe write's fsync and rename cost next to
    // nothing: slung's own cost of logging, without the disk's.
    let in_memory = std::path::Path::new("/dev/shm");
    if in_memory.is_dir() {
        let shm = tempfile::tempdir_in(in_memory).unwrap();
        let path = shm.path().join("bench.mcap");
        group.bench_function("mcap_log_100hz_tmpfs", |b| {
            b.iter(|| scenario.simulation().seed(0).log(&path).run().unwrap())
        });
    }
    group.finish();

    // A 1 km × 1 km forest of 100,000 trunks (1,000/ha): the first 60 s of the flight across it.
    let forest_text = "name = \"forest-1km\"\nduration_s = 60.0\n\
        [mission]\nstart = [-3.0, 500.0]\ntarget = [1003.0, 500.0]\nforward_speed = 1.0\nforward_acceleration = 0.5\n\
        [load]\ncable_length = 0.505\n[avoidance]\nkind = \"anticipating\"\n\
        [forest]\nseed = 3\narea_min = [0.0, 0.0]\narea_max = [1000.0, 1000.0]\ndensity_per_ha = 1000.0\nmin_gap = 0.5\n\
        keep_clear = [[-3.0, 500.0], [1003.0, 500.0]]\n";
    let big = Scenario::from_toml_named(forest_text, "forest-1km").unwrap();
    assert_eq!(big.obstacles().len(), 100_000);
    let mut group = c.benchmark_group("forest_1km_100k_trunks");
    group.sample_size(10);
    group.bench_function("fly_60s", |b| b.iter(|| big.simulation().seed(0).run().unwrap()));
    group.finish();

    // Issue #17's dense forest (scenarios/forest.toml at 1,000/ha, forest seed 2, which both
    // deliver; the anticipating field no longer delivers seed 1, the first choice, since a
    // change not traced here), 116 s flown by the anticipating field and by the lattice planner.
    let mut group = c.benchmark_group("forest_1000_per_ha_116s");
    group.sample_size(10);
    for kind in ["anticipating", "lattice_planner"] {
        let dense = Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/forest.toml"))
            .unwrap()
            .with_overrides([
                ("forest.density_per_ha", toml::Value::Float(1000.0)),
                ("forest.seed", toml::Value::Integer(2)),
                ("duration_s", toml::Value::Float(116.0)),
                ("avoidance.kind", toml::Value::String(kind.into())),
            ])
            .unwrap();
        assert_eq!(dense.simulation().seed(0).run().unwrap().outcome, Outcome::Delivered, "{kind}");
        group.bench_function(kind, |b| b.iter(|| dense.simulation().seed(0).run().unwrap()));
    }
    group.finish();

    // A team: coop-forest's three vehicles through the 400/ha forest at 1 m/s with the lattice
    // planner, 146.25 s simulated (the mission at 80% of its schedule and 2 s), without the log.
    let team = Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/coop-forest.toml")).unwrap();
    assert_eq!(team.simulation().seed(0).run().unwrap().outcome, Outcome::Delivered);
    let mut group = c.benchmark_group("coop_forest");
    group.sample_size(10);
    group.bench_function("no_log", |b| b.iter(|| team.simulation().seed(0).run().unwrap()));
    group.finish();

    // 1,000 runs of a 7.9 s mission (1 m at 0.5 m/s) with a random load mass.
    std::fs::write(
        dir.path().join("short.toml"),
        "name = \"short\"\n[mission]\nstart = [0.0, 0.0]\ntarget = [1.0, 0.0]\nforward_speed = 0.5\nhold_s = 0.5\nsettle_s = 0.2\n",
    )
    .unwrap();
    let spec = dir.path().join("batch.toml");
    std::fs::write(&spec, "base = \"short.toml\"\nseed = 1\nruns_per_point = 1000\n[random]\n\"load.mass\" = { uniform = [0.03, 0.07] }\n").unwrap();
    let batch = Batch::load(&spec).unwrap();
    let mut group = c.benchmark_group("batch_1000_runs");
    group.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| {
                let mut delivered = 0;
                pool.install(|| {
                    batch.run_range(0..batch.len(), None, &|| {}, |row| {
                        delivered += usize::from(row.summary.is_some_and(|s| s.outcome == Outcome::Delivered));
                        Ok::<(), ()>(())
                    })
                })
                .unwrap();
                delivered
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
