//! The MCAP log: topics, messages and the safe write (temporary file, renamed when complete).
//! Chunks are LZ4-compressed by default (`log.compression`).
//! `docs/log-format.md` lists what is written.
//!
//! - `/slung/state` (JSON, [`StateMessage`]): the flat state for plots, at `log.rate_hz`.
//! - `/slung/scene` (`foxglove.SceneUpdate`, protobuf): trunks, vehicle, load, cable,
//!   reference and repulsive force for Foxglove's 3D panel, at `log.scene_rate_hz`.
//! - `/tf` (`foxglove.FrameTransforms`): `world` → `body`, with the scene.
//! - metadata `scenario` (name, seed, the TOML text) and `summary` (the run's outcome), and the
//!   scenario file as an attachment.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use foxglove::Encode;
use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, Point3,
    Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3 as FoxVector3,
};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_avoidance::{Forest, Obstacle};

use crate::scenario::Scenario;

/// State topic.
pub const STATE_TOPIC: &str = "/slung/state";
/// Scene topic.
pub const SCENE_TOPIC: &str = "/slung/scene";
/// Transform topic.
pub const TF_TOPIC: &str = "/tf";
/// Cable and ground event topic (only in logs that have events).
pub const EVENT_TOPIC: &str = "/slung/events";

/// What happened to the cable or the load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The cable went slack: the load flies free.
    Slack,
    /// The hybrid cable straightened with an inelastic jerk.
    Jerk,
    /// An elastic cable started pulling again (no jerk).
    Taut,
    /// The load left the ground.
    LoadLiftOff,
    /// The load touched the ground.
    LoadTouchDown,
    /// The vehicle left the ground.
    VehicleLiftOff,
    /// The vehicle touched the ground.
    VehicleTouchDown,
}

/// One cable or ground event: time, kind and, for a jerk, its size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EventMessage {
    /// Simulation time, s (for a jerk: its located time inside the step).
    pub t: f64,
    /// What happened.
    pub event: EventKind,
    /// Impulse along the cable, N·s (jerks; else 0).
    pub impulse: f64,
    /// Closing speed before the jerk, m/s (jerks; else 0).
    pub closing_speed: f64,
}

impl EventMessage {
    /// JSON Schema of the message.
    pub fn json_schema() -> &'static str {
        "{\"title\":\"slung.Event\",\"description\":\"Cable and ground events: SI units\",\"type\":\"object\",\"properties\":{\"t\":{\"type\":\"number\"},\"event\":{\"type\":\"string\",\"enum\":[\"slack\",\"jerk\",\"taut\",\"load_lift_off\",\"load_touch_down\",\"vehicle_lift_off\",\"vehicle_touch_down\"]},\"impulse\":{\"type\":\"number\"},\"closing_speed\":{\"type\":\"number\"}}}"
    }
}
/// At most this many obstacles are drawn in the scene (the nearest to the mission line).
pub const MAX_DRAWN_OBSTACLES: usize = 20_000;

/// One flat state sample: world frame (z up), SI units, angles in rad. The field order is the
/// column order of `slung export`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateMessage {
    /// Simulation time, s.
    pub t: f64,
    /// Vehicle position, m.
    pub x: f64,
    /// Vehicle position, m.
    pub y: f64,
    /// Vehicle position, m.
    pub z: f64,
    /// Vehicle velocity, m/s.
    pub vx: f64,
    /// Vehicle velocity, m/s.
    pub vy: f64,
    /// Vehicle velocity, m/s.
    pub vz: f64,
    /// Roll φ (ZYX), rad.
    pub roll: f64,
    /// Pitch θ (ZYX), rad.
    pub pitch: f64,
    /// Yaw ψ (ZYX), rad.
    pub yaw: f64,
    /// Body rate about body x, rad/s.
    pub p: f64,
    /// Body rate about body y, rad/s.
    pub q: f64,
    /// Body rate about body z, rad/s.
    pub r: f64,
    /// Load position, m.
    pub load_x: f64,
    /// Load position, m.
    pub load_y: f64,
    /// Load position, m.
    pub load_z: f64,
    /// Paper's load angle θ_c, rad.
    pub load_theta: f64,
    /// Paper's load angle φ_c, rad.
    pub load_phi: f64,
    /// Angle of the cable from the downward vertical, rad.
    pub swing: f64,
    /// Cable tension, N.
    pub tension: f64,
    /// Applied rotor force 1 (front-left), N.
    pub f1: f64,
    /// Applied rotor force 2 (rear-left), N.
    pub f2: f64,
    /// Applied rotor force 3 (rear-right), N.
    pub f3: f64,
    /// Applied rotor force 4 (front-right), N.
    pub f4: f64,
    /// Reference position, m.
    pub ref_x: f64,
    /// Reference position, m.
    pub ref_y: f64,
    /// Reference position, m.
    pub ref_z: f64,
    /// Reference velocity, m/s.
    pub ref_vx: f64,
    /// Reference velocity, m/s.
    pub ref_vy: f64,
    /// Reference velocity, m/s.
    pub ref_vz: f64,
    /// Reference yaw, rad.
    pub ref_yaw: f64,
    /// Repulsive force, N.
    pub repulsive_fx: f64,
    /// Repulsive force, N.
    pub repulsive_fy: f64,
}

/// Column names of [`StateMessage`], in order.
pub const STATE_COLUMNS: [&str; 33] = [
    "t",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "roll",
    "pitch",
    "yaw",
    "p",
    "q",
    "r",
    "load_x",
    "load_y",
    "load_z",
    "load_theta",
    "load_phi",
    "swing",
    "tension",
    "f1",
    "f2",
    "f3",
    "f4",
    "ref_x",
    "ref_y",
    "ref_z",
    "ref_vx",
    "ref_vy",
    "ref_vz",
    "ref_yaw",
    "repulsive_fx",
    "repulsive_fy",
];

impl StateMessage {
    /// The values in column order.
    pub fn values(&self) -> [f64; 33] {
        [
            self.t,
            self.x,
            self.y,
            self.z,
            self.vx,
            self.vy,
            self.vz,
            self.roll,
            self.pitch,
            self.yaw,
            self.p,
            self.q,
            self.r,
            self.load_x,
            self.load_y,
            self.load_z,
            self.load_theta,
            self.load_phi,
            self.swing,
            self.tension,
            self.f1,
            self.f2,
            self.f3,
            self.f4,
            self.ref_x,
            self.ref_y,
            self.ref_z,
            self.ref_vx,
            self.ref_vy,
            self.ref_vz,
            self.ref_yaw,
            self.repulsive_fx,
            self.repulsive_fy,
        ]
    }

    /// JSON Schema of the message (for Foxglove and other readers).
    pub fn json_schema() -> String {
        let properties: Vec<String> =
            STATE_COLUMNS.iter().map(|c| format!("\"{c}\":{{\"type\":\"number\"}}")).collect();
        format!(
            "{{\"title\":\"slung.State\",\"description\":\"Flat state of the slung simulator: SI units, world frame z up, angles in rad\",\"type\":\"object\",\"properties\":{{{}}}}}",
            properties.join(",")
        )
    }
}

/// Time in ns for MCAP records; simulation time starts at 0.
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn timestamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn point(v: &Vector3<f64>) -> Point3 {
    Point3 { x: v.x, y: v.y, z: v.z }
}

fn pose(position: &Vector3<f64>, rotation: &UnitQuaternion<f64>) -> Pose {
    let q = rotation.quaternion();
    Pose {
        position: Some(FoxVector3 { x: position.x, y: position.y, z: position.z }),
        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// What the scene shows at one instant.
pub struct SceneSample<'a> {
    /// Simulation time, s.
    pub time: f64,
    /// Vehicle position, m.
    pub vehicle: Vector3<f64>,
    /// Vehicle attitude.
    pub attitude: UnitQuaternion<f64>,
    /// Load position, m.
    pub load: Vector3<f64>,
    /// Reference position, m.
    pub reference: Vector3<f64>,
    /// Repulsive force, N (world x–y).
    pub repulsive: Vector2<f64>,
    /// Bodies' sizes.
    pub bodies: &'a slung_avoidance::BodyGeometry,
}

/// An MCAP log being written to a temporary file.
pub struct McapLog {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    temp_path: PathBuf,
    final_path: PathBuf,
    state_channel: u16,
    scene_channel: u16,
    tf_channel: u16,
    /// Added at the first event, so logs without events are unchanged.
    event_channel: Option<u16>,
    sequence: u32,
    buffer: Vec<u8>,
    static_scene: Option<SceneUpdate>,
}

/// The temporary path a log is written to before it is complete.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}

fn add_encoded_channel<T: Encode>(writer: &mut mcap::Writer<BufWriter<File>>, topic: &str) -> Result<u16> {
    let schema = T::get_schema().context("foxglove schema missing")?;
    let schema_id = writer.add_schema(&schema.name, &schema.encoding, &schema.data)?;
    Ok(writer.add_channel(schema_id, topic, &T::get_message_encoding(), &BTreeMap::new())?)
}

impl McapLog {
    /// Opens the temporary file next to `path` (fails early on an unwritable location) and
    /// writes the scenario and the static scene.
    pub fn create(path: &Path, scenario: &Scenario, forest: &Forest) -> Result<Self> {
        let temp_path = temporary_path(path);
        let file = File::create(&temp_path).with_context(|| format!("cannot create the log {}", path.display()))?;
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(format!("slung {}", env!("CARGO_PKG_VERSION")))
            .compression(match scenario.log.compression {
                crate::scenario::LogCompression::Lz4 => Some(mcap::Compression::Lz4),
                crate::scenario::LogCompression::Zstd => Some(mcap::Compression::Zstd),
                crate::scenario::LogCompression::None => None,
            });
        let mut writer = options.create(BufWriter::new(file))?;
        let state_schema = writer.add_schema("slung.State", "jsonschema", StateMessage::json_schema().as_bytes())?;
        let state_channel = writer.add_channel(state_schema, STATE_TOPIC, "json", &BTreeMap::new())?;
        let scene_channel = add_encoded_channel::<SceneUpdate>(&mut writer, SCENE_TOPIC)?;
        let tf_channel = add_encoded_channel::<FrameTransforms>(&mut writer, TF_TOPIC)?;
        let mut metadata = BTreeMap::new();
        metadata.insert("name".to_string(), scenario.name.clone());
        metadata.insert("seed".to_string(), scenario.seed.to_string());
        metadata.insert("toml".to_string(), scenario.source.clone());
        writer.write_metadata(&mcap::records::Metadata { name: "scenario".into(), metadata })?;
        writer.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: "scenario.toml".into(),
            media_type: "application/toml".into(),
            data: std::borrow::Cow::Borrowed(scenario.source.as_bytes()),
        })?;
        let static_scene = Some(static_scene(scenario, forest));
        Ok(Self {
            writer: Some(writer),
            temp_path,
            final_path: path.to_path_buf(),
            state_channel,
            scene_channel,
            tf_channel,
            event_channel: None,
            sequence: 0,
            buffer: Vec::with_capacity(4096),
            static_scene,
        })
    }

    fn write(&mut self, channel_id: u16, t: f64) -> Result<()> {
        self.sequence += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: nanos(t),
            publish_time: nanos(t),
        };
        let writer = self.writer.as_mut().context("log already finished")?;
        writer.write_to_known_channel(&header, &self.buffer)?;
        Ok(())
    }

    /// Writes one state sample.
    pub fn state(&mut self, message: &StateMessage) -> Result<()> {
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, message)?;
        self.write(self.state_channel, message.t)
    }

    /// Writes one cable or ground event.
    pub fn event(&mut self, message: &EventMessage) -> Result<()> {
        let channel = match self.event_channel {
            Some(channel) => channel,
            None => {
                let writer = self.writer.as_mut().context("log already finished")?;
                let schema = writer.add_schema("slung.Event", "jsonschema", EventMessage::json_schema().as_bytes())?;
                let channel = writer.add_channel(schema, EVENT_TOPIC, "json", &BTreeMap::new())?;
                self.event_channel = Some(channel);
                channel
            }
        };
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, message)?;
        self.write(channel, message.t)
    }

    /// Writes one scene update and transform.
    pub fn scene(&mut self, s: &SceneSample<'_>) -> Result<()> {
        if let Some(scene) = self.static_scene.take() {
            self.buffer.clear();
            scene.encode(&mut self.buffer)?;
            self.write(self.scene_channel, s.time)?;
        }
        let ts = Some(timestamp(s.time));
        let force_len = s.repulsive.norm();
        let mut arrows = Vec::new();
        if force_len > 1e-6 {
            let direction = Vector3::new(s.repulsive.x, s.repulsive.y, 0.0) / force_len;
            let rotation =
                UnitQuaternion::rotation_between(&Vector3::x(), &direction).unwrap_or_else(UnitQuaternion::identity);
            // Drawn at 0.2 m per newton.
            arrows.push(ArrowPrimitive {
                pose: Some(pose(&s.vehicle, &rotation)),
                shaft_length: 0.2 * force_len,
                shaft_diameter: 0.02,
                head_length: 0.08,
                head_diameter: 0.05,
                color: color(0.9, 0.1, 0.1, 1.0),
            });
        }
        let moving = SceneEntity {
            timestamp: ts,
            frame_id: "world".into(),
            id: "vehicle".into(),
            cubes: vec![CubePrimitive {
                pose: Some(pose(&s.vehicle, &s.attitude)),
                size: Some(FoxVector3 { x: 2.0 * s.bodies.vehicle_radius, y: 2.0 * s.bodies.vehicle_radius, z: 0.08 }),
                color: color(0.1, 0.3, 0.9, 0.9),
            }],
            spheres: vec![
                SpherePrimitive {
                    pose: Some(pose(&s.load, &UnitQuaternion::identity())),
                    size: Some(FoxVector3 {
                        x: 2.0 * s.bodies.load_radius,
                        y: 2.0 * s.bodies.load_radius,
                        z: 2.0 * s.bodies.load_radius,
                    }),
                    color: color(0.9, 0.2, 0.1, 1.0),
                },
                SpherePrimitive {
                    pose: Some(pose(&s.reference, &UnitQuaternion::identity())),
                    size: Some(FoxVector3 { x: 0.05, y: 0.05, z: 0.05 }),
                    color: color(0.1, 0.8, 0.2, 0.8),
                },
            ],
            lines: vec![LinePrimitive {
                r#type: 0,
                thickness: 0.01,
                points: vec![point(&s.vehicle), point(&s.load)],
                color: color(0.2, 0.2, 0.2, 1.0),
                ..LinePrimitive::default()
            }],
            arrows,
            ..SceneEntity::default()
        };
        self.buffer.clear();
        SceneUpdate { deletions: vec![], entities: vec![moving] }.encode(&mut self.buffer)?;
        self.write(self.scene_channel, s.time)?;
        let q = s.attitude.quaternion();
        let tf = FrameTransforms {
            transforms: vec![FrameTransform {
                timestamp: ts,
                parent_frame_id: "world".into(),
                child_frame_id: "body".into(),
                translation: Some(FoxVector3 { x: s.vehicle.x, y: s.vehicle.y, z: s.vehicle.z }),
                rotation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
            }],
        };
        self.buffer.clear();
        tf.encode(&mut self.buffer)?;
        self.write(self.tf_channel, s.time)
    }

    /// Writes the summary, completes the file and moves it to its final path.
    pub fn finish(mut self, summary: &BTreeMap<String, String>) -> Result<()> {
        let mut writer = self.writer.take().context("log already finished")?;
        writer.write_metadata(&mcap::records::Metadata { name: "summary".into(), metadata: summary.clone() })?;
        writer.finish()?;
        let file = writer.into_inner();
        file.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&self.temp_path, &self.final_path)
            .with_context(|| format!("cannot move the log to {}", self.final_path.display()))?;
        Ok(())
    }
}

impl Drop for McapLog {
    fn drop(&mut self) {
        // Unfinished (an error before `finish`): leave nothing half-written behind.
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.temp_path);
        }
    }
}

/// Trunks, boxes and the desired line, drawn once with no expiry.
fn static_scene(scenario: &Scenario, forest: &Forest) -> SceneUpdate {
    let line = match &scenario.reference {
        crate::scenario::ReferenceSpec::Mission(m) => {
            Some((m.params().start, m.params().target, m.params().cruise_height))
        }
        _ => None,
    };
    let mut obstacles: Vec<&Obstacle> = forest.obstacles().iter().collect();
    if obstacles.len() > MAX_DRAWN_OBSTACLES {
        let anchor = line.map_or(scenario.initial.position.xy(), |(a, _, _)| a);
        let distance = |o: &Obstacle| match line {
            Some((a, b, _)) => {
                let ab = b - a;
                let s = ((o.centre() - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                (o.centre() - (a + ab * s)).norm()
            }
            None => (o.centre() - anchor).norm(),
        };
        obstacles.sort_by(|x, y| distance(x).total_cmp(&distance(y)));
        obstacles.truncate(MAX_DRAWN_OBSTACLES);
    }
    let trunk_color = color(0.45, 0.3, 0.15, 1.0);
    let mut cylinders = Vec::new();
    let mut cubes = Vec::new();
    for o in obstacles {
        match o {
            Obstacle::Trunk(t) => cylinders.push(CylinderPrimitive {
                pose: Some(pose(&Vector3::new(t.centre.x, t.centre.y, 0.5 * t.height), &UnitQuaternion::identity())),
                size: Some(FoxVector3 { x: 2.0 * t.radius, y: 2.0 * t.radius, z: t.height }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: trunk_color,
            }),
            Obstacle::Box(b) => cubes.push(CubePrimitive {
                pose: Some(pose(
                    &Vector3::new(b.centre.x, b.centre.y, 0.5 * b.height),
                    &UnitQuaternion::from_euler_angles(0.0, 0.0, b.yaw),
                )),
                size: Some(FoxVector3 { x: 2.0 * b.half_size.x, y: 2.0 * b.half_size.y, z: b.height }),
                color: trunk_color,
            }),
        }
    }
    let mut entities = vec![SceneEntity {
        timestamp: Some(timestamp(0.0)),
        frame_id: "world".into(),
        id: "obstacles".into(),
        cylinders,
        cubes,
        ..SceneEntity::default()
    }];
    if let Some((a, b, z)) = line {
        entities.push(SceneEntity {
            timestamp: Some(timestamp(0.0)),
            frame_id: "world".into(),
            id: "desired_line".into(),
            lines: vec![LinePrimitive {
                r#type: 0,
                thickness: 0.01,
                points: vec![point(&Vector3::new(a.x, a.y, z)), point(&Vector3::new(b.x, b.y, z))],
                color: color(0.1, 0.3, 0.9, 0.6),
                ..LinePrimitive::default()
            }],
            ..SceneEntity::default()
        });
    }
    SceneUpdate { deletions: vec![], entities }
}

#[cfg(test)]
mod tests {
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
