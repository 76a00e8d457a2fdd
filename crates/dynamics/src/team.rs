//! Several vehicles carrying one load: N quadrotors, each attached at its centre of mass by
//! its own massless cable, rigid or elastic, to one point-mass load (the paper's future work;
//! Lee, Sreenath & Kumar, CDC 2013, for the geometry).
//!
//! Coordinates: the load's position x_L and velocity, and for each vehicle i its attitude R_i,
//! body rates Ω_i and the unit direction q_i from the vehicle to the load with its rate; the
//! vehicle is at x_i = x_L − l_i q_i. With T_i the tension of cable i:
//!
//! ```text
//!   m_i ẍ_i = f_i R_i e₃ + F_i − m_i g e₃ + T_i q_i
//!   m_L ẍ_L =              F_L − m_L g e₃ − Σ_j T_j q_j
//!   q_i·q̈_i = −|q̇_i|²  ⇔  T_i = m_i (q_i·(ẍ_L − a_i) + l_i |q̇_i|²)
//!   (m_L I + Σ_j m_j q_j q_jᵀ) ẍ_L = m_L a_L + Σ_j m_j q_j (q_j·a_j − l_j |q̇_j|²)
//!   q̈_i = (ẍ_L − ẍ_i) / l_i,      J_i Ω̇_i = τ_i − Ω_i × J_i Ω_i,      q̇ = ½ q ⊗ (0, Ω)
//! ```
//!
//! with a_i = (f_i R_i e₃ + F_i)/m_i − g e₃ and a_L = F_L/m_L − g e₃, the accelerations without
//! the cables. Each cable's constraint gives its tension from the load's acceleration; in the
//! load's equation they leave one 3 × 3 system in ẍ_L, whatever N, whose matrix (the load's
//! effective mass: m_L I and each vehicle's mass along its cable) is symmetric positive
//! definite and at least m_L I. A team has at most
//! [`MAX_TEAM`] vehicles, held on the stack: the equations allocate nothing. A rigid cable's
//! negative tension means it would have to push ([`TeamDerivative::slackest`]).
//!
//! **Elastic cables** ([`TeamModel::with_cable`]): cable i is ρ_i = l_i + e_i long, e_i its
//! extension, the vehicle at x_i = x_L − ρ_i q_i, and it pulls as the single vehicle's does,
//! T_i = max(0, k e_i + c ė_i) for e_i > 0 and 0 while slack (e_i ≤ 0). The tensions are then
//! given, the bodies accelerate freely under them, and the coordinates follow from the
//! relative acceleration r̈_i = ẍ_L − ẍ_i of r_i = ρ_i q_i:
//!
//! ```text
//!   ë_i = q_i·r̈_i + ρ_i |q̇_i|²,      q̈_i = (r̈_i − ë_i q_i − 2 ė_i q̇_i) / ρ_i
//! ```
//!
//! For one vehicle these are [`crate::SlungLoadModel`]'s equations, rigid or elastic (tests
//! hold them to 10⁻¹² of each other).
//!
//! **Released** ([`TeamState::load_released`]): no cable joins the load to a vehicle any more,
//! T_i = 0, and the elastic equations above (with ρ_i the distance) locate each free body, as
//! for one vehicle. **Ground** ([`TeamModel::with_ground`]): the plane z = 0 pushes back on the
//! load and each vehicle as on one vehicle's ([`crate::GroundParams`]); a load resting on it
//! leaves its cables slack, so a team flies it on elastic cables.
//!
//! **A cut cable** ([`TeamState::cut_cables`], [`TeamState::cut_cable`]): cable i no longer joins
//! vehicle i to the load, T_i = 0; the free body's coordinates follow the elastic equations
//! above with no tension, as after a release, and the other cables carry the load (their rigid
//! constraints solved without it).

use arrayvec::ArrayVec;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::aero::drag_force;
use crate::contact::elastic_tension;
use crate::error::DynamicsError;
use crate::integrator::{DormandPrinceTolerances, Integrable, Integrator, scaled_difference};
use crate::params::VehicleParams;
use crate::rigid_body::{Inertia, attitude_rate};

/// The most vehicles a team may have (the field's benchmarks fly three to eight).
pub const MAX_TEAM: usize = 8;

/// Per-vehicle values of a team, on the stack.
pub type PerVehicle<T> = ArrayVec<T, MAX_TEAM>;

/// Parameters of a team: its vehicles, their cables and the load.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamParams {
    /// The vehicles, in order.
    pub vehicles: Vec<VehicleParams>,
    /// Each vehicle's cable length l_i, m.
    pub cable_lengths: Vec<f64>,
    /// Load mass m_L, kg.
    pub load_mass: f64,
    /// Gravity g, m/s² (along −z).
    pub gravity: f64,
}

/// One vehicle of a team and its cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Member {
    /// Attitude: `v_world = world_from_body * v_body`.
    pub world_from_body: UnitQuaternion<f64>,
    /// Body rates Ω in the body frame, rad/s.
    pub angular_velocity_body: Vector3<f64>,
    /// Unit vector from the vehicle to the load, q_i.
    pub cable_direction: Vector3<f64>,
    /// Its time derivative, 1/s (orthogonal to it).
    pub cable_direction_rate: Vector3<f64>,
    /// The cable's extension e_i beyond its length, m: 0 on a rigid cable, positive while an
    /// elastic one stretches, negative while it is slack.
    pub cable_extension: f64,
    /// Its time derivative ė_i, m/s.
    pub cable_extension_rate: f64,
}

/// The state of a team, world frame (z up).
#[derive(Debug, PartialEq)]
pub struct TeamState {
    /// Load position x_L, m.
    pub load_position: Vector3<f64>,
    /// Load velocity, m/s.
    pub load_velocity: Vector3<f64>,
    /// The vehicles and their cables, in the order of [`TeamParams::vehicles`].
    pub members: PerVehicle<Member>,
    /// Whether the load has been let go: no cable pulls it from then on, and each member's
    /// cable direction and extension only locate the free load from its vehicle.
    pub load_released: bool,
    /// Which cables have been cut (they snapped), by vehicle: each pulls neither body from
    /// then on, its direction and extension only locating the load from its vehicle.
    pub cut_cables: CutCables,
}

/// A set of a team's cables, by vehicle index (< [`MAX_TEAM`]): those cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CutCables(u8);

impl CutCables {
    /// Whether cable `i` is in the set.
    #[inline]
    pub fn contains(self, i: usize) -> bool {
        self.0 & (1 << i) != 0
    }

    /// Puts cable `i` in the set.
    pub fn insert(&mut self, i: usize) {
        self.0 |= 1 << i;
    }

    /// Takes cable `i` out of the set.
    pub fn remove(&mut self, i: usize) {
        self.0 &= !(1 << i);
    }

    /// Whether no cable is in the set (one test, whatever the team's size).
    #[inline]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// How many cables are in the set.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }
}

impl Clone for TeamState {
    fn clone(&self) -> Self {
        Self {
            load_position: self.load_position,
            load_velocity: self.load_velocity,
            members: self.members.clone(),
            load_released: self.load_released,
            cut_cables: self.cut_cables,
        }
    }

    /// Copies only the members there are (a derived `clone_from` would move the whole
    /// [`MAX_TEAM`]'s room): the integrators copy a stepped state back this way.
    fn clone_from(&mut self, source: &Self) {
        self.load_position = source.load_position;
        self.load_velocity = source.load_velocity;
        self.members.clone_from(&source.members);
        self.load_released = source.load_released;
        self.cut_cables = source.cut_cables;
    }
}

impl Member {
    /// The body z axis R e₃ in the world frame: the thrust's direction (as [`crate::State::body_z`]).
    pub fn body_z(&self) -> Vector3<f64> {
        crate::state::body_z(&self.world_from_body)
    }

    /// The member that a vehicle's own state describes: its attitude, rates and its cable to
    /// the load.
    pub fn of_vehicle(state: &crate::State) -> Self {
        Self {
            world_from_body: state.world_from_body,
            angular_velocity_body: state.angular_velocity_body,
            cable_direction: state.cable_direction,
            cable_direction_rate: state.cable_direction_rate,
            cable_extension: state.cable_extension,
            cable_extension_rate: state.cable_extension_rate,
        }
    }
}

impl TeamState {
    /// The team's load at `load_position` moving at `load_velocity` (m, m/s), carried by
    /// `members`.
    pub fn new(load_position: Vector3<f64>, load_velocity: Vector3<f64>, members: PerVehicle<Member>) -> Self {
        Self { load_position, load_velocity, members, load_released: false, cut_cables: CutCables::default() }
    }

    /// Vehicle `i` as one vehicle's model holds it, on a cable of `cable_length` m: its
    /// position, velocity, attitude and rates, and its cable to the load.
    pub fn vehicle_state(&self, i: usize, cable_length: f64) -> crate::State {
        let m = &self.members[i];
        crate::State {
            position: self.vehicle_position(i, cable_length),
            velocity: self.vehicle_velocity(i, cable_length),
            world_from_body: m.world_from_body,
            angular_velocity_body: m.angular_velocity_body,
            cable_direction: m.cable_direction,
            cable_direction_rate: m.cable_direction_rate,
            cable_extension: m.cable_extension,
            cable_extension_rate: m.cable_extension_rate,
            // A vehicle whose cable is cut carries nothing, as after a release.
            load_released: self.load_released | self.cut_cables.contains(i),
        }
    }

    /// The same state with cable `i` cut (module docs); with every cable cut, the load is let
    /// go.
    pub fn cut_cable(&mut self, i: usize) {
        self.cut_cables.insert(i);
        self.load_released |= self.cut_cables.len() == self.members.len();
    }

    /// Vehicle `i`'s position x_L − (l_i + e_i) q_i, m, on a cable of `cable_length` m.
    pub fn vehicle_position(&self, i: usize, cable_length: f64) -> Vector3<f64> {
        let m = &self.members[i];
        self.load_position - (cable_length + m.cable_extension) * m.cable_direction
    }

    /// Vehicle `i`'s velocity ẋ_L − (l_i + e_i) q̇_i − ė_i q_i, m/s.
    pub fn vehicle_velocity(&self, i: usize, cable_length: f64) -> Vector3<f64> {
        let m = &self.members[i];
        let velocity = self.load_velocity - (cable_length + m.cable_extension) * m.cable_direction_rate;
        // A rigid cable's ė = 0 adds nothing (and leaves the bits of a zero as they were).
        if m.cable_extension_rate == 0.0 { velocity } else { velocity - m.cable_extension_rate * m.cable_direction }
    }

    /// The same state back on the constraint manifold: unit quaternions, unit cable
    /// directions, rates orthogonal to them.
    pub fn projected(mut self) -> Self {
        self.project();
        self
    }

    /// [`TeamState::projected`] in place.
    pub fn project(&mut self) {
        for m in &mut self.members {
            m.world_from_body = UnitQuaternion::new_normalize(m.world_from_body.into_inner());
            m.cable_direction = m.cable_direction.normalize();
            let n = m.cable_direction;
            m.cable_direction_rate -= n.dot(&m.cable_direction_rate) * n;
        }
    }
}

/// What acts on a team during a step (held over it).
#[derive(Debug, Clone, PartialEq)]
pub struct TeamInput {
    /// Each vehicle's collective thrust along its body z, N.
    pub thrusts: Vec<f64>,
    /// Each vehicle's body torque, N·m.
    pub torques_body: Vec<Vector3<f64>>,
    /// Forces from outside on each vehicle, world, N.
    pub on_vehicles: Vec<Vector3<f64>>,
    /// Force from outside on the load, world, N.
    pub on_load: Vector3<f64>,
    /// The air's velocity at each vehicle, world, m/s (what its drag is relative to).
    pub air_at_vehicles: Vec<Vector3<f64>>,
    /// The air's velocity at the load, world, m/s.
    pub air_at_load: Vector3<f64>,
}

impl TeamInput {
    /// No thrust, torque or outside force on any of `n` vehicles.
    pub fn none(n: usize) -> Self {
        Self {
            thrusts: vec![0.0; n],
            torques_body: vec![Vector3::zeros(); n],
            on_vehicles: vec![Vector3::zeros(); n],
            on_load: Vector3::zeros(),
            air_at_vehicles: vec![Vector3::zeros(); n],
            air_at_load: Vector3::zeros(),
        }
    }
}

/// The time derivative of one member's coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemberDerivative {
    /// q̇ of the attitude quaternion.
    pub attitude_rate: Quaternion<f64>,
    /// Ω̇, rad/s².
    pub angular_acceleration_body: Vector3<f64>,
    /// q̇_i, 1/s.
    pub cable_direction_rate: Vector3<f64>,
    /// q̈_i, 1/s².
    pub cable_direction_acceleration: Vector3<f64>,
    /// ė_i, m/s (0 on a rigid cable).
    pub cable_extension_rate: f64,
    /// ë_i, m/s² (0 on a rigid cable).
    pub cable_extension_acceleration: f64,
}

/// The time derivative of a [`TeamState`], with the cable tensions it implies (the default
/// has no member: storage that [`TeamModel::derivative_into`] fills).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TeamDerivative {
    /// ẋ_L, m/s.
    pub load_velocity: Vector3<f64>,
    /// ẍ_L, m/s².
    pub load_acceleration: Vector3<f64>,
    /// Each member's.
    pub members: PerVehicle<MemberDerivative>,
    /// Each cable's tension T_i, N.
    pub tensions: PerVehicle<f64>,
}

impl TeamDerivative {
    /// The cable with the lowest tension and that tension, N (negative: it would push).
    pub fn slackest(&self) -> Option<(usize, f64)> {
        self.tensions.iter().copied().enumerate().min_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The equations of motion of a team (module docs), a pure function of state and input.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamModel {
    params: TeamParams,
    bodies: Vec<Body>,
    /// 1/m_L (the derivative multiplies by inverses: a division is several multiplications'
    /// time).
    inverse_load_mass: f64,
    drag: TeamDrag,
    cable: crate::CableModel,
    ground: Option<crate::GroundParams>,
}

/// What the derivative reads of one vehicle and its cable, side by side.
#[derive(Debug, Clone, PartialEq)]
struct Body {
    mass: f64,
    inverse_mass: f64,
    length: f64,
    inverse_length: f64,
    inertia: Inertia,
}

impl Body {
    /// The member's q̇ of its attitude quaternion and Ω̇ under `torque` (body frame).
    #[inline]
    fn rotation(&self, member: &Member, torque: &Vector3<f64>) -> (Quaternion<f64>, Vector3<f64>) {
        let w = &member.angular_velocity_body;
        (attitude_rate(&member.world_from_body.coords, w), self.inertia.angular_acceleration(w, torque))
    }
}

/// The team's quadratic drag, ½ ρ C_d A |v − w| (v − w) against each body's motion through the
/// air w (none by default).
#[derive(Debug, Clone, PartialEq)]
pub struct TeamDrag {
    /// Each vehicle's C_d·A, m², in the team's order.
    pub vehicle_drag_areas: Vec<f64>,
    /// The load's C_d·A, m².
    pub load_drag_area: f64,
    /// Air density ρ, kg/m³.
    pub air_density: f64,
}

impl TeamModel {
    /// The model of `params`. Fails on no vehicle or more than [`MAX_TEAM`], a cable count
    /// that does not match, or a vehicle, cable or load that is not physical.
    pub fn try_new(params: TeamParams) -> Result<Self, DynamicsError> {
        if params.vehicles.len() > MAX_TEAM {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicles",
                value: params.vehicles.len() as f64,
                reason: "a team has at most 8 vehicles",
            });
        }
        if params.vehicles.is_empty() {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicles",
                value: 0.0,
                reason: "a team needs at least one vehicle",
            });
        }
        if params.cable_lengths.len() != params.vehicles.len() {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicles.cable_length",
                value: params.cable_lengths.len() as f64,
                reason: "one cable length per vehicle",
            });
        }
        for (name, value) in [("load.mass", params.load_mass), ("gravity", params.gravity)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(DynamicsError::InvalidParameter { name, value, reason: "must be finite and > 0" });
            }
        }
        let mut bodies = Vec::with_capacity(params.vehicles.len());
        for (vehicle, &l) in params.vehicles.iter().zip(&params.cable_lengths) {
            if !(l.is_finite() && l > 0.0) {
                return Err(DynamicsError::InvalidParameter {
                    name: "vehicles.cable_length",
                    value: l,
                    reason: "must be finite and > 0 m",
                });
            }
            if !(vehicle.mass.is_finite() && vehicle.mass > 0.0) {
                return Err(DynamicsError::InvalidParameter {
                    name: "vehicles.mass",
                    value: vehicle.mass,
                    reason: "must be finite and > 0 kg",
                });
            }
            let inertia_inverse = vehicle.inertia.try_inverse().ok_or(DynamicsError::InvalidParameter {
                name: "vehicles.inertia_diagonal",
                value: 0.0,
                reason: "the inertia must be invertible",
            })?;
            bodies.push(Body {
                mass: vehicle.mass,
                inverse_mass: 1.0 / vehicle.mass,
                length: l,
                inverse_length: 1.0 / l,
                inertia: Inertia::new(vehicle.inertia, inertia_inverse),
            });
        }
        let inverse_load_mass = 1.0 / params.load_mass;
        let drag =
            TeamDrag { vehicle_drag_areas: vec![0.0; params.vehicles.len()], load_drag_area: 0.0, air_density: 1.225 };
        let cable = crate::CableModel::Rigid;
        Ok(Self { params, bodies, inverse_load_mass, drag, cable, ground: None })
    }

    /// The same model with every cable `cable`: rigid (the default) or elastic. Fails on the
    /// hybrid cable, which a team does not fly, or an elastic cable's stiffness that is not
    /// finite and > 0 or damping not finite and ≥ 0.
    pub fn with_cable(mut self, cable: crate::CableModel) -> Result<Self, DynamicsError> {
        if cable == crate::CableModel::Hybrid {
            return Err(DynamicsError::InvalidParameter {
                name: "cable.model",
                value: 0.0,
                reason: "a team's cables are rigid or elastic (the hybrid cable's jerks are one cable's)",
            });
        }
        cable.validate()?;
        self.cable = cable;
        Ok(self)
    }

    /// How the cables behave.
    pub fn cable(&self) -> crate::CableModel {
        self.cable
    }

    /// The same model over the ground plane z = 0 (load and vehicles rest on it). Fails on
    /// rigid cables, which a load resting on the ground would have to push, or ground settings
    /// out of range.
    pub fn with_ground(mut self, ground: crate::GroundParams) -> Result<Self, DynamicsError> {
        if !matches!(self.cable, crate::CableModel::Elastic { .. }) {
            return Err(DynamicsError::InvalidParameter {
                name: "cable.model",
                value: 0.0,
                reason: "a team over the ground flies on elastic cables: a load resting on the ground leaves them \
                         slack, which a rigid cable cannot be",
            });
        }
        self.ground = Some(ground);
        Ok(self)
    }

    /// The ground, if modelled.
    pub fn ground(&self) -> Option<&crate::GroundParams> {
        self.ground.as_ref()
    }

    /// The parameters.
    pub fn params(&self) -> &TeamParams {
        &self.params
    }

    /// The same model with `drag` on its bodies. Fails on areas that are not one per vehicle,
    /// finite and ≥ 0, or a density that is not finite and > 0.
    pub fn with_drag(mut self, drag: TeamDrag) -> Result<Self, DynamicsError> {
        let bad = |name, value, reason| Err(DynamicsError::InvalidParameter { name, value, reason });
        if drag.vehicle_drag_areas.len() != self.params.vehicles.len() {
            return bad("vehicles.drag_area", drag.vehicle_drag_areas.len() as f64, "one drag area per vehicle");
        }
        for &area in &drag.vehicle_drag_areas {
            if !(area.is_finite() && area >= 0.0) {
                return bad("vehicles.drag_area", area, "must be finite and >= 0 m²");
            }
        }
        if !(drag.load_drag_area.is_finite() && drag.load_drag_area >= 0.0) {
            return bad("load.drag_area", drag.load_drag_area, "must be finite and >= 0 m²");
        }
        if !(drag.air_density.is_finite() && drag.air_density > 0.0) {
            return bad("environment.air_density", drag.air_density, "must be finite and > 0 kg/m³");
        }
        self.drag = drag;
        Ok(self)
    }

    /// The drag on the bodies.
    pub fn drag(&self) -> &TeamDrag {
        &self.drag
    }

    /// The derivative of `state` under `input`, with the tensions.
    pub fn derivative(&self, state: &TeamState, input: &TeamInput) -> TeamDerivative {
        let mut out = TeamDerivative::default();
        self.derivative_into(state, input, &mut out);
        out
    }

    /// [`TeamModel::derivative`] written over `out`: the integrators and the closed loop fill
    /// one derivative per stage, as a team's derivative is most of a kilobyte (room for
    /// [`MAX_TEAM`]) and moving it cost the step more than its arithmetic.
    pub fn derivative_into(&self, state: &TeamState, input: &TeamInput, out: &mut TeamDerivative) {
        let p = &self.params;
        let members = &state.members[..];
        let n = members.len();
        // One slice of n per vehicle's value: a state or input of another team panics here,
        // and the loops below index them without further checks.
        let bodies = &self.bodies[..n];
        let (torques, drag_areas) = (&input.torques_body[..n], &self.drag.vehicle_drag_areas[..n]);
        let gravity = Vector3::new(0.0, 0.0, -p.gravity);
        let on_load = self.force_on_load(state, input);
        let free_load = on_load * self.inverse_load_mass + gravity;
        let mut free = [Vector3::zeros(); MAX_TEAM];
        for i in 0..n {
            let (m, body) = (&members[i], &bodies[i]);
            // Without drag or ground, the vehicle's velocity is not needed.
            let outside = if drag_areas[i] > 0.0 || self.ground.is_some() {
                self.force_on_vehicle(state, input, i, &state.vehicle_velocity(i, body.length))
            } else {
                input.on_vehicles[i]
            };
            free[i] = (input.thrusts[i] * m.body_z() + outside) * body.inverse_mass + gravity;
        }
        out.load_velocity = state.load_velocity;
        out.members.clear();
        out.tensions.clear();
        if state.load_released {
            // Free bodies: the elastic cables' equations with no tension are exact for them.
            self.elastic(state, torques, &free, free_load, (0.0, 0.0), out);
            return;
        }
        if let crate::CableModel::Elastic { stiffness, damping } = self.cable {
            self.elastic(state, torques, &free, free_load, (stiffness, damping), out);
            return;
        }
        // Monomorphised twice: a team with no cable cut pays no test per cable.
        if !state.cut_cables.is_empty() {
            self.rigid_with_cuts(state, torques, &free, free_load, out);
        } else {
            self.rigid::<false>(state, torques, &free, free_load, out);
        }
    }

    /// [`TeamModel::rigid`] with cables cut, out of the way of the common case.
    #[cold]
    #[inline(never)]
    fn rigid_with_cuts(
        &self,
        state: &TeamState,
        torques: &[Vector3<f64>],
        free: &[Vector3<f64>; MAX_TEAM],
        free_load: Vector3<f64>,
        out: &mut TeamDerivative,
    ) {
        self.rigid::<true>(state, torques, free, free_load, out);
    }

    /// The derivative with rigid cables (module docs) into `out`, given the vehicles' torques
    /// and each body's acceleration without the cables; with `CUTS`, the cut cables' vehicles
    /// as free bodies.
    #[inline(always)]
    fn rigid<const CUTS: bool>(
        &self,
        state: &TeamState,
        torques: &[Vector3<f64>],
        free: &[Vector3<f64>; MAX_TEAM],
        free_load: Vector3<f64>,
        out: &mut TeamDerivative,
    ) {
        let p = &self.params;
        let members = &state.members[..];
        let n = members.len();
        let bodies = &self.bodies[..n];
        // The load's effective mass M = m_L I + Σ m_i q_i q_iᵀ (its upper triangle, row by row)
        // and M ẍ_L = m_L a_L + Σ m_i q_i (q_i·a_i − l_i |q̇_i|²): one 3 × 3 solve whatever N.
        let mut mass = [p.load_mass, 0.0, 0.0, p.load_mass, 0.0, p.load_mass];
        let mut momentum_rate = p.load_mass * free_load;
        let mut centripetal = [0.0; MAX_TEAM];
        for i in 0..n {
            let (m, body) = (&members[i], &bodies[i]);
            if CUTS && state.cut_cables.contains(i) {
                continue;
            }
            let q = m.cable_direction;
            let mq = body.mass * q;
            let [xx, xy, xz, yy, yz, zz] = &mut mass;
            (*xx, *xy, *xz) = (*xx + mq.x * q.x, *xy + mq.x * q.y, *xz + mq.x * q.z);
            (*yy, *yz, *zz) = (*yy + mq.y * q.y, *yz + mq.y * q.z, *zz + mq.z * q.z);
            centripetal[i] = body.length * m.cable_direction_rate.norm_squared();
            momentum_rate += mq * (q.dot(&free[i]) - centripetal[i]);
        }
        let load_acceleration = solve_symmetric_3(&mass, &momentum_rate);
        out.load_acceleration = load_acceleration;
        for i in 0..n {
            let (m, body) = (&members[i], &bodies[i]);
            if CUTS && state.cut_cables.contains(i) {
                out.tensions.push(0.0);
                out.members.push(free_member(m, body, &free[i], &load_acceleration, &torques[i]));
                continue;
            }
            let q = m.cable_direction;
            // T_i / m_i, from the constraint q_i·(ẍ_L − ẍ_i) = −l_i |q̇_i|².
            let pull = q.dot(&(load_acceleration - free[i])) + centripetal[i];
            out.tensions.push(body.mass * pull);
            let vehicle_acceleration = free[i] + pull * q;
            let (attitude_rate, angular_acceleration_body) = body.rotation(m, &torques[i]);
            out.members.push(MemberDerivative {
                attitude_rate,
                angular_acceleration_body,
                cable_direction_rate: m.cable_direction_rate,
                cable_direction_acceleration: (load_acceleration - vehicle_acceleration) * body.inverse_length,
                cable_extension_rate: 0.0,
                cable_extension_acceleration: 0.0,
            });
        }
    }

    /// The derivative with elastic cables (module docs) into `out`, given the vehicles'
    /// torques, each body's acceleration without the cables and the cables' (stiffness,
    /// damping).
    fn elastic(
        &self,
        state: &TeamState,
        torques: &[Vector3<f64>],
        free: &[Vector3<f64>; MAX_TEAM],
        free_load: Vector3<f64>,
        (stiffness, damping): (f64, f64),
        out: &mut TeamDerivative,
    ) {
        let cut = state.cut_cables;
        let tension = |(i, m): (usize, &Member)| {
            if cut.contains(i) {
                0.0
            } else {
                elastic_tension(stiffness, damping, m.cable_extension, m.cable_extension_rate)
            }
        };
        out.tensions.extend(state.members.iter().enumerate().map(tension));
        let tensions = &out.tensions;
        let pull: Vector3<f64> = state.members.iter().zip(tensions).map(|(m, &t)| t * m.cable_direction).sum();
        let load_acceleration = free_load - pull * self.inverse_load_mass;
        out.load_acceleration = load_acceleration;
        for (i, (m, body)) in state.members.iter().zip(&self.bodies).enumerate() {
            let vehicle_acceleration = free[i] + tensions[i] * body.inverse_mass * m.cable_direction;
            out.members.push(free_member(m, body, &vehicle_acceleration, &load_acceleration, &torques[i]));
        }
    }

    /// One step of `integrator` of `dt` s under `input` held over it (projected back onto the
    /// manifold). Fails on a non-finite result.
    pub fn step(
        &self,
        integrator: &Integrator,
        state: &TeamState,
        input: &TeamInput,
        dt: f64,
    ) -> Result<TeamState, DynamicsError> {
        integrator.step(|s, out| self.derivative_into(s, input, out), state, dt)
    }

    /// [`TeamModel::step`] in place, given `start`, the derivative at `state` (which a loop that
    /// checks the tensions has): the same result to the bit, one derivative fewer. `state` is
    /// left as it was on an error.
    pub fn step_in_place(
        &self,
        integrator: &Integrator,
        state: &mut TeamState,
        input: &TeamInput,
        start: &TeamDerivative,
        dt: f64,
    ) -> Result<(), DynamicsError> {
        integrator.step_in_place(|s, out| self.derivative_into(s, input, out), state, start, dt)
    }

    /// Kinetic plus gravitational potential energy of the team (zero at z = 0), plus the
    /// elastic cables' ½ k e² while stretched, J.
    pub fn mechanical_energy(&self, state: &TeamState) -> f64 {
        let p = &self.params;
        let mut energy =
            0.5 * p.load_mass * state.load_velocity.norm_squared() + p.load_mass * p.gravity * state.load_position.z;
        for (i, (vehicle, &l)) in p.vehicles.iter().zip(&p.cable_lengths).enumerate() {
            let w = state.members[i].angular_velocity_body;
            energy += 0.5 * vehicle.mass * state.vehicle_velocity(i, l).norm_squared()
                + 0.5 * w.dot(&(vehicle.inertia * w))
                + vehicle.mass * p.gravity * state.vehicle_position(i, l).z;
            if let crate::CableModel::Elastic { stiffness, .. } = self.cable
                && !state.load_released
                && !state.cut_cables.contains(i)
            {
                let e = state.members[i].cable_extension.max(0.0);
                energy += 0.5 * stiffness * e * e;
            }
        }
        energy
    }

    /// Every force on the load but its cables' and gravity: the input's, its drag and the
    /// ground's, N (world).
    #[inline]
    fn force_on_load(&self, state: &TeamState, input: &TeamInput) -> Vector3<f64> {
        let d = &self.drag;
        let mut on_load = input.on_load;
        if d.load_drag_area > 0.0 {
            on_load += drag_force(d.load_drag_area, d.air_density, &(state.load_velocity - input.air_at_load));
        }
        if let Some(g) = &self.ground {
            on_load += g.force(g.load_clearance, &state.load_position, &state.load_velocity);
        }
        on_load
    }

    /// The outside force on vehicle `i` moving at `velocity` (m/s): the input's, its drag and
    /// the ground's, N.
    fn force_on_vehicle(
        &self,
        state: &TeamState,
        input: &TeamInput,
        i: usize,
        velocity: &Vector3<f64>,
    ) -> Vector3<f64> {
        let d = &self.drag;
        let mut outside = input.on_vehicles[i];
        if d.vehicle_drag_areas[i] > 0.0 {
            outside += drag_force(d.vehicle_drag_areas[i], d.air_density, &(velocity - input.air_at_vehicles[i]));
        }
        if let Some(g) = &self.ground {
            outside += g.force(g.vehicle_clearance, &state.vehicle_position(i, self.bodies[i].length), velocity);
        }
        outside
    }

    /// Power of thrusts, torques, outside forces, drag and the ground, W (rigid cables do no
    /// work; an elastic cable's spring is in the energy, its damping dissipates).
    pub fn input_power(&self, state: &TeamState, input: &TeamInput) -> f64 {
        let p = &self.params;
        let on_load = self.force_on_load(state, input);
        let mut power = on_load.dot(&state.load_velocity);
        for (i, &l) in p.cable_lengths.iter().enumerate() {
            let m = &state.members[i];
            let v = state.vehicle_velocity(i, l);
            let outside = self.force_on_vehicle(state, input, i, &v);
            power += input.thrusts[i] * m.body_z().dot(&v)
                + outside.dot(&v)
                + input.torques_body[i].dot(&m.angular_velocity_body);
        }
        power
    }

    /// Total linear momentum, kg·m/s.
    pub fn momentum(&self, state: &TeamState) -> Vector3<f64> {
        let p = &self.params;
        let vehicles: Vector3<f64> =
            (0..p.vehicles.len()).map(|i| p.vehicles[i].mass * state.vehicle_velocity(i, p.cable_lengths[i])).sum();
        vehicles + p.load_mass * state.load_velocity
    }
}

/// x with M x = b for the symmetric positive-definite M given by its upper triangle
/// (m₁₁, m₁₂, m₁₃, m₂₂, m₂₃, m₃₃), by its adjugate: one division, no square root. The load's
/// effective mass is at least m_L I, so M is as well conditioned as the masses are apart.
fn solve_symmetric_3(m: &[f64; 6], b: &Vector3<f64>) -> Vector3<f64> {
    let [a, b12, c, d, e, f] = *m;
    let (co11, co12, co13) = (d * f - e * e, c * e - b12 * f, b12 * e - c * d);
    let (co22, co23, co33) = (a * f - c * c, b12 * c - a * e, a * d - b12 * b12);
    let inverse_determinant = 1.0 / (a * co11 + b12 * co12 + c * co13);
    Vector3::new(
        co11 * b.x + co12 * b.y + co13 * b.z,
        co12 * b.x + co22 * b.y + co23 * b.z,
        co13 * b.x + co23 * b.y + co33 * b.z,
    ) * inverse_determinant
}

impl Member {
    /// `self + c d`, the quaternion's raw 4-vector included (renormalised by the projection;
    /// meanwhile the unit wrapper holds it unchecked).
    #[inline(always)]
    fn advance(&mut self, c: f64, d: &MemberDerivative) {
        self.world_from_body.as_mut_unchecked().coords += c * d.attitude_rate.coords;
        self.angular_velocity_body += c * d.angular_acceleration_body;
        self.cable_direction += c * d.cable_direction_rate;
        self.cable_direction_rate += c * d.cable_direction_acceleration;
        self.cable_extension += c * d.cable_extension_rate;
        self.cable_extension_rate += c * d.cable_extension_acceleration;
    }
}

/// The derivative of member `m` whose vehicle accelerates at `vehicle_acceleration` and the
/// load at `load_acceleration` (m/s², the cable's pull in both if it pulls), its rotors
/// giving `torque` (N·m, body): its cable's coordinates as the elastic equations have them
/// (module docs).
#[inline(always)]
fn free_member(
    m: &Member,
    body: &Body,
    vehicle_acceleration: &Vector3<f64>,
    load_acceleration: &Vector3<f64>,
    torque: &Vector3<f64>,
) -> MemberDerivative {
    let (q, q_rate) = (m.cable_direction, m.cable_direction_rate);
    let rho = body.length + m.cable_extension;
    let relative = load_acceleration - vehicle_acceleration;
    let extension_acceleration = q.dot(&relative) + rho * q_rate.norm_squared();
    let (attitude_rate, angular_acceleration_body) = body.rotation(m, torque);
    MemberDerivative {
        attitude_rate,
        angular_acceleration_body,
        cable_direction_rate: q_rate,
        cable_direction_acceleration: (relative - extension_acceleration * q - 2.0 * m.cable_extension_rate * q_rate)
            / rho,
        cable_extension_rate: m.cable_extension_rate,
        cable_extension_acceleration: extension_acceleration,
    }
}

/// `next = state + c k`: [`Integrable::advance_into`] of one term.
fn advance_one_term(state: &TeamState, c: f64, k: &TeamDerivative, next: &mut TeamState) {
    next.load_position = state.load_position + c * k.load_velocity;
    next.load_velocity = state.load_velocity + c * k.load_acceleration;
    next.load_released = state.load_released;
    next.cut_cables = state.cut_cables;
    next.members.clear();
    for (m, d) in state.members.iter().zip(&k.members) {
        let mut member = *m;
        member.advance(c, d);
        next.members.push(member);
    }
}

impl Integrable for TeamState {
    type Derivative = TeamDerivative;

    fn advance_into(&self, terms: &[(f64, &TeamDerivative)], h: f64, next: &mut TeamState) {
        // Member by member, each sum over the terms in their order (the same bits as term by
        // term). A stage of RK4 has one term: unrolled, it skips the loop over them.
        if let [(weight, k)] = terms {
            advance_one_term(self, weight * h, k, next);
            return;
        }
        next.load_position = self.load_position;
        next.load_velocity = self.load_velocity;
        next.load_released = self.load_released;
        next.cut_cables = self.cut_cables;
        next.members.clear();
        for (weight, k) in terms {
            let c = weight * h;
            next.load_position += c * k.load_velocity;
            next.load_velocity += c * k.load_acceleration;
        }
        for (i, m) in self.members.iter().enumerate() {
            let mut member = *m;
            for (weight, k) in terms {
                member.advance(weight * h, &k.members[i]);
            }
            next.members.push(member);
        }
    }

    fn project(&mut self) {
        TeamState::project(self);
    }

    fn first_non_finite(&self) -> Option<&'static str> {
        // A sum of finite values is finite unless it overflows (then the scan below finds
        // nothing): one branch per step instead of one per coordinate.
        let sum = |v: &[f64]| v.iter().sum::<f64>();
        let mut total = sum(self.load_position.as_slice()) + sum(self.load_velocity.as_slice());
        for m in &self.members {
            total += sum(m.world_from_body.coords.as_slice())
                + sum(m.angular_velocity_body.as_slice())
                + sum(m.cable_direction.as_slice())
                + sum(m.cable_direction_rate.as_slice())
                + m.cable_extension
                + m.cable_extension_rate;
        }
        if total.is_finite() {
            return None;
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(self.load_position.as_slice()) {
            return Some("load position");
        }
        if !finite(self.load_velocity.as_slice()) {
            return Some("load velocity");
        }
        self.members.iter().find_map(|m| {
            if !finite(m.world_from_body.coords.as_slice()) {
                Some("attitude")
            } else if !finite(m.angular_velocity_body.as_slice()) {
                Some("body rates")
            } else if !(finite(m.cable_direction.as_slice()) && finite(m.cable_direction_rate.as_slice())) {
                Some("cable direction")
            } else if !(m.cable_extension.is_finite() && m.cable_extension_rate.is_finite()) {
                Some("cable extension")
            } else {
                None
            }
        })
    }

    fn error_norm(&self, b: &TeamState, tol: &DormandPrinceTolerances) -> f64 {
        let mut worst = scaled_difference(0.0, self.load_position.as_slice(), b.load_position.as_slice(), tol);
        worst = scaled_difference(worst, self.load_velocity.as_slice(), b.load_velocity.as_slice(), tol);
        for (x, y) in self.members.iter().zip(&b.members) {
            worst =
                scaled_difference(worst, x.world_from_body.coords.as_slice(), y.world_from_body.coords.as_slice(), tol);
            worst =
                scaled_difference(worst, x.angular_velocity_body.as_slice(), y.angular_velocity_body.as_slice(), tol);
            worst = scaled_difference(worst, x.cable_direction.as_slice(), y.cable_direction.as_slice(), tol);
            worst = scaled_difference(worst, x.cable_direction_rate.as_slice(), y.cable_direction_rate.as_slice(), tol);
            let (e, f) = ([x.cable_extension, x.cable_extension_rate], [y.cable_extension, y.cable_extension_rate]);
            worst = scaled_difference(worst, &e, &f, tol);
        }
        worst
    }
}
