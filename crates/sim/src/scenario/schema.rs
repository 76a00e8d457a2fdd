//! The scenario file as written: serde types that mirror the TOML (`deny_unknown_fields`, so
//! a misspelt key is an error), before any check. [`crate::Scenario`] is what they validate
//! into. Every key is documented with its unit in `docs/scenario.md`.

use serde::{Deserialize, Serialize};
use slung_avoidance::{BodyGeometry, FieldParams, ForestSpec, LidarParams, Obstacle};
use slung_control::{
    AttitudeLoop, GeometricGains, LoadGeometricGains, MissionParams, PflGains, ScheduleEntry, SensorParams,
};
use slung_dynamics::{CABLE_LENGTH_L1, GroundParams, Integrator, WindParams};

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawVehicle {
    pub(crate) preset: Option<String>,
    pub(crate) mass: Option<f64>,
    pub(crate) inertia_diagonal: Option<[f64; 3]>,
    pub(crate) arm_length: Option<f64>,
    pub(crate) yaw_moment_per_thrust: Option<f64>,
    pub(crate) thrust_coefficient: Option<f64>,
    pub(crate) rotor_force_max: Option<f64>,
    pub(crate) motor_time_constant_s: Option<f64>,
    pub(crate) drag_area: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct RawLoad {
    pub(crate) mass: f64,
    /// `None` when not written: the paper's l1 for one vehicle; a team's cables are each
    /// vehicle's own.
    pub(crate) cable_length: Option<f64>,
    pub(crate) drag_area: f64,
}

impl Default for RawLoad {
    fn default() -> Self {
        Self { mass: 0.050, cable_length: None, drag_area: 0.0 }
    }
}

impl RawLoad {
    /// The single vehicle's cable length, m.
    pub(crate) fn cable_length(&self) -> f64 {
        self.cable_length.unwrap_or(CABLE_LENGTH_L1)
    }
}

/// One vehicle of a team (`[[vehicles]]`): any `[vehicle]` key, its cable and its start.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTeamVehicle {
    pub(crate) name: String,
    pub(crate) cable_length: f64,
    pub(crate) preset: Option<String>,
    pub(crate) mass: Option<f64>,
    pub(crate) inertia_diagonal: Option<[f64; 3]>,
    pub(crate) arm_length: Option<f64>,
    pub(crate) yaw_moment_per_thrust: Option<f64>,
    pub(crate) thrust_coefficient: Option<f64>,
    pub(crate) rotor_force_max: Option<f64>,
    pub(crate) motor_time_constant_s: Option<f64>,
    pub(crate) drag_area: Option<f64>,
    pub(crate) initial: RawTeamVehicleInitial,
    pub(crate) controller: Option<RawTeamVehicleController>,
}

impl RawTeamVehicle {
    /// Its `[vehicle]` keys, as a single vehicle's.
    pub(crate) fn vehicle(&self) -> RawVehicle {
        RawVehicle {
            preset: self.preset.clone(),
            mass: self.mass,
            inertia_diagonal: self.inertia_diagonal,
            arm_length: self.arm_length,
            yaw_moment_per_thrust: self.yaw_moment_per_thrust,
            thrust_coefficient: self.thrust_coefficient,
            rotor_force_max: self.rotor_force_max,
            motor_time_constant_s: self.motor_time_constant_s,
            drag_area: self.drag_area,
        }
    }
}

/// `[vehicles.initial]`: where a team's vehicle starts (its cable from there to the load).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTeamVehicleInitial {
    pub(crate) position: [f64; 3],
    #[serde(default)]
    pub(crate) velocity: [f64; 3],
    #[serde(default)]
    pub(crate) attitude_deg: [f64; 3],
    #[serde(default)]
    pub(crate) body_rates: [f64; 3],
}

/// `[vehicles.controller]`: a team's vehicle flying its own schedule.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTeamVehicleController {
    pub(crate) kind: ControllerKind,
    #[serde(default)]
    pub(crate) schedule: Vec<ScheduleEntry>,
}

/// `[controller.formation]`: how a team holds its cables (each key defaults to the team's
/// initial geometry).
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFormation {
    pub(crate) spread_deg: Option<f64>,
    /// The PFL team's vehicle–vehicle field (its defaults without it).
    pub(crate) repulsion: Option<slung_control::VehicleRepulsion>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct RawEnvironment {
    pub(crate) gravity: f64,
    pub(crate) air_density: f64,
    pub(crate) wind: WindParams,
}

impl Default for RawEnvironment {
    fn default() -> Self {
        Self { gravity: 9.81, air_density: 1.225, wind: WindParams::default() }
    }
}

/// Which cable (`[cable] model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RawCableModel {
    #[default]
    Rigid,
    Hybrid,
    Elastic,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCable {
    #[serde(default)]
    pub(crate) model: RawCableModel,
    pub(crate) stiffness: Option<f64>,
    pub(crate) damping: Option<f64>,
}

/// The ground as a contact (`[ground]`): present means on.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct RawGround {
    pub(crate) stiffness: f64,
    pub(crate) damping: f64,
    pub(crate) friction: f64,
    pub(crate) slip_speed: f64,
    pub(crate) vehicle_clearance: f64,
}

impl Default for RawGround {
    fn default() -> Self {
        let g = GroundParams::default();
        Self {
            stiffness: g.stiffness,
            damping: g.damping,
            friction: g.friction,
            slip_speed: g.slip_speed,
            vehicle_clearance: g.vehicle_clearance,
        }
    }
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawInitial {
    pub(crate) position: Option<[f64; 3]>,
    pub(crate) load_position: Option<[f64; 3]>,
    /// A team's load only (a single vehicle's load moves with its cable).
    pub(crate) load_velocity: Option<[f64; 3]>,
    #[serde(default)]
    pub(crate) velocity: [f64; 3],
    #[serde(default)]
    pub(crate) attitude_deg: [f64; 3],
    #[serde(default)]
    pub(crate) body_rates: [f64; 3],
    #[serde(default)]
    pub(crate) load_angles_deg: [f64; 2],
    #[serde(default)]
    pub(crate) load_angle_rates: [f64; 2],
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHover {
    pub(crate) position: [f64; 3],
    #[serde(default)]
    pub(crate) yaw_deg: f64,
}

/// Which controller flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's partial-feedback-linearization controller.
    #[default]
    Pfl,
    /// The geometric SE(3) baseline.
    Geometric,
    /// Geometric control of the load through the cable direction (Sreenath, Lee & Kumar).
    LoadGeometric,
    /// A replayed schedule of commands.
    OpenLoop,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct RawController {
    pub(crate) kind: ControllerKind,
    pub(crate) rate_hz: f64,
    pub(crate) pfl: PflGains,
    pub(crate) geometric: GeometricGains,
    pub(crate) load_geometric: LoadGeometricGains,
    pub(crate) schedule: Vec<ScheduleEntry>,
    pub(crate) model: ControllerModel,
    pub(crate) attitude_loop: Option<AttitudeLoop>,
    pub(crate) formation: Option<RawFormation>,
}

/// What the controller believes about the plant, where it differs from the simulated one
/// (`[controller.model]`): each key defaults to the plant's value.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerModel {
    /// Vehicle mass m the controller uses, kg.
    pub vehicle_mass: Option<f64>,
    /// Load mass m_c the controller uses, kg.
    pub load_mass: Option<f64>,
    /// Cable length l the controller uses, m.
    pub cable_length: Option<f64>,
    /// Diagonal of the inertia J the controller uses (body x, y, z), kg·m².
    pub inertia_diagonal: Option<[f64; 3]>,
    /// The load's drag area C_d A the controller uses (an air drop's aim), m².
    pub load_drag_area: Option<f64>,
}

impl Default for RawController {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Pfl,
            rate_hz: 30.0,
            pfl: PflGains::default(),
            geometric: GeometricGains::default(),
            load_geometric: LoadGeometricGains::default(),
            schedule: Vec::new(),
            model: ControllerModel::default(),
            attitude_loop: None,
            formation: None,
        }
    }
}

/// When the load is let go (`[release] when`): a name, or a time.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(try_from = "toml::Value", into = "toml::Value")]
pub(crate) enum RawReleaseWhen {
    /// `"at_target"`, `"air_drop"` or `"over_target"`.
    Named(String),
    /// `{ time_s = T }`, s.
    At(f64),
}

const RELEASE_WHEN: &str = "expected \"at_target\", \"air_drop\", \"over_target\" or { time_s = T } (s)";

impl TryFrom<toml::Value> for RawReleaseWhen {
    type Error = String;

    fn try_from(value: toml::Value) -> Result<Self, String> {
        match value {
            toml::Value::String(name) => Ok(Self::Named(name)),
            toml::Value::Table(table) if table.len() == 1 => match table.get("time_s") {
                Some(toml::Value::Float(t)) => Ok(Self::At(*t)),
                Some(toml::Value::Integer(t)) => Ok(Self::At(*t as f64)),
                _ => Err(RELEASE_WHEN.into()),
            },
            _ => Err(RELEASE_WHEN.into()),
        }
    }
}

impl From<RawReleaseWhen> for toml::Value {
    fn from(when: RawReleaseWhen) -> Self {
        match when {
            RawReleaseWhen::Named(name) => toml::Value::String(name),
            RawReleaseWhen::At(t) => toml::Value::Table(toml::Table::from_iter([("time_s".into(), t.into())])),
        }
    }
}

/// `[release]`: the load let go during the run.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRelease {
    pub(crate) when: RawReleaseWhen,
    #[serde(default = "yes")]
    pub(crate) informed: bool,
    pub(crate) detect: Option<bool>,
    pub(crate) detection_threshold: Option<f64>,
    pub(crate) detection_window_s: Option<f64>,
    #[serde(default)]
    pub(crate) wind_known: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct RawPhysics {
    pub(crate) dt: f64,
    pub(crate) integrator: Integrator,
}

impl Default for RawPhysics {
    fn default() -> Self {
        Self { dt: 1e-3, integrator: Integrator::Rk4 }
    }
}

/// Chunk compression of the MCAP log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LogCompression {
    /// LZ4: fast (on tmpfs the log adds 12–15% to `paper-exp3`, against 24–26% with zstd),
    /// files 1.15× those of zstd.
    #[default]
    Lz4,
    /// Zstandard (level 3, on the writing thread alone): the smallest files.
    Zstd,
    /// No compression: files twice those of LZ4 (the double-precision values compress little).
    None,
}

/// Encoding of the `/slung/state` messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LogEncoding {
    /// Protobuf (`slung.State`, schema in the file): compact and fast to write.
    #[default]
    Protobuf,
    /// JSON with a JSON Schema: readable with any JSON tool, about 2.5× larger.
    Json,
}

/// What gets logged and how often.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogSettings {
    /// State messages per second of simulated time, Hz.
    pub rate_hz: f64,
    /// 3D scene updates per second of simulated time, Hz.
    pub scene_rate_hz: f64,
    /// Chunk compression.
    pub compression: LogCompression,
    /// Encoding of the state messages (scene and transforms are always protobuf, events
    /// always JSON).
    pub encoding: LogEncoding,
}

impl Default for LogSettings {
    fn default() -> Self {
        Self { rate_hz: 100.0, scene_rate_hz: 20.0, compression: LogCompression::Lz4, encoding: LogEncoding::Protobuf }
    }
}

/// When a mission counts as delivered.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuccessCriteria {
    /// Largest distance between vehicle and target at the end, m.
    pub arrival_tolerance: f64,
    /// Largest vehicle speed at the end, m/s.
    pub arrival_speed: f64,
}

impl Default for SuccessCriteria {
    fn default() -> Self {
        Self { arrival_tolerance: 0.1, arrival_speed: 0.1 }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawScenario {
    pub(crate) name: String,
    #[serde(default)]
    pub(crate) description: String,
    #[serde(default)]
    pub(crate) seed: u64,
    pub(crate) duration_s: Option<f64>,
    pub(crate) vehicle: Option<RawVehicle>,
    #[serde(default, deserialize_with = "team")]
    pub(crate) vehicles: Vec<RawTeamVehicle>,
    #[serde(default)]
    pub(crate) load: RawLoad,
    #[serde(default)]
    pub(crate) environment: RawEnvironment,
    #[serde(default)]
    pub(crate) cable: RawCable,
    pub(crate) ground: Option<RawGround>,
    #[serde(default)]
    pub(crate) initial: RawInitial,
    pub(crate) mission: Option<MissionParams>,
    pub(crate) hover: Option<RawHover>,
    #[serde(default)]
    pub(crate) controller: RawController,
    #[serde(default)]
    pub(crate) avoidance: FieldParams,
    #[serde(default)]
    pub(crate) obstacles: Vec<Obstacle>,
    pub(crate) forest: Option<ForestSpec>,
    #[serde(default)]
    pub(crate) sensor: SensorParams,
    #[serde(default)]
    pub(crate) physics: RawPhysics,
    #[serde(default)]
    pub(crate) log: LogSettings,
    #[serde(default)]
    pub(crate) bodies: BodyGeometry,
    #[serde(default)]
    pub(crate) success: SuccessCriteria,
    pub(crate) lidar: Option<LidarParams>,
    pub(crate) release: Option<RawRelease>,
    #[serde(default)]
    pub(crate) faults: Vec<crate::scenario::faults::RawFault>,
}

/// `vehicles`, when the file has it: a team of at least one. Empty, it would be read as no
/// team, and the single vehicle would fly without a word.
fn team<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<Vec<RawTeamVehicle>, D::Error> {
    let vehicles = Vec::<RawTeamVehicle>::deserialize(deserializer)?;
    if vehicles.is_empty() {
        return Err(serde::de::Error::custom(
            "a team of no vehicles: give it [[vehicles]] entries, or remove `vehicles` to fly one vehicle ([vehicle])",
        ));
    }
    Ok(vehicles)
}
