//! The subcommands: one clap struct each, with a `run` method.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use nalgebra::Vector2;
use slung_sim::log::reading::TeamRows;
use slung_sim::log::recorder::TEAM_METADATA;
use slung_sim::log::state::STATE_COLUMNS;
use slung_sim::run::events::EventMessage;
use slung_sim::run::team::TeamSummary;
use slung_sim::{Outcome, Scenario};

use crate::error::{BadInput, BatchPartial, RunFailed, from_sim, read_log};
use crate::observers::{Interrupt, Progress};

/// The scenario `slung run` flies when given none: the paper's four-obstacle experiment.
pub const DEFAULT_SCENARIO: &str = include_str!("../../../scenarios/paper-exp3.toml");

fn load_scenario(path: Option<&Path>) -> Result<Scenario> {
    match path {
        Some(p) => Ok(Scenario::from_path(p).map_err(BadInput::from)?),
        None => Ok(Scenario::from_toml_named(DEFAULT_SCENARIO, "<embedded paper-exp3.toml>").map_err(BadInput::from)?),
    }
}

/// A scenario error after `--set`: one at an override names it as typed (`--set
/// load.mass=nan`), not as the library re-wrote its value.
fn at_typed_set(mut error: slung_sim::ScenarioError, typed: &[String]) -> BadInput {
    if let Some(assignment) = &error.assignment {
        let key_of = |text: &str| text.split_once('=').map(|(key, _)| key.trim().to_string());
        let key = key_of(assignment);
        let text = typed.iter().rev().find(|t| key_of(t) == key).map_or(assignment.as_str(), |t| t.trim());
        error.assignment = Some(format!("--set {text}"));
    }
    BadInput::from(error)
}

/// Writes `text` to `path` through a temporary file, so a crash never leaves half a file.
fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let temp = slung_sim::log::recorder::temporary_path(path);
    std::fs::write(&temp, text).map_err(|e| BadInput(format!("cannot write {}: {e}", path.display())))?;
    std::fs::rename(&temp, path).with_context(|| format!("cannot move {} into place", path.display()))
}

/// Checks that a file can be created at `path`, without leaving anything there.
fn check_writable(path: &Path) -> Result<()> {
    let temp = slung_sim::log::recorder::temporary_path(path);
    std::fs::File::create(&temp).map_err(|e| BadInput(format!("cannot write {}: {e}", path.display())))?;
    let _ = std::fs::remove_file(&temp);
    Ok(())
}

/// Run a scenario and print its mission summary.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML). Without one, the embedded `paper-exp3` runs.
    pub scenario: Option<PathBuf>,
    /// Write the MCAP log here.
    #[arg(short, long, value_name = "LOG.mcap")]
    pub output: Option<PathBuf>,
    /// Seed of the run's random streams (overrides the scenario's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Also write the summary as JSON here.
    #[arg(long, value_name = "OUT.json")]
    pub summary: Option<PathBuf>,
    /// Set a scenario key for this run (dotted, as in batch files): `--set
    /// mission.forward_speed=0.6 --set avoidance.kind=lattice_planner`. Validated again.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Serve a live view while the run flies: a Foxglove WebSocket server at ADDR:PORT
    /// (default 127.0.0.1:8765) with the log's topics and schemas. In Foxglove: Open
    /// connection → Foxglove WebSocket → ws://ADDR:PORT.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<std::net::SocketAddr>,
    /// With --live: simulated seconds per wall-clock second (1: real time), or `max`, as fast
    /// as it can.
    #[arg(long, value_name = "X|max", default_value = "1", value_parser = parse_speed, requires = "live")]
    pub speed: Speed,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// How fast a live run flies: a multiple of real time, or as fast as it can (`None`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Speed(pub Option<f64>);

fn parse_speed(text: &str) -> Result<Speed, String> {
    if text == "max" {
        return Ok(Speed(None));
    }
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(Speed(Some(x))),
        _ => Err(format!("`{text}`: a positive number (1 = real time) or `max`")),
    }
}

impl RunArgs {
    /// Runs; the outcome decides the exit code.
    pub fn run(&self) -> Result<()> {
        let scenario = load_scenario(self.scenario.as_deref())?;
        let assignments = self
            .overrides
            .iter()
            .map(|a| slung_sim::scenario::overrides::parse_assignment(a).map_err(|e| BadInput(format!("--set {e}"))))
            .collect::<Result<Vec<_>, _>>()?;
        let scenario = if assignments.is_empty() {
            scenario
        } else {
            scenario
                .with_overrides(assignments.iter().map(|(k, v)| (k.as_str(), v.clone())))
                .map_err(|e| at_typed_set(e, &self.overrides))?
        };
        let seed = self.seed.unwrap_or(scenario.seed());
        if let Some(path) = &self.summary {
            check_writable(path)?;
        }
        let interrupt = Arc::new(AtomicBool::new(false));
        {
            let flag = interrupt.clone();
            // A second Ctrl-C (or a failure to install the handler) falls back to the default.
            let _ = ctrlc::set_handler(move || {
                if flag.swap(true, Ordering::SeqCst) {
                    std::process::exit(130);
                }
            });
        }
        let mut stop = Interrupt(&interrupt);
        let mut progress = (!self.quiet && std::io::stderr().is_terminal() && scenario.timing().steps() > 200_000)
            .then(|| Progress::new(scenario.timing().steps()));
        let mut simulation = scenario.simulation().seed(seed).observer(&mut stop).observer(&mut progress);
        if let Some(path) = &self.output {
            simulation = simulation.log(path);
        }
        if let Some(address) = self.live {
            simulation = simulation.live(slung_sim::log::live::LiveSettings { address, speed: self.speed.0 });
            if !self.quiet {
                let pace = self.speed.0.map_or("as fast as it can".to_string(), |x| format!("{x}× real time"));
                eprintln!("live view: ws://{address} ({pace}); in Foxglove: Open connection → Foxglove WebSocket");
            }
        }
        let summary = simulation.run().map_err(from_sim)?;
        drop(progress);
        self.finish(summary)
    }

    /// Writes and prints `summary`; the run's outcome as the command's result.
    fn finish(&self, summary: slung_sim::Summary) -> anyhow::Result<()> {
        if let Some(path) = &self.summary {
            write_atomically(path, &(serde_json::to_string_pretty(&summary)? + "\n"))?;
        }
        if !self.quiet {
            println!("{}", summary.table());
            if self.output.is_none() && self.live.is_none() {
                println!("(no log written: add -o run.mcap to keep one)");
            }
        }
        match summary.outcome {
            Outcome::Delivered | Outcome::Completed => Ok(()),
            outcome => Err(RunFailed { outcome }.into()),
        }
    }
}

/// Validate a scenario without running it.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
}

impl CheckArgs {
    /// Validates and describes.
    pub fn run(&self) -> Result<()> {
        let s = load_scenario(Some(&self.scenario))?;
        let timing = s.timing();
        println!(
            "{}: ok — {} obstacles, {:.1} s at dt = {} s, controller every {:.4} s",
            s.name(),
            s.obstacles().len(),
            timing.duration,
            timing.physics_dt,
            timing.control_period
        );
        Ok(())
    }
}

/// Export a log's state as CSV (columns: `docs/log-format.md`), and a team's log's Foxglove
/// layout.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("output").required(true).multiple(true).args(["csv", "layout", "events"])))]
pub struct ExportArgs {
    /// The MCAP log.
    pub log: PathBuf,
    /// CSV file to write: a single vehicle's state columns, or a team's (`t`, `load_*`, and
    /// per vehicle `NAME_x` … `NAME_tension`).
    #[arg(long, value_name = "OUT.csv")]
    pub csv: Option<PathBuf>,
    /// A team's log: write a Foxglove layout for its vehicles here (a single vehicle's is
    /// docs/foxglove-layout.json).
    #[arg(long, value_name = "OUT.json")]
    pub layout: Option<PathBuf>,
    /// Also write the cable and ground events (`/slung/events`) as CSV here (a team's log adds
    /// a column `vehicle`: the name of the vehicle a per-vehicle event happened to).
    #[arg(long, value_name = "EVENTS.csv")]
    pub events: Option<PathBuf>,
}

impl ExportArgs {
    /// Writes the CSV.
    pub fn run(&self) -> Result<()> {
        let log = read_log(&self.log)?;
        let team = log.team_rows().map_err(BadInput::from)?;
        if let Some(path) = &self.events {
            let events = log.events().map_err(BadInput::from)?;
            let names = team.as_ref().map(TeamRows::names);
            let text = events_csv(&self.log, &events, names.as_deref())?;
            write_atomically(path, &text)?;
            eprintln!("wrote {} events to {}", events.len(), path.display());
        }
        if let Some(path) = &self.layout {
            let Some(team) = &team else {
                return Err(BadInput(format!(
                    "{}: --layout is for a team's log; a single vehicle's layout is docs/foxglove-layout.json",
                    self.log.display()
                ))
                .into());
            };
            let text = serde_json::to_string_pretty(&slung_sim::log::layout::team_layout(&team.names()))?;
            write_atomically(path, &text)?;
            eprintln!("wrote a layout for {} vehicles to {}", team.names().len(), path.display());
        }
        let Some(csv) = &self.csv else {
            return Ok(());
        };
        let (columns, rows): (Vec<String>, Vec<Vec<f64>>) = match team {
            Some(team) => (team.columns, team.rows),
            None => {
                let states = log.states().map_err(BadInput::from)?;
                let columns = STATE_COLUMNS.iter().map(|c| c.to_string()).collect();
                (columns, states.iter().map(|s| s.values().to_vec()).collect())
            }
        };
        let mut text = columns.join(",");
        text.push('\n');
        for row in &rows {
            let values: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            text.push_str(&values.join(","));
            text.push('\n');
        }
        write_atomically(csv, &text)?;
        eprintln!("wrote {} rows × {} columns to {}", rows.len(), columns.len(), csv.display());
        Ok(())
    }
}

/// The events as CSV, `t,event,impulse,closing_speed`; with a team's vehicles' `names`, a
/// column `vehicle` more: the name of the vehicle a per-vehicle event happened to, empty for
/// the load's. An event naming a vehicle the team does not have is a corrupt log.
fn events_csv(log: &Path, events: &[EventMessage], names: Option<&[String]>) -> Result<String, BadInput> {
    let mut text = String::from(if names.is_some() {
        "t,event,impulse,closing_speed,vehicle\n"
    } else {
        "t,event,impulse,closing_speed\n"
    });
    for e in events {
        text.push_str(&format!("{},{},{},{}", e.t, e.event.as_str(), e.impulse, e.closing_speed));
        if let Some(names) = names {
            let name = match e.vehicle {
                None => "",
                Some(i) => names.get(i).ok_or_else(|| {
                    BadInput(format!(
                        "{}: the {} event at t = {} s is of vehicle {i}, and the team has {} ({})",
                        log.display(),
                        e.event.as_str(),
                        e.t,
                        names.len(),
                        names.join(", ")
                    ))
                })?,
            };
            text.push(',');
            text.push_str(name);
        }
        text.push('\n');
    }
    Ok(text)
}

/// Show what a log holds.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The MCAP log.
    pub log: PathBuf,
}

impl InspectArgs {
    /// Prints topics, counts, duration, the scenario and the outcome; for a team's log, its
    /// vehicles and what each did.
    pub fn run(&self) -> Result<()> {
        let log = read_log(&self.log)?;
        let names = log.team_rows().map_err(BadInput::from)?.map(|team| team.names());
        let summary = log.summary();
        if let Some(stats) = &summary.stats {
            println!(
                "{}: {}{} messages, {:.3} s of simulated time",
                self.log.display(),
                if names.is_some() { "a team's log, " } else { "" },
                stats.message_count,
                (stats.message_end_time.saturating_sub(stats.message_start_time)) as f64 * 1e-9
            );
            let mut channels: Vec<_> = summary.channels.values().collect();
            channels.sort_by_key(|c| c.id);
            for channel in channels {
                let count = stats.channel_message_counts.get(&channel.id).copied().unwrap_or(0);
                let schema = channel.schema.as_ref().map_or("-".to_string(), |s| s.name.clone());
                println!("  {:<14} {:>8} messages  {} ({})", channel.topic, count, schema, channel.message_encoding);
            }
        }
        for index in &summary.metadata_indexes {
            let record = mcap::read::metadata(log.bytes(), index)?;
            match record.name.as_str() {
                "scenario" => println!(
                    "scenario: {} (seed {}), {} lines of TOML embedded",
                    record.metadata.get("name").map_or("?", String::as_str),
                    record.metadata.get("seed").map_or("?", String::as_str),
                    record.metadata.get("toml").map_or(0, |t| t.lines().count())
                ),
                "summary" => {
                    println!("outcome: {}", record.metadata.get("outcome").map_or("?", String::as_str));
                    if let Some(reason) = record.metadata.get("reason").filter(|r| r.as_str() != "null") {
                        println!("reason: {reason}");
                    }
                    if let Some(team) = record.metadata.get("team") {
                        print_team_summary(team);
                    }
                }
                TEAM_METADATA => match &names {
                    Some(names) => println!("team: {} vehicles: {}", names.len(), names.join(", ")),
                    None => println!("metadata: {TEAM_METADATA}"),
                },
                other => println!("metadata: {other}"),
            }
        }
        for index in &summary.attachment_indexes {
            println!("attachment: {} ({}, {} bytes)", index.name, index.media_type, index.data_size);
        }
        Ok(())
    }
}

/// Prints what each vehicle of a team did, from the summary's `team` (JSON text).
fn print_team_summary(json: &str) {
    let team: TeamSummary = match serde_json::from_str(json) {
        Ok(team) => team,
        Err(e) => return println!("team: {json} (not a team's summary: {e})"),
    };
    for v in &team.vehicles {
        println!(
            "  {}: tension {:.3} to {:.3} N, slack {:.3} s, peak tilt {:.2}°, rotors saturated {:.3} s",
            v.name, v.min_tension_n, v.max_tension_n, v.slack_s, v.peak_tilt_deg, v.rotor_saturation_s
        );
    }
    if let (Some([a, b]), Some(distance)) = (&team.closest_pair, team.min_vehicle_distance_m) {
        println!("  closest vehicles: {a} and {b}, {distance:.3} m apart");
    }
    println!("  peak load tracking error: {:.4} m", team.peak_load_tracking_error_m);
}

/// Recover the complete chunks of an unfinished log.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The unfinished log (`LOG.mcap.PID.tmp`, left by a run that was killed).
    pub log: PathBuf,
    /// The complete log to write.
    #[arg(short, long, value_name = "OUT.mcap")]
    pub output: PathBuf,
}

impl RecoverArgs {
    /// Copies every complete, intact chunk and says what was lost.
    pub fn run(&self) -> Result<()> {
        let r = slung_sim::recover(&self.log, &self.output).map_err(BadInput::from)?;
        eprintln!(
            "recovered {} chunks, {} messages up to t = {:.3} s into {}; lost about {} bytes after them",
            r.chunks,
            r.messages,
            r.last_time_s,
            self.output.display(),
            r.bytes_lost
        );
        Ok(())
    }
}

/// Write a forest scenario: seeded random trunks over an area.
#[derive(Debug, Args)]
pub struct ForestArgs {
    /// Scenario file to write.
    #[arg(short, long, value_name = "SCENARIO.toml")]
    pub output: PathBuf,
    /// Seed of the trunk positions and sizes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Length of the forest along x, m.
    #[arg(long, default_value_t = 100.0)]
    pub length: f64,
    /// Width of the forest along y, m.
    #[arg(long, default_value_t = 20.0)]
    pub width: f64,
    /// Trunks per hectare.
    #[arg(long, default_value_t = 400.0)]
    pub density: f64,
    /// Mean trunk diameter, m.
    #[arg(long, default_value_t = 0.25)]
    pub diameter_mean: f64,
    /// Standard deviation of the diameter, m.
    #[arg(long, default_value_t = 0.08)]
    pub diameter_std: f64,
    /// Smallest gap between trunk surfaces, m.
    #[arg(long, default_value_t = 1.0)]
    pub min_gap: f64,
    /// Forward speed of the mission, m/s.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Write the trunks as explicit `[[obstacles]]` instead of a seeded `[forest]` block.
    #[arg(long)]
    pub explicit: bool,
}

impl ForestArgs {
    /// Writes the scenario.
    pub fn run(&self) -> Result<()> {
        if !(self.speed.is_finite() && self.speed > 0.0) {
            bail!(BadInput("--speed must be finite and > 0".into()));
        }
        let (half_width, margin) = (0.5 * self.width, 3.0);
        let start = Vector2::new(-margin, 0.0);
        let target = Vector2::new(self.length + margin, 0.0);
        let spec = slung_avoidance::ForestSpec {
            seed: self.seed,
            area_min: Vector2::new(0.0, -half_width),
            area_max: Vector2::new(self.length, half_width),
            density_per_ha: self.density,
            diameter_mean: self.diameter_mean,
            diameter_std: self.diameter_std,
            diameter_min: (0.3 * self.diameter_mean).max(0.02),
            diameter_max: 3.0 * self.diameter_mean,
            min_gap: self.min_gap,
            height: 15.0,
            keep_clear: vec![start, target],
            keep_clear_radius: 2.0,
        };
        let trunks = spec.generate().map_err(|e| BadInput(e.to_string()))?;
        let mut text = format!(
            "# Generated by `slung forest --seed {} --length {} --width {} --density {}`.\n\
             name = \"forest-{}\"\n\
             description = \"{} trunks over {} m x {} m ({} per ha), flown at {} m/s.\"\n\
             seed = 0\n\n\
             [mission]\nstart = [{:?}, 0.0]\ntarget = [{:?}, 0.0]\ncruise_height = 1.5\nforward_speed = {:?}\nforward_acceleration = 0.5\n\n\
             [load]\nmass = 0.05\ncable_length = 0.505\n\n\
             [avoidance]\nkind = \"anticipating\"\n\n\
             [log]\nrate_hz = 50.0\nscene_rate_hz = 10.0\n",
            self.seed,
            self.length,
            self.width,
            self.density,
            self.seed,
            trunks.len(),
            self.length,
            self.width,
            self.density,
            self.speed,
            start.x,
            target.x,
            self.speed
        );
        if self.explicit {
            for t in &trunks {
                if let slung_avoidance::Obstacle::Trunk(t) = t {
                    text.push_str(&format!(
                        "\n[[obstacles]]\nshape = \"trunk\"\ncentre = [{:?}, {:?}]\nradius = {:?}\nheight = {:?}\n",
                        t.centre.x, t.centre.y, t.radius, t.height
                    ));
                }
            }
        } else {
            text.push_str(&format!("\n[forest]\n{}", toml::to_string(&spec)?));
        }
        write_atomically(&self.output, &text)?;
        eprintln!("wrote {} trunks to {}", trunks.len(), self.output.display());
        Ok(())
    }
}

fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let (k, n) = text.split_once('/').ok_or("expected K/N, e.g. 3/8")?;
    let (k, n): (usize, usize) =
        (k.trim().parse().map_err(|_| "K is not a number")?, n.trim().parse().map_err(|_| "N is not a number")?);
    if n == 0 || k == 0 || k > n {
        return Err(format!("need 1 <= K <= N, got {k}/{n}"));
    }
    Ok((k, n))
}

/// Run a batch of scenario variations in parallel.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Batch specification (TOML): base scenario, grid, random draws.
    pub spec: PathBuf,
    /// Directory for runs.csv, runs.jsonl, aggregate.txt (and logs/).
    #[arg(short, long, value_name = "DIR", default_value = "batch-results")]
    pub output: PathBuf,
    /// Run only the K-th of N disjoint slices (for job arrays across machines).
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

fn print_failures(failures: &[crate::batch::Failure]) {
    for f in failures.iter().take(20) {
        eprintln!("run {} (seed {}) failed: {}", f.run, f.seed, f.reason);
    }
    if failures.len() > 20 {
        eprintln!("… and {} more (see runs.csv)", failures.len() - 20);
    }
}

impl BatchArgs {
    /// Runs the batch.
    pub fn run(&self) -> Result<()> {
        let batch = slung_sim::Batch::load(&self.spec).map_err(BadInput::from)?;
        let range = crate::batch::shard_range(batch.len(), self.shard.unwrap_or((1, 1)));
        let writer = crate::batch::ResultsWriter::create(&self.output).map_err(|e| BadInput(format!("{e:#}")))?;
        let log_dir = batch.spec.logs.then(|| self.output.join("logs"));
        if let Some(dir) = &log_dir {
            std::fs::create_dir_all(dir).map_err(|e| BadInput(format!("cannot create {}: {e}", dir.display())))?;
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(self.threads.unwrap_or(0)).build()?;
        let progress = (!self.quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::new(range.len() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {per_sec}, ETA {eta}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar
        });
        let mut writer = writer;
        let done = || {
            if let Some(bar) = &progress {
                bar.inc(1);
            }
        };
        pool.install(|| batch.run_range(range.clone(), log_dir.as_deref(), &done, |row| writer.write(&row)))?;
        if let Some(bar) = &progress {
            bar.finish_and_clear();
        }
        let (aggregate, failures) = writer.finish(&self.output)?;
        if !self.quiet {
            println!("{}", aggregate.table());
        }
        print_failures(&failures);
        if failures.is_empty() {
            Ok(())
        } else {
            Err(BatchPartial { failed: failures.len(), total: range.len() }.into())
        }
    }
}

/// Combine the results of batch shards into the table a single-machine run gives.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Shard result directories (each holding runs.jsonl).
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Directory for the merged runs.csv, runs.jsonl, aggregate.txt.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Print nothing but errors (the failed runs).
    #[arg(short, long)]
    pub quiet: bool,
}

impl MergeArgs {
    /// Merges: shards hold contiguous runs, so ordering them by their first run streams rows
    /// in order without holding them all.
    pub fn run(&self) -> Result<()> {
        use std::io::BufRead;
        let first_run = |dir: &Path| -> Result<usize> {
            let path = dir.join("runs.jsonl");
            let file =
                std::fs::File::open(&path).map_err(|e| BadInput(format!("cannot read {}: {e}", path.display())))?;
            let line = std::io::BufReader::new(file).lines().next().transpose()?.unwrap_or_default();
            if line.is_empty() {
                return Ok(usize::MAX);
            }
            let row: slung_sim::Row =
                serde_json::from_str(&line).map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
            Ok(row.run)
        };
        let mut shards: Vec<(usize, &PathBuf)> =
            self.shards.iter().map(|d| first_run(d).map(|r| (r, d))).collect::<Result<_>>()?;
        shards.sort_by_key(|(first, _)| *first);
        let mut writer = crate::batch::ResultsWriter::create(&self.output).map_err(|e| BadInput(format!("{e:#}")))?;
        let mut next = 0usize;
        for (_, dir) in shards {
            let path = dir.join("runs.jsonl");
            for line in std::io::BufReader::new(std::fs::File::open(&path)?).lines() {
                let row: slung_sim::Row =
                    serde_json::from_str(&line?).map_err(|e| BadInput(format!("{}: {e}", path.display())))?;
                if row.run != next {
                    bail!(BadInput(format!(
                        "{}: expected run {next}, found run {} (missing or overlapping shard)",
                        path.display(),
                        row.run
                    )));
                }
                writer.write(&row)?;
                next += 1;
            }
        }
        let (aggregate, failures) = writer.finish(&self.output)?;
        if !self.quiet {
            println!("{}", aggregate.table());
        }
        print_failures(&failures);
        Ok(())
    }
}

/// Draw the paper's kinds of figure from a log (SVG and PNG).
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The MCAP log.
    pub log: PathBuf,
    /// Directory for the figures.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

impl PlotArgs {
    /// Writes top view, positions, load angles, speed/clearance/rotor forces (a team's: top
    /// view, heights, load tracking, tilt, clearances, a tension per cable).
    pub fn run(&self) -> Result<()> {
        let run = crate::plot::LoggedRun::read(&self.log)?;
        let files = crate::plot::plot_run(&run, &self.output)?;
        eprintln!("wrote {} figures to {}", files.len(), self.output.display());
        Ok(())
    }
}

/// Overlay several runs in one set of figures.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The MCAP logs (the first one's obstacles are drawn): all single vehicles' or all teams'.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Directory for the figures.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Show only the stretch of the top view with x from FROM to TO (m), e.g. `--window 40,50`.
    #[arg(long, value_name = "FROM,TO", value_parser = parse_window)]
    pub window: Option<(f64, f64)>,
}

/// `FROM,TO` with FROM < TO, both finite (m).
fn parse_window(text: &str) -> std::result::Result<(f64, f64), String> {
    let (from, to) = text.split_once(',').ok_or("expected FROM,TO (two numbers, m)")?;
    let number = |t: &str| t.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    match (number(from), number(to)) {
        (Some(from), Some(to)) if from < to => Ok((from, to)),
        _ => Err(format!("expected FROM,TO with FROM < TO in m, got `{text}`")),
    }
}

impl CompareArgs {
    /// Writes the overlays.
    pub fn run(&self) -> Result<()> {
        let runs = self.logs.iter().map(|p| crate::plot::LoggedRun::read(p)).collect::<Result<Vec<_>>>()?;
        let files = crate::plot::plot_comparison(&runs, &self.output, self.window)?;
        eprintln!("wrote {} figures to {}", files.len(), self.output.display());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use slung_sim::run::events::EventKind;

    use super::*;

    fn event(t: f64, event: EventKind, vehicle: Option<usize>) -> EventMessage {
        EventMessage { t, event, impulse: 0.0, closing_speed: 0.0, vehicle }
    }

    /// A team's events CSV names each per-vehicle event's vehicle and leaves the load's empty;
    /// one vehicle's has no such column; an event of a vehicle the team does not have is bad
    /// input naming the log and the team.
    #[test]
    fn a_teams_events_name_their_vehicle_and_the_loads_none() {
        let log = Path::new("team.mcap");
        let events = [
            event(0.5, EventKind::Slack, Some(1)),
            event(2.25, EventKind::LoadTouchDown, None),
            event(3.0, EventKind::Taut, Some(0)),
        ];
        let names = ["front".to_string(), "back".to_string()];
        let team = events_csv(log, &events, Some(&names)).unwrap();
        assert_eq!(
            team,
            "t,event,impulse,closing_speed,vehicle\n0.5,slack,0,0,back\n2.25,load_touch_down,0,0,\n3,taut,0,0,front\n"
        );
        let single = events_csv(log, &events[1..2], None).unwrap();
        assert_eq!(single, "t,event,impulse,closing_speed\n2.25,load_touch_down,0,0\n");
        let e = events_csv(log, &[event(1.0, EventKind::Jerk, Some(2))], Some(&names)).unwrap_err().0;
        assert!(e.starts_with("team.mcap: ") && e.contains("vehicle 2") && e.contains("front, back"), "{e}");
    }
}
