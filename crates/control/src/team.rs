//! Several vehicles carrying one load: the team's closed loop and the load-geometric team
//! controller, after Lee, Sreenath & Kumar, "Geometric control of cooperating multiple
//! quadrotor UAVs with a suspended payload" (CDC 2013), for a point-mass load.
//!
//! The controller tracks the load's reference. With M = m_L + Σ m_i the team's mass, the
//! load's commanded acceleration and the force the cables are to exert on it are
//!
//! ```text
//! a_c = ẍ_Ld − (k_x e_x + k_v e_v) / M            (e_x = x_L − x_Ld, the same gains as N = 1)
//! F_L = m_L (a_c + g e₃)
//! μ_i = F_L / N + (|F_L| / N) ĥ_i                  (cable i's pull on the load, Σ μ_i = F_L)
//! ```
//!
//! (k_x, k_v act on the whole team, as the single-vehicle law's act on vehicle and load: a team
//! flown as stiffly per kilogram scales them by the ratio of the masses), where ĥ_i is vehicle
//! i's formation direction (tan θ_i times its azimuth's horizontal unit vector, less the
//! team's mean, across F_L): the formation term, an internal force Σ = 0 that holds each cable
//! at its spread angle θ_i from F_L, so the vehicles stay apart. A cone has one θ for all; a fan
//! (one cable straight up, θ = 0, the others out to either side in one vertical plane) flies
//! in file, as narrow as one vehicle across that plane. Each vehicle carries its own
//! weight and acceleration, pulls its cable with its share of μ_i, and steers the cable to
//! q_ci = −μ_i/|μ_i| with the single-vehicle law's cable loop (`crate::load_geometric`):
//!
//! ```text
//! F_i = m_i (a_c + g e₃) + (μ_i·q_i + m_i l_i |q̇_i|²) q_i + k_q e_q + k_ω q̇_i,   e_q = q_i × (q_i × q_ci)
//! ```
//!
//! tilt-limited, with the SE(3) attitude law on F_i's direction. With every cable at q_ci,
//! F_i = m_i (a_c + g e₃) + μ_i and Σ_i F_i = M (a_c + g e₃): the team carries itself and the
//! load, and a hover in formation is an exact equilibrium (each tension m_L g / (N cos θ)).
//!
//! The load let go ([`TeamController::release_load`]), each vehicle holds its place in the
//! formation, x_i* = x_Ld − l_i q_i* with q_i* its cable's direction in a hover, as one vehicle
//! without a load would: F_i = m_i (ẍ_Ld + g e₃ − (k_x e_i + k_v ė_i) / M), e_i = x_i − x_i*, the
//! team's gains per kilogram.
//!
//! **Faults.** A vehicle lost to a fault (told, or noticed: [`crate::fault`]) leaves the
//! formation: the others share F_L, now that of the load and of each stopped vehicle hanging
//! from it, (m_L + Σ m_stopped)(a_c + g e₃), in the formation of the vehicles left with their
//! azimuths spaced evenly again ([`TeamFormation::respaced`]); M leaves out the vehicles no
//! longer joined to the load. A vehicle whose cable snapped holds the place it was first
//! commanded at after the fault; a stopped one is commanded nothing.
//!
//! A team flies through the one closed loop ([`crate::ClosedLoop`] of a
//! [`slung_dynamics::TeamModel`]): every vehicle's motors, onboard attitude loop, sensor and
//! load-loss detector as one vehicle's.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{PerVehicle, RotorAllocation, TeamParams, TeamState};

use crate::controller::{ControlOutput, Controller};
use crate::error::ControlError;
use crate::geometric::{attitude_torque, thrust_attitude};
use crate::load_geometric::LoadGeometricGains;
use crate::open_loop::OpenLoopController;
use crate::pfl::{limit_tilt, saturated_acceleration};
use crate::reference::ReferenceSample;

/// Where each vehicle flies around the load: each cable's spread angle θ_i from the load force
/// and each vehicle's azimuth (world frame, from +x towards +y). A cone has one θ for every
/// cable; a fan in a vertical plane (a file along the direction of travel, to pass a gap
/// narrower than a cone) has a cable at θ = 0 straight up and the others out to either side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamFormation {
    /// Spread angle θ_i of each cable from the load force (from the vertical in a hover), rad,
    /// in the team's order.
    pub spreads: Vec<f64>,
    /// Each vehicle's azimuth, rad, in the team's order (any, for a cable at θ_i = 0).
    pub azimuths: Vec<f64>,
}

/// The largest spread of a formation's cable, 75°: a cable's tension is its share of the load
/// force over cos θ, 3.9 times the share at 75°.
pub const MAX_SPREAD_DEG: f64 = 75.0;

impl TeamFormation {
    /// `n` vehicles evenly spaced in azimuth from `first_azimuth` (rad), each cable `spread`
    /// (rad) from the vertical in a hover: a cone.
    pub fn even(n: usize, spread: f64, first_azimuth: f64) -> Self {
        let step = std::f64::consts::TAU / n.max(1) as f64;
        Self { spreads: vec![spread; n], azimuths: (0..n).map(|i| first_azimuth + step * i as f64).collect() }
    }

    /// The formation of the vehicles `kept` (indices, in the team's order) once the others are
    /// lost: each keeps its spread and its place in the order around the load, and their
    /// azimuths are spaced evenly again, 2π/n apart, turned as little as they can be (by the
    /// circular mean of each one's turn), so that the vehicles left are as far apart as n
    /// cables allow and the formation stays balanced (module docs, "Faults").
    pub fn respaced(&self, kept: &[usize]) -> Self {
        let tau = std::f64::consts::TAU;
        let mut around: Vec<usize> = kept.to_vec();
        around.sort_by(|&a, &b| self.azimuths[a].rem_euclid(tau).total_cmp(&self.azimuths[b].rem_euclid(tau)));
        let step = tau / around.len().max(1) as f64;
        let (sum_sin, sum_cos) = around.iter().enumerate().fold((0.0, 0.0), |(s, c), (k, &i)| {
            let (sin, cos) = slung_math::sin_cos(self.azimuths[i] - step * k as f64);
            (s + sin, c + cos)
        });
        let turn = slung_math::atan2(sum_sin, sum_cos);
        let mut azimuths = vec![0.0; kept.len()];
        for (k, &i) in around.iter().enumerate() {
            azimuths[kept.iter().position(|&j| j == i).expect("one of kept")] = turn + step * k as f64;
        }
        Self { spreads: kept.iter().map(|&i| self.spreads[i]).collect(), azimuths }
    }

    /// The same vehicles with every cable at `spread` (rad): a cone at their azimuths.
    pub fn with_spread(self, spread: f64) -> Self {
        Self { spreads: vec![spread; self.azimuths.len()], ..self }
    }

    /// The team's state hanging at rest in this formation with the load at `load_position`:
    /// each cable along its share of the load's weight (at its spread angle when the
    /// formation is symmetric), each vehicle tilted so that its thrust holds its own weight
    /// and its cable's pull, heading +x (the equilibrium of [`TeamLoadGeometric`]).
    pub fn hover_state(&self, params: &TeamParams, load_position: Vector3<f64>) -> TeamState {
        let shares = FormationShares::unchecked(self);
        let weight = Vector3::new(0.0, 0.0, params.load_mass * params.gravity);
        let members = shares
            .pulls(&weight)
            .iter()
            .zip(&params.vehicles)
            .map(|(pull, vehicle)| {
                // From the vehicle (out at its azimuth, above) down to the load.
                let cable_direction = cable_direction_of(pull);
                let thrust = Vector3::new(0.0, 0.0, vehicle.mass * params.gravity) + pull;
                slung_dynamics::Member {
                    // The team law's attitude at the equilibrium, heading +x.
                    world_from_body: nalgebra::UnitQuaternion::from_rotation_matrix(&thrust_attitude(
                        &thrust,
                        &Vector3::x(),
                    )),
                    angular_velocity_body: Vector3::zeros(),
                    cable_direction,
                    cable_direction_rate: Vector3::zeros(),
                    cable_extension: 0.0,
                    cable_extension_rate: 0.0,
                }
            })
            .collect();
        TeamState::new(load_position, Vector3::zeros(), members)
    }
}

/// Each vehicle's command, in the team's order, held until the next control tick: its rotor
/// forces (within its rotors' limits), the force and attitude it wants (an onboard attitude
/// loop's setpoint), whether its rotors were clipped.
pub type TeamCommand = PerVehicle<ControlOutput>;

/// A controller of a whole team (one law for all the vehicles: it sees every vehicle's state).
pub trait TeamController {
    /// The command at time `t` (s) for the `measured` team and the load's `reference`, with
    /// `external_force_xy` (world, N) the avoidance field's push on the team.
    fn command(
        &mut self,
        t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand;

    /// The load has been let go (told, or noticed by a vehicle): fly without it from the next
    /// command on. A law that models no load ignores it (the default).
    fn release_load(&mut self) {}

    /// `fault` has struck (the law is told, or has noticed it): from the next command on, fly
    /// with it, and say what the law does to the team at once. A law with no response to it
    /// ignores it (the default).
    fn fault(&mut self, _fault: &crate::FaultKind) -> crate::FaultResponse {
        crate::FaultResponse::Fly
    }
}

/// A boxed team controller flies as the one inside.
impl<T: TeamController + ?Sized> TeamController for Box<T> {
    fn command(
        &mut self,
        t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        (**self).command(t, measured, reference, external_force_xy)
    }

    fn release_load(&mut self) {
        (**self).release_load();
    }

    fn fault(&mut self, fault: &crate::FaultKind) -> crate::FaultResponse {
        (**self).fault(fault)
    }
}

/// The load-geometric team controller (module docs).
#[derive(Debug, Clone)]
pub struct TeamLoadGeometric {
    /// Gains, shared by every vehicle; the cable gains scale with each vehicle's m_i l_i.
    pub gains: LoadGeometricGains,
    formation: TeamFormation,
    params: TeamParams,
    allocations: Vec<RotorAllocation>,
    shares: FormationShares,
    /// Whether the load has been let go: each vehicle then holds its place.
    released: bool,
    /// Over a ground, the height of the load's centre resting on it, m
    /// ([`TeamLoadGeometric::with_ground`]).
    ground_rest: Option<f64>,
    /// Whether the load's reference has left the ground (take-off flown; a landing sets down).
    lifted: bool,
    /// Whether every cable has been taut since the take-off began: until then each vehicle
    /// flies to its taut place and the load waits on the ground, so that no vehicle lifts it
    /// alone; from then on the cable law flies them all.
    all_taut: bool,
    /// The vehicles lost to a fault the law was told of, each as it was lost.
    lost: Vec<Option<Lost>>,
    /// The shares over the vehicles that carry the load, once one is lost.
    carriers: Option<Box<(FormationShares, PerVehicle<usize>)>>,
}

/// How a vehicle was lost to the team (module docs, "Faults").
#[derive(Debug, Clone, Copy, PartialEq)]
enum Lost {
    /// Its cable snapped: it holds a place above the one it was at (set at its first command
    /// after the fault).
    Snapped(Option<Vector3<f64>>),
    /// Its rotors stopped: the law let go of its cable, and it falls clear of the load.
    Stopped,
}

/// A vehicle stays in the team after a rotor fails if the rotor still gives this many times
/// its share of a hover: with less, it could hold its place only by giving up yaw, spinning up
/// beside the others.
const CARRY_MARGIN: f64 = 1.2;

/// A vehicle whose cable snapped climbs this far above where it was, m: the others' new
/// formation may take its place around the load.
const SNAPPED_CLIMB: f64 = 1.0;

/// A load's reference this far above its resting height has left the ground, m.
const LIFTED: f64 = 0.05;

/// Set down, each cable is held this fraction of its length short of taut.
const SET_DOWN_SLACK: f64 = 0.1;

/// Taking off, a cable measured within this of its length counts as taut: the vehicles fly to
/// their taut places to the measurement's few millimetres, m.
const TAUT_MARGIN: f64 = 1e-3;

/// The cable direction (unit, vehicle to load) that pulls the load with `pull` (N): −μ/|μ|,
/// straight down for no pull.
pub(crate) fn cable_direction_of(pull: &Vector3<f64>) -> Vector3<f64> {
    let norm = pull.norm();
    if norm > 1e-9 { -pull / norm } else { -Vector3::z() }
}

/// How a formation shares the load's force F over the cables: cable i pulls the load with
/// μ_i = F/N + (|F|/N) ĥ_i, ĥ_i = tan θ_i û_i less the team's mean, across F, û_i its azimuth's
/// direction (module docs).
#[derive(Debug, Clone)]
pub(crate) struct FormationShares {
    /// ĥ_i / τ before the projection across F: (tan θ_i / τ) û_i less their mean.
    spread_directions: PerVehicle<Vector3<f64>>,
    /// τ, the largest tan θ_i (a cone's ratios tan θ_i / τ are exactly 1).
    tan_spread: f64,
}

impl FormationShares {
    /// The shares of `formation` over a team of `n` vehicles. Fails on a formation that does
    /// not name every vehicle once or spreads a cable by [`MAX_SPREAD_DEG`] or more.
    pub(crate) fn try_new(formation: &TeamFormation, n: usize) -> Result<Self, ControlError> {
        if formation.azimuths.len() != n || formation.spreads.len() != n || n > slung_dynamics::MAX_TEAM {
            return Err(ControlError::InvalidParameter {
                name: "controller.formation.azimuths (one per vehicle)",
                value: formation.azimuths.len() as f64,
            });
        }
        if let Some(&bad) = formation.spreads.iter().find(|&&s| !(s >= 0.0 && s < MAX_SPREAD_DEG.to_radians())) {
            return Err(ControlError::InvalidParameter {
                name: "controller.formation.spread_deg",
                value: bad.to_degrees(),
            });
        }
        Ok(Self::unchecked(formation))
    }

    /// The shares of a formation already checked.
    fn unchecked(formation: &TeamFormation) -> Self {
        let n = formation.azimuths.len().max(1) as f64;
        let tans: Vec<f64> = formation.spreads.iter().map(|&s| slung_math::tan(s)).collect();
        let tan_spread = tans.iter().copied().fold(0.0, f64::max);
        let directions: Vec<Vector3<f64>> = formation
            .azimuths
            .iter()
            .zip(&tans)
            .map(|(&a, &t)| {
                let (s, c) = slung_math::sin_cos(a);
                let ratio = if tan_spread > 0.0 { t / tan_spread } else { 1.0 };
                ratio * Vector3::new(c, s, 0.0)
            })
            .collect();
        let mean = directions.iter().sum::<Vector3<f64>>() / n;
        let spread_directions = directions.iter().map(|d| d - mean).collect();
        Self { spread_directions, tan_spread }
    }

    /// Each cable's pull on the load μ_i (world, N) for the load force `load_force` (N).
    pub(crate) fn pulls(&self, load_force: &Vector3<f64>) -> PerVehicle<Vector3<f64>> {
        let n = self.spread_directions.len() as f64;
        let norm = load_force.norm();
        let along = if norm > 1e-9 { load_force / norm } else { Vector3::z() };
        self.spread_directions
            .iter()
            .map(|h| {
                let across = h - h.dot(&along) * along;
                load_force / n + (norm / n) * self.tan_spread * across
            })
            .collect()
    }
}

impl TeamLoadGeometric {
    /// A controller for the team `params` (its model of the plant) holding `formation`. Fails
    /// on gains out of range, a formation that does not name every vehicle once or spreads the
    /// cables by 60° or more, or rotors that cannot be allocated.
    pub fn try_new(
        params: TeamParams,
        gains: LoadGeometricGains,
        formation: TeamFormation,
    ) -> Result<Self, ControlError> {
        gains.validate()?;
        let shares = FormationShares::try_new(&formation, params.vehicles.len())?;
        let allocations = params.vehicles.iter().map(RotorAllocation::try_new).collect::<Result<Vec<_>, _>>()?;
        let lost = vec![None; allocations.len()];
        Ok(Self {
            gains,
            formation,
            params,
            allocations,
            shares,
            released: false,
            ground_rest: None,
            lifted: false,
            all_taut: false,
            lost,
            carriers: None,
        })
    }

    /// The same law over a ground on which the load rests with its centre `rest_height` m up
    /// (module docs): taking off, each vehicle flies to where its cable is taut until every
    /// cable is (the cable law's pull would draw a vehicle on a slack cable towards the load,
    /// and the first taut would lift the load alone), and once the load's reference has left
    /// the ground and come back to it, the team sets the load down and hovers over it, its
    /// cables slack.
    pub fn with_ground(mut self, rest_height: f64) -> Self {
        self.ground_rest = Some(rest_height);
        self
    }

    /// The formation the cables are held in (fixed: the shares are built from it).
    pub fn formation(&self) -> &TeamFormation {
        &self.formation
    }

    /// Each cable's desired pull on the load μ_i (world, N) and the load's commanded
    /// acceleration a_c (m/s²), for the `measured` team pushed by `external_force_xy` (N).
    pub fn cable_pulls(
        &self,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> (PerVehicle<Vector3<f64>>, Vector3<f64>) {
        let p = &self.params;
        let g = &self.gains;
        let total_mass = self.flying_mass();
        let e_x = measured.load_position - reference.position;
        let e_v = measured.load_velocity - reference.velocity;
        // The field's push, as for one vehicle: a saturated acceleration of the whole team.
        let a_field = saturated_acceleration(external_force_xy, total_mass, g.external_acceleration_max);
        let a_c = reference.acceleration - (g.position * e_x + g.velocity * e_v) / total_mass
            + Vector3::new(a_field.x, a_field.y, 0.0);
        let gravity = Vector3::new(0.0, 0.0, p.gravity);
        let load_force = p.load_mass * (a_c + gravity);
        let pulls = match self.carriers.as_deref() {
            None => self.shares.pulls(&load_force),
            Some((shares, carriers)) => {
                let mut pulls: PerVehicle<Vector3<f64>> = (0..p.vehicles.len()).map(|_| Vector3::zeros()).collect();
                for (&i, pull) in carriers.iter().zip(shares.pulls(&load_force)) {
                    pulls[i] = pull;
                }
                pulls
            }
        };
        (pulls, a_c)
    }

    /// The mass the law moves, kg: the load's and every vehicle's still joined to it.
    fn flying_mass(&self) -> f64 {
        let p = &self.params;
        let joined = |i: &usize| self.lost[*i].is_none();
        p.load_mass + (0..p.vehicles.len()).filter(joined).map(|i| p.vehicles[i].mass).sum::<f64>()
    }

    /// Each lost vehicle's command over `command`: a stopped one's rotors off, one whose
    /// cable snapped holding a place [`SNAPPED_CLIMB`] above where it was at the fault, out of
    /// the way of the others' new formation.
    fn command_lost(&mut self, command: &mut TeamCommand, measured: &TeamState, reference: &ReferenceSample) {
        for i in 0..command.len() {
            match self.lost[i] {
                None => {}
                Some(Lost::Stopped) => command[i] = ControlOutput::default(),
                Some(Lost::Snapped(hold)) => {
                    let place = hold.unwrap_or_else(|| {
                        measured.vehicle_position(i, self.params.cable_lengths[i]) + SNAPPED_CLIMB * Vector3::z()
                    });
                    self.lost[i] = Some(Lost::Snapped(Some(place)));
                    let target = (place, Vector3::zeros(), Vector3::zeros());
                    command[i] = self.fly_to(i, measured, reference, target, &Vector2::zeros());
                }
            }
        }
    }
}

impl TeamLoadGeometric {
    /// Each vehicle holding its place in a hover formation around the load's `reference`
    /// (module docs), the load gone.
    fn hold_places(
        &self,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        let hover = self.shares.pulls(&(self.params.load_mass * Vector3::new(0.0, 0.0, self.params.gravity)));
        let around = (reference.position, reference.velocity, reference.acceleration);
        self.fly_to_places(measured, reference, &hover, around, 1.0, external_force_xy)
    }

    /// Every vehicle flown to its place `reach` of its cable's length from `anchor` (world:
    /// position, m; velocity, m/s; acceleration, m/s²), along the cable direction that pulls
    /// the load with `pulls`, moving as the anchor does.
    fn fly_to_places(
        &self,
        measured: &TeamState,
        reference: &ReferenceSample,
        pulls: &[Vector3<f64>],
        (anchor, velocity, acceleration): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
        reach: f64,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        let lengths = &self.params.cable_lengths;
        let place = |i: usize, mu| anchor - (reach * lengths[i]) * cable_direction_of(mu);
        let target = |i, mu| (place(i, mu), velocity, acceleration);
        pulls
            .iter()
            .enumerate()
            .map(|(i, mu)| self.fly_to(i, measured, reference, target(i, mu), external_force_xy))
            .collect()
    }

    /// Vehicle `i` flown to `place` (world: position, m; velocity, m/s; acceleration, m/s²)
    /// as one vehicle alone would be, with the team's gains per kilogram, pushed by the field.
    fn fly_to(
        &self,
        i: usize,
        measured: &TeamState,
        reference: &ReferenceSample,
        (place, velocity, acceleration): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput {
        let p = &self.params;
        let g = &self.gains;
        let total_mass = self.flying_mass();
        let a_field = saturated_acceleration(external_force_xy, total_mass, g.external_acceleration_max);
        let (vehicle, l) = (&p.vehicles[i], p.cable_lengths[i]);
        let e = measured.vehicle_position(i, l) - place;
        let e_rate = measured.vehicle_velocity(i, l) - velocity;
        let a_c = acceleration - (g.position * e + g.velocity * e_rate) / total_mass
            + Vector3::new(a_field.x, a_field.y, 0.0);
        let force = limit_tilt(vehicle.mass * (a_c + Vector3::new(0.0, 0.0, p.gravity)), g.max_tilt_deg.to_radians());
        self.vehicle_command(i, measured, reference, force, Vector3::zeros())
    }

    /// Vehicle `i`'s command for the force `force` (world, N) it is to produce, with its
    /// estimate of its cable's pull on it `cable_force` (world, N).
    fn vehicle_command(
        &self,
        i: usize,
        measured: &TeamState,
        reference: &ReferenceSample,
        force: Vector3<f64>,
        cable_force: Vector3<f64>,
    ) -> ControlOutput {
        let (g, vehicle, member) = (&self.gains, &self.params.vehicles[i], &measured.members[i]);
        let (torque, desired_attitude) = attitude_torque(
            &force,
            reference,
            &member.world_from_body,
            &member.angular_velocity_body,
            g.attitude,
            g.angular_rate,
            &vehicle.inertia,
        );
        let unclipped = self.allocations[i].pseudo_inverse_forces(&force, &torque, &member.world_from_body);
        let (rotor_forces, saturated) = unclipped.saturated(vehicle.rotor_force_max);
        ControlOutput {
            rotor_forces,
            desired_force_world: force,
            desired_attitude,
            estimated_cable_force: cable_force,
            saturated,
            unclipped_rotor_forces: unclipped,
        }
    }
}

impl TeamController for TeamLoadGeometric {
    fn command(
        &mut self,
        _t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        let mut command = self.carry(measured, reference, external_force_xy);
        if self.carriers.is_some() {
            self.command_lost(&mut command, measured, reference);
        }
        command
    }

    fn release_load(&mut self) {
        self.released = true;
    }

    /// A vehicle lost (its cable snapped, its rotors stopped, or a rotor too weak to hover its
    /// share with 1.2 times to spare): the others share the load in the formation without it,
    /// respaced; a stopped vehicle's cable is let go, so that it falls clear rather than jerk
    /// the load when its cable straightens below it, and one with a weak rotor is given up.
    fn fault(&mut self, fault: &crate::FaultKind) -> crate::FaultResponse {
        let joined = |i: &usize| *i < self.params.vehicles.len() && self.lost[*i].is_none();
        if let crate::FaultKind::Rotor { vehicle, force_factor, .. } = *fault
            && joined(&vehicle)
            && !self.hovers_on(vehicle, force_factor)
        {
            self.lose(vehicle, Lost::Stopped);
            return crate::FaultResponse::GiveUp(vehicle);
        }
        let Some(i) = fault.lost_vehicle().filter(joined) else {
            return crate::FaultResponse::Fly;
        };
        self.lose(
            i,
            match fault {
                crate::FaultKind::VehicleStop { .. } => Lost::Stopped,
                _ => Lost::Snapped(None),
            },
        );
        match self.lost[i] {
            Some(Lost::Stopped) => crate::FaultResponse::LetGoCable(i),
            _ => crate::FaultResponse::Fly,
        }
    }
}

impl TeamLoadGeometric {
    /// Whether vehicle `i` still hovers with its share of the load when one of its rotors
    /// keeps `force_factor` of its limit: the rotor gives [`CARRY_MARGIN`] times its quarter
    /// of the vehicle's weight and cable pull in a hover, so that no yaw is given up.
    fn hovers_on(&self, i: usize, force_factor: f64) -> bool {
        let p = &self.params;
        let weight = Vector3::new(0.0, 0.0, p.load_mass * p.gravity);
        let pull = match self.carriers.as_deref() {
            None => self.shares.pulls(&weight)[i].norm(),
            Some((shares, carriers)) => {
                carriers.iter().position(|&j| j == i).map_or(0.0, |k| shares.pulls(&weight)[k].norm())
            }
        };
        let thrust = (Vector3::new(0.0, 0.0, p.vehicles[i].mass * p.gravity) + pull * Vector3::z()).norm();
        force_factor * p.vehicles[i].rotor_force_max >= CARRY_MARGIN * thrust / 4.0
    }

    /// Takes vehicle `i` out of the formation as `how`: the others respaced without it.
    fn lose(&mut self, i: usize, how: Lost) {
        self.lost[i] = Some(how);
        let carriers: PerVehicle<usize> = (0..self.params.vehicles.len()).filter(|&j| self.lost[j].is_none()).collect();
        let formation = self.formation.respaced(&carriers);
        self.carriers = Some(Box::new((FormationShares::unchecked(&formation), carriers)));
    }
}

impl TeamLoadGeometric {
    /// The commands of the vehicles that carry the load (a lost vehicle's is overwritten).
    fn carry(
        &mut self,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> TeamCommand {
        if self.released {
            return self.hold_places(measured, reference, external_force_xy);
        }
        let p = &self.params;
        let g = &self.gains;
        let (pulls, a_c) = self.cable_pulls(measured, reference, external_force_xy);
        let gravity = Vector3::new(0.0, 0.0, p.gravity);
        if let Some(rest) = self.ground_rest {
            let lost = &self.lost;
            self.all_taut |= measured
                .members
                .iter()
                .enumerate()
                .all(|(i, m)| lost[i].is_some() || m.cable_extension >= -TAUT_MARGIN);
            if !self.all_taut {
                // Taking off: each vehicle to where its cable is taut along the direction the law
                // wants, moving with the load, the law's pull held back (it would draw a vehicle on
                // a slack cable towards the load) until every cable is taut.
                let with_load = (measured.load_position, measured.load_velocity, Vector3::zeros());
                return self.fly_to_places(measured, reference, &pulls, with_load, 1.0, external_force_xy);
            }
            let on_ground = reference.position.z <= rest + LIFTED;
            self.lifted |= !on_ground;
            if self.lifted && on_ground {
                // Landed: set the load down where it is and hover over it, every cable slack.
                let still = (measured.load_position, Vector3::zeros(), Vector3::zeros());
                return self.fly_to_places(measured, reference, &pulls, still, 1.0 - SET_DOWN_SLACK, external_force_xy);
            }
        }
        let mut command = TeamCommand::new();
        for (i, member) in measured.members.iter().enumerate() {
            let (vehicle, l) = (&p.vehicles[i], p.cable_lengths[i]);
            let (q, q_rate) = (member.cable_direction, member.cable_direction_rate);
            let mu = pulls[i];
            let q_c = cable_direction_of(&mu);
            let e_q = q.cross(&q.cross(&q_c));
            let (k_q, k_omega) = g.cable_gains(vehicle.mass, l);
            // q̇_c = 0, as for one vehicle (`crate::load_geometric`).
            let pull = mu.dot(&q) + vehicle.mass * l * q_rate.norm_squared();
            let force = vehicle.mass * (a_c + gravity) + pull * q + k_q * e_q + k_omega * q_rate;
            let force = limit_tilt(force, g.max_tilt_deg.to_radians());
            command.push(self.vehicle_command(i, measured, reference, force, pull * q));
        }
        command
    }
}

/// Each vehicle its own open-loop schedule (how the team's model is checked against others).
#[derive(Debug, Clone)]
pub struct TeamOpenLoop {
    /// One schedule per vehicle, in the team's order.
    pub schedules: Vec<OpenLoopController>,
}

impl TeamController for TeamOpenLoop {
    fn command(&mut self, t: f64, _: &TeamState, _: &ReferenceSample, _: &Vector2<f64>) -> TeamCommand {
        // A schedule reads nothing but the time.
        let anywhere = slung_dynamics::State::hover(Vector3::zeros());
        let nothing = (ReferenceSample::default(), Vector2::zeros());
        self.schedules.iter_mut().map(|s| Controller::command(s, t, &anywhere, &nothing.0, &nothing.1)).collect()
    }
}
