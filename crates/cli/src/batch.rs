//! Batch results: one CSV and JSON line per run, aggregate tables (all runs and per grid
//! point), shards of a batch for job arrays, and their merge. Running the batch itself is the
//! library's ([`slung_sim::Batch`]).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use slung_avoidance::Touched;
use slung_sim::Row;

/// The K-th of N disjoint slices of `0..len` (K from 1), as a range.
pub fn shard_range(len: usize, shard: (usize, usize)) -> std::ops::Range<usize> {
    let (k, n) = shard;
    let start = len * (k - 1) / n;
    let end = len * k / n;
    start..end
}

/// CSV header of the rows.
pub const CSV_HEADER: &str = "run,seed,group,outcome,error,time_to_target_s,forward_speed_loss,min_clearance_vehicle,\
min_clearance_load,min_clearance_cable,peak_swing_deg,rms_swing_deg,swing_settled_5deg_s,swing_settled_2deg_s,\
peak_tilt_deg,rotor_saturation_s,final_distance_to_target,slack_events,jerks,peak_jerk_impulse,peak_tension,lift_off_s,set_down_s,\
set_down_distance_to_target,contact_time_s,contact_body,contact_with,swing_at_contact_deg,mean_forward_speed,planner_blocked_replans,\
planner_slowest_rate,release_s,vehicle_height_excursion_m,vehicle_settle_s,detection_delay_s,landing_error_m,landing_speed_mps,\
min_vehicle_distance_m,peak_load_tracking_error_m,parameters";

fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text.to_string() }
}

/// One CSV line for a row.
pub fn csv_line(row: &Row) -> String {
    let o = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let s = row.summary.as_ref();
    let cable = s.and_then(|s| s.cable.as_ref());
    let contact = s.and_then(|s| s.contact.first_contact);
    let release = s.and_then(|s| s.release.as_ref());
    let team = s.and_then(|s| s.team.as_ref());
    let parameters: Vec<String> = row.parameters.iter().map(|(k, v)| format!("{k}={v}")).collect();
    [
        row.run.to_string(),
        row.seed.to_string(),
        csv_field(&row.group),
        s.map_or("error".into(), |s| s.outcome.as_str().to_string()),
        // The error that stopped the run, or the reason a run diverged (as in runs.jsonl).
        csv_field(&row.failure_reason().unwrap_or_default()),
        o(s.and_then(|s| s.mission.time_to_target_s)),
        o(s.and_then(|s| s.mission.forward_speed_loss)),
        o(s.and_then(|s| s.clearance.min_clearance_vehicle)),
        o(s.and_then(|s| s.clearance.min_clearance_load)),
        o(s.and_then(|s| s.clearance.min_clearance_cable)),
        o(s.map(|s| s.motion.peak_swing_deg)),
        o(s.map(|s| s.motion.rms_swing_deg)),
        o(s.and_then(|s| s.motion.swing_settled_5deg_s)),
        o(s.and_then(|s| s.motion.swing_settled_2deg_s)),
        o(s.map(|s| s.motion.peak_tilt_deg)),
        o(s.map(|s| s.motion.rotor_saturation_s)),
        o(s.and_then(|s| s.final_distance_to_target)),
        // Slack cable and ground: empty for runs whose model has neither.
        o(cable.map(|c| f64::from(c.slack_events))),
        o(cable.map(|c| f64::from(c.jerks))),
        o(cable.map(|c| c.peak_jerk_impulse)),
        o(cable.map(|c| c.peak_tension)),
        o(cable.and_then(|c| c.lift_off_s)),
        o(cable.and_then(|c| c.set_down_s)),
        o(cable.and_then(|c| c.set_down_distance_to_target)),
        // The first contact: when, which body, with what (an obstacle by its index in the
        // scenario, or the ground), and the swing then.
        o(contact.map(|c| c.time)),
        contact.map_or(String::new(), |c| format!("{:?}", c.body).to_lowercase()),
        contact.map_or(String::new(), |c| match c.touched {
            Touched::Obstacle(i) => format!("obstacle {i}"),
            Touched::Ground => "ground".into(),
            Touched::Vehicle(i) => format!("vehicle {i}"),
        }),
        o(s.and_then(|s| s.contact.swing_at_contact_deg)),
        o(s.and_then(|s| s.mission.mean_forward_speed)),
        // The lattice planner: empty for runs flown without it.
        o(s.and_then(|s| s.planner).map(|p| p.blocked_replans as f64)),
        o(s.and_then(|s| s.planner).map(|p| p.slowest_rate)),
        // The release: empty for runs that carry their load throughout.
        o(release.and_then(|r| r.time_s)),
        o(release.and_then(|r| r.vehicle_height_excursion_m)),
        o(release.and_then(|r| r.vehicle_settle_s)),
        o(release.and_then(|r| r.detection_delay_s)),
        o(release.and_then(|r| r.landing_error_m)),
        o(release.and_then(|r| r.landing_speed_mps)),
        // A team: empty for one vehicle (and the closest pair for a team of one).
        o(team.and_then(|t| t.min_vehicle_distance_m)),
        o(team.map(|t| t.peak_load_tracking_error_m)),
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
    #[serde(default)]
    landing_error: Vec<f64>,
    #[serde(default)]
    height_excursion: Vec<f64>,
}

/// The `p`-th percentile of `values`, interpolated between the closest ranks (`None` when
/// empty): the aggregate tables' percentiles.
pub fn percentile(values: &[f64], p: f64) -> Option<f64> {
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
            self.time_to_target.extend(s.mission.time_to_target_s);
            self.clearance.extend(s.clearance.min_clearance_vehicle);
            self.clearance_load.extend(s.clearance.min_clearance_load);
            self.clearance_cable.extend(s.clearance.min_clearance_cable);
            self.peak_swing.push(s.motion.peak_swing_deg);
            self.speed_loss.extend(s.mission.forward_speed_loss);
            if let Some(r) = &s.release {
                self.landing_error.extend(r.landing_error_m);
                self.height_excursion.extend(r.vehicle_height_excursion_m);
            }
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
        let mut rows: Vec<(&str, &[f64], f64)> = vec![
            ("time to target (s)", &self.time_to_target, 1.0),
            ("min clearance vehicle (m)", &self.clearance, 1.0),
            ("peak swing (deg)", &self.peak_swing, 1.0),
            ("forward speed loss (%)", &self.speed_loss, 100.0),
        ];
        // The release's rows only for batches that release.
        if !self.height_excursion.is_empty() {
            rows.push(("landing error (m)", &self.landing_error, 1.0));
            rows.push(("height excursion (m)", &self.height_excursion, 1.0));
        }
        for (name, values, scale) in rows {
            let cell = |p| percentile(values, p).map_or("—".to_string(), |v| format!("{:.3}", v * scale));
            let _ = writeln!(out, "  {:<28} {:>9} {:>9} {:>9}", name, cell(5.0), cell(50.0), cell(95.0));
        }
        out
    }
}

/// A run that failed: could not run, or diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Run index.
    pub run: usize,
    /// Its seed, to rerun it alone.
    pub seed: u64,
    /// The error that stopped it, or the divergence the summary reports.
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
            let reason = row.failure_reason().unwrap_or_default();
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
    fn percentiles_interpolate() {
        let v = [4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(percentile(&v, 50.0), Some(3.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 95.0), Some(4.8));
    }
}
