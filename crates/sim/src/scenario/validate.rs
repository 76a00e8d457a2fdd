//! The one conversion from the raw file layer to a [`Scenario`]: ranges, finiteness and
//! geometry are checked here, and every part of the run that can be built (forest,
//! controller, mission) is built here, once. A problem names the dotted key it is about;
//! [`Scenario::from_toml_named`] turns that key into file:line:column.

use crate::scenario::faults::FaultContext;
use std::path::Path;
use std::sync::Arc;

use nalgebra::{Vector2, Vector3};
use slung_avoidance::{FieldKind, Forest};
use slung_control::{
    ClosedLoop, GeometricController, Hover, LoadGeometricController, Mission, MissionStart, PflController, Timing,
};
use slung_dynamics::{
    CableModel, DragParams, GroundParams, Integrator, LoadAngles, SlungLoadModel, State, SystemParams, WindParams,
};

use crate::error::ScenarioError;
use crate::location::{path_at, span_of};
use crate::scenario::build::{mission_duration, open_loop, vehicle_params};
use crate::scenario::problem::{Problem, finite, library, problem};
use crate::scenario::release::{ReleaseContext, ReleaseWhen, overflown};
use crate::scenario::schema::{ControllerKind, ControllerModel, RawCableModel, RawScenario};
use crate::scenario::{ControllerSpec, Origin, ReferenceSpec, Scenario};

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let source = std::fs::read_to_string(path).map_err(|e| ScenarioError::unreadable(&file, &e))?;
        Self::from_toml_named(&source, &file)
    }

    /// Validates scenario text (errors name it `<toml>`).
    pub fn from_toml(source: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_named(source, "<toml>")
    }

    /// Validates scenario text; `file` names it in errors.
    pub fn from_toml_named(source: &str, file: &str) -> Result<Self, ScenarioError> {
        let mut scenario =
            Self::from_text(source).map_err(|p| ScenarioError::at(file, source, p.offset, p.key, p.message))?;
        scenario.origin = Arc::new(Origin { file: file.to_string(), text: source.to_string() });
        Ok(scenario)
    }

    /// Validates scenario text; a problem is at a byte offset of it.
    fn from_text(source: &str) -> Result<Self, TextProblem> {
        let raw: RawScenario = toml::from_str(source).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let key = if span.is_empty() { None } else { path_at(source, &span) };
            TextProblem { key, offset: span.start, message: e.message().trim().to_string() }
        })?;
        raw.validate(source).map_err(|p| {
            let span = span_of(source, &p.key).unwrap_or(0..0);
            TextProblem { key: Some(p.key), offset: span.start, message: p.message }
        })
    }

    /// This scenario with some keys set to other values, validated again. Keys are dotted
    /// paths as in batch files (`mission.forward_speed`, `load.mass`); tables on the way are
    /// created. Errors name the file the scenario was read from: a problem at a key an override
    /// set is at that override ([`ScenarioError::assignment`], `load.mass=nan`), one at a key
    /// no override set at that key's line in the file (if it has it).
    pub fn with_overrides<'k>(
        &self,
        overrides: impl IntoIterator<Item = (&'k str, toml::Value)>,
    ) -> Result<Self, ScenarioError> {
        let origin = &self.origin;
        let fail = |key: Option<String>, assignment: Option<String>, message: String| {
            // At a line of the file only for a key no override set (the text validated is
            // re-serialised: its lines are not the file's).
            let span = match (&assignment, &key) {
                (None, Some(key)) => span_of(&origin.text, key),
                _ => None,
            };
            let location = span.map(|span| {
                let (line, column) = crate::location::line_column(&origin.text, span.start);
                crate::error::Location { line, column }
            });
            ScenarioError { file: origin.file.clone(), location, assignment, key, message }
        };
        let mut table: toml::Table = toml::from_str(&self.source)
            .map_err(|e| fail(None, None, format!("the scenario text no longer parses: {e}")))?;
        let mut assignments: Vec<(&str, String)> = Vec::new();
        for (key, value) in overrides {
            let assignment = format!("{key}={value}");
            crate::scenario::overrides::set(&mut table, key, value)
                .map_err(|message| fail(Some(key.to_string()), Some(assignment.clone()), message))?;
            assignments.push((key, assignment));
        }
        let text = toml::to_string(&table).map_err(|e| fail(None, None, e.to_string()))?;
        let mut scenario = Self::from_text(&text).map_err(|p| {
            // The override that set the key (the last, if several did); a problem with no key
            // is the overrides' (the file was valid without them): at the last.
            let set = match &p.key {
                Some(key) => assignments.iter().rev().find(|(set, _)| touches(set, key)),
                None => assignments.last(),
            };
            fail(p.key, set.map(|(_, assignment)| assignment.clone()), p.message)
        })?;
        scenario.origin = self.origin.clone();
        Ok(scenario)
    }
}

/// Whether an override of key `set` sets `key`: the same key, a key within it (`release` sets
/// `release.when`), or one it is within.
fn touches(set: &str, key: &str) -> bool {
    let within = |inner: &str, outer: &str| {
        inner.strip_prefix(outer).is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
    };
    within(key, set) || within(set, key)
}

/// A problem of scenario text: its dotted key, if it has one, at byte `offset`.
struct TextProblem {
    key: Option<String>,
    offset: usize,
    message: String,
}

impl ControllerModel {
    /// The plant's parameters with what the controller believes instead, checked.
    fn believed(&self, plant: &SystemParams) -> Result<SystemParams, Problem> {
        let mut believed = plant.clone();
        let positive = |key: &str, value: f64| {
            if value.is_finite() && value > 0.0 { Ok(value) } else { Err(problem(key, "must be finite and > 0")) }
        };
        if let Some(m) = self.vehicle_mass {
            believed.vehicle.mass = positive("controller.model.vehicle_mass", m)?;
        }
        if let Some(m) = self.load_mass {
            believed.load.mass = positive("controller.model.load_mass", m)?;
        }
        if let Some(l) = self.cable_length {
            believed.load.cable_length = positive("controller.model.cable_length", l)?;
        }
        if let Some(area) = self.load_drag_area {
            if !(area.is_finite() && area >= 0.0) {
                return Err(problem("controller.model.load_drag_area", "must be finite and >= 0 m²"));
            }
            believed.drag.load_drag_area = area;
        }
        if let Some(j) = self.inertia_diagonal {
            for v in j {
                positive("controller.model.inertia_diagonal", v)?;
            }
            believed.vehicle.inertia = nalgebra::Matrix3::from_diagonal(&Vector3::from(j));
        }
        Ok(believed)
    }
}

impl RawScenario {
    /// The PFL gains as flown: eq. 21 taken literally lifts the push's saturation (only the
    /// tilt limit caps it).
    pub(crate) fn pfl_gains(&self) -> slung_control::PflGains {
        let mut gains = self.controller.pfl.clone();
        if self.avoidance.kind == FieldKind::PaperLiteral {
            gains.external_acceleration_max = f64::INFINITY;
        }
        gains
    }

    pub(crate) fn validate(self, source: &str) -> Result<Scenario, Problem> {
        if !self.vehicles.is_empty() {
            let (team, single) = self.team_parts()?;
            // The single view's start is the first vehicle's, and its cable the first's.
            let mut scenario = single.validate(source).map_err(|mut p| {
                p.key = match p.key.as_str() {
                    "initial.position" => "vehicles[0].initial.position".into(),
                    "load.cable_length" => "vehicles[0].cable_length".into(),
                    _ => p.key,
                };
                p.message = p.message.replace("vehicle.drag_area", "vehicles[].drag_area");
                p
            })?;
            team.check_start(&scenario.forest, &scenario.bodies)?;
            let shared = crate::scenario::team::Shared {
                timing: scenario.timing,
                integrator: scenario.integrator(),
                reference: &scenario.reference,
                release: scenario.closed_loop.release(),
                ground: scenario.params.ground,
                arrival_tolerance: scenario.success.arrival_tolerance,
            };
            let mut team = team.build(&self, shared)?;
            let drag = team.closed_loop.model().drag();
            let context = FaultContext {
                names: Some(&team.names),
                mission: self.mission.as_ref(),
                physics_dt: scenario.timing.physics_dt,
                duration: team.closed_loop.timing().duration,
                has_drag: drag.load_drag_area > 0.0 || drag.vehicle_drag_areas.iter().any(|&a| a > 0.0),
            };
            let faults = crate::scenario::faults::build(&self.faults, &context)?;
            team.closed_loop = team.closed_loop.with_faults(&faults).map_err(|e| library("faults", e.key(), e))?;
            scenario.timing = *team.closed_loop.timing();
            scenario.team = Some(std::sync::Arc::new(team));
            return Ok(scenario);
        }
        // A team's keys, in a single vehicle's file: refused rather than ignored.
        if self.initial.load_velocity.is_some() {
            return Err(problem(
                "initial.load_velocity",
                "a team's key: one vehicle's load moves with its cable (initial.load_angle_rates)",
            ));
        }
        if self.controller.formation.is_some() {
            return Err(problem("controller.formation", "a team's key: it needs [[vehicles]]"));
        }
        let params = self.system_params()?;
        let physics_dt = self.physics.dt;
        if !(physics_dt.is_finite() && physics_dt > 0.0) {
            return Err(problem("physics.dt", "must be finite and > 0 s"));
        }
        if let Integrator::DormandPrince(t) = self.physics.integrator
            && !(t.relative.is_finite() && t.relative > 0.0 && t.absolute.is_finite() && t.absolute > 0.0)
        {
            return Err(problem("physics.integrator", "Dormand–Prince tolerances must be finite and > 0"));
        }
        let rate = self.controller.rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(problem("controller.rate_hz", "must be finite and > 0 Hz"));
        }
        if physics_dt > 1.0 / rate {
            return Err(problem(
                "physics.dt",
                format!(
                    "physics step {physics_dt} s is larger than the controller period 1/{rate} = {:.6} s",
                    1.0 / rate
                ),
            ));
        }
        let initial_xy = self.mission.as_ref().map(|m| m.start).unwrap_or_else(Vector2::zeros);
        let initial = self.initial_state(&params, initial_xy)?;
        let start_yaw = self.initial.attitude_deg[2].to_radians();
        let release_when = self.release.as_ref().map(|r| r.when()).transpose()?;
        let reference = match (&self.mission, &self.hover) {
            (Some(_), Some(_)) => return Err(problem("hover", "give either [mission] or [hover], not both")),
            (Some(m), None) => {
                finite("mission", &[m.start.x, m.start.y, m.target.x, m.target.y, m.cruise_height])?;
                let flown = if release_when.is_some_and(ReleaseWhen::in_passing) { overflown(m) } else { m.clone() };
                let mission = Mission::try_new(flown, MissionStart { height: initial.position.z, yaw: start_yaw })
                    .map_err(|e| library("mission", e.key(), e))?;
                ReferenceSpec::Mission(mission)
            }
            (None, Some(h)) => {
                finite("hover.position", &h.position)?;
                finite("hover.yaw_deg", &[h.yaw_deg])?;
                ReferenceSpec::Hover(Hover { position: Vector3::from(h.position), yaw: h.yaw_deg.to_radians() })
            }
            (None, None) => {
                if self.controller.kind == ControllerKind::OpenLoop {
                    ReferenceSpec::Hover(Hover { position: initial.position, yaw: start_yaw })
                } else {
                    return Err(problem("mission", "a closed-loop scenario needs a [mission] or a [hover] table"));
                }
            }
        };
        let duration = match (self.duration_s, &reference) {
            (Some(d), _) => d,
            (None, ReferenceSpec::Mission(m)) => mission_duration(
                m,
                self.avoidance.kind == FieldKind::LatticePlanner,
                release_when == Some(ReleaseWhen::AtTarget),
            ),
            (None, ReferenceSpec::Hover(_)) => return Err(problem("duration_s", "required without a [mission]")),
        };
        let timing = Timing { physics_dt, control_period: 1.0 / rate, duration };
        // The plant's loop, built once: it checks the timing and the rotor geometry.
        let closed_loop = ClosedLoop::new(SlungLoadModel::new(params.clone()), timing)
            .map_err(|e| match e {
                slung_control::ControlError::InvalidParameter { name: "timing.duration", .. } => {
                    problem("duration_s", "must be finite and > 0 s")
                }
                other => problem("duration_s", other.to_string()),
            })?
            .with_integrator(self.physics.integrator);
        let believed = self.controller.model.believed(&params)?;
        let closed_loop = match self.controller.attitude_loop {
            Some(_) if self.controller.kind == ControllerKind::OpenLoop => {
                return Err(problem(
                    "controller.attitude_loop",
                    "an open-loop schedule commands the rotors itself: it has no attitude setpoint",
                ));
            }
            Some(attitude_loop) => closed_loop
                .with_attitude_loop(attitude_loop, &[believed.vehicle.inertia])
                .map_err(|e| library("controller.attitude_loop", e.key(), e))?,
            None => closed_loop,
        };
        let context = FaultContext {
            names: None,
            mission: self.mission.as_ref(),
            physics_dt,
            duration,
            has_drag: params.drag.vehicle_drag_area > 0.0 || params.drag.load_drag_area > 0.0,
        };
        let faults = crate::scenario::faults::build(&self.faults, &context)?;
        let closed_loop = closed_loop.with_faults(&faults).map_err(|e| library("faults", e.key(), e))?;
        let controller = match self.controller.kind {
            ControllerKind::Pfl => ControllerSpec::Pfl(
                PflController::try_new(believed.clone(), self.pfl_gains())
                    .map_err(|e| library("controller.pfl", e.key(), e))?,
            ),
            ControllerKind::Geometric => {
                let g = &self.controller.geometric;
                finite("controller.geometric", &[g.position, g.velocity, g.attitude, g.angular_rate, g.max_tilt_deg])?;
                ControllerSpec::Geometric(
                    GeometricController::try_new(believed.clone(), *g)
                        .map_err(|e| library("controller.geometric", e.key(), e))?,
                )
            }
            ControllerKind::LoadGeometric => ControllerSpec::LoadGeometric(
                LoadGeometricController::try_new(believed.clone(), self.controller.load_geometric)
                    .map_err(|e| library("controller.load_geometric", e.key(), e))?,
            ),
            ControllerKind::OpenLoop => {
                if self.controller.schedule.is_empty() {
                    return Err(problem(
                        "controller.schedule",
                        "an open-loop controller needs a [[controller.schedule]]",
                    ));
                }
                ControllerSpec::OpenLoop(open_loop(&params.vehicle, &self.controller.schedule, "controller")?)
            }
        };
        let release = match (&self.release, release_when) {
            (Some(raw), Some(when)) => {
                let context = ReleaseContext {
                    plant: &params,
                    believed: &believed,
                    mission: match (&reference, &self.mission) {
                        (ReferenceSpec::Mission(flown), Some(written)) => Some((flown, written.target)),
                        _ => None,
                    },
                    physics_dt,
                    duration,
                    wind: &self.environment.wind,
                    success: &self.success,
                    load_radius: self.bodies.load_radius,
                };
                Some(crate::scenario::release::build(raw, when, &context)?)
            }
            _ => None,
        };
        let (release, closed_loop) = match release {
            Some((spec, release)) => {
                (Some(spec), closed_loop.with_release(release).map_err(|e| library("release", e.key(), e))?)
            }
            None => (None, closed_loop),
        };
        self.avoidance.validate().map_err(|e| library("avoidance", e.key(), e))?;
        self.sensor.validate().map_err(|e| library("sensor", e.key(), e))?;
        let b = &self.bodies;
        if !(b.vehicle_radius.is_finite() && b.vehicle_radius > 0.0) {
            return Err(problem("bodies.vehicle_radius", "must be finite and > 0 m"));
        }
        if !(b.load_radius.is_finite() && b.load_radius > 0.0) {
            return Err(problem("bodies.load_radius", "must be finite and > 0 m"));
        }
        let log = self.log;
        for (key, value) in [("log.rate_hz", log.rate_hz), ("log.scene_rate_hz", log.scene_rate_hz)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(problem(key, "must be finite and > 0 Hz"));
            }
            // The log samples whole physics steps: a rate that does not divide the physics
            // rate would be rounded to another one without a word.
            let physics_rate = 1.0 / physics_dt;
            let steps = physics_rate / value;
            if steps < 1.0 - 1e-9 || (steps - steps.round()).abs() > 1e-9 * steps {
                return Err(problem(
                    key,
                    format!(
                        "{value} Hz does not divide the physics rate ({physics_rate} Hz, physics.dt = {physics_dt} s): \
                         the log samples whole physics steps"
                    ),
                ));
            }
        }
        let s = self.success;
        if !(s.arrival_tolerance.is_finite() && s.arrival_tolerance > 0.0) {
            return Err(problem("success.arrival_tolerance", "must be finite and > 0 m"));
        }
        if !(s.arrival_speed.is_finite() && s.arrival_speed > 0.0) {
            return Err(problem("success.arrival_speed", "must be finite and > 0 m/s"));
        }
        let forest = self.forest(&initial, &reference)?;
        let wind = self.wind()?;
        if let Some(lidar) = &self.lidar {
            lidar.validate().map_err(|e| library("lidar", e.key(), e))?;
        }
        Ok(Scenario {
            name: self.name,
            description: self.description,
            seed: self.seed,
            params,
            initial,
            reference,
            controller,
            timing,
            closed_loop,
            field: self.avoidance,
            forest: std::sync::Arc::new(forest),
            sensor: self.sensor,
            log,
            bodies: self.bodies,
            success: self.success,
            wind,
            lidar: self.lidar,
            release,
            team: None,
            source: source.to_string(),
            // The caller knows the file: `from_toml_named` sets it, `with_overrides` keeps it.
            origin: Arc::default(),
        })
    }

    fn wind(&self) -> Result<WindParams, Problem> {
        let w = &self.environment.wind;
        let vehicle_drag = self.vehicle.as_ref().and_then(|v| v.drag_area).unwrap_or(0.0);
        if !w.is_calm() && vehicle_drag == 0.0 && self.load.drag_area == 0.0 {
            // Air acts on vehicle and load through their drag alone: with both areas zero the
            // wind would change nothing, and the run would fly as in still air.
            return Err(problem(
                "environment.wind",
                "a wind acts only through drag, and vehicle.drag_area and load.drag_area are both 0: \
                 set one of them (m²), or remove the wind",
            ));
        }
        finite("environment.wind.mean", w.mean.as_slice())?;
        let nonnegative = |key: &str, values: &[f64]| {
            if values.iter().all(|v| v.is_finite() && *v >= 0.0) {
                Ok(())
            } else {
                Err(problem(key, "must be finite and >= 0"))
            }
        };
        nonnegative("environment.wind.gust_std", w.gust_std.as_slice())?;
        nonnegative("environment.wind.canopy_height", &[w.canopy_height])?;
        nonnegative("environment.wind.canopy_attenuation", &[w.canopy_attenuation])?;
        for (key, value) in [
            ("environment.wind.gust_length", w.gust_length),
            ("environment.wind.gust_reference_speed", w.gust_reference_speed),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(problem(key, "must be finite and > 0"));
            }
        }
        Ok(*w)
    }

    /// The `[cable]` table's model.
    pub(crate) fn cable_model(&self) -> Result<CableModel, Problem> {
        let c = &self.cable;
        match c.model {
            RawCableModel::Rigid | RawCableModel::Hybrid => {
                if c.stiffness.is_some() || c.damping.is_some() {
                    let key = if c.stiffness.is_some() { "cable.stiffness" } else { "cable.damping" };
                    return Err(problem(
                        key,
                        "only an elastic cable (model = \"elastic\") has a stiffness and damping",
                    ));
                }
                Ok(if c.model == RawCableModel::Rigid { CableModel::Rigid } else { CableModel::Hybrid })
            }
            RawCableModel::Elastic => Ok(CableModel::Elastic {
                stiffness: c.stiffness.ok_or_else(|| problem("cable", "an elastic cable needs `stiffness` (N/m)"))?,
                damping: c.damping.unwrap_or(0.0),
            }),
        }
    }

    fn system_params(&self) -> Result<SystemParams, Problem> {
        let v = self.vehicle.clone().unwrap_or_default();
        let vehicle = vehicle_params(&v, "vehicle")?;
        let cable = self.cable_model()?;
        let ground = self.ground.as_ref().map(|g| GroundParams {
            stiffness: g.stiffness,
            damping: g.damping,
            friction: g.friction,
            slip_speed: g.slip_speed,
            vehicle_clearance: g.vehicle_clearance,
            load_clearance: self.bodies.load_radius,
        });
        let params = SystemParams {
            vehicle,
            load: slung_dynamics::LoadParams { mass: self.load.mass, cable_length: self.load.cable_length(), cable },
            gravity: self.environment.gravity,
            drag: DragParams {
                vehicle_drag_area: v.drag_area.unwrap_or(0.0),
                load_drag_area: self.load.drag_area,
                air_density: self.environment.air_density,
            },
            ground,
        };
        params.validate().map_err(|e| library("vehicle", e.key(), e))?;
        let (m, m_c) = (params.vehicle.mass, params.load.mass);
        if let Some(ground) = &params.ground {
            ground.validate(m.min(m_c), params.gravity, self.physics.dt).map_err(|e| library("ground", e.key(), e))?;
        }
        if let CableModel::Elastic { stiffness, .. } = cable {
            // RK4 resolves the axial oscillation ω = √(k/μ) only while ω h stays small.
            let reduced = m * m_c / (m + m_c);
            let omega_h = (stiffness / reduced).sqrt() * self.physics.dt;
            if omega_h > 1.0 {
                return Err(problem(
                    "cable.stiffness",
                    format!(
                        "too stiff for physics.dt: sqrt(k/μ) * dt = {omega_h:.2} (needs <= 1; μ = m m_c/(m + m_c) = {reduced:.4} kg)"
                    ),
                ));
            }
        }
        Ok(params)
    }

    fn initial_state(&self, params: &SystemParams, start_xy: Vector2<f64>) -> Result<State, Problem> {
        let i = &self.initial;
        finite("initial.velocity", &i.velocity)?;
        finite("initial.attitude_deg", &i.attitude_deg)?;
        finite("initial.body_rates", &i.body_rates)?;
        finite("initial.load_angles_deg", &i.load_angles_deg)?;
        finite("initial.load_angle_rates", &i.load_angle_rates)?;
        let position = match (i.position, &self.hover, &params.ground) {
            (Some(p), _, _) => {
                finite("initial.position", &p)?;
                Vector3::from(p)
            }
            (None, Some(h), _) => Vector3::from(h.position),
            // Standing on the ground at the start, its load beside it: a real take-off.
            (None, None, Some(ground)) => Vector3::new(start_xy.x, start_xy.y, ground.vehicle_clearance),
            // Hanging just clear of the ground below the start: the take-off of the mission.
            (None, None, None) => {
                Vector3::new(start_xy.x, start_xy.y, params.load.cable_length + self.bodies.load_radius + 0.2)
            }
        };
        let load_position = match (i.load_position, &params.ground) {
            (Some(p), _) => {
                finite("initial.load_position", &p)?;
                if i.load_angles_deg != [0.0; 2] || i.load_angle_rates != [0.0; 2] {
                    return Err(problem(
                        "initial.load_position",
                        "give either initial.load_position or the load angles, not both",
                    ));
                }
                Some(Vector3::from(p))
            }
            (None, Some(_)) if i.position.is_none() && self.hover.is_none() => Some(Vector3::new(
                position.x - self.bodies.vehicle_radius - self.bodies.load_radius,
                position.y,
                self.bodies.load_radius,
            )),
            // Too low for the load to hang: it rests on the ground below the vehicle.
            (None, Some(_))
                if position.z - params.load.cable_length < self.bodies.load_radius
                    && i.load_angles_deg == [0.0; 2]
                    && i.load_angle_rates == [0.0; 2] =>
            {
                Some(Vector3::new(position.x, position.y, self.bodies.load_radius))
            }
            _ => None,
        };
        let [theta, phi] = i.load_angles_deg.map(f64::to_radians);
        if theta.abs() >= std::f64::consts::FRAC_PI_2 || phi.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(problem("initial.load_angles_deg", "load angles must lie strictly between −90° and 90°"));
        }
        let [roll, pitch, yaw] = i.attitude_deg.map(f64::to_radians);
        if pitch.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(problem("initial.attitude_deg", "pitch must lie strictly between −90° and 90°"));
        }
        let mut state = State::hover(position).with_load_angles(LoadAngles { theta, phi });
        state.velocity = Vector3::from(i.velocity);
        state.world_from_body = slung_math::rotation::from_euler_angles(roll, pitch, yaw);
        state.angular_velocity_body = Vector3::from(i.body_rates);
        // ṅ from the load-angle rates: differentiate −Λ(θ_c, φ_c).
        let [theta_rate, phi_rate] = i.load_angle_rates;
        let (st, ct) = slung_math::sin_cos(theta);
        let (sp, cp) = slung_math::sin_cos(phi);
        state.cable_direction_rate = -Vector3::new(
            ct * cp * theta_rate - st * sp * phi_rate,
            cp * phi_rate,
            -st * cp * theta_rate - ct * sp * phi_rate,
        );
        if let Some(load) = load_position {
            let l = params.load.cable_length;
            state = state.with_load_at(load, Vector3::zeros(), l);
            let distance = l + state.cable_extension;
            let key = if i.load_position.is_some() { "initial.load_position" } else { "ground" };
            if distance < 0.1 * l {
                return Err(problem(key, format!("the load would start {distance:.3} m from the vehicle (inside it)")));
            }
            match params.load.cable {
                CableModel::Rigid if state.cable_extension.abs() > 1e-9 => {
                    return Err(problem(
                        key,
                        format!(
                            "the load would start {distance:.3} m from the vehicle on a rigid {l} m cable; \
                             a slack start needs [cable] model = \"hybrid\" or \"elastic\""
                        ),
                    ));
                }
                CableModel::Rigid | CableModel::Hybrid if state.cable_extension > 1e-9 => {
                    return Err(problem(
                        key,
                        format!("the load would start {distance:.3} m from the vehicle, beyond the {l} m cable"),
                    ));
                }
                CableModel::Rigid | CableModel::Hybrid if state.cable_extension > 0.0 => {
                    state.cable_extension = 0.0;
                }
                _ => {}
            }
        }
        let load_z = state.load_position(params.load.cable_length).z;
        // With a ground contact the load may rest on it (the contact pushes it out).
        if load_z - self.bodies.load_radius < -1e-9 {
            return Err(problem(
                if i.position.is_some() { "initial.position" } else { "load.cable_length" },
                format!("the load would start {:.3} m below the ground (z = 0)", self.bodies.load_radius - load_z),
            ));
        }
        Ok(state.projected())
    }

    /// The listed and generated obstacles, indexed; none overlapping, none at the start,
    /// the target or the initial position.
    fn forest(&self, initial: &State, reference: &ReferenceSpec) -> Result<Forest, Problem> {
        let mut all = Vec::with_capacity(self.obstacles.len());
        for (i, o) in self.obstacles.iter().enumerate() {
            o.validate(i).map_err(|e| {
                let slung_avoidance::AvoidanceError::InvalidObstacle { field, .. } = &e else {
                    return problem(format!("obstacles[{i}]"), e.to_string());
                };
                let key = field.split('.').next().unwrap_or(field);
                problem(format!("obstacles[{i}].{key}"), e.to_string())
            })?;
            all.push(*o);
        }
        if let Some(spec) = &self.forest {
            let generated = spec.generate().map_err(|e| library("forest", e.key(), e))?;
            all.extend(generated);
        }
        let forest = Forest::try_new(all, self.avoidance.sensing_range.max(1.0))
            .map_err(|e| library("obstacles", e.key(), e))?;
        if let Some((a, b)) = forest.first_overlap() {
            let listed = self.obstacles.len();
            let name = |i: usize| {
                if i < listed { format!("obstacles[{i}]") } else { format!("generated trunk {}", i - listed) }
            };
            let key = if b < listed { format!("obstacles[{b}]") } else { "forest".to_string() };
            return Err(problem(key, format!("{} overlaps {}", name(b), name(a))));
        }
        let inside = |point: Vector2<f64>, key: &str, what: &str| -> Result<(), Problem> {
            match forest.contains(&point, self.bodies.vehicle_radius) {
                Some(i) => Err(problem(
                    key,
                    format!(
                        "the {what} ({:.3}, {:.3}) is inside obstacle {i} (with the vehicle's radius)",
                        point.x, point.y
                    ),
                )),
                None => Ok(()),
            }
        };
        if self.avoidance.kind != FieldKind::None || !forest.is_empty() {
            if let ReferenceSpec::Mission(m) = reference {
                inside(m.params().start, "mission.start", "start")?;
                if let Some(written) = &self.mission {
                    inside(written.target, "mission.target", "target")?;
                }
                // An air drop's line runs on past the target to where the vehicle stops.
                inside(m.params().target, "mission.target", "end of the line flown past the target")?;
            }
            let key = if self.initial.position.is_some() { "initial.position" } else { "mission.start" };
            inside(initial.position.xy(), key, "initial position")?;
        }
        Ok(forest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HOVER: &str = "name = \"h\"\nduration_s = 1.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n";

    fn error(text: &str) -> ScenarioError {
        Scenario::from_toml_named(text, "t.toml").expect_err("invalid")
    }

    #[test]
    fn a_library_parameter_is_reported_at_its_scenario_key_and_line() {
        // The dynamics crate names it `gravity`; the file has it under [environment].
        let e = error(&format!("{HOVER}\n[environment]\ngravity = -9.81\n"));
        assert_eq!(e.key.as_deref(), Some("environment.gravity"));
        assert_eq!(e.location, Some(crate::error::Location { line: 7, column: 11 }));
        let e = error(&format!("{HOVER}\n[vehicle]\nmotor_time_constant_s = -0.1\n"));
        assert_eq!(e.key.as_deref(), Some("vehicle.motor_time_constant_s"));
        let e = error(&format!("{HOVER}\n[controller.pfl]\nmax_tilt_deg = 95.0\n"));
        assert_eq!(e.key.as_deref(), Some("controller.pfl.max_tilt_deg"));
        // The key once, not again in the message (issue #24).
        assert_eq!(e.to_string(), "t.toml:7:16: `controller.pfl.max_tilt_deg`: 95 is invalid");
    }

    #[test]
    fn a_zero_yaw_moment_is_an_error_not_a_panic() {
        let e = error(&format!("{HOVER}\n[vehicle]\nyaw_moment_per_thrust = 0.0\n"));
        assert_eq!(e.key.as_deref(), Some("vehicle.yaw_moment_per_thrust"));
    }

    #[test]
    fn the_forest_is_built_once_with_listed_and_generated_obstacles() {
        let text = format!(
            "{HOVER}\n[[obstacles]]\nshape = \"trunk\"\ncentre = [5.0, 5.0]\nradius = 0.2\nheight = 3.0\n\n\
             [forest]\nseed = 1\narea_min = [10.0, -5.0]\narea_max = [30.0, 5.0]\ndensity_per_ha = 400.0\n"
        );
        let scenario = Scenario::from_toml(&text).unwrap();
        // 400 per hectare over 200 m²: about 8 generated, plus the listed one.
        let n = scenario.obstacles().len();
        assert!((4..=13).contains(&n), "{n} obstacles");
        assert_eq!(scenario.forest().len(), n);
        assert!(scenario.obstacles().iter().any(|o| (o.centre() - nalgebra::Vector2::new(5.0, 5.0)).norm() < 1e-12));
    }

    #[test]
    fn the_start_inside_a_trunk_names_the_initial_position() {
        let text = "name = \"m\"\n[mission]\nstart = [0.0, 0.0]\ntarget = [5.0, 0.0]\n\n\
                    [[obstacles]]\nshape = \"trunk\"\ncentre = [0.1, 0.0]\nradius = 0.2\nheight = 3.0\n";
        assert_eq!(error(text).key.as_deref(), Some("mission.start"));
    }

    #[test]
    fn overrides_are_validated_again_and_name_their_key() {
        let scenario = Scenario::from_toml(HOVER).unwrap();
        let heavier = scenario.with_overrides([("load.mass", toml::Value::Float(0.08))]).unwrap();
        assert_eq!((heavier.params().load.mass, scenario.params().load.mass), (0.08, 0.05));
        let e = scenario.with_overrides([("load.mass", toml::Value::Float(-1.0))]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("load.mass"));
        let e = scenario.with_overrides([("name.first", toml::Value::Integer(1))]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("name.first"));
    }

    /// Issue #37: an error after overrides named "NAME (with overrides)" and a line of the
    /// re-serialised text. It names the file: at the override for a key an override set, at
    /// the file's line for a key none did, through overrides of overrides alike.
    #[test]
    fn an_error_after_overrides_names_the_file_and_the_override_not_the_reserialised_text() {
        let text = format!("{HOVER}[log]\nrate_hz = 100.0\n");
        let scenario = Scenario::from_toml_named(&text, "u.toml").unwrap();
        let e = scenario.with_overrides([("load.mass", toml::Value::Float(f64::NAN))]).unwrap_err();
        assert_eq!((e.location, e.assignment.as_deref()), (None, Some("load.mass=nan")), "{e}");
        assert_eq!(e.to_string(), "u.toml: load.mass=nan: `load.mass`: NaN is invalid: must be finite and > 0");
        let faster = scenario.with_overrides([("controller.rate_hz", toml::Value::Float(50.0))]).unwrap();
        for scenario in [&scenario, &faster] {
            // 1/0.003 s is no multiple of the file's 100 Hz log rate: at the file's line 6.
            let e = scenario.with_overrides([("physics.dt", toml::Value::Float(0.003))]).unwrap_err();
            assert_eq!(e.key.as_deref(), Some("log.rate_hz"), "{e}");
            assert_eq!(
                (e.location, e.assignment.as_deref()),
                (Some(crate::error::Location { line: 6, column: 11 }), None)
            );
            assert!(e.to_string().starts_with("u.toml:6:11: `log.rate_hz`: 100 Hz does not divide"), "{e}");
        }
        let e = scenario.with_overrides([("release", toml::Value::Integer(1))]).unwrap_err();
        assert_eq!((e.key.as_deref(), e.assignment.as_deref()), (Some("release"), Some("release=1")), "{e}");
    }

    /// A wind with no drag to act through is an error at the wind's table, not a still-air
    /// run (issue #24); a log rate that does not divide the physics rate is one at its key.
    #[test]
    fn a_wind_without_drag_and_a_log_rate_that_rounds_are_located_errors() {
        let wind = format!("{HOVER}[environment.wind]\nmean = [2.0, 0.0, 0.0]\n");
        let e = error(&wind);
        assert_eq!(e.key.as_deref(), Some("environment.wind"), "{e}");
        assert!(e.message.contains("drag_area"), "{e}");
        assert_eq!(e.location.unwrap().line, 5, "{e}");
        Scenario::from_toml(&format!("{wind}[load]\ndrag_area = 0.01\n")).unwrap();
        let e = error(&format!("{HOVER}[log]\nrate_hz = 300.0\n"));
        assert_eq!(e.key.as_deref(), Some("log.rate_hz"), "{e}");
        assert!(e.message.contains("does not divide the physics rate (1000 Hz"), "{e}");
        let e = error(&format!("{HOVER}[log]\nscene_rate_hz = 3000.0\n"));
        assert_eq!(e.key.as_deref(), Some("log.scene_rate_hz"), "{e}");
    }

    /// A team's keys in a single vehicle's scenario are errors at their key, not ignored.
    #[test]
    fn a_teams_keys_without_a_team_are_located_errors() {
        let e = error(&format!("{HOVER}[initial]\nload_velocity = [0.0, 0.0, 1.0]\n"));
        assert_eq!(e.key.as_deref(), Some("initial.load_velocity"), "{e}");
        let e = error(&format!(
            "{HOVER}[controller]\nkind = \"load_geometric\"\n[controller.formation]\nspread_deg = 30.0\n"
        ));
        assert_eq!(e.key.as_deref(), Some("controller.formation"), "{e}");
    }

    /// Two vehicles on 0.5 m cables around a load at (0, 0, 1); `{a}` and `{b}` their positions.
    fn team(a: &str, b: &str, extra: &str) -> String {
        format!(
            "name = \"t\"\nduration_s = 1.0\n[load]\nmass = 0.1\n[hover]\nposition = [0.0, 0.0, 1.0]\n\
             [initial]\nload_position = [0.0, 0.0, 1.0]\n{extra}\n\
             [[vehicles]]\nname = \"a\"\ncable_length = 0.5\n[vehicles.initial]\nposition = {a}\n\
             [[vehicles]]\nname = \"b\"\ncable_length = 0.5\n[vehicles.initial]\nposition = {b}\n"
        )
    }

    /// Issue #37: a team's vehicle that no formation can hold (below the load, or its cable 75°
    /// or more from the vertical) is an error at its position that says the limit, whichever
    /// team law flies it; a formation given by `spread_deg` holds a low start's cable.
    #[test]
    fn a_team_vehicle_outside_the_formations_limit_is_reported_at_its_position() {
        let above = "[-0.3, 0.0, 1.4]";
        for kind in ["pfl", "load_geometric"] {
            let controller = format!("[controller]\nkind = \"{kind}\"");
            let e = error(&team(above, "[0.0, 0.0, 0.5]", &controller));
            assert_eq!(e.key.as_deref(), Some("vehicles[1].initial.position"), "{e}");
            assert!(e.message.contains("0.500 m below the load") && e.message.contains("75°"), "{e}");
            assert_eq!(e.location.map(|l| l.line), Some(20), "{e}");
            // 80° from the vertical: above the load, but beyond the limit.
            let low = "[0.492403876506104, 0.0, 1.086824088833465]";
            let e = error(&team(low, above, &controller));
            assert_eq!(e.key.as_deref(), Some("vehicles[0].initial.position"), "{e}");
            assert!(e.message.contains("80.0° from the vertical") && e.message.contains("75°"), "{e}");
            Scenario::from_toml(&team(low, above, &format!("{controller}\n[controller.formation]\nspread_deg = 30.0")))
                .unwrap();
        }
    }

    /// Issue #37: `vehicles = []` flew the single vehicle; it is an error at `vehicles`.
    #[test]
    fn an_empty_team_is_a_located_error_not_a_single_vehicle_run() {
        let e = error(&format!("vehicles = []\n{HOVER}"));
        assert_eq!(e.key.as_deref(), Some("vehicles"), "{e}");
        assert_eq!(e.location, Some(crate::error::Location { line: 1, column: 12 }), "{e}");
        assert!(e.message.contains("a team of no vehicles"), "{e}");
    }

    #[test]
    fn an_unreadable_file_is_named_without_a_location() {
        let e = Scenario::from_path("/nonexistent/scenario.toml").unwrap_err();
        assert_eq!(e.location, None);
        assert!(e.to_string().starts_with("/nonexistent/scenario.toml: cannot read: "), "{e}");
    }
}
