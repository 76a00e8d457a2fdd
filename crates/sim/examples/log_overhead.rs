//! What the MCAP log costs a run, measured as a user's program sees it: `paper-exp3` flown
//! alternately without and with the log, 60 times each in one process, and the medians
//! printed. The log goes to the path given (default `/dev/shm/slung-log-overhead.mcap`, tmpfs,
//! which leaves out the disk's `fsync`); `nolog` or `log` as the first argument flies only one
//! kind, for `perf stat`.
//!
//! ```sh
//! cargo run --release -p slung-sim --example log_overhead -- both /tmp/x.mcap
//! ```

use std::time::Instant;

fn median_ms(mut samples: Vec<f64>) -> Option<f64> {
    samples.sort_by(f64::total_cmp);
    samples.get(samples.len() / 2).copied()
}

fn main() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp3.toml");
    let scenario = slung_sim::Scenario::from_path(root).expect("the shipped scenario loads");
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "both".into());
    let path = std::path::PathBuf::from(args.next().unwrap_or_else(|| "/dev/shm/slung-log-overhead.mcap".into()));
    let (mut without, mut with) = (Vec::new(), Vec::new());
    for _ in 0..60 {
        if mode != "log" {
            let start = Instant::now();
            scenario.simulation().seed(0).run().expect("the run completes");
            without.push(start.elapsed().as_secs_f64() * 1e3);
        }
        if mode != "nolog" {
            let start = Instant::now();
            scenario.simulation().seed(0).log(&path).run().expect("the log is written");
            with.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    let show = |m: Option<f64>| m.map_or_else(|| "—".to_string(), |m| format!("{m:.3} ms"));
    println!("median without the log {}, with it {}", show(median_ms(without)), show(median_ms(with)));
}
