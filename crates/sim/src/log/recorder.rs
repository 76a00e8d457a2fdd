//! The MCAP log: topics, messages and the safe write (temporary file, renamed when complete),
//! as an [`Observer`] a library user can attach to any run. Chunks are LZ4-compressed by
//! default (`log.compression`) on a writing thread of the recorder's own, so the run does not
//! wait on encoding and compression. `docs/log-format.md` lists what is written.
//!
//! - `/slung/state` ([`StateMessage`], protobuf `slung.State`, or JSON with `log.encoding =
//!   "json"`): the flat state for plots, at `log.rate_hz`.
//! - `/slung/scene` (`foxglove.SceneUpdate`, protobuf): trunks, vehicle, load, cable,
//!   reference and repulsive force for Foxglove's 3D panel, at `log.scene_rate_hz`.
//! - `/tf` (`foxglove.FrameTransforms`): `world` → `body`, with the scene.
//! - `/slung/clearance` ([`ClearanceMessage`], protobuf): exact clearances, with the scene.
//! - `/slung/events` (JSON, [`EventMessage`]): cable and ground events, in logs that have any.
//! - a team's log has `/slung/team` (protobuf `slung.TeamState`, one double per column of
//!   [`TeamTrace`](crate::log::trace::TeamTrace), its schema in the log; or JSON) instead of
//!   `/slung/state`; its clearances are the nearest of any vehicle, cable and the load; its
//!   scene draws every vehicle and cable, and `/tf` has `world` → `NAME` per vehicle. The
//!   metadata `team` lists the columns.
//! - metadata `scenario` (name, seed, the TOML text) and `summary` (the run's outcome), and the
//!   scenario file as an attachment.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use foxglove::schemas::{FrameTransforms, SceneUpdate};
use foxglove::{Encode, RawChannel};
use nalgebra::{Vector2, Vector3};
use slung_avoidance::{BodyGeometry, ClearanceMonitor, Clearances, Forest};
use slung_control::{Observer, StepRecord};

use crate::error::SimError;
use crate::log::clearance::{CLEARANCE_SCHEMA_NAME, CLEARANCE_TOPIC, ClearanceMessage};
use crate::log::handover::Handover;
use crate::log::live::{LiveServer, LiveSettings, publish};
use crate::log::scene::{SceneSample, TeamSceneSample, nanos, static_scene};
use crate::log::state::{StateMessage, StateSample, steps_between};
use crate::log::trace::{team_columns, team_row};
use crate::log::wire::{STATE_SCHEMA_NAME, TEAM_SCHEMA_NAME, encode_doubles, team_field_numbers, team_schema};
use crate::run::contact::vehicle_monitors;
use crate::run::events::{EventDetector, EventMessage};
use crate::run::summary::Summary;
use crate::scenario::Scenario;
use crate::scenario::schema::{LogCompression, LogEncoding, LogSettings};

/// State topic.
pub const STATE_TOPIC: &str = "/slung/state";
/// Scene topic.
pub const SCENE_TOPIC: &str = "/slung/scene";
/// Transform topic.
pub const TF_TOPIC: &str = "/tf";
/// Cable and ground event topic (only in logs that have events).
pub const EVENT_TOPIC: &str = "/slung/events";
/// A team's state topic (in a team's log, instead of [`STATE_TOPIC`]).
pub const TEAM_TOPIC: &str = "/slung/team";
/// The metadata record that lists a team's columns.
pub const TEAM_METADATA: &str = "team";

/// What a team's log needs to know of the team.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamLogSetup {
    /// The vehicles' names, in the team's order: they name the columns and the frames.
    pub names: Vec<String>,
}

/// What a recorder needs of a run: what to write, how often, and the static scene. Build it
/// with [`Scenario::recorder_setup`], or by hand for a loop assembled without a scenario.
/// It is handed to the recorder's writing thread, which writes the file's opening records.
#[derive(Debug, Clone)]
pub struct RecorderSetup {
    /// Scenario name, for the `scenario` metadata.
    pub name: String,
    /// Seed of the run, for the `scenario` metadata.
    pub seed: u64,
    /// The scenario's TOML text, embedded as metadata and attachment (empty: none).
    pub source: String,
    /// Rates and compression.
    pub settings: LogSettings,
    /// Physics step of the run, s (the rates are counted in steps).
    pub physics_dt: f64,
    /// Sizes of vehicle and load, as drawn.
    pub bodies: BodyGeometry,
    /// The obstacles, drawn once and measured for the clearance topic (shared, not copied).
    pub forest: Arc<Forest>,
    /// The mission's line (start, target, cruise height), drawn once.
    pub line: Option<(Vector2<f64>, Vector2<f64>, f64)>,
    /// Where the vehicle starts (the centre of the drawn obstacles when there is no line), m.
    pub start: Vector3<f64>,
    /// Events to log: a detector for runs whose cable can go slack or that have a ground.
    pub events: Option<EventDetector>,
    /// A team's run: its vehicles (the log is then a team's).
    pub team: Option<TeamLogSetup>,
}

impl Scenario {
    /// What an [`McapRecorder`] needs to log a run of this scenario with `seed`.
    pub fn recorder_setup(&self, seed: u64) -> RecorderSetup {
        let params = &self.params;
        let events = self.has_cable_events().then(|| EventDetector::new(params.ground, self.timing.physics_dt));
        let team = self.team().map(|t| TeamLogSetup { names: t.names().to_vec() });
        RecorderSetup {
            name: self.name.clone(),
            seed,
            source: self.source.clone(),
            settings: self.log,
            physics_dt: self.timing.physics_dt,
            bodies: self.bodies,
            forest: Arc::clone(&self.forest),
            line: self.mission().map(|m| (m.params().start, m.params().target, m.params().cruise_height)),
            start: self.team().map_or(self.initial.position, |t| t.initial().load_position),
            events,
            team,
        }
    }
}

/// An MCAP log being written to a temporary file next to its path; [`McapRecorder::finish`]
/// completes it and moves it into place. Dropped unfinished (a failed run), it removes the
/// temporary file: no half-written log is ever left under the final name.
///
/// The run's thread only samples what is logged; a writing thread opens the file's records,
/// derives the logged angles, encodes, measures the logged clearances, compresses and writes,
/// in the order things were sampled, so the file's bytes are the same as if one thread did
/// both (and the run does not wait on compression). The thread sleeps until a batch is handed
/// over; batches are large, so the run wakes it rarely (a wake-up is a system call, and on a
/// virtual machine an interrupt to the other processor). At the end the run's own thread
/// writes what is left and the file's end, which saves two wake-ups between the threads.
pub struct McapRecorder {
    handover: Arc<Handover<Record, WriterSlot>>,
    /// Records not yet handed over: they go in batches of [`BATCH`].
    pending: Vec<Record>,
    /// Set at the writer's first error; the run is stopped at it.
    failed: Arc<AtomicBool>,
    /// The file being written and its final path; `None` for a live view without a log.
    paths: Option<(PathBuf, PathBuf)>,
    /// Records per hand-over: [`BATCH`], or 1 for a live view paced in real time (so that
    /// the view is not a second behind).
    batch: usize,
    /// The live view's port, if there is one.
    live_port: Option<u16>,
    state_every: u64,
    scene_every: u64,
    events: Option<EventDetector>,
    /// Whether the log is a team's.
    team: bool,
    /// The first write error; the run is stopped at it and `finish` reports it.
    error: Option<String>,
    /// Moved into place by `finish`: nothing to clean up.
    completed: bool,
}

/// What the writing thread is handed, in the order it writes it.
enum Record {
    /// A state sample, whose message the writing thread derives.
    Sample(StateSample),
    /// A message made by the caller ([`McapRecorder::state`]).
    State(StateMessage),
    Event(EventMessage),
    /// A clearance message, then (first time only) the static scene, the scene and `/tf`.
    Scene(SceneSample),
    /// A team's row, in its columns' order.
    TeamRow(Vec<f64>),
    /// (First time only) the static scene, then the team's scene and `/tf`.
    TeamScene(TeamSceneSample),
}

/// The log's writer, as the side holding it finds it.
enum WriterSlot {
    /// Not opened yet: the writing thread opens it first thing, unless the run gets to it
    /// first (a run that ends at once).
    Unopened(Box<Opening>),
    Open(Box<LogWriter>),
    /// Its first error: nothing more is written.
    Failed(String),
    /// Finished, or closed unfinished.
    Closed,
}

/// What opening the log needs.
struct Opening {
    file: Option<File>,
    live: Option<LiveServer>,
    setup: RecorderSetup,
    fail_after: Option<u32>,
}

/// Records handed to the writing thread at a time: about one hand-over, and so one wake-up
/// of the writing thread, per simulated second of a run logged at 100 Hz. Larger batches
/// leave more to write after the run's last step, smaller ones wake the thread more often
/// (measured: 32 and 256 both cost a logged paper-exp3 run more than 128).
const BATCH: usize = 128;
/// How many batches may wait for the writing thread before the run waits for it.
const QUEUE: usize = 32;

/// The temporary path a file is written to before it is complete: `NAME.PID.tmp` beside it.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

/// The writing thread's side: where the messages go and everything encoding needs.
struct LogWriter {
    outputs: Outputs,
    state_channel: usize,
    state_encoding: LogEncoding,
    scene_channel: usize,
    tf_channel: usize,
    /// None in a team's log.
    clearance_channel: usize,
    /// A team's columns and names (a team's log).
    team: Option<TeamColumns>,
    /// Measure the logged clearances, one per vehicle (the first also the load's). They never
    /// record a minimum, so their clearances are exact (their bounds only skip obstacles that
    /// cannot be the nearest).
    clearances: Vec<ClearanceMonitor>,
    forest: Arc<Forest>,
    /// Added at the first event, so logs without events have no event channel.
    event_channel: Option<usize>,
    sequence: u32,
    buffer: Vec<u8>,
    static_scene: Option<SceneUpdate>,
    /// The static scene, kept for the live view, and when it was last published (wall clock).
    live_scene: Option<(Vec<u8>, Instant)>,
    bodies: BodyGeometry,
    /// Fail after this many messages, as a full disk would (tests only).
    fail_after: Option<u32>,
}

/// A team's row keys (`"column":`, written once, for JSON), its field numbers (protobuf) and
/// its vehicles' names (the frames).
struct TeamColumns {
    keys: Vec<String>,
    numbers: Vec<u32>,
    names: Vec<String>,
}

/// Where the encoded messages go: the MCAP file, the live view's server, or both. Each
/// channel is registered on both, in the same order, so the file's bytes do not depend on
/// whether a live view is served.
struct Outputs {
    file: Option<mcap::Writer<BufWriter<File>>>,
    live: Option<LiveServer>,
    /// Per channel, by its index.
    channels: Vec<OutputChannel>,
}

/// One channel's place in each output.
struct OutputChannel {
    file: Option<u16>,
    live: Option<Arc<RawChannel>>,
    /// Live messages go out no more often than this, wall-clock: a run flown faster than real
    /// time is shown at the log's rates in real time (every message stays in the file), so
    /// the view costs the run little however fast it flies.
    live_period: Duration,
    live_last: Option<Instant>,
}

impl Outputs {
    /// Registers a channel for `topic` with its schema; returns its index.
    fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<usize, String> {
        let e = |e: mcap::McapError| e.to_string();
        let file_channel = match &mut self.file {
            Some(writer) => {
                let id = writer.add_schema(schema_name, schema_encoding, schema).map_err(e)?;
                Some(writer.add_channel(id, topic, message_encoding, &BTreeMap::new()).map_err(e)?)
            }
            None => None,
        };
        let live_channel = match &self.live {
            Some(live) => Some(live.channel(topic, schema_name, schema_encoding, schema, message_encoding)?),
            None => None,
        };
        self.channels.push(OutputChannel {
            file: file_channel,
            live: live_channel,
            live_period: Duration::ZERO,
            live_last: None,
        });
        Ok(self.channels.len() - 1)
    }

    /// Live messages on `channel` at most twice per `period` of wall-clock time (twice: so
    /// that a run paced in real time loses none to the scheduler's jitter).
    fn throttle_live(&mut self, channel: usize, period: f64) {
        self.channels[channel].live_period = Duration::from_secs_f64(0.5 * period);
    }

    /// A channel for a message type that carries its foxglove schema.
    fn add_encoded_channel<T: Encode>(&mut self, topic: &str) -> Result<usize, String> {
        let schema = T::get_schema().ok_or("foxglove schema missing")?;
        self.add_channel(topic, &schema.name, &schema.encoding, &schema.data, &T::get_message_encoding())
    }

    /// Writes `message` on `channel` at simulated time `t` (s).
    fn write(&mut self, channel: usize, sequence: u32, t: f64, message: &[u8]) -> Result<(), String> {
        let out = &mut self.channels[channel];
        if let Some(live) = &out.live {
            let now = Instant::now();
            if out.live_last.is_none_or(|last| now.duration_since(last) >= out.live_period) {
                publish(live, message, nanos(t));
                out.live_last = Some(now);
            }
        }
        match (&mut self.file, out.file) {
            (Some(writer), Some(channel_id)) => {
                let header =
                    mcap::records::MessageHeader { channel_id, sequence, log_time: nanos(t), publish_time: nanos(t) };
                writer.write_to_known_channel(&header, message).map_err(|e| e.to_string())
            }
            _ => Ok(()),
        }
    }
}

impl McapRecorder {
    /// Opens the temporary file next to `path` (so an unwritable location fails before the
    /// run) and starts the writing thread, which writes the scenario and the static scene
    /// first (an error there stops the run at its first step, as any write error does).
    pub fn create(path: impl AsRef<Path>, setup: RecorderSetup) -> Result<Self, SimError> {
        Self::start(Some(path.as_ref()), setup, None, None)
    }

    /// A recorder that also serves a live view (`docs/log-format.md`, Live view): the same
    /// topics, schemas and messages as the log, published on a Foxglove WebSocket server at
    /// `live.address` while the run flies. With `path`, the log is written too. The server is
    /// listening when this returns ([`McapRecorder::live_port`]); it stops when the recorder is
    /// finished or dropped. Pace the run with a [`Pacer`](crate::log::live::Pacer) for real
    /// time ([`Simulation::live`](crate::Simulation::live) does both).
    pub fn with_live(path: Option<&Path>, setup: RecorderSetup, live: &LiveSettings) -> Result<Self, SimError> {
        let server = LiveServer::start(live.address)
            .map_err(|message| SimError::Live { address: live.address.to_string(), message })?;
        let mut recorder = Self::start(path, setup, None, Some(server))?;
        if live.speed.is_some() {
            recorder.batch = 1;
        }
        Ok(recorder)
    }

    /// The port of the live view's server, if this recorder serves one.
    pub fn live_port(&self) -> Option<u16> {
        self.live_port
    }

    /// [`McapRecorder::create`]; with `fail_after`, the writing thread fails as a full disk
    /// would once that many messages are written (to test the error path).
    fn start(
        path: Option<&Path>,
        mut setup: RecorderSetup,
        fail_after: Option<u32>,
        live: Option<LiveServer>,
    ) -> Result<Self, SimError> {
        let paths = path.map(|path| (temporary_path(path), path.to_path_buf()));
        let file = match &paths {
            Some((temp_path, path)) => {
                Some(File::create(temp_path).map_err(|source| SimError::CreateLog { path: path.clone(), source })?)
            }
            None => None,
        };
        let live_port = live.as_ref().map(LiveServer::port);
        let events = setup.events.take();
        let every = |rate: f64| steps_between(rate, setup.physics_dt);
        let (state_every, scene_every) = (every(setup.settings.rate_hz), every(setup.settings.scene_rate_hz));
        let team = setup.team.is_some();
        let failed = Arc::new(AtomicBool::new(false));
        let opening = Opening { file, live, setup, fail_after };
        let handover = Arc::new(Handover::new(WriterSlot::Unopened(Box::new(opening)), QUEUE));
        let (shared, flag) = (Arc::clone(&handover), Arc::clone(&failed));
        // Not joined: it ends by itself once the hand-over is closed (see `finish`).
        std::thread::Builder::new()
            .name("slung-log".into())
            .spawn(move || {
                if let Some(mut slot) = shared.writer() {
                    slot.open(&flag);
                }
                shared.serve(|slot, batch| slot.write(batch.drain(..), &flag));
            })
            .map_err(|e| {
                if let Some((temp_path, _)) = &paths {
                    let _ = std::fs::remove_file(temp_path);
                }
                SimError::WriteLog {
                    path: path.map(Path::to_path_buf).unwrap_or_default(),
                    message: format!("cannot start the log's writing thread: {e}"),
                }
            })?;
        Ok(Self {
            handover,
            pending: Vec::with_capacity(BATCH),
            failed,
            paths,
            batch: BATCH,
            live_port,
            state_every,
            scene_every,
            events,
            team,
            error: None,
            completed: false,
        })
    }

    /// Queues `record` for the writing thread (in order), handing over a full batch; an error
    /// if the thread has stopped.
    fn send(&mut self, record: Record) -> Result<(), String> {
        if self.failed.load(Ordering::Relaxed) {
            return Err(self.writer_error());
        }
        self.pending.push(record);
        if self.pending.len() >= self.batch {
            let batch = std::mem::take(&mut self.pending);
            self.pending = self.handover.hand_over(batch).unwrap_or_else(|| Vec::with_capacity(self.batch));
        }
        Ok(())
    }

    /// The writer's first error (once the writing thread has finished its batch).
    fn writer_error(&self) -> String {
        match self.handover.writer().as_deref() {
            Some(WriterSlot::Failed(message)) => message.clone(),
            Some(_) => "the log could not be written".into(),
            None => "the log's writing thread panicked".into(),
        }
    }

    /// Writes one state sample (encoded by the writing thread).
    pub fn state(&mut self, message: &StateMessage) -> Result<(), String> {
        self.send(Record::State(*message))
    }

    /// Writes one cable or ground event.
    pub fn event(&mut self, message: &EventMessage) -> Result<(), String> {
        self.send(Record::Event(*message))
    }

    /// The write error that stopped the run, if any (the log is then left unfinished and
    /// removed when dropped).
    pub fn take_error(&mut self) -> Result<(), SimError> {
        if self.error.is_none() && self.failed.load(Ordering::Relaxed) {
            self.error = Some(self.writer_error());
        }
        match self.error.take() {
            Some(message) => Err(SimError::WriteLog { path: self.final_path(), message }),
            None => Ok(()),
        }
    }

    /// The log's path (empty for a live view without a log).
    fn final_path(&self) -> PathBuf {
        self.paths.as_ref().map(|(_, path)| path.clone()).unwrap_or_default()
    }

    /// Writes the summary, completes the file and moves it to its final path (and stops the
    /// live view's server).
    pub fn finish(mut self, summary: &Summary) -> Result<(), SimError> {
        self.take_error()?;
        let path = self.final_path();
        let fail = |message: String| SimError::WriteLog { path: path.clone(), message };
        let result = self.write_rest_and_finish(summary.to_metadata()).and_then(|()| match &self.paths {
            Some((temp_path, final_path)) => {
                std::fs::rename(temp_path, final_path).map_err(|e| format!("cannot move it into place: {e}"))
            }
            None => Ok(()),
        });
        self.completed = result.is_ok();
        result.map_err(fail)
    }

    /// Closes the hand-over and, on this thread, writes the batches the writing thread had not
    /// taken, the records not yet handed over, the summary and the file's end.
    fn write_rest_and_finish(&mut self, metadata: BTreeMap<String, String>) -> Result<(), String> {
        let (slot, rest) = self.handover.close();
        let mut slot = slot.ok_or("the log's writing thread panicked")?;
        slot.open(&self.failed);
        for mut batch in rest {
            slot.write(batch.drain(..), &self.failed);
        }
        slot.write(self.pending.drain(..), &self.failed);
        match std::mem::replace(&mut *slot, WriterSlot::Closed) {
            WriterSlot::Open(log) => log.finish(metadata),
            WriterSlot::Failed(message) => Err(message),
            WriterSlot::Unopened(_) | WriterSlot::Closed => Err("log already finished".into()),
        }
    }

    fn record(&mut self, r: &StepRecord<'_>) -> Result<(), String> {
        if let Some(detector) = &mut self.events {
            let events = detector.update(r);
            for event in events {
                self.send(Record::Event(event))?;
            }
        }
        if r.step.is_multiple_of(self.state_every) {
            let record =
                if self.team { Record::TeamRow(team_row(r)) } else { Record::Sample(StateSample::from_step(r)) };
            self.send(record)?;
        }
        if r.step.is_multiple_of(self.scene_every) {
            let cables = !r.vehicles[0].load_released;
            let record = if self.team {
                Record::TeamScene(TeamSceneSample {
                    time: r.time,
                    vehicles: r.vehicles.iter().map(|v| (v.position, v.world_from_body)).collect(),
                    load: r.load_position,
                    cables,
                    reference: r.reference.position,
                    repulsive: *r.field_force,
                })
            } else {
                let s = &r.vehicles[0];
                Record::Scene(SceneSample {
                    time: r.time,
                    vehicle: s.position,
                    attitude: s.world_from_body,
                    load: r.load_position,
                    cable: cables,
                    reference: r.reference.position,
                    repulsive: *r.field_force,
                })
            };
            self.send(record)?;
        }
        Ok(())
    }
}

impl WriterSlot {
    /// Opens the log (header, schemas, channels, the scenario) if it is not open yet; an
    /// error there is the writer's first.
    fn open(&mut self, failed: &AtomicBool) {
        if !matches!(self, WriterSlot::Unopened(_)) {
            return;
        }
        let WriterSlot::Unopened(opening) = std::mem::replace(self, WriterSlot::Closed) else { return };
        let Opening { file, live, setup, fail_after } = *opening;
        *self = match LogWriter::open(file, live, &setup, fail_after) {
            Ok(log) => WriterSlot::Open(Box::new(log)),
            Err(message) => {
                failed.store(true, Ordering::Relaxed);
                WriterSlot::Failed(message)
            }
        };
    }

    /// Writes `records` in order; at the first error it sets `failed` and drops the rest.
    fn write(&mut self, records: impl Iterator<Item = Record>, failed: &AtomicBool) {
        self.open(failed);
        let WriterSlot::Open(log) = self else { return };
        let mut result = Ok(());
        for record in records {
            result = match record {
                Record::Sample(sample) => log.state(&sample.message()),
                Record::State(message) => log.state(&message),
                Record::Event(message) => log.event(&message),
                Record::Scene(sample) => log.scene(&sample),
                Record::TeamRow(row) => log.team_row(&row),
                Record::TeamScene(sample) => log.team_scene(&sample),
            };
            if result.is_err() {
                break;
            }
        }
        if let Err(message) = result {
            failed.store(true, Ordering::Relaxed);
            *self = WriterSlot::Failed(message);
        }
    }
}

impl LogWriter {
    /// Opens the log: header, schemas, channels, the scenario.
    fn open(
        file: Option<File>,
        live: Option<LiveServer>,
        setup: &RecorderSetup,
        fail_after: Option<u32>,
    ) -> Result<Self, String> {
        let serves_live = live.is_some();
        Self::open_outputs(file, live, setup).map(|(outputs, channels, clearance_channel)| LogWriter {
            outputs,
            state_channel: channels[0],
            state_encoding: setup.settings.encoding,
            scene_channel: channels[1],
            tf_channel: channels[2],
            clearance_channel,
            // Names are ASCII letters, digits, `_` and `-` (checked): no escaping needed.
            team: setup.team.as_ref().map(|t| {
                let columns = team_columns(&t.names);
                TeamColumns {
                    keys: columns.iter().map(|c| format!("\"{c}\":")).collect(),
                    numbers: team_field_numbers(columns.len()),
                    names: t.names.clone(),
                }
            }),
            clearances: vehicle_monitors(setup.bodies, setup.team.as_ref().map_or(1, |t| t.names.len())),
            forest: Arc::clone(&setup.forest),
            event_channel: None,
            sequence: 0,
            buffer: Vec::with_capacity(4096),
            static_scene: Some(static_scene(&setup.forest, setup.line, setup.start)),
            live_scene: serves_live.then(|| (Vec::new(), Instant::now())),
            bodies: setup.bodies,
            fail_after,
        })
    }

    /// The outputs with their schemas and channels (state or a team's, scene, tf, clearance),
    /// and the file's metadata and attachment.
    fn open_outputs(
        file: Option<File>,
        live: Option<LiveServer>,
        setup: &RecorderSetup,
    ) -> Result<(Outputs, [usize; 3], usize), String> {
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(format!("slung {}", env!("CARGO_PKG_VERSION")))
            // zstd on the writing thread alone: its own worker threads (one per core by
            // default) would compete with the run for the cores.
            .compression_threads(0)
            .compression(match setup.settings.compression {
                LogCompression::Lz4 => Some(mcap::Compression::Lz4),
                LogCompression::Zstd => Some(mcap::Compression::Zstd),
                LogCompression::None => None,
            });
        let e = |e: mcap::McapError| e.to_string();
        let file = match file {
            Some(file) => Some(options.create(BufWriter::new(file)).map_err(e)?),
            None => None,
        };
        let mut outputs = Outputs { file, live, channels: Vec::new() };
        let state_channel = match (&setup.team, setup.settings.encoding) {
            (Some(team), LogEncoding::Protobuf) => outputs.add_channel(
                TEAM_TOPIC,
                TEAM_SCHEMA_NAME,
                "protobuf",
                &team_schema(&team_columns(&team.names)),
                "protobuf",
            )?,
            (Some(team), LogEncoding::Json) => outputs.add_channel(
                TEAM_TOPIC,
                TEAM_SCHEMA_NAME,
                "jsonschema",
                team_json_schema(&team_columns(&team.names)).as_bytes(),
                "json",
            )?,
            (None, LogEncoding::Protobuf) => outputs.add_channel(
                STATE_TOPIC,
                STATE_SCHEMA_NAME,
                "protobuf",
                &StateMessage::protobuf_schema(),
                "protobuf",
            )?,
            (None, LogEncoding::Json) => outputs.add_channel(
                STATE_TOPIC,
                STATE_SCHEMA_NAME,
                "jsonschema",
                StateMessage::json_schema().as_bytes(),
                "json",
            )?,
        };
        let scene_channel = outputs.add_encoded_channel::<SceneUpdate>(SCENE_TOPIC)?;
        let tf_channel = outputs.add_encoded_channel::<FrameTransforms>(TF_TOPIC)?;
        let clearance_channel = outputs.add_channel(
            CLEARANCE_TOPIC,
            CLEARANCE_SCHEMA_NAME,
            "protobuf",
            &ClearanceMessage::protobuf_schema(),
            "protobuf",
        )?;
        outputs.throttle_live(state_channel, 1.0 / setup.settings.rate_hz);
        for channel in [scene_channel, tf_channel, clearance_channel] {
            outputs.throttle_live(channel, 1.0 / setup.settings.scene_rate_hz);
        }
        if let Some(writer) = &mut outputs.file {
            let mut metadata = BTreeMap::new();
            metadata.insert("name".to_string(), setup.name.clone());
            metadata.insert("seed".to_string(), setup.seed.to_string());
            metadata.insert("toml".to_string(), setup.source.clone());
            writer.write_metadata(&mcap::records::Metadata { name: "scenario".into(), metadata }).map_err(e)?;
            if let Some(team) = &setup.team {
                let columns = team_columns(&team.names).join(",");
                let metadata = BTreeMap::from([("columns".to_string(), columns)]);
                writer.write_metadata(&mcap::records::Metadata { name: TEAM_METADATA.into(), metadata }).map_err(e)?;
            }
            writer
                .attach(&mcap::Attachment {
                    log_time: 0,
                    create_time: 0,
                    name: "scenario.toml".into(),
                    media_type: "application/toml".into(),
                    data: std::borrow::Cow::Borrowed(setup.source.as_bytes()),
                })
                .map_err(e)?;
        }
        Ok((outputs, [state_channel, scene_channel, tf_channel], clearance_channel))
    }

    /// Writes the summary, completes the file and flushes it to disk.
    fn finish(self, metadata: BTreeMap<String, String>) -> Result<(), String> {
        let Some(mut writer) = self.outputs.file else {
            return Ok(());
        };
        let e = |e: mcap::McapError| e.to_string();
        writer.write_metadata(&mcap::records::Metadata { name: "summary".into(), metadata }).map_err(e)?;
        writer.finish().map_err(e)?;
        let file = writer.into_inner().into_inner().map_err(|e| e.into_error().to_string())?;
        // The whole file is flushed here, none of it during the run: measured on ext4, flushes
        // during the run slowed the run by more than they shortened this one.
        file.sync_all().map_err(|e| e.to_string())
    }

    fn write(&mut self, channel: usize, t: f64) -> Result<(), String> {
        self.sequence += 1;
        if self.fail_after.is_some_and(|n| self.sequence > n) {
            return Err("No space left on device (os error 28)".into());
        }
        self.outputs.write(channel, self.sequence, t, &self.buffer)
    }

    /// Writes one state sample.
    fn state(&mut self, message: &StateMessage) -> Result<(), String> {
        self.buffer.clear();
        match self.state_encoding {
            LogEncoding::Protobuf => message.encode_protobuf(&mut self.buffer),
            LogEncoding::Json => serde_json::to_writer(&mut self.buffer, message).map_err(|e| e.to_string())?,
        }
        self.write(self.state_channel, message.t)
    }

    /// Writes one cable or ground event.
    fn event(&mut self, message: &EventMessage) -> Result<(), String> {
        let channel = match self.event_channel {
            Some(channel) => channel,
            None => {
                let schema = EventMessage::json_schema();
                let channel =
                    self.outputs.add_channel(EVENT_TOPIC, "slung.Event", "jsonschema", schema.as_bytes(), "json")?;
                self.event_channel = Some(channel);
                channel
            }
        };
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, message).map_err(|e| e.to_string())?;
        self.write(channel, message.t)
    }

    /// Writes the clearances of every vehicle, its cable and the load at `time`: the nearest
    /// of any (one vehicle's own).
    fn clearances(
        &mut self,
        time: f64,
        vehicles: impl Iterator<Item = Vector3<f64>>,
        load: &Vector3<f64>,
    ) -> Result<(), String> {
        let c =
            self.clearances.iter_mut().zip(vehicles).fold(Clearances::unbounded(), |nearest, (monitor, vehicle)| {
                nearest.min(&monitor.clearances(&self.forest, &vehicle, load).0)
            });
        let message = ClearanceMessage {
            t: time,
            vehicle: c.vehicle,
            load: c.load,
            cable: c.cable,
            vehicle_ground: c.vehicle_ground,
            load_ground: c.load_ground,
        };
        self.buffer.clear();
        message.encode_protobuf(&mut self.buffer);
        self.write(self.clearance_channel, time)
    }

    /// Writes the clearances, then one scene update and transform.
    fn scene(&mut self, s: &SceneSample) -> Result<(), String> {
        self.clearances(s.time, std::iter::once(s.vehicle), &s.load)?;
        self.static_scene_once(s.time)?;
        self.moving_scene(s.time, &s.update(&self.bodies), &s.transforms())
    }

    /// Writes one scene update and its transforms at `time`.
    fn moving_scene(&mut self, time: f64, update: &SceneUpdate, transforms: &FrameTransforms) -> Result<(), String> {
        self.buffer.clear();
        update.encode(&mut self.buffer).map_err(|e| e.to_string())?;
        self.write(self.scene_channel, time)?;
        self.buffer.clear();
        transforms.encode(&mut self.buffer).map_err(|e| e.to_string())?;
        self.write(self.tf_channel, time)
    }

    /// Writes one team row: protobuf, a double per column, or a JSON object of its columns.
    fn team_row(&mut self, row: &[f64]) -> Result<(), String> {
        let team = self.team.as_ref().ok_or("a single vehicle's log has no team topic")?;
        self.buffer.clear();
        match self.state_encoding {
            LogEncoding::Protobuf => encode_doubles(&team.numbers, row, &mut self.buffer),
            LogEncoding::Json => {
                self.buffer.push(b'{');
                for (k, (key, value)) in team.keys.iter().zip(row).enumerate() {
                    if k > 0 {
                        self.buffer.push(b',');
                    }
                    self.buffer.extend_from_slice(key.as_bytes());
                    serde_json::to_writer(&mut self.buffer, value).map_err(|e| e.to_string())?;
                }
                self.buffer.push(b'}');
            }
        }
        self.write(self.state_channel, row[0])
    }

    /// Writes the clearances, (first time only) the static scene, then one team scene update
    /// and transforms.
    fn team_scene(&mut self, s: &TeamSceneSample) -> Result<(), String> {
        self.clearances(s.time, s.vehicles.iter().map(|(p, _)| *p), &s.load)?;
        self.static_scene_once(s.time)?;
        let names = &self.team.as_ref().ok_or("a single vehicle's log has no team")?.names;
        let transforms = s.transforms(names);
        self.moving_scene(s.time, &s.update(&self.bodies), &transforms)
    }

    /// The static scene, at the first scene sample; for a live view, published again every
    /// second for clients that connected since.
    fn static_scene_once(&mut self, time: f64) -> Result<(), String> {
        if let Some(scene) = self.static_scene.take() {
            self.buffer.clear();
            scene.encode(&mut self.buffer).map_err(|e| e.to_string())?;
            self.write(self.scene_channel, time)?;
            if let Some((kept, published)) = &mut self.live_scene {
                (*kept, *published) = (self.buffer.clone(), Instant::now());
            }
        } else if let Some((kept, published)) = &mut self.live_scene
            && published.elapsed() >= Duration::from_secs(1)
        {
            // Live only: a client that connected since sees the trunks too.
            if let Some(live) = &self.outputs.channels[self.scene_channel].live {
                publish(live, kept, nanos(time));
            }
            *published = Instant::now();
        }
        Ok(())
    }
}

/// The JSON schema of a team's rows: an object of numbers, one per column.
fn team_json_schema(columns: &[String]) -> String {
    let properties: serde_json::Map<String, serde_json::Value> =
        columns.iter().map(|c| (c.clone(), serde_json::json!({ "type": "number" }))).collect();
    serde_json::json!({
        "title": "slung.TeamState",
        "type": "object",
        "properties": properties,
        "required": columns,
    })
    .to_string()
}

impl McapRecorder {
    /// One step's record by `record`, stopping the run at the first error (kept for
    /// `finish` to report): a log missing steps would be a corrupt log.
    fn observe_with(
        &mut self,
        r: &StepRecord<'_>,
        record: impl FnOnce(&mut Self, &StepRecord<'_>) -> Result<(), String>,
    ) -> ControlFlow<String> {
        if self.error.is_none()
            && let Err(e) = record(self, r)
        {
            self.error = Some(e);
        }
        match self.error {
            None => ControlFlow::Continue(()),
            Some(_) => ControlFlow::Break("the log could not be written".into()),
        }
    }
}

impl Observer for McapRecorder {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        self.observe_with(r, Self::record)
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // Unfinished (an error before or in `finish`): stop the writing thread and leave
        // nothing half-written behind.
        if !self.completed {
            // Closes the file (and stops the live view) before it is removed; whatever was
            // still queued is dropped.
            if let (Some(mut slot), _) = self.handover.close() {
                *slot = WriterSlot::Closed;
            }
            if let Some((temp_path, _)) = &self.paths {
                let _ = std::fs::remove_file(temp_path);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    /// A write that fails during the run (a disk filling up, as the writing thread sees it):
    /// the run stops soon after, the error is reported with the log's path, and neither the
    /// log nor its temporary file is left behind.
    #[test]
    fn a_write_error_during_the_run_stops_it_and_is_reported() {
        use super::*;
        let scenario =
            Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp3.toml")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("full.mcap");
        // 500 messages: about 4 s of the 20.7 s mission at 100 Hz state and 20 Hz scene.
        let mut recorder = McapRecorder::start(Some(&path), scenario.recorder_setup(0), Some(500), None).unwrap();
        let summary = scenario.simulation().observer(&mut recorder).run().unwrap();
        assert_eq!(summary.reason.as_deref(), Some("the log could not be written"));
        // Stopped within the records already queued (64 batches of 32) of the failure.
        assert!(summary.simulated_time_s < 25.0 * 0.5, "stopped at {} s", summary.simulated_time_s);
        let error = recorder.take_error().unwrap_err().to_string();
        assert!(error.contains("full.mcap") && error.contains("No space left"), "{error}");
        drop(recorder);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing left behind");
    }

    /// Every compression writes the same messages: the logs of one run read back the same,
    /// and zstd's file is the smallest (its compression runs on the writing thread alone).
    #[test]
    fn every_compression_reads_back_the_same_messages() {
        use super::*;
        use crate::log::reading::LogFile;
        let scenario =
            Scenario::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper-exp3.toml")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let logs: Vec<(u64, Vec<StateMessage>, Vec<crate::log::clearance::ClearanceMessage>)> = ["lz4", "zstd", "none"]
            .iter()
            .map(|kind| {
                let path = dir.path().join(format!("{kind}.mcap"));
                let variant = scenario
                    .with_overrides([
                        ("log.compression", toml::Value::String((*kind).into())),
                        ("duration_s", toml::Value::Float(4.0)),
                    ])
                    .unwrap();
                variant.simulation().log(&path).run().unwrap();
                let log = LogFile::open(&path).unwrap();
                (std::fs::metadata(&path).unwrap().len(), log.states().unwrap(), log.clearances().unwrap())
            })
            .collect();
        assert_eq!(logs[0].1.len(), 401, "4 s at 100 Hz");
        for (_, states, clearances) in &logs[1..] {
            assert_eq!(states.len(), logs[0].1.len());
            assert!(
                states
                    .iter()
                    .zip(&logs[0].1)
                    .all(|(a, b)| a.values().map(f64::to_bits) == b.values().map(f64::to_bits))
            );
            assert_eq!(clearances.len(), logs[0].2.len());
        }
        let [lz4, zstd, none] = [logs[0].0, logs[1].0, logs[2].0];
        assert!(zstd < lz4 && lz4 < none, "zstd {zstd}, lz4 {lz4}, none {none} bytes");
    }

    /// Regression: without serde_json's `float_roundtrip`, parsed floats could be one ULP off,
    /// so merged batch shards and exported CSV differed in the last digit from the original.
    #[test]
    fn json_floats_round_trip_exactly() {
        let mut x: u64 = 0x1234_5678_9abc_def0;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let value = f64::from_bits(x);
            if !value.is_finite() {
                continue;
            }
            let text = serde_json::to_string(&value).unwrap();
            assert_eq!(serde_json::from_str::<f64>(&text).unwrap().to_bits(), value.to_bits(), "{text}");
        }
    }
}
