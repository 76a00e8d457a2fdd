//! Batches: one base scenario, a grid and/or random draws of its parameters, many runs in
//! parallel, one row of mission metrics per run, and an aggregate table.
//!
//! Run i is replicate r = i mod `runs_per_point` of its grid point, and its seed derives from
//! (batch seed, r) alone. Every grid point therefore flies the same forests, noise and random
//! draws (common random numbers: a paired comparison), and results do not depend on the thread
//! count, the run order or the shard a run lands in. Rows are written in run-index
//! order as chunks complete; no trajectory is kept, so memory stays flat as batches grow.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::location::line_column;
use crate::scenario::{Scenario, ScenarioError};
use crate::sim::{RunOptions, forest_of, run};
use crate::summary::{Outcome, Summary};

/// How one parameter is drawn for each run.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Draw {
    /// Uniform on [low, high].
    Uniform([f64; 2]),
    /// Normal with [mean, standard deviation].
    Normal([f64; 2]),
    /// One of the listed values, each equally likely.
    Choice(Vec<toml::Value>),
}

/// A batch specification file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BatchSpec {
    /// Base scenario, relative to the spec file.
    pub base: PathBuf,
    /// Seed of the batch: replicate r's seed derives from (seed, r).
    #[serde(default)]
    pub seed: u64,
    /// Runs per grid point (random draws are made for each).
    #[serde(default = "one")]
    pub runs_per_point: usize,
    /// Dotted scenario keys and the values to try: every combination is a grid point.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    /// Dotted scenario keys drawn at random for each run.
    #[serde(default)]
    pub random: BTreeMap<String, Draw>,
    /// Write one MCAP log per run into `logs/` of the results directory.
    #[serde(default)]
    pub logs: bool,
}

fn one() -> usize {
    1
}

/// One row of results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Run index in the whole batch.
    pub run: usize,
    /// The run's seed.
    pub seed: u64,
    /// The grid point, as `key=value` pairs joined by `;` (empty without a grid).
    #[serde(default)]
    pub group: String,
    /// The parameters set for this run (dotted key → value).
    pub parameters: BTreeMap<String, toml::Value>,
    /// The summary, when the run could be built.
    pub summary: Option<Summary>,
    /// Why the run failed to run, if it did.
    pub error: Option<String>,
}

impl Row {
    /// True for a row that failed: it could not run, or it diverged.
    pub fn failed(&self) -> bool {
        self.error.is_some() || self.summary.as_ref().is_some_and(|s| s.outcome == Outcome::Diverged)
    }
}

/// SplitMix64 of (batch seed, index): independent, well-mixed per-run seeds.
pub fn run_seed(batch_seed: u64, index: usize) -> u64 {
    let mut z = batch_seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A loaded batch: the spec and the base scenario's TOML.
pub struct Batch {
    /// The spec.
    pub spec: BatchSpec,
    base_text: String,
    base_name: String,
    grid_keys: Vec<String>,
    grid_sizes: Vec<usize>,
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let mut parts = key.split('.').peekable();
    let mut current = table;
    while let Some(part) = parts.next() {
        if parts.peek().is_none() {
            current.insert(part.to_string(), value);
            return Ok(());
        }
        let entry = current.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current =
            entry.as_table_mut().ok_or_else(|| format!("`{key}`: `{part}` is not a table in the base scenario"))?;
    }
    Err(format!("empty key `{key}`"))
}

impl Batch {
    /// Reads a spec and its base scenario (which must itself be valid).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let fail = |line, column, key: Option<String>, message: String| ScenarioError {
            file: file.clone(),
            line,
            column,
            key,
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| fail(0, 0, None, format!("cannot read: {e}")))?;
        let spec: BatchSpec = toml::from_str(&text).map_err(|e| {
            let (line, column) = line_column(&text, e.span().unwrap_or(0..0).start);
            fail(line, column, None, e.message().trim().to_string())
        })?;
        let at = |key: &str| {
            let span = crate::location::span_of(&text, key).unwrap_or(0..0);
            line_column(&text, span.start)
        };
        if spec.runs_per_point == 0 {
            let (l, c) = at("runs_per_point");
            return Err(fail(l, c, Some("runs_per_point".into()), "must be at least 1".into()));
        }
        for (key, values) in &spec.grid {
            if values.is_empty() {
                let (l, c) = at("grid");
                return Err(fail(l, c, Some(format!("grid.{key}")), "needs at least one value".into()));
            }
        }
        for (key, draw) in &spec.random {
            let bad = match draw {
                Draw::Uniform([a, b]) => !(a.is_finite() && b.is_finite() && a <= b),
                Draw::Normal([m, s]) => !(m.is_finite() && s.is_finite() && *s >= 0.0),
                Draw::Choice(v) => v.is_empty(),
            };
            if bad {
                let (l, c) = at("random");
                return Err(fail(l, c, Some(format!("random.{key}")), "invalid distribution".into()));
            }
        }
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.base);
        let base = Scenario::load(&base_path)?;
        let base_text = std::fs::read_to_string(&base_path).map_err(|e| fail(0, 0, None, e.to_string()))?;
        let grid_keys: Vec<String> = spec.grid.keys().cloned().collect();
        let grid_sizes = spec.grid.values().map(Vec::len).collect();
        Ok(Self { spec, base_text, base_name: base.name, grid_keys, grid_sizes })
    }

    /// Number of runs in the whole batch.
    pub fn len(&self) -> usize {
        self.grid_sizes.iter().product::<usize>() * self.spec.runs_per_point
    }

    /// True when the batch has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The grid point of run `index` as a label.
    pub fn group(&self, index: usize) -> String {
        self.group_of(&self.draw(index).1)
    }

    fn group_of(&self, parameters: &BTreeMap<String, toml::Value>) -> String {
        self.grid_keys.iter().map(|k| format!("{k}={}", parameters[k])).collect::<Vec<_>>().join(";")
    }

    /// The scenario of run `index`: grid point, random draws, seeds.
    pub fn scenario(&self, index: usize) -> (u64, BTreeMap<String, toml::Value>, Result<Scenario, String>) {
        let (seed, parameters, error) = self.draw(index);
        if let Some(error) = error {
            return (seed, parameters, Err(error));
        }
        let scenario = self.build(index, seed, &parameters);
        (seed, parameters, scenario)
    }

    /// Seed and parameter values of run `index` (and an error if a draw was impossible).
    fn draw(&self, index: usize) -> (u64, BTreeMap<String, toml::Value>, Option<String>) {
        let seed = run_seed(self.spec.seed, index % self.spec.runs_per_point);
        let mut parameters = BTreeMap::new();
        let mut point = index / self.spec.runs_per_point;
        for (key, size) in self.grid_keys.iter().zip(&self.grid_sizes).rev() {
            parameters.insert(key.clone(), self.spec.grid[key][point % size].clone());
            point /= size;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for (key, draw) in &self.spec.random {
            let value = match draw {
                Draw::Uniform([a, b]) => toml::Value::Float(if a == b { *a } else { rng.random_range(*a..=*b) }),
                Draw::Normal([m, s]) => match rand_distr::Normal::new(*m, *s) {
                    Ok(n) => toml::Value::Float(rand_distr::Distribution::sample(&n, &mut rng)),
                    Err(e) => return (seed, parameters, Some(e.to_string())),
                },
                Draw::Choice(values) => values[rng.random_range(0..values.len())].clone(),
            };
            parameters.insert(key.clone(), value);
        }
        (seed, parameters, None)
    }

    fn build(&self, index: usize, seed: u64, parameters: &BTreeMap<String, toml::Value>) -> Result<Scenario, String> {
        let mut table: toml::Table = toml::from_str(&self.base_text).map_err(|e| e.to_string())?;
        // TOML integers are i64: the file gets a placeholder, the scenario the full seed.
        set_path(&mut table, "seed", toml::Value::Integer(0))?;
        if table.contains_key("forest") {
            let forest_seed = run_seed(seed, usize::MAX) >> 1;
            set_path(&mut table, "forest.seed", toml::Value::Integer(forest_seed as i64))?;
        }
        for (key, value) in parameters {
            set_path(&mut table, key, value.clone())?;
        }
        let text = toml::to_string(&table).map_err(|e| e.to_string())?;
        let mut scenario =
            Scenario::parse(&text, &format!("{} run {index}", self.base_name)).map_err(|e| e.to_string())?;
        scenario.seed = seed;
        Ok(scenario)
    }

    /// Runs `index`, logging into `log_dir` when asked.
    pub fn run_one(&self, index: usize, log_dir: Option<&Path>) -> Row {
        let (seed, parameters, scenario) = self.scenario(index);
        let group = self.group_of(&parameters);
        let outcome = scenario.and_then(|scenario| {
            let forest = forest_of(&scenario).map_err(|e| e.to_string())?;
            let mut log = match log_dir {
                Some(dir) => Some(
                    crate::log::McapLog::create(&dir.join(format!("run-{index:06}.mcap")), &scenario, &forest)
                        .map_err(|e| format!("{e:#}"))?,
                ),
                None => None,
            };
            let summary = run(&scenario, &forest, seed, RunOptions { log: log.as_mut(), ..RunOptions::default() })
                .map_err(|e| format!("{e:#}"))?;
            if let Some(log) = log {
                log.finish(&summary.to_metadata()).map_err(|e| format!("{e:#}"))?;
            }
            Ok(summary)
        });
        match outcome {
            Ok(summary) => Row { run: index, seed, group, parameters, summary: Some(summary), error: None },
            Err(error) => Row { run: index, seed, group, parameters, summary: None, error: Some(error) },
        }
    }
}

/// The K-th of N disjoint slices of `0..len` (K from 1), as a range.
pub fn shard_range(len: usize, shard: (usize, usize)) -> std::ops::Range<usize> {
    let (k, n) = shard;
    let start = len * (k - 1) / n;
    let end = len * k / n;
    start..end
}

/// CSV header of the rows.
pub const CSV_HEADER: &str = "run,seed,group,outcome,error,time_to_target_s,forward_speed_loss,min_clearance_vehicle,\
min_clearance_load,min_clearance_cable,peak_swing_deg,rms_swing_deg,peak_tilt_deg,rotor_saturation_s,\
final_distance_to_target,slack_events,jerks,peak_jerk_impulse,peak_tension,lift_off_s,set_down_s,\
set_down_distance_to_target,parameters";

fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text.to_string() }
}

/// One CSV line for a row.
pub fn csv_line(row: &Row) -> String {
    let o = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let s = row.summary.as_ref();
    let cable = s.and_then(|s| s.cable.as_ref());
    let parameters: Vec<String> = row.parameters.iter().map(|(k, v)| format!("{k}={v}")).collect();
    [
        row.run.to_string(),
        row.seed.to_string(),
        csv_field(&row.group),
        s.map_or("error".into(), |s| s.outcome.as_str().to_string()),
        csv_field(row.error.as_deref().unwrap_or("")),
        o(s.and_then(|s| s.time_to_target_s)),
        o(s.and_then(|s| s.forward_speed_loss)),
        o(s.and_then(|s| s.min_clearance_vehicle)),
        o(s.and_then(|s| s.min_clearance_load)),
        o(s.and_then(|s| s.min_clearance_cable)),
        o(s.map(|s| s.peak_swing_deg)),
        o(s.map(|s| s.rms_swing_deg)),
        o(s.map(|s| s.peak_tilt_deg)),
        o(s.map(|s| s.rotor_saturation_s)),
        o(s.and_then(|s| s.final_distance_to_target)),
        // Slack cable and ground: empty for runs whose model has neither.
        o(cable.map(|c| f64::from(c.slack_events))),
        o(cable.map(|c| f64::from(c.jerks))),
        o(cable.map(|c| c.peak_jerk_impulse)),
        o(cable.map(|c| c.peak_tension)),
        o(cable.and_then(|c| c.lift_off_s)),
        o(cable.and_then(|c| c.set_down_s)),
        o(cable.and_then(|c| c.set_down_distance_to_target)),
        csv_field(&parameters.join(";")),
    ]
    .join(",")
}

/// Streaming statistics for the aggregate table: exact percentiles need the values, but only
/// a handful of numbers per run are kept, never trajectories.
#[derive(Debug, Default, Clone, Serialize, Deserialize)]
pub struct Aggregate {
    /// Runs seen.
    pub runs: usize,
    /// Count per outcome (and "error").
    pub outcomes: BTreeMap<String, usize>,
    time_to_target: Vec<f64>,
    clearance: Vec<f64>,
    clearance_load: Vec<f64>,
    clearance_cable: Vec<f64>,
    peak_swing: Vec<f64>,
    speed_loss: Vec<f64>,
}

fn percentile(values: &[f64], p: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = p / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64))
}

impl Aggregate {
    /// Adds a row.
    pub fn add(&mut self, row: &Row) {
        self.runs += 1;
        let key = row.summary.as_ref().map_or("error", |s| s.outcome.as_str());
        *self.outcomes.entry(key.to_string()).or_default() += 1;
        if let Some(s) = &row.summary {
            self.time_to_target.extend(s.time_to_target_s);
            self.clearance.extend(s.min_clearance_vehicle);
            self.clearance_load.extend(s.min_clearance_load);
            self.clearance_cable.extend(s.min_clearance_cable);
            self.peak_swing.push(s.peak_swing_deg);
            self.speed_loss.extend(s.forward_speed_loss);
        }
    }

    /// Fraction of runs delivered.
    pub fn delivery_rate(&self) -> f64 {
        self.outcome_rate("delivered")
    }

    /// Fraction of runs that ended with `outcome` (its lower-case name).
    pub fn outcome_rate(&self, outcome: &str) -> f64 {
        self.outcomes.get(outcome).copied().unwrap_or(0) as f64 / self.runs.max(1) as f64
    }

    /// Header of [`Aggregate::markdown_row`].
    pub const MARKDOWN_HEADER: &'static str = "| configuration | runs | delivered | collided | time to target p50 (s) | speed loss p50 | min clearance vehicle / load / cable p5 (m) | peak swing p50 / p95 |\n|---|---|---|---|---|---|---|---|";

    /// One markdown row for configuration `name`.
    pub fn markdown_row(&self, name: &str) -> String {
        let f = |values: &[f64], p: f64, scale: f64, digits: usize| {
            percentile(values, p).map_or("—".to_string(), |v| format!("{:.*}", digits, v * scale))
        };
        format!(
            "| {name} | {} | {:.0}% | {:.0}% | {} | {}% | {} / {} / {} | {}° / {}° |",
            self.runs,
            100.0 * self.delivery_rate(),
            100.0 * self.outcome_rate("collided"),
            f(&self.time_to_target, 50.0, 1.0, 1),
            f(&self.speed_loss, 50.0, 100.0, 1),
            f(&self.clearance, 5.0, 1.0, 2),
            f(&self.clearance_load, 5.0, 1.0, 2),
            f(&self.clearance_cable, 5.0, 1.0, 2),
            f(&self.peak_swing, 50.0, 1.0, 1),
            f(&self.peak_swing, 95.0, 1.0, 1),
        )
    }

    /// The aggregate as a table.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "  runs           {}", self.runs);
        let _ = writeln!(out, "  delivered      {:.1} %", 100.0 * self.delivery_rate());
        let outcomes: Vec<String> = self.outcomes.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(out, "  outcomes       {}", outcomes.join(", "));
        let _ = writeln!(out, "  {:<28} {:>9} {:>9} {:>9}", "", "p5", "p50", "p95");
        let rows: [(&str, &[f64], f64); 4] = [
            ("time to target (s)", &self.time_to_target, 1.0),
            ("min clearance vehicle (m)", &self.clearance, 1.0),
            ("peak swing (deg)", &self.peak_swing, 1.0),
            ("forward speed loss (%)", &self.speed_loss, 100.0),
        ];
        for (name, values, scale) in rows {
            let cell = |p| percentile(values, p).map_or("—".to_string(), |v| format!("{:.3}", v * scale));
            let _ = writeln!(out, "  {:<28} {:>9} {:>9} {:>9}", name, cell(5.0), cell(50.0), cell(95.0));
        }
        out
    }
}

/// Runs the rows of `range` on the current rayon pool, in chunks, handing each finished row
/// to `sink` in index order.
pub fn run_range(
    batch: &Batch,
    range: std::ops::Range<usize>,
    log_dir: Option<&Path>,
    progress: Option<&indicatif::ProgressBar>,
    mut sink: impl FnMut(&Row) -> Result<()>,
) -> Result<()> {
    const CHUNK: usize = 256;
    let mut start = range.start;
    while start < range.end {
        let end = (start + CHUNK).min(range.end);
        let rows: Vec<Row> = (start..end)
            .into_par_iter()
            .map(|i| {
                let row = batch.run_one(i, log_dir);
                if let Some(bar) = progress {
                    bar.inc(1);
                }
                row
            })
            .collect();
        for row in &rows {
            sink(row)?;
        }
        start = end;
    }
    Ok(())
}

/// A run that failed: could not run, or diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Run index.
    pub run: usize,
    /// Its seed, to rerun it alone.
    pub seed: u64,
    /// Why.
    pub reason: String,
}

/// Writes rows and the aggregate to `dir` (runs.csv, runs.jsonl, aggregate.txt).
pub struct ResultsWriter {
    csv: std::io::BufWriter<std::fs::File>,
    jsonl: std::io::BufWriter<std::fs::File>,
    /// The running aggregate.
    pub aggregate: Aggregate,
    /// Aggregates per grid point.
    pub groups: BTreeMap<String, Aggregate>,
    /// Rows that failed.
    pub failures: Vec<Failure>,
}

impl ResultsWriter {
    /// Creates the files in `dir` (which is created if missing).
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let open = |name: &str| -> Result<std::io::BufWriter<std::fs::File>> {
            let path = dir.join(name);
            Ok(std::io::BufWriter::new(
                std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
            ))
        };
        let mut csv = open("runs.csv")?;
        writeln!(csv, "{CSV_HEADER}")?;
        Ok(Self {
            csv,
            jsonl: open("runs.jsonl")?,
            aggregate: Aggregate::default(),
            groups: BTreeMap::new(),
            failures: Vec::new(),
        })
    }

    /// Writes one row.
    pub fn write(&mut self, row: &Row) -> Result<()> {
        writeln!(self.csv, "{}", csv_line(row))?;
        serde_json::to_writer(&mut self.jsonl, row)?;
        writeln!(self.jsonl)?;
        self.aggregate.add(row);
        if !row.group.is_empty() {
            self.groups.entry(row.group.clone()).or_default().add(row);
        }
        if row.failed() {
            let reason =
                row.error.clone().or_else(|| row.summary.as_ref().and_then(|s| s.reason.clone())).unwrap_or_default();
            self.failures.push(Failure { run: row.run, seed: row.seed, reason });
        }
        Ok(())
    }

    /// Flushes the rows and writes the aggregate tables next to them: `aggregate.txt` (all
    /// runs, then each grid point) and `aggregate.md` (one markdown row per grid point).
    pub fn finish(mut self, dir: &Path) -> Result<(Aggregate, Vec<Failure>)> {
        self.csv.flush()?;
        self.jsonl.flush()?;
        let mut text = self.aggregate.table();
        let mut markdown = format!("{}\n", Aggregate::MARKDOWN_HEADER);
        for (group, aggregate) in &self.groups {
            let _ = write!(text, "\n{group}\n{}", aggregate.table());
            let _ = writeln!(markdown, "{}", aggregate.markdown_row(group));
        }
        if self.groups.is_empty() {
            let _ = writeln!(markdown, "{}", self.aggregate.markdown_row("all runs"));
        }
        std::fs::write(dir.join("aggregate.txt"), text)?;
        std::fs::write(dir.join("aggregate.md"), markdown)?;
        Ok((self.aggregate, self.failures))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_run_once() {
        for len in [0, 1, 7, 1000] {
            for n in 1..6 {
                let covered: Vec<usize> = (1..=n).flat_map(|k| shard_range(len, (k, n))).collect();
                assert_eq!(covered, (0..len).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn run_seeds_are_distinct_and_stable() {
        let seeds: std::collections::BTreeSet<u64> = (0..10_000).map(|i| run_seed(42, i)).collect();
        assert_eq!(seeds.len(), 10_000);
        assert_eq!(run_seed(42, 7), run_seed(42, 7));
        assert_ne!(run_seed(42, 7), run_seed(43, 7));
    }

    #[test]
    fn percentiles_interpolate() {
        let v = [4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(percentile(&v, 50.0), Some(3.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 95.0), Some(4.8));
    }
}
