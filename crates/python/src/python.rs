//! The Python bindings: `slung._slung`, wrapped by the package `slung` (python/slung).

use std::convert::Infallible;
use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use slung_sim::log::state::STATE_COLUMNS;
use slung_sim::log::trace::Trace;
use slung_sim::{Batch, Scenario, ScenarioError, Summary};

use slung_sim::env::{
    EnvConfig, EnvCore, EnvError, StepInfo, StepResult, Task, TeamEnvConfig, TeamEnvCore, TeamStepInfo, TeamStepResult,
    TeamTask,
};

create_exception!(
    slung,
    PyScenarioError,
    PyValueError,
    "A scenario that does not load: `file`, `line` and `column` (None when the file could not be read), `key` (the dotted key, or None) and `message`."
);

fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let error = PyScenarioError::new_err(e.to_string());
    let value = error.value(py);
    let set = |name: &str, v: Py<PyAny>| value.setattr(name, v);
    let attributes = (|| -> PyResult<()> {
        set("file", e.file.clone().into_pyobject(py)?.into_any().unbind())?;
        set("line", e.location.map(|l| l.line).into_pyobject(py)?.into_any().unbind())?;
        set("column", e.location.map(|l| l.column).into_pyobject(py)?.into_any().unbind())?;
        set("key", e.key.clone().into_pyobject(py)?.into_any().unbind())?;
        set("message", e.message.clone().into_pyobject(py)?.into_any().unbind())
    })();
    match attributes {
        Ok(()) => error,
        Err(other) => other,
    }
}

/// A JSON-serialisable Rust value as the Python object `json.loads` makes of it.
fn to_python<T: serde::Serialize>(py: Python<'_>, value: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A Python value given for a scenario key, as TOML.
fn to_toml(key: &str, value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if let Ok(b) = value.extract::<bool>() {
        return Ok(toml::Value::Boolean(b));
    }
    if value.is_instance_of::<pyo3::types::PyInt>() {
        return Ok(toml::Value::Integer(value.extract::<i64>()?));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if let Ok(s) = value.extract::<String>() {
        return Ok(toml::Value::String(s));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let nested = to_toml(&format!("{key}.{k}"), &v)?;
            table.insert(k, nested);
        }
        return Ok(toml::Value::Table(table));
    }
    if let Ok(items) = value.try_iter() {
        return Ok(toml::Value::Array(items.map(|v| to_toml(key, &v?)).collect::<PyResult<_>>()?));
    }
    Err(PyValueError::new_err(format!("`{key}`: cannot set a scenario key to {value}")))
}

/// A validated scenario: what a run needs, built and checked once.
#[pyclass(name = "Scenario", module = "slung", frozen)]
pub struct PyScenario {
    inner: Arc<Scenario>,
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file; raises ScenarioError naming file, line, column, key.
    #[staticmethod]
    fn from_path(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        Scenario::from_path(&path).map(|s| Self { inner: Arc::new(s) }).map_err(|e| scenario_error(py, &e))
    }

    /// Validates scenario text (TOML).
    #[staticmethod]
    #[pyo3(signature = (text, name = "<toml>"))]
    fn from_toml(py: Python<'_>, text: &str, name: &str) -> PyResult<Self> {
        Scenario::from_toml_named(text, name).map(|s| Self { inner: Arc::new(s) }).map_err(|e| scenario_error(py, &e))
    }

    /// This scenario with dotted keys set (as in batch files), validated again.
    fn with_overrides(&self, py: Python<'_>, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut values = Vec::with_capacity(overrides.len());
        for (key, value) in overrides.iter() {
            let key: String = key.extract()?;
            let value = to_toml(&key, &value)?;
            values.push((key, value));
        }
        self.inner
            .with_overrides(values.iter().map(|(k, v)| (k.as_str(), v.clone())))
            .map(|s| Self { inner: Arc::new(s) })
            .map_err(|e| scenario_error(py, &e))
    }

    /// Runs the scenario (with the GIL released) and returns its summary, state and events.
    /// `seed` defaults to the scenario's; with `log`, an MCAP log is written there too. With
    /// `live` ("ADDR:PORT", e.g. "127.0.0.1:8765"), the run is served to Foxglove while it
    /// flies, as `slung run --live` does, paced at `speed` × real time (`None`: as fast as it
    /// can).
    #[pyo3(signature = (seed = None, log = None, live = None, speed = Some(1.0)))]
    fn run(
        &self,
        py: Python<'_>,
        seed: Option<u64>,
        log: Option<PathBuf>,
        live: Option<String>,
        speed: Option<f64>,
    ) -> PyResult<PyRun> {
        let live = match live {
            Some(text) => Some(text.parse::<std::net::SocketAddr>().map_err(|e| {
                PyValueError::new_err(format!("live = {text:?}: {e} (an ADDR:PORT, such as 127.0.0.1:8765)"))
            })?),
            None => None,
        };
        if let Some(x) = speed
            && !(x.is_finite() && x > 0.0)
        {
            return Err(PyValueError::new_err(format!("speed = {x}: a positive number (1 = real time) or None")));
        }
        let scenario = self.inner.clone();
        let result = py.detach(move || {
            let mut trace = scenario.trace();
            let mut simulation = scenario.simulation().seed(seed.unwrap_or(scenario.seed())).observer(&mut trace);
            if let Some(path) = log {
                simulation = simulation.log(path);
            }
            if let Some(address) = live {
                simulation = simulation.live(slung_sim::log::live::LiveSettings { address, speed });
            }
            simulation.run().map(|summary| (summary, trace))
        });
        let (summary, trace) = result.map_err(|e| match e {
            slung_sim::SimError::Live { .. } => PyOSError::new_err(e.to_string()),
            e => PyRuntimeError::new_err(e.to_string()),
        })?;
        Ok(PyRun { summary, trace })
    }

    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// What the scenario shows.
    #[getter]
    fn description(&self) -> &str {
        self.inner.description()
    }

    /// The default seed of a run.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }

    /// Simulated time of a run, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.timing().duration
    }

    /// Number of obstacles (listed and generated).
    #[getter]
    fn obstacle_count(&self) -> usize {
        self.inner.obstacles().len()
    }

    /// The TOML text it came from.
    #[getter]
    fn toml(&self) -> &str {
        self.inner.source()
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, {} obstacles, {} s)", self.inner.name(), self.obstacle_count(), self.duration_s())
    }
}

/// One finished run: its summary, the logged state as numpy arrays, and the events.
#[pyclass(name = "Run", module = "slung", frozen)]
pub struct PyRun {
    summary: Summary,
    /// What the log would hold: one vehicle's states, or a team's rows, and the events.
    trace: Trace,
}

#[pymethods]
impl PyRun {
    /// The mission summary (the fields of `slung run --summary`).
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &self.summary)
    }

    /// How the run ended: "delivered", "completed", "collided", "timed_out", "diverged".
    #[getter]
    fn outcome(&self) -> &'static str {
        self.summary.outcome.as_str()
    }

    /// The logged state: one float64 array per CSV column of `slung export` (same values). For
    /// a team: `t`, `load_x`, …, `load_vz` and per vehicle `NAME_x`, `NAME_y`, `NAME_z`,
    /// `NAME_roll`, `NAME_pitch`, `NAME_yaw` (rad) and `NAME_tension` (N), at `log.rate_hz`.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        if let Some(team) = &self.trace.team {
            let dict = PyDict::new(py);
            for (index, name) in team.columns.iter().enumerate() {
                let column: Vec<f64> = team.rows.iter().map(|row| row[index]).collect();
                dict.set_item(name, PyArray1::from_vec(py, column))?;
            }
            return Ok(dict);
        }
        let rows = self.trace.states.len();
        let mut columns: Vec<Vec<f64>> = (0..STATE_COLUMNS.len()).map(|_| Vec::with_capacity(rows)).collect();
        for state in &self.trace.states {
            for (column, value) in columns.iter_mut().zip(state.values()) {
                column.push(value);
            }
        }
        let dict = PyDict::new(py);
        for (name, column) in STATE_COLUMNS.iter().zip(columns) {
            dict.set_item(name, PyArray1::from_vec(py, column))?;
        }
        Ok(dict)
    }

    /// The cable and ground events: dicts of t, event, impulse, closing_speed.
    #[getter]
    fn events(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &self.trace.event_log)
    }

    fn __repr__(&self) -> String {
        let samples = self.trace.team.as_ref().map_or(self.trace.states.len(), |t| t.rows.len());
        format!("Run({:?}, {}, {samples} samples)", self.summary.scenario, self.outcome())
    }
}

/// Runs a batch spec (as `slung batch`) on Rust threads with the GIL released; returns one
/// dict per run, in run order: run, seed, group, parameters, summary (or None) and error.
#[pyfunction]
#[pyo3(signature = (spec_path, threads = None))]
fn batch(py: Python<'_>, spec_path: PathBuf, threads: Option<usize>) -> PyResult<Py<PyAny>> {
    let batch = Batch::load(&spec_path).map_err(|e| scenario_error(py, &e))?;
    let rows = py.detach(move || {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
        let mut rows = Vec::with_capacity(batch.len());
        pool.install(|| {
            batch.run_range(0..batch.len(), None, &|| {}, |row| {
                rows.push(row);
                Ok::<(), Infallible>(())
            })
        })
        .unwrap_or_else(|never| match never {});
        Ok::<_, rayon::ThreadPoolBuildError>(rows)
    });
    let rows = rows.map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    to_python(py, &rows)
}

/// The settings of an environment for `task` from its keywords: each is a setting of the
/// environment, a keyword of the task's scenario or a key of the scenario itself
/// (`EnvConfig::set`), its value as TOML.
fn env_config(py: Python<'_>, task: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<EnvConfig> {
    let names = || Task::NAMES.map(|(n, _)| n).join(", ");
    let task =
        Task::from_name(task).ok_or_else(|| PyValueError::new_err(format!("unknown task `{task}` ({})", names())))?;
    let mut config = EnvConfig::new(task);
    if let Some(settings) = settings {
        for (key, value) in settings.iter() {
            let key: String = key.extract()?;
            let value = to_toml(&key, &value)?;
            config.set(&key, value).map_err(|e| env_error(py, e))?;
        }
    }
    Ok(config)
}

/// A named field of a step's info (`I`: one vehicle's or a team's).
type InfoField<I, T> = (&'static str, fn(&I) -> T);

/// The numbers of a step's info, by name.
const INFO_NUMBERS: [InfoField<StepInfo, f64>; 5] = [
    ("time", |i| i.time),
    ("swing_deg", |i| i.swing_deg),
    ("tilt_deg", |i| i.tilt_deg),
    ("clearance", |i| i.clearance),
    ("progress", |i| i.progress),
];

/// The flags of a step's info, by name.
const INFO_FLAGS: [InfoField<StepInfo, bool>; 4] = [
    ("delivered", |i| i.delivered),
    ("collided", |i| i.collided),
    ("out_of_bounds", |i| i.out_of_bounds),
    ("diverged", |i| i.diverged),
];

/// The numbers of a team step's info, by name.
const TEAM_INFO_NUMBERS: [InfoField<TeamStepInfo, f64>; 6] = [
    ("time", |i| i.time),
    ("swing_deg", |i| i.swing_deg),
    ("tilt_deg", |i| i.tilt_deg),
    ("clearance", |i| i.clearance),
    ("progress", |i| i.progress),
    ("target_distance", |i| i.target_distance),
];

/// The flags of a team step's info, by name.
const TEAM_INFO_FLAGS: [InfoField<TeamStepInfo, bool>; 4] = [
    ("delivered", |i| i.delivered),
    ("collided", |i| i.collided),
    ("out_of_bounds", |i| i.out_of_bounds),
    ("diverged", |i| i.diverged),
];

/// A step's info as a dict, by its `numbers` and `flags`.
fn info_dict_of<'py, I>(
    py: Python<'py>,
    info: &I,
    numbers: &[InfoField<I, f64>],
    flags: &[InfoField<I, bool>],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in numbers {
        d.set_item(name, value(info))?;
    }
    for (name, value) in flags {
        d.set_item(name, value(info))?;
    }
    Ok(d)
}

/// The infos of N environments as Gymnasium's vector info: one array per key.
fn batched_info_of<'py, I>(
    py: Python<'py>,
    infos: &[I],
    numbers: &[InfoField<I, f64>],
    flags: &[InfoField<I, bool>],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in numbers {
        d.set_item(name, PyArray1::from_vec(py, infos.iter().map(value).collect()))?;
    }
    for (name, value) in flags {
        d.set_item(name, PyArray1::from_vec(py, infos.iter().map(value).collect()))?;
    }
    Ok(d)
}

fn info_dict<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    info_dict_of(py, info, &INFO_NUMBERS, &INFO_FLAGS)
}

fn batched_info<'py>(py: Python<'py>, infos: &[StepInfo]) -> PyResult<Bound<'py, PyDict>> {
    batched_info_of(py, infos, &INFO_NUMBERS, &INFO_FLAGS)
}

/// The top view of `core` as a `size` × `size` × 3 uint8 array.
fn top_view<'py>(py: Python<'py>, core: &EnvCore, size: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let image = slung_sim::env::render::top_view(core, size);
    let array = numpy::ndarray::Array3::from_shape_vec((size, size, 3), image)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// An environment error as Python's ValueError (a setting; a scenario that does not validate
/// with the settings, as ScenarioError, a ValueError naming the key and the keyword) or
/// RuntimeError (a step out of turn).
fn env_error(py: Python<'_>, error: EnvError) -> PyErr {
    match error {
        EnvError::Finished => PyRuntimeError::new_err(error.to_string()),
        EnvError::Scenario(e) => scenario_error(py, &e),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn check_action(core: &EnvCore, action: &[f64]) -> PyResult<()> {
    let size = core.config().settings.action.size();
    if size > 0 && action.len() != size {
        return Err(PyValueError::new_err(format!("an action has {size} numbers, not {}", action.len())));
    }
    Ok(())
}

/// The stepping core of one environment (see slung.envs for the Gymnasium class).
#[pyclass(name = "EnvCore", module = "slung._slung")]
pub struct PyEnvCore {
    core: EnvCore,
}

#[pymethods]
impl PyEnvCore {
    /// An environment for `task` ("forest" or "hover") with settings overridden by name.
    #[new]
    #[pyo3(signature = (task, **settings))]
    fn new(py: Python<'_>, task: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let core = EnvCore::new(env_config(py, task, settings)?).map_err(|e| env_error(py, e))?;
        Ok(Self { core })
    }

    /// Starts an episode; returns the first observation (float32).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        Ok(PyArray1::from_vec(py, self.core.reset(seed).map_err(|e| env_error(py, e))?))
    }

    /// Flies one action; returns (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity, reason = "Gymnasium's step tuple")]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>)> {
        let action = action.as_slice()?;
        check_action(&self.core, action)?;
        let StepResult { observation, reward, terminated, truncated, info } =
            self.core.step(action).map_err(|e| env_error(py, e))?;
        Ok((PyArray1::from_vec(py, observation), reward, terminated, truncated, info_dict(py, &info)?))
    }

    /// The top view, `size` × `size` RGB pixels (uint8).
    #[pyo3(signature = (size = 256))]
    fn render<'py>(&self, py: Python<'py>, size: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        top_view(py, &self.core, size)
    }

    /// Numbers in one observation.
    #[getter]
    fn observation_size(&self) -> usize {
        self.core.config().observation_size()
    }

    /// Numbers in one action (its interface's: 3 for `acceleration`, 4 for `attitude` and
    /// `rotor_forces`, 0 for `scenario`).
    #[getter]
    fn action_size(&self) -> usize {
        self.core.config().settings.action.size()
    }

    /// Actions per second, Hz (the scenario's `controller.rate_hz`).
    #[getter]
    fn control_rate_hz(&self) -> f64 {
        1.0 / self.core.scenario().timing().control_period
    }

    /// Episode length, s (the scenario's `duration_s`).
    #[getter]
    fn time_limit_s(&self) -> f64 {
        self.core.scenario().timing().duration
    }

    /// The run's summary of the episode (a dict, as `Run.summary`): at its end, its outcome by
    /// the run's rules (`delivered`, `collided`, …); in flight, or after leaving the area,
    /// `interrupted`.
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &self.core.summary())
    }

    /// This episode's scenario as TOML text: `slung run` of it with `seed` flies the episode
    /// (with the scenario's own controller).
    #[getter]
    fn scenario_toml(&self) -> String {
        self.core.scenario().source().to_string()
    }

    /// The seed of this episode's random streams.
    #[getter]
    fn seed(&self) -> u64 {
        self.core.seed()
    }
}

/// Steps every core with its action on all cores, the GIL released, with next-step autoreset:
/// a core whose episode ended at its last step is handed no action and starts its next
/// episode instead (`step(core, None)`), its action unused. `ended` says which results end an
/// episode; `min_len` cores at least go to one rayon task.
fn step_all<C: Send, R: Send>(
    py: Python<'_>,
    cores: &mut [C],
    pending: &mut [bool],
    actions: &[Vec<f64>],
    min_len: usize,
    step: impl Fn(&mut C, Option<&[f64]>) -> Result<R, EnvError> + Sync,
    ended: impl Fn(&R) -> bool + Sync,
) -> Vec<Result<R, EnvError>> {
    py.detach(|| {
        cores
            .par_iter_mut()
            .zip(pending.par_iter_mut())
            .zip(actions.par_iter())
            .with_min_len(min_len)
            .map(|((core, pending), action)| {
                let restart = std::mem::take(pending);
                let result = step(core, (!restart).then_some(action.as_slice()))?;
                *pending = !restart && ended(&result);
                Ok(result)
            })
            .collect()
    })
}

/// N environments stepped together in Rust (on all cores), with next-step autoreset.
#[pyclass(name = "VecEnvCore", module = "slung._slung")]
pub struct PyVecEnvCore {
    cores: Vec<EnvCore>,
    /// Which sub-environments ended at the last step and reset at the next.
    pending_reset: Vec<bool>,
}

#[pymethods]
impl PyVecEnvCore {
    /// `num_envs` environments for `task`, with the same settings.
    #[new]
    #[pyo3(signature = (num_envs, task, **settings))]
    fn new(py: Python<'_>, num_envs: usize, task: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let config = env_config(py, task, settings)?;
        let cores = (0..num_envs).map(|_| EnvCore::new(config.clone())).collect::<Result<Vec<_>, _>>();
        Ok(Self { cores: cores.map_err(|e| env_error(py, e))?, pending_reset: vec![false; num_envs] })
    }

    /// Resets every sub-environment; sub-environment i is seeded `seed + i`.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let d = self.cores[0].config().observation_size();
        let mut out = Vec::with_capacity(self.cores.len() * d);
        for (i, core) in self.cores.iter_mut().enumerate() {
            out.extend(core.reset(seed.map(|s| s.wrapping_add(i as u64))).map_err(|e| env_error(py, e))?);
        }
        self.pending_reset.fill(false);
        let array =
            Array2::from_shape_vec((self.cores.len(), d), out).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    /// Steps every sub-environment with its row of `actions` (N × action size), the GIL released.
    /// Returns (observations, rewards, terminations, truncations, infos: one array per key).
    #[allow(clippy::type_complexity, reason = "Gymnasium's step tuple")]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        let actions = actions.as_array();
        let n = self.cores.len();
        let size = self.cores[0].config().settings.action.size();
        if actions.shape()[0] != n || (size > 0 && actions.shape()[1] != size) {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {size}), not {:?}",
                actions.shape()
            )));
        }
        let actions: Vec<Vec<f64>> = actions.rows().into_iter().map(|r| r.to_vec()).collect();
        // A few sub-environments per task: a step is ~10 µs, rayon's hand-off ~1 µs.
        let results = step_all(
            py,
            &mut self.cores,
            &mut self.pending_reset,
            &actions,
            4,
            |core, action| {
                let restart = |observation| StepResult {
                    observation,
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                    info: StepInfo::default(),
                };
                let Some(action) = action else { return core.reset(None).map(restart) };
                core.step(action)
            },
            |r| r.terminated || r.truncated,
        );
        let d = self.cores[0].config().observation_size();
        let mut observations = Vec::with_capacity(n * d);
        let (mut rewards, mut terminated, mut truncated) =
            (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        let mut infos = Vec::with_capacity(n);
        for result in results {
            let r = result.map_err(|e| env_error(py, e))?;
            observations.extend(r.observation);
            rewards.push(r.reward);
            terminated.push(r.terminated);
            truncated.push(r.truncated);
            infos.push(r.info);
        }
        let observations =
            Array2::from_shape_vec((n, d), observations).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((
            observations.into_pyarray(py),
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
            batched_info(py, &infos)?,
        ))
    }

    /// Number of sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.cores.len()
    }

    /// Numbers in one observation.
    #[getter]
    fn observation_size(&self) -> usize {
        self.cores[0].config().observation_size()
    }

    /// Numbers in one action.
    #[getter]
    fn action_size(&self) -> usize {
        self.cores[0].config().settings.action.size()
    }

    /// The top view of sub-environment `index`.
    #[pyo3(signature = (index = 0, size = 256))]
    fn render<'py>(&self, py: Python<'py>, index: usize, size: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let core = self.cores.get(index).ok_or_else(|| PyValueError::new_err(format!("no sub-environment {index}")))?;
        top_view(py, core, size)
    }
}

/// The settings of a team environment for `task` from its keywords (`TeamEnvConfig::set`).
fn team_config(py: Python<'_>, task: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<TeamEnvConfig> {
    let names = || TeamTask::NAMES.map(|(n, _)| n).join(", ");
    let task = TeamTask::from_name(task)
        .ok_or_else(|| PyValueError::new_err(format!("unknown team task `{task}` ({})", names())))?;
    let mut config = TeamEnvConfig::new(task);
    if let Some(settings) = settings {
        for (key, value) in settings.iter() {
            let key: String = key.extract()?;
            let value = to_toml(&key, &value)?;
            config.set(&key, value).map_err(|e| env_error(py, e))?;
        }
    }
    Ok(config)
}

fn team_info_dict<'py>(py: Python<'py>, info: &TeamStepInfo) -> PyResult<Bound<'py, PyDict>> {
    info_dict_of(py, info, &TEAM_INFO_NUMBERS, &TEAM_INFO_FLAGS)
}

fn team_batched_info<'py>(py: Python<'py>, infos: &[TeamStepInfo]) -> PyResult<Bound<'py, PyDict>> {
    batched_info_of(py, infos, &TEAM_INFO_NUMBERS, &TEAM_INFO_FLAGS)
}

/// Every agent's observation as one agents × numbers array.
fn agents_array<'py>(py: Python<'py>, observations: Vec<Vec<f32>>) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let (n, d) = (observations.len(), observations.first().map_or(0, Vec::len));
    let flat = observations.into_iter().flatten().collect();
    let array = Array2::from_shape_vec((n, d), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// The stepping core of one team environment (see slung.team for the PettingZoo and
/// Gymnasium classes).
#[pyclass(name = "TeamEnvCore", module = "slung._slung")]
pub struct PyTeamEnvCore {
    core: TeamEnvCore,
}

#[pymethods]
impl PyTeamEnvCore {
    /// A team environment for `task` ("team_hover" or "team_transport") with settings
    /// overridden by name.
    #[new]
    #[pyo3(signature = (task, **settings))]
    fn new(py: Python<'_>, task: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let core = TeamEnvCore::new(team_config(py, task, settings)?).map_err(|e| env_error(py, e))?;
        Ok(Self { core })
    }

    /// Starts an episode; returns every agent's first observation (agents × numbers, float32).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let observations = self.core.reset(seed).map_err(|e| env_error(py, e))?;
        agents_array(py, observations)
    }

    /// Flies every agent's action (agents × action size, the team's order); returns
    /// (observations, the team's reward, terminated, truncated, info).
    #[allow(clippy::type_complexity, reason = "Gymnasium's step tuple")]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, f64, bool, bool, Bound<'py, PyDict>)> {
        let actions = actions.as_array();
        let (n, size) = (self.core.agents().len(), self.core.action_size());
        if actions.shape() != [n, size] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {size}), not {:?}",
                actions.shape()
            )));
        }
        // Row by row: the team's order, agent after agent.
        let flat: Vec<f64> = actions.iter().copied().collect();
        let TeamStepResult { observations, reward, terminated, truncated, info } =
            self.core.step(&flat).map_err(|e| env_error(py, e))?;
        Ok((agents_array(py, observations)?, reward, terminated, truncated, team_info_dict(py, &info)?))
    }

    /// The agents' names: the scenario's `[[vehicles]]`, in the team's order.
    #[getter]
    fn agents(&self) -> Vec<String> {
        self.core.agents().to_vec()
    }

    /// Numbers in one agent's observation.
    #[getter]
    fn observation_size(&self) -> usize {
        self.core.observation_size()
    }

    /// Numbers in one agent's action (its interface's: 3, 4, or 0 for `scenario`).
    #[getter]
    fn action_size(&self) -> usize {
        self.core.action_size()
    }

    /// Actions per second, Hz.
    #[getter]
    fn control_rate_hz(&self) -> f64 {
        1.0 / self.core.scenario().timing().control_period
    }

    /// Episode length, s.
    #[getter]
    fn time_limit_s(&self) -> f64 {
        self.core.scenario().timing().duration
    }

    /// The run's summary of the episode (a dict, as `Run.summary`).
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_python(py, &self.core.summary())
    }

    /// This episode's scenario as TOML text, its start written in: `slung run` of it with
    /// `seed` flies the episode with the scenario's team law.
    #[getter]
    fn scenario_toml(&self) -> String {
        self.core.scenario().source().to_string()
    }

    /// The seed of this episode's random streams.
    #[getter]
    fn seed(&self) -> u64 {
        self.core.seed()
    }

    /// The target the load is to be held at (x, y, z), m.
    #[getter]
    fn target(&self) -> (f64, f64, f64) {
        let t = self.core.target();
        (t.x, t.y, t.z)
    }

    /// The load's position (x, y, z) now, m.
    #[getter]
    fn load_position(&self) -> (f64, f64, f64) {
        let p = self.core.state().load_position;
        (p.x, p.y, p.z)
    }
}

/// N team environments stepped together in Rust (on all cores), with next-step autoreset,
/// each as one centralised agent: its observation every agent's, its action every agent's.
#[pyclass(name = "TeamVecEnvCore", module = "slung._slung")]
pub struct PyTeamVecEnvCore {
    cores: Vec<TeamEnvCore>,
    pending_reset: Vec<bool>,
}

#[pymethods]
impl PyTeamVecEnvCore {
    /// `num_envs` team environments for `task`, with the same settings.
    #[new]
    #[pyo3(signature = (num_envs, task, **settings))]
    fn new(py: Python<'_>, num_envs: usize, task: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let config = team_config(py, task, settings)?;
        let cores = (0..num_envs).map(|_| TeamEnvCore::new(config.clone())).collect::<Result<Vec<_>, _>>();
        Ok(Self { cores: cores.map_err(|e| env_error(py, e))?, pending_reset: vec![false; num_envs] })
    }

    /// Resets every environment (environment i seeded `seed + i`); returns N × (agents ·
    /// observation size).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let d = self.centralised_observation_size();
        let mut out = Vec::with_capacity(self.cores.len() * d);
        for (i, core) in self.cores.iter_mut().enumerate() {
            let observations = core.reset(seed.map(|s| s.wrapping_add(i as u64))).map_err(|e| env_error(py, e))?;
            out.extend(observations.into_iter().flatten());
        }
        self.pending_reset.fill(false);
        let array =
            Array2::from_shape_vec((self.cores.len(), d), out).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    /// Steps every environment with its row of `actions` (N × (agents · action size)), the GIL
    /// released. Returns (observations, rewards, terminations, truncations, infos).
    #[allow(clippy::type_complexity, reason = "Gymnasium's step tuple")]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        let actions = actions.as_array();
        let n = self.cores.len();
        let size = self.cores[0].action_size() * self.cores[0].agents().len();
        if actions.shape() != [n, size] {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {size}), not {:?}",
                actions.shape()
            )));
        }
        let actions: Vec<Vec<f64>> = actions.rows().into_iter().map(|r| r.to_vec()).collect();
        // A team's step costs about three vehicles' steps: fewer per rayon task.
        let results = step_all(
            py,
            &mut self.cores,
            &mut self.pending_reset,
            &actions,
            2,
            |core, action| {
                let restart = |observations| TeamStepResult {
                    observations,
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                    info: TeamStepInfo::default(),
                };
                let Some(action) = action else { return core.reset(None).map(restart) };
                core.step(action)
            },
            |r| r.terminated || r.truncated,
        );
        let d = self.centralised_observation_size();
        let mut observations = Vec::with_capacity(n * d);
        let (mut rewards, mut terminated, mut truncated) =
            (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        let mut infos = Vec::with_capacity(n);
        for result in results {
            let r = result.map_err(|e| env_error(py, e))?;
            observations.extend(r.observations.into_iter().flatten());
            rewards.push(r.reward);
            terminated.push(r.terminated);
            truncated.push(r.truncated);
            infos.push(r.info);
        }
        let observations =
            Array2::from_shape_vec((n, d), observations).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((
            observations.into_pyarray(py),
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
            team_batched_info(py, &infos)?,
        ))
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.cores.len()
    }

    /// The agents' names.
    #[getter]
    fn agents(&self) -> Vec<String> {
        self.cores[0].agents().to_vec()
    }

    /// Numbers in one agent's observation.
    #[getter]
    fn observation_size(&self) -> usize {
        self.cores[0].observation_size()
    }

    /// Numbers in one agent's action.
    #[getter]
    fn action_size(&self) -> usize {
        self.cores[0].action_size()
    }
}

impl PyTeamVecEnvCore {
    fn centralised_observation_size(&self) -> usize {
        self.cores[0].observation_size() * self.cores[0].agents().len()
    }
}

/// The module `slung._slung`.
#[pymodule]
pub fn _slung(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRun>()?;
    m.add_class::<PyEnvCore>()?;
    m.add_class::<PyVecEnvCore>()?;
    m.add_class::<PyTeamEnvCore>()?;
    m.add_class::<PyTeamVecEnvCore>()?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add("ScenarioError", m.py().get_type::<PyScenarioError>())?;
    m.add("STATE_COLUMNS", STATE_COLUMNS.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
