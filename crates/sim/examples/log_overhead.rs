//! What the MCAP log costs a run, measured as a user's program sees it: `paper-exp3` flown
//! alternately without and with the log, 60 times each in one process. It prints the medians
//! and the median of the ratios of neighbouring pairs, which the machine's slow and fast
//! spells (both runs of a pair share them) disturb far less than the medians. The log goes to
//! the path given (default `/dev/shm/slung-log-overhead.mcap`, tmpfs, which leaves out the
//! disk's `fsync`); `nolog` or `log` as the first argument flies only one kind, for `perf
//! stat`, and a third argument names another scenario. Every logged run replaces the log of
//! the one before, as a user's repeated `slung run -o` does; `fresh` as the fourth argument
//! gives each its own file instead (removed at the end), which leaves out the cost of
//! replacing a file: freeing its blocks (and, on a file system mounted with `discard`,
//! trimming them at the next journal commit). Further arguments `KEY=VALUE` override the
//! scenario (a TOML value: `'log.compression="zstd"'`).
//!
//! ```sh
//! cargo run --release -p slung-sim --example log_overhead -- both /tmp/x.mcap
//! cargo run --release -p slung-sim --example log_overhead -- both /tmp/x.mcap scenarios/paper-exp3.toml fresh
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
    let rest: Vec<String> = args.collect();
    let fresh = rest.iter().any(|a| a == "fresh");
    let assignments: Vec<(String, toml::Value)> = rest
        .iter()
        .filter(|a| a.contains('='))
        .map(|a| slung_sim::scenario::overrides::parse_assignment(a).expect("KEY=VALUE"))
        .collect();
    let overrides: Vec<(&str, toml::Value)> = assignments.iter().map(|(k, v)| (k.as_str(), v.clone())).collect();
    let scenario = slung_sim::Scenario::from_path(&scenario_path)
        .and_then(|s| if overrides.is_empty() { Ok(s) } else { s.with_overrides(overrides) })
        .expect("the scenario loads");
    let mut written = Vec::new();
    let mut time = |log: bool| {
        let log_path = if fresh { path.with_extension(format!("{}.mcap", written.len())) } else { path.clone() };
        let start = Instant::now();
        let simulation = scenario.simulation().seed(0);
        let simulation = if log { simulation.log(&log_path) } else { simulation };
        simulation.run().expect("the run completes and its log is written");
        let elapsed = start.elapsed().as_secs_f64() * 1e3;
        if log {
            written.push(log_path);
        }
        elapsed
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
    if fresh {
        written.iter().for_each(|p| std::fs::remove_file(p).expect("the log was written"));
    }
    let ratios: Vec<f64> = with.iter().zip(&without).map(|(w, wo)| w / wo).collect();
    let show = |m: Option<f64>| m.map_or_else(|| "—".to_string(), |m| format!("{m:.3} ms"));
    let ratio = median(ratios).map_or_else(String::new, |r| format!(", median ratio of pairs {r:.3}"));
    println!("median without the log {}, with it {}{ratio}", show(median(without)), show(median(with)));
}
