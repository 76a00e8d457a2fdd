//! Several vehicles carrying one load (`[[vehicles]]`): the team's part of a scenario, checked
//! once. Each vehicle hangs on its own rigid cable from the point-mass load; its initial
//! position must lie on its cable's sphere around `[initial] load_position` and its velocity
//! relative to the load across its cable. The mission or hover is the load's reference. The
//! tables a team shares with a single vehicle (mission, hover, timing, log, success) are
//! checked by the single vehicle's validation, on the team's first vehicle and its cable.

use std::collections::HashSet;

use nalgebra::Vector3;
use slung_avoidance::FieldKind;
use slung_control::{
    ClosedLoop, DetectorParams, DropAim, Mission, MissionStart, Notice, OpenLoopController, Release, ReleaseTrigger,
    TeamController, TeamFormation, TeamLoadGeometric, TeamOpenLoop, TeamPfl, Timing, VehicleRepulsion,
};
use slung_dynamics::{
    GroundParams, Integrator, MAX_TEAM, Member, SystemParams, TeamDrag, TeamModel, TeamParams, TeamState,
};

use crate::scenario::ReferenceSpec;
use crate::scenario::build::{mission_duration, open_loop, vehicle_params};
use crate::scenario::problem::{Problem, finite, library, problem};
use crate::scenario::schema::{
    ControllerKind, ControllerModel, RawCableModel, RawInitial, RawScenario, RawTeamVehicle,
};

/// How far a vehicle may start off its cable's sphere, m (and its relative velocity along its
/// cable, m/s): the rigid cable holds it exactly.
const ON_SPHERE: f64 = 1e-6;

/// A validated team: its vehicles' names, the model's parameters, the start, the controller and
/// the loop that flies them.
#[derive(Debug, Clone)]
pub struct TeamSpec {
    pub(crate) names: Vec<String>,
    pub(crate) params: TeamParams,
    pub(crate) initial: TeamState,
    pub(crate) controller: TeamControllerSpec,
    /// The team's loop (model, rotors, integrator, timing, onboard loops), calm: each run adds
    /// its gusts.
    pub(crate) closed_loop: ClosedLoop<TeamModel>,
    pub(crate) reference: ReferenceSpec,
}

/// A team's controller, built (each run flies a fresh copy).
#[derive(Debug, Clone)]
pub enum TeamControllerSpec {
    /// The load tracked through the cables held in a formation.
    LoadGeometric(TeamLoadGeometric),
    /// Each vehicle its own open-loop schedule.
    OpenLoop(TeamOpenLoop),
    /// Each vehicle flies its place in the formation with the paper's PFL (ref. \[27\]).
    Pfl(TeamPfl),
}

impl TeamControllerSpec {
    /// A fresh copy of the controller, boxed.
    pub fn boxed(&self) -> Box<dyn TeamController + Send + Sync> {
        match self {
            Self::LoadGeometric(c) => Box::new(c.clone()),
            Self::OpenLoop(c) => Box::new(c.clone()),
            Self::Pfl(c) => Box::new(c.clone()),
        }
    }
}

impl TeamSpec {
    /// The vehicles' names, in the team's order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The team's model parameters.
    pub fn params(&self) -> &TeamParams {
        &self.params
    }

    /// The team's state at t = 0.
    pub fn initial(&self) -> &TeamState {
        &self.initial
    }

    /// The controller as built.
    pub fn controller(&self) -> &TeamControllerSpec {
        &self.controller
    }

    /// The radius of the team's footprint around the load, m: the farthest vehicle's
    /// horizontal distance from the load at the start, plus `bodies.vehicle_radius` (what a
    /// planner must keep clear of the obstacles, the formation being held).
    pub fn footprint_radius(&self, bodies: &slung_avoidance::BodyGeometry) -> f64 {
        let lengths = &self.params.cable_lengths;
        let load = self.initial.load_position.xy();
        let farthest = (0..self.initial.members.len())
            .map(|i| (self.initial.vehicle_position(i, lengths[i]).xy() - load).norm())
            .fold(0.0, f64::max);
        farthest + bodies.vehicle_radius.max(bodies.load_radius)
    }

    /// The team's closed loop (model, rotors, integrator, timing, onboard loops).
    pub fn closed_loop(&self) -> &ClosedLoop<TeamModel> {
        &self.closed_loop
    }

    /// The load's reference.
    pub fn reference(&self) -> &ReferenceSpec {
        &self.reference
    }
}

/// What the team's check leaves for the shared tables' check to finish.
pub(crate) struct TeamParts {
    names: Vec<String>,
    params: TeamParams,
    initial: TeamState,
    kind: ControllerKind,
    schedules: Vec<OpenLoopController>,
    spread: Option<f64>,
    repulsion: VehicleRepulsion,
    drag: TeamDrag,
    cable: slung_dynamics::CableModel,
}

fn key(i: usize, rest: &str) -> String {
    format!("vehicles[{i}].{rest}")
}

impl RawScenario {
    /// The team's own checks, and the single-vehicle view of the scenario (its first vehicle
    /// and cable) on which the shared tables are checked.
    pub(crate) fn team_parts(&self) -> Result<(TeamParts, RawScenario), Problem> {
        self.refuse_single_vehicle_keys()?;
        let vehicles = &self.vehicles;
        if vehicles.len() > MAX_TEAM {
            return Err(problem(key(MAX_TEAM, "name"), format!("a team has at most {MAX_TEAM} vehicles")));
        }
        let mut seen = HashSet::new();
        for (i, v) in vehicles.iter().enumerate() {
            let valid = !v.name.is_empty() && v.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !valid {
                return Err(problem(
                    key(i, "name"),
                    "a vehicle's name must be non-empty ASCII letters, digits, `_` or `-` (it heads CSV columns)",
                ));
            }
            if !seen.insert(v.name.as_str()) {
                return Err(problem(key(i, "name"), format!("`{}` names two vehicles", v.name)));
            }
        }
        let load_position = self
            .initial
            .load_position
            .ok_or_else(|| problem("initial", "a team needs initial.load_position (m): its vehicles hang from it"))?;
        finite("initial.load_position", &load_position)?;
        let load_velocity = self.initial.load_velocity.unwrap_or_default();
        finite("initial.load_velocity", &load_velocity)?;
        let (load_position, load_velocity) = (Vector3::from(load_position), Vector3::from(load_velocity));
        let cable = self.cable_model()?;
        // The load's and the world's parameters at their own keys, before each vehicle is
        // checked carrying its share of the load.
        for (key, value) in [("load.mass", self.load.mass), ("environment.gravity", self.environment.gravity)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(problem(key, format!("{value} is invalid: must be finite and > 0")));
            }
        }
        // An elastic cable may start stretched or slack; a rigid one on its sphere.
        let elastic = matches!(cable, slung_dynamics::CableModel::Elastic { .. });
        let mut params = TeamParams {
            vehicles: Vec::with_capacity(vehicles.len()),
            cable_lengths: Vec::with_capacity(vehicles.len()),
            load_mass: self.load.mass,
            gravity: self.environment.gravity,
        };
        let mut members = slung_dynamics::PerVehicle::new();
        for (i, v) in vehicles.iter().enumerate() {
            let vehicle = vehicle_params(&v.vehicle(), &format!("vehicles[{i}]"))?;
            let l = v.cable_length;
            if !(l.is_finite() && l > 0.0) {
                return Err(problem(key(i, "cable_length"), "must be finite and > 0 m"));
            }
            // The single vehicle's checks of a vehicle's parameters, on this one carrying its
            // share of the load (a light vehicle may not lift the whole load alone).
            let mut alone = SystemParams { vehicle: vehicle.clone(), ..SystemParams::ardrone_paper(l) };
            alone.load.mass = self.load.mass / vehicles.len() as f64;
            alone.validate().map_err(|e| {
                // At its scenario key (`vehicle.motor_time_constant_s`), this vehicle's.
                let mut p = library(&format!("vehicles[{i}]"), e.key(), e);
                if let Some(field) = p.key.strip_prefix("vehicle.") {
                    p.key = key(i, field);
                }
                p
            })?;
            if v.drag_area.is_some_and(|a| !(a.is_finite() && a >= 0.0)) {
                return Err(problem(key(i, "drag_area"), "must be finite and >= 0 m²"));
            }
            members.push(member(i, v, load_position, load_velocity, elastic)?);
            params.vehicles.push(vehicle);
            params.cable_lengths.push(l);
        }
        TeamModel::try_new(params.clone()).map_err(|e| library("vehicles", e.key(), e))?;
        if let slung_dynamics::CableModel::Elastic { stiffness, .. } = cable {
            // The fastest axial mode: the load bouncing on every cable against the lightest
            // vehicle, ω² ≤ k (N/m_L + 1/m_i) (one vehicle's √(k/μ)). RK4 resolves it only
            // while ω h stays small.
            let lightest = params.vehicles.iter().map(|v| v.mass).fold(f64::INFINITY, f64::min);
            let n = params.vehicles.len() as f64;
            let omega_h = (stiffness * (n / params.load_mass + 1.0 / lightest)).sqrt() * self.physics.dt;
            if !stiffness.is_finite() || omega_h > 1.0 {
                return Err(problem(
                    "cable.stiffness",
                    format!(
                        "too stiff for physics.dt: sqrt(k (N/m_L + 1/m_i)) * dt = {omega_h:.2} for the team (needs <= 1)"
                    ),
                ));
            }
        }
        // On the constraint manifold to the last bit, as the integrators leave every step.
        let initial = TeamState::new(load_position, load_velocity, members).projected();
        let own: Vec<bool> = vehicles.iter().map(|v| v.controller.is_some()).collect();
        let (kind, schedules) = if own.iter().any(|&o| o) {
            if let Some(i) = own.iter().position(|&o| !o) {
                return Err(problem(
                    format!("vehicles[{i}]"),
                    "every vehicle of a team flies its own [vehicles.controller], or none does",
                ));
            }
            let schedules = vehicles
                .iter()
                .enumerate()
                .map(|(i, v)| schedule(i, v, &params.vehicles[i]))
                .collect::<Result<Vec<_>, _>>()?;
            (ControllerKind::OpenLoop, schedules)
        } else {
            match self.controller.kind {
                kind @ (ControllerKind::LoadGeometric | ControllerKind::Pfl) => (kind, Vec::new()),
                ControllerKind::OpenLoop => {
                    return Err(problem(
                        "controller.kind",
                        "a team's open-loop schedules are each vehicle's own: [vehicles.controller] kind = \"open_loop\"",
                    ));
                }
                ControllerKind::Geometric => {
                    return Err(problem(
                        "controller.kind",
                        "a team flies kind = \"pfl\" or \"load_geometric\" (or each vehicle its own open-loop \
                         schedule): the SE(3) baseline ignores the load, and a team's vehicles share one",
                    ));
                }
            }
        };
        let spread = match self.controller.formation.and_then(|f| f.spread_deg) {
            Some(deg) if !(deg.is_finite() && (0.0..slung_control::MAX_SPREAD_DEG).contains(&deg)) => {
                return Err(problem(
                    "controller.formation.spread_deg",
                    format!("must lie in [0°, {}°)", slung_control::MAX_SPREAD_DEG),
                ));
            }
            spread => spread.map(f64::to_radians),
        };
        // The PFL team's gains, read by it alone, as `[controller.pfl]` is: a scenario can
        // carry both laws' gains and fly either.
        let repulsion = self.controller.formation.and_then(|f| f.repulsion);
        let repulsion = repulsion.unwrap_or_default();
        repulsion.validate().map_err(|e| library("controller.formation.repulsion", e.key(), e))?;
        let drag = TeamDrag {
            vehicle_drag_areas: vehicles.iter().map(|v| v.drag_area.unwrap_or(0.0)).collect(),
            load_drag_area: self.load.drag_area,
            air_density: self.environment.air_density,
        };
        let single = self.single_view(&initial, &params)?;
        Ok((
            TeamParts {
                names: vehicles.iter().map(|v| v.name.clone()).collect(),
                params,
                initial,
                kind,
                schedules,
                spread,
                repulsion,
                drag,
                cable,
            },
            single,
        ))
    }

    /// Keys a team does not use (its vehicles carry their own) and what a team does not fly
    /// yet: each a located error, never ignored.
    fn refuse_single_vehicle_keys(&self) -> Result<(), Problem> {
        let not_for_a_team = |key: &str, why: &str| Err(problem(key, format!("not for a team: {why}")));
        if self.vehicle.is_some() {
            return not_for_a_team("vehicle", "each [[vehicles]] entry has its own vehicle keys");
        }
        if self.load.cable_length.is_some() {
            return not_for_a_team("load.cable_length", "each vehicle has its own cable_length");
        }
        let i: &RawInitial = &self.initial;
        let single_start = [
            ("initial.position", i.position.is_some()),
            ("initial.velocity", i.velocity != [0.0; 3]),
            ("initial.attitude_deg", i.attitude_deg != [0.0; 3]),
            ("initial.body_rates", i.body_rates != [0.0; 3]),
            ("initial.load_angles_deg", i.load_angles_deg != [0.0; 2]),
            ("initial.load_angle_rates", i.load_angle_rates != [0.0; 2]),
        ];
        if let Some((key, _)) = single_start.iter().find(|(_, given)| *given) {
            return not_for_a_team(key, "each vehicle starts from its own [vehicles.initial]");
        }
        if self.cable.model == RawCableModel::Hybrid {
            return Err(problem(
                "cable.model",
                "a team's cables are \"rigid\" or \"elastic\": the hybrid cable's slack and jerks are one \
                 cable's (not for a team yet)",
            ));
        }
        if self.ground.is_some() && self.cable.model != RawCableModel::Elastic {
            return Err(problem(
                "ground",
                "a team over the ground flies on elastic cables ([cable] model = \"elastic\"): a load resting on \
                 the ground leaves its cables slack, which a rigid cable cannot be",
            ));
        }
        if !self.controller.schedule.is_empty() {
            return not_for_a_team("controller.schedule", "each vehicle has its own [[vehicles.controller.schedule]]");
        }
        Ok(())
    }

    /// The scenario as its first vehicle would fly it alone with the load on its cable: the
    /// tables a team shares with one vehicle are checked on it, by the one validation.
    fn single_view(&self, initial: &TeamState, params: &TeamParams) -> Result<RawScenario, Problem> {
        let first = &self.vehicles[0];
        let mut single = self.clone();
        single.vehicles = Vec::new();
        // A team's faults name its vehicles: the team checks them.
        single.faults = Vec::new();
        single.vehicle = Some(first.vehicle());
        // The single view's "a wind acts only through drag" asks whether any body has drag.
        let team_drag: f64 = self.vehicles.iter().filter_map(|v| v.drag_area).sum();
        if let Some(vehicle) = &mut single.vehicle {
            vehicle.drag_area = Some(team_drag);
        }
        single.load.cable_length = Some(params.cable_lengths[0]);
        single.initial = RawInitial {
            // On its cable's sphere even if an elastic cable starts stretched: the single view
            // checks the shared tables, not the stretch.
            position: Some(
                (initial.load_position - params.cable_lengths[0] * initial.members[0].cable_direction).into(),
            ),
            load_position: Some(initial.load_position.into()),
            ..RawInitial::default()
        };
        single.controller.formation = None;
        if let Some(own) = &first.controller {
            // Open-loop vehicles: the single view flies the first one's schedule (a hover over
            // its start is then its reference, as for one open-loop vehicle).
            (single.controller.kind, single.controller.schedule) = (own.kind, own.schedule.clone());
        }
        Ok(single)
    }
}

/// Vehicle `i`'s member of the team: its cable from its initial position to the load.
fn member(
    i: usize,
    v: &RawTeamVehicle,
    load: Vector3<f64>,
    load_velocity: Vector3<f64>,
    elastic: bool,
) -> Result<Member, Problem> {
    let start = &v.initial;
    finite(&key(i, "initial.position"), &start.position)?;
    finite(&key(i, "initial.velocity"), &start.velocity)?;
    finite(&key(i, "initial.attitude_deg"), &start.attitude_deg)?;
    finite(&key(i, "initial.body_rates"), &start.body_rates)?;
    let to_load = load - Vector3::from(start.position);
    let l = v.cable_length;
    let distance = to_load.norm();
    if elastic && distance < ON_SPHERE {
        return Err(problem(key(i, "initial.position"), "is at the load: its cable has no direction"));
    }
    if !elastic && (distance - l).abs() > ON_SPHERE {
        return Err(problem(
            key(i, "initial.position"),
            format!(
                "is {distance:.6} m from the load (initial.load_position), not on its {l} m cable: {:+.6} m off",
                distance - l
            ),
        ));
    }
    let q = to_load / distance;
    let relative = load_velocity - Vector3::from(start.velocity);
    let along = relative.dot(&q);
    if !elastic && along.abs() > ON_SPHERE {
        return Err(problem(
            key(i, "initial.velocity"),
            format!(
                "moves {along:+.6} m/s along its cable relative to the load: a rigid cable's relative velocity \
                 is across it"
            ),
        ));
    }
    // An elastic cable starts as far and as fast as the bodies say (stretched, or slack).
    let (extension, extension_rate, rho) = if elastic { (distance - l, along, distance) } else { (0.0, 0.0, l) };
    let [roll, pitch, yaw] = start.attitude_deg.map(f64::to_radians);
    if pitch.abs() >= std::f64::consts::FRAC_PI_2 {
        return Err(problem(key(i, "initial.attitude_deg"), "pitch must lie strictly between −90° and 90°"));
    }
    Ok(Member {
        world_from_body: slung_math::rotation::from_euler_angles(roll, pitch, yaw),
        angular_velocity_body: Vector3::from(start.body_rates),
        cable_direction: q,
        cable_direction_rate: (relative - along * q) / rho,
        cable_extension: extension,
        cable_extension_rate: extension_rate,
    })
}

/// What the team's build takes from the shared tables' check on the single view.
pub(crate) struct Shared<'a> {
    pub(crate) timing: Timing,
    pub(crate) integrator: Integrator,
    /// The single view's reference (its first vehicle's), rebuilt for the load.
    pub(crate) reference: &'a ReferenceSpec,
    /// The single view's release, rebuilt for the team.
    pub(crate) release: Option<&'a Release>,
    pub(crate) ground: Option<GroundParams>,
    pub(crate) arrival_tolerance: f64,
}

/// The single view's `release` for the team believed to be `believed`, whose load flies
/// `mission`: each vehicle its own detector (its own mass and motors, its share of the load's
/// weight, what a formation's cable pulls up with), the trigger on the load (its hover over the
/// target, its fall in an air drop: the tracked body is the load, its cable of no length).
fn team_release(single: &Release, mission: Option<&Mission>, believed: &TeamParams, tolerance: f64) -> Release {
    let n = believed.vehicles.len();
    let notice = match &single.notice {
        Notice::Detected(template) => Notice::Detected(
            believed
                .vehicles
                .iter()
                .map(|v| DetectorParams {
                    vehicle_mass: v.mass,
                    load_mass: believed.load_mass / n as f64,
                    motor_time_constant: v.motor_time_constant,
                    ..template[0]
                })
                .collect(),
        ),
        other => other.clone(),
    };
    let trigger = match (&single.trigger, mission) {
        (ReleaseTrigger::Hovering { position, .. }, Some(m)) => {
            ReleaseTrigger::Hovering { after_s: m.arrival_time() + m.params().hold_s, position: *position, tolerance }
        }
        (ReleaseTrigger::InPassing(aim), _) => {
            ReleaseTrigger::InPassing(DropAim { cable_length: 0.0, load_mass: believed.load_mass, ..*aim })
        }
        (other, _) => other.clone(),
    };
    Release { trigger, notice }
}

/// Vehicle `i`'s open-loop schedule.
fn schedule(
    i: usize,
    v: &RawTeamVehicle,
    params: &slung_dynamics::VehicleParams,
) -> Result<OpenLoopController, Problem> {
    let Some(controller) = &v.controller else { unreachable!("checked by the caller") };
    if controller.kind != ControllerKind::OpenLoop {
        return Err(problem(
            key(i, "controller.kind"),
            "a team's vehicle flies its own controller only as kind = \"open_loop\"",
        ));
    }
    if controller.schedule.is_empty() {
        return Err(problem(
            key(i, "controller"),
            "an open-loop vehicle needs [[vehicles.controller.schedule]] entries",
        ));
    }
    open_loop(params, &controller.schedule, &format!("vehicles[{i}].controller"))
}

impl TeamParts {
    /// The team, built with the scenario's controller tables and what the shared tables' check
    /// made (`shared`: the timing, the integrator, the reference, rebuilt to start at the load,
    /// the release, rebuilt for the team's load and vehicles, and the ground).
    pub(crate) fn build(self, raw: &RawScenario, shared: Shared<'_>) -> Result<TeamSpec, Problem> {
        let (gains, pfl_gains) = (raw.controller.load_geometric, raw.pfl_gains());
        let (attitude_loop, duration_s) = (raw.controller.attitude_loop, raw.duration_s);
        let reference = match shared.reference {
            ReferenceSpec::Mission(m) => ReferenceSpec::Mission(
                Mission::try_new(m.params().clone(), MissionStart { height: self.initial.load_position.z, yaw: 0.0 })
                    .map_err(|e| problem("mission", e.to_string()))?,
            ),
            ReferenceSpec::Hover(h) => ReferenceSpec::Hover(*h),
        };
        let mission = match &reference {
            ReferenceSpec::Mission(m) => Some(m),
            ReferenceSpec::Hover(_) => None,
        };
        // Without a duration, the single vehicle's rule on the load's own mission.
        let duration = match (duration_s, mission) {
            (None, Some(m)) => mission_duration(
                m,
                raw.avoidance.kind == FieldKind::LatticePlanner,
                matches!(shared.release.map(|r| &r.trigger), Some(ReleaseTrigger::Hovering { .. })),
            ),
            _ => shared.timing.duration,
        };
        let believed = self.believed(&raw.controller.model);
        let mut model = TeamModel::try_new(self.params.clone())
            .and_then(|m| m.with_drag(self.drag.clone()))
            .and_then(|m| m.with_cable(self.cable))
            .map_err(|e| problem(e.key().unwrap_or("load"), e.to_string()))?;
        if let Some(ground) = shared.ground {
            let lightest = self.params.vehicles.iter().map(|v| v.mass).fold(self.params.load_mass, f64::min);
            ground
                .validate(lightest, self.params.gravity, shared.timing.physics_dt)
                .map_err(|e| library("ground", e.key(), e))?;
            model = model.with_ground(ground).map_err(|e| problem("ground", e.to_string()))?;
        }
        let inertias: Vec<_> = believed.vehicles.iter().map(|v| v.inertia).collect();
        let closed_loop = ClosedLoop::new(model, Timing { duration, ..shared.timing })
            .map_err(|e| problem("duration_s", e.to_string()))?
            .with_integrator(shared.integrator);
        let closed_loop = match shared.release {
            Some(release) => closed_loop
                .with_release(team_release(release, mission, &believed, shared.arrival_tolerance))
                .map_err(|e| library("release", e.key(), e))?,
            None => closed_loop,
        };
        // Checked already by the single view's validation, on the same timing.
        let closed_loop = match attitude_loop {
            Some(law) => closed_loop
                .with_attitude_loop(law, &inertias)
                .map_err(|e| library("controller.attitude_loop", e.key(), e))?,
            None => closed_loop,
        };
        let controller = match self.kind {
            ControllerKind::OpenLoop => TeamControllerSpec::OpenLoop(TeamOpenLoop { schedules: self.schedules }),
            kind => {
                self.check_formation_start()?;
                let formation = self.formation_from_start();
                let formation = match self.spread {
                    Some(spread) => formation.with_spread(spread),
                    None => formation,
                };
                if kind == ControllerKind::Pfl {
                    TeamControllerSpec::Pfl(
                        TeamPfl::try_new(believed, pfl_gains, formation, self.repulsion)
                            .map_err(|e| library("controller.pfl", e.key(), e))?,
                    )
                } else {
                    let law = TeamLoadGeometric::try_new(believed, gains, formation)
                        .map_err(|e| problem("controller.load_geometric", e.to_string()))?;
                    TeamControllerSpec::LoadGeometric(match shared.ground {
                        Some(ground) => law.with_ground(ground.load_clearance),
                        None => law,
                    })
                }
            }
        };
        Ok(TeamSpec {
            names: self.names,
            params: self.params,
            initial: self.initial,
            controller,
            closed_loop,
            reference,
        })
    }

    /// What the team's controller believes (`[controller.model]`): its vehicles' mass, cable
    /// length and inertia (one value for every vehicle) and the load's mass, where given; the
    /// plant's otherwise. The values were checked on the single view.
    fn believed(&self, model: &ControllerModel) -> TeamParams {
        let mut believed = self.params.clone();
        for vehicle in &mut believed.vehicles {
            if let Some(m) = model.vehicle_mass {
                vehicle.mass = m;
            }
            if let Some(j) = model.inertia_diagonal {
                vehicle.inertia = nalgebra::Matrix3::from_diagonal(&Vector3::from(j));
            }
        }
        if let Some(l) = model.cable_length {
            believed.cable_lengths.fill(l);
        }
        if let Some(m) = model.load_mass {
            believed.load_mass = m;
        }
        believed
    }

    /// Every vehicle and the load start clear of the obstacles.
    pub(crate) fn check_start(
        &self,
        forest: &slung_avoidance::Forest,
        bodies: &slung_avoidance::BodyGeometry,
    ) -> Result<(), Problem> {
        let load = self.initial.load_position;
        if let Some(o) = forest.contains(&load.xy(), bodies.load_radius) {
            return Err(problem("initial.load_position", format!("is inside obstacle {o} (with bodies.load_radius)")));
        }
        for i in 0..self.initial.members.len() {
            let p = self.initial.vehicle_position(i, self.params.cable_lengths[i]);
            if let Some(o) = forest.contains(&p.xy(), bodies.vehicle_radius) {
                return Err(problem(
                    key(i, "initial.position"),
                    format!("is inside obstacle {o} (with bodies.vehicle_radius)"),
                ));
            }
        }
        Ok(())
    }

    /// Every vehicle starts above the load, and (without `controller.formation.spread_deg`,
    /// when the formation is the start's) its cable less than [`slung_control::MAX_SPREAD_DEG`]
    /// from the vertical: a formation holds its cables up from the load, and a cable only
    /// pulls.
    fn check_formation_start(&self) -> Result<(), Problem> {
        let limit = slung_control::MAX_SPREAD_DEG;
        let load = self.initial.load_position;
        for i in 0..self.initial.members.len() {
            let height = self.initial.vehicle_position(i, self.params.cable_lengths[i]).z - load.z;
            let up = -self.initial.members[i].cable_direction.z;
            let from_vertical = slung_math::acos(up.clamp(-1.0, 1.0)).to_degrees();
            // A slack cable of a formation given its spread holds nothing yet: a vehicle standing
            // on the ground beside its load climbs into its place.
            let slack = self.initial.members[i].cable_extension < 0.0;
            if slack && self.spread.is_some() {
                continue;
            }
            if up <= 1e-9 {
                let (by, side) =
                    if height < 0.0 { (format!("{:.3} m ", -height), "below") } else { (String::new(), "level with") };
                return Err(problem(
                    key(i, "initial.position"),
                    format!(
                        "is {by}{side} the load (initial.load_position): a formation holds every cable above the \
                         load, less than {limit}° from the vertical, so a vehicle below or level with the load \
                         cannot fly in one"
                    ),
                ));
            }
            if self.spread.is_none() && from_vertical >= limit {
                return Err(problem(
                    key(i, "initial.position"),
                    format!(
                        "its cable starts {from_vertical:.1}° from the vertical, and the formation is the start's: \
                         a formation holds each cable less than {limit}° from the vertical; start the vehicle \
                         higher above the load, or set controller.formation.spread_deg"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The formation the team starts in: each vehicle's azimuth around the load and its
    /// cable's angle from the vertical. Cables within 10⁻⁹ rad of their mean form a cone at
    /// the mean (a cone written to a TOML file's digits differs only by its rounding). A cable
    /// straight up has azimuth 0, which its share does not use.
    fn formation_from_start(&self) -> TeamFormation {
        let (mut azimuths, mut spreads) = (Vec::new(), Vec::new());
        for m in &self.initial.members {
            let out = -m.cable_direction;
            azimuths.push(slung_math::atan2(out.y, out.x));
            spreads.push(slung_math::acos(out.z.clamp(-1.0, 1.0)));
        }
        let mean = spreads.iter().sum::<f64>() / spreads.len() as f64;
        if spreads.iter().all(|s| (s - mean).abs() < 1e-9) {
            spreads.fill(mean);
        }
        TeamFormation { spreads, azimuths }
    }
}
