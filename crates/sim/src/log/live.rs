//! A live view of a run: a Foxglove WebSocket server (the `foxglove` crate's) that publishes
//! the log's topics with the log's schemas while the run flies, and a [`Pacer`] that holds the
//! run to real time (or a multiple of it).
//!
//! The recorder's writing thread encodes each message once and hands it to the MCAP file, the
//! server, or both ([`McapRecorder::with_live`](crate::log::recorder::McapRecorder::with_live)),
//! so the live view shows what the log holds. Messages carry the simulation time, as in the
//! log. Each topic goes out at most at twice its logged rate in wall-clock time: a run paced in
//! real time shows every message, one flown faster shows a sample of them in real time (the
//! file keeps them all), so the view costs a fast run little. The static scene (the trunks) is
//! published again every second, so a client that connects during the run sees the forest.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use slung_sim::Scenario;
//! use slung_sim::log::live::LiveSettings;
//!
//! let scenario = Scenario::from_path("scenarios/paper-exp3.toml")?;
//! // Open ws://127.0.0.1:8765 in Foxglove (Open connection → Foxglove WebSocket).
//! let live = LiveSettings { address: "127.0.0.1:8765".parse()?, speed: Some(1.0) };
//! let summary = scenario.simulation().live(live).run()?;
//! assert_eq!(summary.outcome, slung_sim::Outcome::Delivered);
//! # Ok(()) }
//! ```

use std::net::SocketAddr;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::{Duration, Instant};

use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};
use slung_control::{Observer, StepRecord};

/// Where to serve a live view and how fast to fly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveSettings {
    /// The server's address, e.g. `127.0.0.1:8765` (port 0: any free port).
    pub address: SocketAddr,
    /// Simulated seconds per second of wall-clock time (1: real time), or `None`: as fast as
    /// the run can fly.
    pub speed: Option<f64>,
}

impl Default for LiveSettings {
    fn default() -> Self {
        Self { address: SocketAddr::from(([127, 0, 0, 1], 8765)), speed: Some(1.0) }
    }
}

/// A running Foxglove WebSocket server with its own context (so that it publishes this run's
/// channels only). Stopped when dropped.
pub(crate) struct LiveServer {
    context: Arc<Context>,
    handle: Option<WebSocketServerHandle>,
    /// The port it listens on (the one asked for, or the one chosen for port 0).
    port: u16,
}

impl LiveServer {
    /// Binds and starts the server; an error names what the operating system said.
    pub(crate) fn start(address: SocketAddr) -> Result<Self, String> {
        let context = Context::new();
        let handle = WebSocketServer::new()
            .name(format!("slung {}", env!("CARGO_PKG_VERSION")))
            .bind(address.ip().to_string(), address.port())
            .context(&context)
            .start_blocking()
            .map_err(|e| e.to_string())?;
        let port = handle.port();
        Ok(Self { context, handle: Some(handle), port })
    }

    /// The port the server listens on.
    pub(crate) fn port(&self) -> u16 {
        self.port
    }

    /// A channel for `topic` with the log's schema and message encoding.
    pub(crate) fn channel(
        &self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<Arc<RawChannel>, String> {
        ChannelBuilder::new(topic)
            .schema(Schema::new(schema_name, schema_encoding, schema.to_vec()))
            .message_encoding(message_encoding)
            .context(&self.context)
            .build_raw()
            .map_err(|e| e.to_string())
    }
}

/// Publishes `message` on `channel`, stamped with the simulation time `log_time_ns`.
pub(crate) fn publish(channel: &RawChannel, message: &[u8], log_time_ns: u64) {
    channel.log_with_meta(message, PartialMetadata { log_time: Some(log_time_ns) });
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if let Some(handle) = self.handle.take() {
            // Closes the clients' connections and waits for the server's tasks to end.
            handle.stop().wait_blocking();
        }
    }
}

/// Holds a run to `speed` × real time: at each step it sleeps until the wall clock has caught
/// up with the simulated time. Put it before the recorder, so that what is published is on
/// time.
#[derive(Debug, Clone)]
pub struct Pacer {
    speed: f64,
    started: Option<Instant>,
}

impl Pacer {
    /// Simulated seconds per wall-clock second (1: real time); must be positive.
    pub fn new(speed: f64) -> Self {
        Self { speed, started: None }
    }
}

impl Pacer {
    /// Sleeps until simulated `time` (s) is due.
    fn pace(&mut self, time: f64) -> ControlFlow<String> {
        let started = *self.started.get_or_insert_with(Instant::now);
        let due = Duration::from_secs_f64((time / self.speed).max(0.0));
        let elapsed = started.elapsed();
        // A millisecond's grace: sleeping for less than the scheduler's tick is not worth it.
        if due > elapsed + Duration::from_millis(1) {
            std::thread::sleep(due - elapsed);
        }
        ControlFlow::Continue(())
    }
}

impl Observer for Pacer {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        self.pace(r.time)
    }
}
