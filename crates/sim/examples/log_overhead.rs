//! What the MCAP log costs a run, measured as a user's program sees it: `paper-exp3` flown
//! alternately without and with the log, 60 times each in one process. It prints the medians
//! and the median of the ratios of neighbouring pairs, which the machine's slow and fast
//! spells (both runs of a pair share them) disturb far less than the medians. The log goes to
//! the path given (default `/dev/shm/slung-log-overhead.mcap`, tmpfs, which leaves out the
//! disk's `fsync`); `nolog` or `log` as the first argument flies only one kind, for `perf
//! stat`, and a third argument names another scenario.
//!
//! ```sh
//! cargo run --release -p slung-sim --example log_overhead -- both /tmp/x.mcap
//! ```

use std::time::Instant;

fn median(mut samples: Vec<f64>) -> Option<f64> {
    samples.sort_by(f64::total_cmp);
    samples.get(samples.len() / 2).copied()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "both".into());
    let path = std::path::PathBuf::from(args.next().unwrap_or_else(|| "/dev/shm/slung-log-overhead.mcap".into()));
    let scenario_path =
        args.next().unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp3.toml").into());
    let scenario = slung_sim::Scenario::from_path(&scenario_path).expect("the scenario loads");
    let time = |log: bool| {
        let start = Instant::now();
        let simulation = scenario.simulation().seed(0);
        let simulation = if log { simulation.log(&path) } else { simulation };
        simulation.run().expect("the run completes and its log is written");
        start.elapsed().as_secs_f64() * 1e3
    };
    let (mut without, mut with) = (Vec::new(), Vec::new());
    for _ in 0..60 {
        if mode != "log" {
            without.push(time(false));
        }
        if mode != "nolog" {
            with.push(time(true));
        }
    }
    let ratios: Vec<f64> = with.iter().zip(&without).map(|(w, wo)| w / wo).collect();
    let show = |m: Option<f64>| m.map_or_else(|| "—".to_string(), |m| format!("{m:.3} ms"));
    let ratio = median(ratios).map_or_else(String::new, |r| format!(", median ratio of pairs {r:.3}"));
    println!("median without the log {}, with it {}{ratio}", show(median(without)), show(median(with)));
}
