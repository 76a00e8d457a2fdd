//! Equations of motion of the quadrotor with a cable-suspended point-mass load.
//!
//! With m the vehicle mass, m_c the load mass, l the cable length, n the unit vector from
//! vehicle to load, f the collective thrust along the body axis b₃ = 𝓡 e₃, T the cable
//! tension (≥ 0 while taut), and F_v, F_c external forces on vehicle and load:
//!
//! ```text
//!   m ξ̈          = f b₃ + F_v − m g e₃ + T n                    (vehicle)
//!   m_c (ξ̈ + l n̈) =        F_c − m_c g e₃ − T n                 (load, ξ_c = ξ + l n)
//!   n·n = 1  ⇒  n·n̈ = −|ṅ|²                                     (rigid cable)
//!   T = [ m_c m l |ṅ|² + m n·F_c − m_c n·(f b₃ + F_v) ] / (m + m_c)
//!   J Ω̇ = τ − Ω × J Ω,      q̇ = ½ q ⊗ (0, Ω)                    (attitude)
//! ```
//!
//! Once the load is let go ([`State::released`]) T = 0: vehicle and load are two free
//! bodies, each under its own forces, located as the slack cable locates them (the load at
//! distance l + e along n), which is exact for any distance other than zero.
//!
//! These are the Euler–Lagrange equations of the paper's eqs. 1–10 (Lagrangian eq. 2 with a
//! point-mass load, J_c = 0) written in Cartesian form with the constraint force solved in
//! closed form: no mass matrix is inverted at run time. The attachment at the centre of mass
//! decouples rotation from the load, which is why the paper can take D_r = 0 (eq. 12).
//! See `docs/model.md` for the derivation and the map to the paper's symbols.

use nalgebra::Vector3;

use crate::contact::{CableJerk, CableModel, Stepped, elastic_tension, jerk_taut};
use crate::error::DynamicsError;
use crate::integrator::Integrator;
use crate::params::SystemParams;
use crate::rigid_body::{Inertia, attitude_rate};
use crate::rotors::{RotorAllocation, RotorForces};
use crate::state::State;
pub use crate::state::StateDerivative;

/// What the rotors apply: collective thrust along body +z and body torques.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuation {
    /// Collective thrust f, N.
    pub thrust: f64,
    /// Body torque τ, N·m, in the body frame.
    pub torque_body: Vector3<f64>,
    /// Forces from outside the vehicle (contact, tests…), world frame.
    pub external: ExternalForces,
    /// The air's velocity where vehicle and load are, for drag (held over a step).
    pub air: AirVelocity,
}

/// Wind velocity at the vehicle and at the load, world frame, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AirVelocity {
    /// At the vehicle.
    pub at_vehicle: Vector3<f64>,
    /// At the load.
    pub at_load: Vector3<f64>,
}

/// External forces, world frame, N.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalForces {
    /// On the vehicle's centre of mass.
    pub on_vehicle: Vector3<f64>,
    /// On the load.
    pub on_load: Vector3<f64>,
}

impl Actuation {
    /// Thrust equal to the total weight and no torque.
    pub fn hover(params: &SystemParams) -> Self {
        Self { thrust: params.total_mass() * params.gravity, ..Self::default() }
    }

    /// The thrust and torques produced by rotor forces through an allocation.
    pub fn from_rotor_forces(allocation: &RotorAllocation, forces: &RotorForces) -> Self {
        let (thrust, torque_body) = allocation.wrench(forces);
        Self { thrust, torque_body, ..Self::default() }
    }
}

/// Quantities derived from one evaluation of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outputs {
    /// Cable tension T, N.
    pub cable_tension: f64,
    /// Vehicle acceleration ξ̈, m/s².
    pub acceleration: Vector3<f64>,
    /// Load acceleration ξ̈_c, m/s².
    pub load_acceleration: Vector3<f64>,
    /// Total mechanical energy (kinetic + potential, zero at z = 0), J.
    pub mechanical_energy: f64,
}

/// Anything the integrators can step: a pure function of state and input.
pub trait Dynamics {
    /// The state derivative for `state` under `input`. Must have no side effects.
    fn derivative(&self, state: &State, input: &Actuation) -> StateDerivative;

    /// One physics step of `integrator`, with the model's discrete events (the hybrid
    /// cable's jerk).
    fn step(
        &self,
        integrator: &Integrator,
        state: &State,
        input: &Actuation,
        dt: f64,
    ) -> Result<Stepped, DynamicsError> {
        self.step_from(integrator, state, input, &self.derivative(state, input), dt)
    }

    /// [`Dynamics::step`] given `start`, the derivative at `state` under `input`, which the
    /// step then does not evaluate again (the same result to the bit). The default has no
    /// discrete events.
    fn step_from(
        &self,
        integrator: &Integrator,
        state: &State,
        input: &Actuation,
        start: &StateDerivative,
        dt: f64,
    ) -> Result<Stepped, DynamicsError> {
        Ok(Stepped {
            state: integrator.step_from(|s, out| *out = self.derivative(s, input), state, start, dt)?,
            jerk: None,
            slack_onset: None,
        })
    }

    /// [`Dynamics::step_from`] that overwrites `state` with the stepped state (left as it was on
    /// an error) and returns the step's events, the jerk and the slack onset: the same values,
    /// for a caller that keeps one state and steps it (a closed loop).
    fn step_in_place(
        &self,
        integrator: &Integrator,
        state: &mut State,
        input: &Actuation,
        start: &StateDerivative,
        dt: f64,
    ) -> Result<(Option<CableJerk>, Option<f64>), DynamicsError> {
        Ok(self.step_from(integrator, state, input, start, dt)?.write_state(state))
    }
}

/// The coupled rigid-body + rigid-cable point-mass model.
#[derive(Debug, Clone, PartialEq)]
pub struct SlungLoadModel {
    params: SystemParams,
    /// J with J⁻¹, cached because every evaluation needs it.
    inertia: Inertia,
    reciprocals: Reciprocals,
}

/// 1/m, 1/m_c, 1/(m + m_c) and 1/l: the model multiplies by them rather than dividing at
/// every evaluation (three divisions in a row would lie on each stage's critical path).
#[derive(Debug, Clone, PartialEq)]
struct Reciprocals {
    mass: f64,
    load_mass: f64,
    total_mass: f64,
    cable_length: f64,
}

impl SlungLoadModel {
    /// The model for `params`. Parameters are trusted here; validate them first with
    /// [`SystemParams::validate`] when they come from outside.
    pub fn new(params: SystemParams) -> Self {
        // A zero inverse would silently freeze the attitude: fall back only for invalid
        // parameters, which `validate` rejects.
        let inertia_inverse = params.vehicle.inertia.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros);
        let inertia = Inertia::new(params.vehicle.inertia, inertia_inverse);
        let (m, m_c) = (params.vehicle.mass, params.load.mass);
        let reciprocals = Reciprocals {
            mass: 1.0 / m,
            load_mass: 1.0 / m_c,
            total_mass: 1.0 / (m + m_c),
            cable_length: 1.0 / params.load.cable_length,
        };
        Self { params, inertia, reciprocals }
    }

    /// The parameters the model was built with.
    pub fn params(&self) -> &SystemParams {
        &self.params
    }

    /// Tension, accelerations and energy at `state` under `input`.
    pub fn evaluate(&self, state: &State, input: &Actuation) -> Outputs {
        let d = self.derivative(state, input);
        let l = self.params.load.cable_length;
        Outputs {
            cable_tension: d.cable_tension,
            acceleration: d.acceleration,
            load_acceleration: d.acceleration + l * d.cable_direction_acceleration,
            mechanical_energy: self.mechanical_energy(state),
        }
    }

    /// Kinetic plus gravitational potential energy of vehicle and load, J.
    pub fn mechanical_energy(&self, state: &State) -> f64 {
        let p = &self.params;
        let (m, m_c, l, g) = (p.vehicle.mass, p.load.mass, p.load.cable_length, p.gravity);
        let w = &state.angular_velocity_body;
        let kinetic = 0.5 * m * state.velocity.norm_squared()
            + 0.5 * w.dot(&(p.vehicle.inertia * w))
            + 0.5 * m_c * state.load_velocity(l).norm_squared();
        let stretch = state.cable_extension.max(0.0);
        let elastic = match p.load.cable {
            CableModel::Elastic { stiffness, .. } if !state.load_released => 0.5 * stiffness * stretch * stretch,
            _ => 0.0,
        };
        kinetic + g * (m * state.position.z + m_c * state.load_position(l).z) + elastic
    }

    /// Power delivered by thrust, torques, external forces, drag and ground contact, W (the
    /// rigid cable is workless; an elastic cable's spring is in the energy, its damper is not).
    pub fn input_power(&self, state: &State, input: &Actuation) -> f64 {
        let l = self.params.load.cable_length;
        let body_z = state.body_z();
        let (on_vehicle, on_load) = self.forces_from_outside(state, input);
        input.thrust * body_z.dot(&state.velocity)
            + input.torque_body.dot(&state.angular_velocity_body)
            + on_vehicle.dot(&state.velocity)
            + on_load.dot(&state.load_velocity(l))
    }

    /// External forces plus drag on vehicle and load, world frame, N.
    #[inline]
    fn forces_from_outside(&self, state: &State, input: &Actuation) -> (Vector3<f64>, Vector3<f64>) {
        let d = &self.params.drag;
        let l = self.params.load.cable_length;
        let mut on_vehicle = input.external.on_vehicle;
        let mut on_load = input.external.on_load;
        if d.vehicle_drag_area > 0.0 {
            on_vehicle +=
                crate::aero::drag_force(d.vehicle_drag_area, d.air_density, &(state.velocity - input.air.at_vehicle));
        }
        // The load's velocity once, for drag and ground alike (none for the paper's model).
        let load_velocity = (d.load_drag_area > 0.0 || self.params.ground.is_some()).then(|| state.load_velocity(l));
        if let Some(v) = load_velocity
            && d.load_drag_area > 0.0
        {
            on_load += crate::aero::drag_force(d.load_drag_area, d.air_density, &(v - input.air.at_load));
        }
        if let (Some(ground), Some(v)) = (&self.params.ground, load_velocity) {
            on_vehicle += ground.force(ground.vehicle_clearance, &state.position, &state.velocity);
            on_load += ground.force(ground.load_clearance, &state.load_position(l), &v);
        }
        (on_vehicle, on_load)
    }

    /// The derivative with the rigid cable's constraint: the tension from n·n̈ = −|ṅ|².
    #[inline]
    fn taut(
        &self,
        state: &State,
        input: &Actuation,
        on_vehicle: Vector3<f64>,
        on_load: Vector3<f64>,
    ) -> StateDerivative {
        let p = &self.params;
        let (m, m_c, l, g) = (p.vehicle.mass, p.load.mass, p.load.cable_length, p.gravity);
        let n = state.cable_direction;
        let n_rate = state.cable_direction_rate;
        let body_z = state.body_z();
        let applied = input.thrust * body_z + on_vehicle;

        let r = &self.reciprocals;
        let tension =
            (m_c * m * l * n_rate.norm_squared() + m * n.dot(&on_load) - m_c * n.dot(&applied)) * r.total_mass;
        let gravity = Vector3::new(0.0, 0.0, -g);
        let acceleration = (applied + tension * n) * r.mass + gravity;
        let load_acceleration = (on_load - tension * n) * r.load_mass + gravity;
        let cable_direction_acceleration = (load_acceleration - acceleration) * r.cable_length;
        self.with_attitude(state, input, acceleration, cable_direction_acceleration, 0.0, tension)
    }

    /// The derivative with a given cable tension (N) and the distance free: slack or elastic.
    #[inline]
    fn free(
        &self,
        state: &State,
        input: &Actuation,
        on_vehicle: Vector3<f64>,
        on_load: Vector3<f64>,
        tension: f64,
    ) -> StateDerivative {
        let p = &self.params;
        let g = p.gravity;
        let n = state.cable_direction;
        let n_rate = state.cable_direction_rate;
        let distance = p.load.cable_length + state.cable_extension;
        let body_z = state.body_z();
        let gravity = Vector3::new(0.0, 0.0, -g);
        let r = &self.reciprocals;
        let acceleration = (input.thrust * body_z + on_vehicle + tension * n) * r.mass + gravity;
        let load_acceleration = (on_load - tension * n) * r.load_mass + gravity;
        let relative = load_acceleration - acceleration;
        let extension_acceleration = n.dot(&relative) + distance * n_rate.norm_squared();
        let cable_direction_acceleration =
            (relative - extension_acceleration * n - 2.0 * state.cable_extension_rate * n_rate) * (1.0 / distance);
        self.with_attitude(state, input, acceleration, cable_direction_acceleration, extension_acceleration, tension)
    }

    /// Completes a derivative with the attitude dynamics (decoupled from the load).
    // Out of line: inlined into each cable model's equations, the single vehicle's
    // closed-loop step ran 8% more instructions and 15% longer (callgrind; criterion,
    // `closed_loop_1s_single`, builds alternated three times).
    #[inline(never)]
    fn with_attitude(
        &self,
        state: &State,
        input: &Actuation,
        acceleration: Vector3<f64>,
        cable_direction_acceleration: Vector3<f64>,
        cable_extension_acceleration: f64,
        cable_tension: f64,
    ) -> StateDerivative {
        let w = state.angular_velocity_body;
        let angular_acceleration_body = self.inertia.angular_acceleration(&w, &input.torque_body);
        let attitude_rate = attitude_rate(&state.world_from_body.coords, &w);
        StateDerivative {
            velocity: state.velocity,
            acceleration,
            attitude_rate,
            angular_acceleration_body,
            cable_direction_rate: state.cable_direction_rate,
            cable_direction_acceleration,
            cable_extension_rate: state.cable_extension_rate,
            cable_extension_acceleration,
            cable_tension,
        }
    }
}

impl Dynamics for SlungLoadModel {
    #[inline]
    fn derivative(&self, state: &State, input: &Actuation) -> StateDerivative {
        let (on_vehicle, on_load) = self.forces_from_outside(state, input);
        if state.load_released {
            // Two free bodies: the slack cable's equations with no tension are exact for them.
            return self.free(state, input, on_vehicle, on_load, 0.0);
        }
        match self.params.load.cable {
            CableModel::Rigid => self.taut(state, input, on_vehicle, on_load),
            CableModel::Hybrid => {
                if state.cable_on_taut_manifold() {
                    let taut = self.taut(state, input, on_vehicle, on_load);
                    if taut.cable_tension >= 0.0 {
                        return taut;
                    }
                }
                self.free(state, input, on_vehicle, on_load, 0.0)
            }
            CableModel::Elastic { stiffness, damping } => {
                let tension = elastic_tension(stiffness, damping, state.cable_extension, state.cable_extension_rate);
                self.free(state, input, on_vehicle, on_load, tension)
            }
        }
    }

    fn step_from(
        &self,
        integrator: &Integrator,
        state: &State,
        input: &Actuation,
        start: &StateDerivative,
        dt: f64,
    ) -> Result<Stepped, DynamicsError> {
        if self.params.load.cable == CableModel::Hybrid && !state.load_released {
            self.hybrid_step(integrator, state, input, start, dt, 0)
        } else {
            Ok(Stepped {
                state: integrator.step_from(|s, out| *out = self.derivative(s, input), state, start, dt)?,
                jerk: None,
                slack_onset: None,
            })
        }
    }

    fn step_in_place(
        &self,
        integrator: &Integrator,
        state: &mut State,
        input: &Actuation,
        start: &StateDerivative,
        dt: f64,
    ) -> Result<(Option<CableJerk>, Option<f64>), DynamicsError> {
        if self.params.load.cable == CableModel::Hybrid && !state.load_released {
            Ok(self.hybrid_step(integrator, state, input, start, dt, 0)?.write_state(state))
        } else {
            integrator.step_in_place(|s, out| *out = self.derivative(s, input), state, start, dt)?;
            Ok((None, None))
        }
    }
}

/// The coupled model with the cable always taut (the rigid cable's equations, whatever the
/// tension): the flow whose tension root is the hybrid cable's slack onset.
struct TautOnly<'a>(&'a SlungLoadModel);

impl Dynamics for TautOnly<'_> {
    fn derivative(&self, state: &State, input: &Actuation) -> StateDerivative {
        let (on_vehicle, on_load) = self.0.forces_from_outside(state, input);
        self.0.taut(state, input, on_vehicle, on_load)
    }
}

/// Events located inside one step and the steps after them: deeper than this (a cable
/// chattering between slack and taut within a step), the rest of the step is taken whole.
const MAX_EVENTS_PER_STEP: u8 = 4;

/// The shortest step length, relative to the step, to which an event is located.
const EVENT_RESOLUTION: f64 = 1e-9;

/// Bisection on the step length over (0, `dt`]: the shortest `h` (to [`EVENT_RESOLUTION`] of
/// `dt`) at which `crossed(step(h))` holds, with the stepped value there. `crossed` must hold
/// at `dt`, where `at_dt` was stepped.
fn locate<T>(
    dt: f64,
    at_dt: T,
    mut step: impl FnMut(f64) -> Result<T, DynamicsError>,
    crossed: impl Fn(&T) -> bool,
) -> Result<(f64, T), DynamicsError> {
    let (mut short, mut long, mut at_long) = (0.0, dt, at_dt);
    while long - short > EVENT_RESOLUTION * dt {
        let mid = 0.5 * (short + long);
        let trial = step(mid)?;
        if crossed(&trial) {
            (long, at_long) = (mid, trial);
        } else {
            short = mid;
        }
    }
    Ok((long, at_long))
}

impl SlungLoadModel {
    /// One step of the hybrid cable, with its events located inside it so that no integrator
    /// stage mixes the taut and the slack equations: the slack onset at the root of the taut
    /// flow's tension, the jerk where the slack distance reaches the cable length. After an
    /// event the rest of the step is stepped the same way (`depth` events so far).
    fn hybrid_step(
        &self,
        integrator: &Integrator,
        state: &State,
        input: &Actuation,
        start: &StateDerivative,
        dt: f64,
        depth: u8,
    ) -> Result<Stepped, DynamicsError> {
        let on_manifold = state.cable_on_taut_manifold();
        let after = integrator.step_from(|s, out| *out = self.derivative(s, input), state, start, dt)?;
        if depth >= MAX_EVENTS_PER_STEP {
            let jerked = (after.cable_extension > 0.0).then(|| self.jerk(&after, dt));
            return Ok(match jerked {
                Some((state, jerk)) => Stepped { state, jerk: Some(jerk), slack_onset: None },
                None => Stepped { state: after, jerk: None, slack_onset: None },
            });
        }
        if on_manifold && start.cable_tension >= 0.0 {
            if after.cable_on_taut_manifold() {
                return Ok(Stepped { state: after, jerk: None, slack_onset: None });
            }
            // Left the manifold: the rigid tension reached zero inside the step.
            let taut = TautOnly(self);
            let taut_after = |h: f64| -> Result<(State, f64), DynamicsError> {
                let s = integrator.step_from(|s, out| *out = taut.derivative(s, input), state, start, h)?;
                let tension = taut.derivative(&s, input).cable_tension;
                Ok((s, tension))
            };
            let at_end = taut_after(dt)?;
            if at_end.1 >= 0.0 {
                // Only an intermediate stage saw a negative tension: taut at both ends.
                return Ok(Stepped { state: at_end.0, jerk: None, slack_onset: None });
            }
            let (onset, (at_onset, _)) = locate(dt, at_end, taut_after, |(_, tension)| *tension < 0.0)?;
            // From `onset` on, the taut tension is negative: the load flies free.
            let rest = self.rest_of_step(integrator, &at_onset, input, dt - onset, depth)?;
            return Ok(Stepped { slack_onset: Some(onset), ..rest.after(onset) });
        }
        if after.cable_extension <= 0.0 {
            // On the manifold with a negative tension already (just after a jerk, or an input
            // that changed at the step's start): slack from the step's start.
            let slack_onset = (on_manifold && after.cable_slack()).then_some(0.0);
            return Ok(Stepped { state: after, jerk: None, slack_onset });
        }
        if !state.cable_slack() {
            // Left the taut manifold and came back within the step: jerk at its end.
            let (jerked, jerk) = self.jerk(&after, dt);
            return Ok(Stepped { state: jerked, jerk: Some(jerk), slack_onset: None });
        }
        // The cable straightened inside the step: the impulse acts on the state at that instant.
        let (straight, at_straight) = locate(
            dt,
            after,
            |h| integrator.step_from(|s, out| *out = self.derivative(s, input), state, start, h),
            |s: &State| s.cable_extension > 0.0,
        )?;
        let (jerked, jerk) = self.jerk(&at_straight, straight);
        if straight >= dt {
            return Ok(Stepped { state: jerked, jerk: Some(jerk), slack_onset: None });
        }
        let rest = self.rest_of_step(integrator, &jerked, input, dt - straight, depth)?.after(straight);
        let jerk = match rest.jerk {
            // Taut, slack and taut again within the step: one jerk, the sum of both.
            Some(second) => CableJerk {
                impulse: jerk.impulse + second.impulse,
                energy_lost: jerk.energy_lost + second.energy_lost,
                ..jerk
            },
            None => jerk,
        };
        Ok(Stepped { jerk: Some(jerk), ..rest })
    }

    /// The inelastic jerk on a state whose cable has just straightened, `time_in_step` s in.
    fn jerk(&self, state: &State, time_in_step: f64) -> (State, CableJerk) {
        let (jerked, jerk) = jerk_taut(state, self.params.vehicle.mass, self.params.load.mass);
        (jerked, CableJerk { time_in_step, ..jerk })
    }

    /// The remaining `dt` s of a step from `state`, just after an event.
    fn rest_of_step(
        &self,
        integrator: &Integrator,
        state: &State,
        input: &Actuation,
        dt: f64,
        depth: u8,
    ) -> Result<Stepped, DynamicsError> {
        self.hybrid_step(integrator, state, input, &self.derivative(state, input), dt, depth + 1)
    }
}

impl Stepped {
    /// Moves the stepped state into `state` and returns the step's events (jerk, slack onset).
    fn write_state(self, state: &mut State) -> (Option<CableJerk>, Option<f64>) {
        *state = self.state;
        (self.jerk, self.slack_onset)
    }

    /// The same result for a sub-step that began `offset` s into the step.
    fn after(self, offset: f64) -> Self {
        Self {
            state: self.state,
            jerk: self.jerk.map(|j| CableJerk { time_in_step: offset + j.time_in_step, ..j }),
            slack_onset: self.slack_onset.map(|s| offset + s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rigid_body::attitude_rate;
    use crate::{CABLE_LENGTH_L1, LoadAngles};
    use approx::assert_relative_eq;
    use nalgebra::Quaternion;

    #[test]
    fn the_attitude_rate_and_the_principal_inertia_give_the_full_products_to_the_bit() {
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let model = SlungLoadModel::new(params.clone());
        assert!(model.inertia.is_principal());
        let j = params.vehicle.inertia;
        for a in 0..6 {
            for b in 0..6 {
                let q =
                    slung_math::rotation::from_euler_angles(0.7 * f64::from(a) - 2.0, 0.5 * f64::from(b) - 1.2, 1.1);
                let w = Vector3::new(0.3 * f64::from(a) - 0.8, -1.7 + 0.6 * f64::from(b), 2.5 - f64::from(a * b) * 0.1);
                let full = q.into_inner() * Quaternion::from_parts(0.0, w) * 0.5;
                assert_eq!(attitude_rate(&q.coords, &w), full);
                let mut state = State::hover(Vector3::zeros());
                (state.world_from_body, state.angular_velocity_body) = (q, w);
                let input = Actuation { torque_body: Vector3::new(0.01, -0.02, 0.003), ..Actuation::hover(&params) };
                let torque = input.torque_body - w.cross(&(j * w));
                let expected = j.try_inverse().unwrap() * torque;
                assert_eq!(model.derivative(&state, &input).angular_acceleration_body, expected);
            }
        }
    }

    #[test]
    fn stepping_in_place_gives_the_stepped_state_and_events() {
        for cable in [CableModel::Rigid, CableModel::Hybrid] {
            let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
            params.load.cable = cable;
            let model = SlungLoadModel::new(params.clone());
            let mut state =
                State::hover(Vector3::new(0.0, 0.0, 2.0)).with_load_angles(LoadAngles { theta: 0.3, phi: 0.1 });
            // The vehicle pushed down faster than the load falls: the hybrid cable goes slack.
            let external = ExternalForces { on_vehicle: Vector3::new(0.0, 0.0, -10.0), ..ExternalForces::default() };
            let input = Actuation { external, ..Actuation::hover(&params) };
            for _ in 0..50 {
                let start = model.derivative(&state, &input);
                let stepped = model.step_from(&Integrator::Rk4, &state, &input, &start, 1e-3).unwrap();
                let events = model.step_in_place(&Integrator::Rk4, &mut state, &input, &start, 1e-3).unwrap();
                assert_eq!((state, events), (stepped.state, (stepped.jerk, stepped.slack_onset)));
            }
            assert_eq!(state.cable_slack(), cable == CableModel::Hybrid);
        }
    }

    #[test]
    fn hover_is_an_equilibrium_with_tension_equal_to_load_weight() {
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let model = SlungLoadModel::new(params.clone());
        let d = model.derivative(&State::hover(Vector3::new(1.0, 2.0, 3.0)), &Actuation::hover(&params));
        assert_relative_eq!(d.acceleration, Vector3::zeros(), epsilon = 1e-14);
        assert_relative_eq!(d.cable_direction_acceleration, Vector3::zeros(), epsilon = 1e-14);
        assert_relative_eq!(d.cable_tension, params.load.mass * params.gravity, epsilon = 1e-14);
    }

    #[test]
    fn constraint_acceleration_is_consistent() {
        // n·n̈ = −|ṅ|² must hold for any state and input, or the cable would stretch.
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let model = SlungLoadModel::new(params);
        let mut state = State::hover(Vector3::zeros()).with_load_angles(LoadAngles { theta: 0.4, phi: -0.3 });
        state.cable_direction_rate = Vector3::new(0.3, 1.2, -0.5);
        state = state.projected();
        state.world_from_body = slung_math::rotation::from_euler_angles(0.1, 0.3, -0.2);
        let input = Actuation {
            thrust: 5.0,
            torque_body: Vector3::new(0.01, 0.0, 0.0),
            external: ExternalForces {
                on_vehicle: Vector3::new(0.2, 0.0, 0.0),
                on_load: Vector3::new(0.0, -0.1, 0.05),
            },
            ..Actuation::default()
        };
        let d = model.derivative(&state, &input);
        let n = state.cable_direction;
        assert_relative_eq!(
            n.dot(&d.cable_direction_acceleration),
            -state.cable_direction_rate.norm_squared(),
            epsilon = 1e-12
        );
        // Newton for the whole system: total external force = total rate of momentum.
        let p = model.params();
        let body_z = state.body_z();
        let external = input.thrust * body_z + input.external.on_vehicle + input.external.on_load
            - Vector3::z() * p.total_mass() * p.gravity;
        let momentum_rate = p.vehicle.mass * d.acceleration
            + p.load.mass * (d.acceleration + p.load.cable_length * d.cable_direction_acceleration);
        assert_relative_eq!(momentum_rate, external, epsilon = 1e-12);
    }
}
