//! Batches: one base scenario, a grid and/or random draws of its parameters, many runs in
//! parallel, one row of mission metrics per run, and an aggregate table.
//!
//! Run i is replicate r = i mod `runs_per_point` of its grid point, and its seed derives from
//! (batch seed, r) alone. Every grid point therefore flies the same forests, noise and random
//! draws (common random numbers: a paired comparison), and results do not depend on the thread
//! count, the run order or the shard a run lands in. Rows are written in run-index
//! order as chunks complete; no trajectory is kept, so memory stays flat as batches grow.
//!
//! The spec format is the library's (the CLI, the Python package and a user's own code run the
//! same batches with the same results); the CLI adds the results files, shards and merge.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::ScenarioError;
use crate::run::outcome::Outcome;
use crate::run::seeds::{Stream, derive, stream_seed};
use crate::run::summary::Summary;
use crate::scenario::Scenario;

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
    /// Named points, each a set of dotted keys and values (`[[point]]`): for comparisons that
    /// are not a product of values, such as a ladder adding one change at a time. Every point
    /// is flown with every grid combination; rows name it as `point`.
    #[serde(default, rename = "point")]
    pub points: Vec<Point>,
    /// Write one MCAP log per run into `logs/` of the results directory.
    #[serde(default)]
    pub logs: bool,
}

fn one() -> usize {
    1
}

/// A named point of a batch: the scenario keys it sets.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// Name, unique in the spec (the rows' `point` parameter).
    pub name: String,
    /// Dotted scenario keys and their values.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

/// The parameter that names a row's `[[point]]`.
pub const POINT: &str = "point";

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

    /// Why a failed row failed: the error that stopped it, or the divergence its summary
    /// reports. `None` for a row that did not fail (a collision is an outcome, not a failure).
    pub fn failure_reason(&self) -> Option<String> {
        if !self.failed() {
            return None;
        }
        self.error.clone().or_else(|| self.summary.as_ref().and_then(|s| s.reason.clone()))
    }
}

/// A loaded batch: the spec and the base scenario's TOML.
pub struct Batch {
    /// The specification as read (base, seed, grid, random draws).
    pub spec: BatchSpec,
    base_text: String,
    base_name: String,
    grid_keys: Vec<String>,
    grid_sizes: Vec<usize>,
}

impl Batch {
    /// Reads a spec and its base scenario (which must itself be valid).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::unreadable(&file, &e))?;
        let spec: BatchSpec = toml::from_str(&text).map_err(|e| {
            ScenarioError::at(&file, &text, e.span().unwrap_or(0..0).start, None, e.message().trim().to_string())
        })?;
        let fail = |table: &str, key: String, message: &str| {
            let offset = crate::location::span_of(&text, table).unwrap_or(0..0).start;
            ScenarioError::at(&file, &text, offset, Some(key), message.to_string())
        };
        if spec.runs_per_point == 0 {
            return Err(fail("runs_per_point", "runs_per_point".into(), "must be at least 1"));
        }
        for (key, values) in &spec.grid {
            if values.is_empty() {
                return Err(fail("grid", format!("grid.{key}"), "needs at least one value"));
            }
        }
        for (key, draw) in &spec.random {
            let bad = match draw {
                Draw::Uniform([a, b]) => !(a.is_finite() && b.is_finite() && a <= b),
                Draw::Normal([m, s]) => !(m.is_finite() && s.is_finite() && *s >= 0.0),
                Draw::Choice(v) => v.is_empty(),
            };
            if bad {
                return Err(fail("random", format!("random.{key}"), "invalid distribution"));
            }
        }
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.base);
        let base = Scenario::from_path(&base_path)?;
        for (i, point) in spec.points.iter().enumerate() {
            if point.name.is_empty() || spec.points[..i].iter().any(|p| p.name == point.name) {
                return Err(fail("point", format!("point[{i}].name"), "needs a name of its own"));
            }
            // Each point's keys must make a valid scenario of the base.
            if let Err(e) = base.with_overrides(point.set.iter().map(|(k, v)| (k.as_str(), v.clone()))) {
                let key =
                    e.key.clone().map_or(format!("point.{}", point.name), |k| format!("point.{}.{k}", point.name));
                return Err(fail("point", key, &e.message));
            }
        }
        let grid_keys: Vec<String> = spec.grid.keys().cloned().collect();
        let grid_sizes = spec.grid.values().map(Vec::len).collect();
        Ok(Self { spec, base_text: base.source.clone(), base_name: base.name.clone(), grid_keys, grid_sizes })
    }

    /// Number of runs in the whole batch.
    pub fn len(&self) -> usize {
        self.spec.points.len().max(1) * self.grid_sizes.iter().product::<usize>() * self.spec.runs_per_point
    }

    /// True when the batch has no runs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn group_of(&self, parameters: &BTreeMap<String, toml::Value>) -> String {
        let point = parameters.get(POINT).map(|p| format!("{POINT}={p}"));
        let grid = self.grid_keys.iter().map(|k| format!("{k}={}", parameters[k]));
        point.into_iter().chain(grid).collect::<Vec<_>>().join(";")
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
        let seed = derive(self.spec.seed, index % self.spec.runs_per_point);
        let mut parameters = BTreeMap::new();
        let mut point = index / self.spec.runs_per_point;
        for (key, size) in self.grid_keys.iter().zip(&self.grid_sizes).rev() {
            parameters.insert(key.clone(), self.spec.grid[key][point % size].clone());
            point /= size;
        }
        // What is left is the named point (points outermost).
        if let Some(named) = self.spec.points.get(point) {
            parameters.insert(POINT.to_string(), toml::Value::String(named.name.clone()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(seed, Stream::Draws));
        for (key, draw) in &self.spec.random {
            let value = match draw {
                Draw::Uniform([a, b]) => toml::Value::Float(if a == b { *a } else { rng.random_range(*a..=*b) }),
                Draw::Normal([m, s]) => match slung_math::normal::Normal::new(*m, *s) {
                    Some(n) => toml::Value::Float(n.sample(&mut rng)),
                    None => return (seed, parameters, Some(format!("normal draw of `{key}`: mean {m}, std {s}"))),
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
        crate::scenario::overrides::set(&mut table, "seed", toml::Value::Integer(0))?;
        if table.contains_key("forest") {
            let forest_seed = stream_seed(seed, Stream::Forest);
            // Cannot fail: forest seeds are shifted to fit in an i64.
            let forest_seed = i64::try_from(forest_seed).map_err(|e| e.to_string())?;
            crate::scenario::overrides::set(&mut table, "forest.seed", toml::Value::Integer(forest_seed))?;
        }
        let named = parameters
            .get(POINT)
            .and_then(|name| self.spec.points.iter().find(|p| Some(p.name.as_str()) == name.as_str()));
        let set = |table: &mut toml::Table, key: &str, value: &toml::Value| {
            crate::scenario::overrides::set(table, key, value.clone()).map_err(|e| format!("`{key}`: {e}"))
        };
        for (key, value) in named.iter().flat_map(|p| &p.set) {
            set(&mut table, key, value)?;
        }
        for (key, value) in parameters.iter().filter(|(k, _)| k.as_str() != POINT) {
            set(&mut table, key, value)?;
        }
        let text = toml::to_string(&table).map_err(|e| e.to_string())?;
        let scenario =
            Scenario::from_toml_named(&text, &format!("{} run {index}", self.base_name)).map_err(|e| e.to_string())?;
        Ok(scenario.with_seed(seed))
    }

    /// Runs `index`, logging into `log_dir` when asked.
    pub fn run_one(&self, index: usize, log_dir: Option<&Path>) -> Row {
        let (seed, parameters, scenario) = self.scenario(index);
        let group = self.group_of(&parameters);
        let outcome = scenario.and_then(|scenario| {
            let simulation = scenario.simulation().seed(seed);
            let simulation = match log_dir {
                Some(dir) => simulation.log(dir.join(format!("run-{index:06}.mcap"))),
                None => simulation,
            };
            simulation.run().map_err(|e| e.to_string())
        });
        match outcome {
            Ok(summary) => Row { run: index, seed, group, parameters, summary: Some(summary), error: None },
            Err(error) => Row { run: index, seed, group, parameters, summary: None, error: Some(error) },
        }
    }

    /// Runs the rows of `range` on the current rayon pool (install one to choose the thread
    /// count), in chunks, handing each finished row to `sink` in index order and calling
    /// `done` from the worker as each run ends (for progress). Rows do not depend on the
    /// thread count or the order in which runs finish.
    pub fn run_range<E>(
        &self,
        range: std::ops::Range<usize>,
        log_dir: Option<&Path>,
        done: &(dyn Fn() + Sync),
        mut sink: impl FnMut(Row) -> Result<(), E>,
    ) -> Result<(), E> {
        // Enough runs in flight to keep every thread busy, few enough to hold only a chunk.
        const CHUNK: usize = 256;
        let mut start = range.start;
        while start < range.end {
            let end = (start + CHUNK).min(range.end);
            let rows: Vec<Row> = (start..end)
                .into_par_iter()
                .map(|i| {
                    let row = self.run_one(i, log_dir);
                    done();
                    row
                })
                .collect();
            for row in rows {
                sink(row)?;
            }
            start = end;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(dir: &Path, spec: &str) -> Result<Batch, ScenarioError> {
        std::fs::write(
            dir.join("base.toml"),
            "name = \"base\"\nduration_s = 0.05\n[hover]\nposition = [0.0, 0.0, 1.5]\n",
        )
        .unwrap();
        std::fs::write(dir.join("spec.toml"), spec).unwrap();
        Batch::load(&dir.join("spec.toml"))
    }

    #[test]
    fn grid_points_share_replicate_seeds_and_draws_stay_in_range() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "base = \"base.toml\"\nseed = 5\nruns_per_point = 3\n[grid]\n\"load.mass\" = [0.04, 0.06]\n\
                    [random]\n\"sensor.position_std\" = { uniform = [0.001, 0.002] }\n";
        let batch = batch(dir.path(), spec).unwrap();
        assert_eq!(batch.len(), 6);
        let draws: Vec<_> = (0..6).map(|i| batch.draw(i)).collect();
        for r in 0..3 {
            // Replicate r of both grid points: same seed, same random draw (paired runs).
            assert_eq!(draws[r].0, draws[r + 3].0);
            assert_eq!(draws[r].1["sensor.position_std"], draws[r + 3].1["sensor.position_std"]);
            assert_ne!(draws[r].1["load.mass"], draws[r + 3].1["load.mass"]);
            let std = draws[r].1["sensor.position_std"].as_float().unwrap();
            assert!((0.001..=0.002).contains(&std));
        }
        assert_ne!(draws[0].0, draws[1].0);
        let (seed, _, scenario) = batch.scenario(4);
        let scenario = scenario.unwrap();
        assert_eq!((scenario.seed(), scenario.params().load.mass), (seed, 0.06));
    }

    #[test]
    fn named_points_are_outermost_and_set_their_keys_under_the_grid() {
        let dir = tempfile::tempdir().unwrap();
        let spec = "base = \"base.toml\"\nruns_per_point = 2\n[grid]\n\"load.mass\" = [0.04, 0.06]\n\
                    [[point]]\nname = \"light\"\nset = { \"load.cable_length\" = 0.5 }\n\
                    [[point]]\nname = \"long\"\nset = { \"load.cable_length\" = 1.2, \"load.mass\" = 0.08 }\n";
        let ladder = batch(dir.path(), spec).unwrap();
        assert_eq!(ladder.len(), 2 * 2 * 2);
        let built: Vec<(String, f64, f64)> = (0..ladder.len())
            .map(|i| {
                let (_, parameters, scenario) = ladder.scenario(i);
                let load = scenario.unwrap().params().load.clone();
                (parameters[POINT].as_str().unwrap().to_string(), load.cable_length, load.mass)
            })
            .collect();
        // Points outermost, then the grid, then replicates; the grid's value wins over the
        // point's for a key both set.
        assert_eq!(built[0], ("light".to_string(), 0.5, 0.04));
        assert_eq!(built[3], ("light".to_string(), 0.5, 0.06));
        assert_eq!(built[4], ("long".to_string(), 1.2, 0.04));
        assert_eq!(ladder.run_one(5, None).group, "point=\"long\";load.mass=0.04");
        // A point with a bad key or a repeated name is refused when the spec is loaded.
        let bad = batch(dir.path(), "base = \"base.toml\"\n[[point]]\nname = \"a\"\nset = { \"load.mass\" = -1.0 }\n");
        assert_eq!(bad.err().unwrap().key.as_deref(), Some("point.a.load.mass"));
        let twice = "base = \"base.toml\"\n[[point]]\nname = \"a\"\n[[point]]\nname = \"a\"\n";
        assert_eq!(batch(dir.path(), twice).err().unwrap().key.as_deref(), Some("point[1].name"));
    }

    #[test]
    fn bad_specs_name_the_key_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let error = batch(dir.path(), "base = \"base.toml\"\nruns_per_point = 0\n").err().unwrap();
        assert_eq!((error.key.as_deref(), error.location.map(|l| l.line)), (Some("runs_per_point"), Some(2)));
        let error = batch(dir.path(), "base = \"base.toml\"\n[random]\n\"load.mass\" = { uniform = [2.0, 1.0] }\n")
            .err()
            .unwrap();
        assert_eq!(error.key.as_deref(), Some("random.load.mass"));
        let error = batch(dir.path(), "base = \"missing.toml\"\n").err().unwrap();
        assert!(error.location.is_none() && error.file.ends_with("missing.toml"), "{error}");
    }
}
