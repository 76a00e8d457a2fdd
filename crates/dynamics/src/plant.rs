//! What a closed loop flies, whatever the number of vehicles: [`Plant`], implemented by one
//! vehicle's model ([`SlungLoadModel`]) and by a team's ([`TeamModel`]).
//!
//! A plant is N vehicles, each with its rotors and its cable, carrying one load. The loop
//! sees it through each vehicle's [`State`] (its position, attitude and its cable to the
//! load, as one vehicle's model holds them: for one vehicle, the state itself), the load's
//! position and velocity, and per vehicle its tension and acceleration; it drives it through
//! each vehicle's thrust and torque and the air each body moves through. One loop, observer
//! and log serve every plant that way.

use nalgebra::Vector3;

use crate::contact::{CableJerk, GroundParams};
use crate::error::DynamicsError;
use crate::integrator::{Integrable, Integrator};
use crate::model::{Actuation, Dynamics, SlungLoadModel};
use crate::params::VehicleParams;
use crate::state::{State, StateDerivative};
use crate::team::{MAX_TEAM, TeamDerivative, TeamInput, TeamModel, TeamState};

/// What one cable did during a physics step, located inside it (hybrid cables only; nothing
/// for rigid and elastic ones, whose tension says it all).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CableStep {
    /// Its inelastic jerk taut, with its time relative to the step start.
    pub jerk: Option<CableJerk>,
    /// When it went slack, s after the step start.
    pub slack_onset: Option<f64>,
}

/// Why a state cannot be flown on: the model left its validity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// A quantity blew up or left its bounds.
    Quantity {
        /// Which, in words.
        quantity: &'static str,
        /// Its value (NaN for a non-finite part of the state).
        value: f64,
    },
    /// A rigid cable of a team would have to push.
    CablePushes {
        /// The cable's index, in the team's order.
        cable: usize,
        /// Its tension, N (negative).
        tension: f64,
    },
}

/// Bounds past which the state is taken to have exploded: no quadrotor flies at 1 km/s or
/// spins its airframe at 10³ rad/s (≈ 9,500 rpm).
const MAX_SPEED: f64 = 1e3;
const MAX_ANGULAR_SPEED: f64 = 1e3;
const MAX_DISTANCE: f64 = 1e7;

/// The load closer to the vehicle than this fraction of the cable length has hit it (or the
/// slack-cable equations near their singularity at zero distance).
const MIN_LOAD_DISTANCE_FRACTION: f64 = 0.1;

/// Room for one [`State`] per vehicle: where a team's plant writes its vehicles' views.
pub type VehicleStates = [State; MAX_TEAM];

/// The states of [`VehicleStates`] before any is written.
pub fn vehicle_states() -> VehicleStates {
    [State::hover(Vector3::zeros()); MAX_TEAM]
}

/// N vehicles on cables to one load, as the closed loop flies them (module docs). Every
/// method is a pure function of its arguments; vehicles are indexed 0..N in the plant's order.
pub trait Plant {
    /// The model's own state.
    type State: Integrable + std::fmt::Debug + PartialEq;
    /// What acts on the plant during a step (held over it).
    type Input: Clone + std::fmt::Debug;

    /// The number of vehicles N (1 for one vehicle; a constant the loop's per-vehicle work is
    /// unrolled on).
    fn vehicle_count(&self) -> usize;

    /// Each vehicle's parameters.
    fn vehicles(&self) -> &[VehicleParams];

    /// The ground, if modelled.
    fn ground(&self) -> Option<&GroundParams>;

    /// An input with no thrust, torque or air on any body.
    fn idle_input(&self) -> Self::Input;

    /// Vehicle `i`'s rotors give `thrust` (N, along its body z) and `torque_body` (N·m).
    fn set_rotors(&self, input: &mut Self::Input, i: usize, thrust: f64, torque_body: Vector3<f64>);

    /// The air moves at `air` (world, m/s) where vehicle `i` is.
    fn set_air_at_vehicle(&self, input: &mut Self::Input, i: usize, air: Vector3<f64>);

    /// The air moves at `air` (world, m/s) where the load is.
    fn set_air_at_load(&self, input: &mut Self::Input, air: Vector3<f64>);

    /// The derivative of `state` under `input`, written over `out`.
    fn derivative_into(
        &self,
        state: &Self::State,
        input: &Self::Input,
        out: &mut <Self::State as Integrable>::Derivative,
    );

    /// One step of `integrator` of `dt` s from `state`, overwritten (left as it was on an
    /// error), given `start`, the derivative there; each cable's events of the step are written
    /// over `cables` (one per vehicle).
    fn step_in_place(
        &self,
        integrator: &Integrator,
        state: &mut Self::State,
        input: &Self::Input,
        start: &<Self::State as Integrable>::Derivative,
        dt: f64,
        cables: &mut [CableStep],
    ) -> Result<(), DynamicsError>;

    /// Each vehicle's state as one vehicle's model holds it (its cable to the load), written
    /// over `room` if the plant does not hold them as such.
    fn vehicle_states<'a>(&self, state: &'a Self::State, room: &'a mut VehicleStates) -> &'a [State];

    /// The load's position (m) and velocity (m/s), world frame.
    fn load(&self, state: &Self::State) -> (Vector3<f64>, Vector3<f64>);

    /// Each cable's tension, N, from a derivative.
    fn tensions<'a>(&self, derivative: &'a <Self::State as Integrable>::Derivative) -> &'a [f64];

    /// The same state with the load let go: no cable joins it to a vehicle from now on.
    fn release(&self, state: &mut Self::State);

    /// The same state with vehicle `i`'s cable cut (it snapped): it joins that vehicle to the
    /// load no more; the others carry the load (one vehicle's: the load is let go).
    fn cut_cable(&self, state: &mut Self::State, i: usize);

    /// The state measured as `measured` says each vehicle's is (each vehicle's own sensor),
    /// with the true state `truth`: the state the controller is handed.
    fn measured(&self, truth: &Self::State, measured: &[State]) -> Self::State;

    /// Whether `state` with its `derivative` is still within the model's validity: its
    /// speeds, distances and tensions. Its finiteness is not looked at again: the integrators
    /// check every state they step ([`Integrable::first_non_finite`]), the loop the first.
    fn check(&self, state: &Self::State, derivative: &<Self::State as Integrable>::Derivative) -> Result<(), Fault>;
}

impl Plant for SlungLoadModel {
    type State = State;
    type Input = Actuation;

    #[inline]
    fn vehicle_count(&self) -> usize {
        1
    }

    fn vehicles(&self) -> &[VehicleParams] {
        std::slice::from_ref(&self.params().vehicle)
    }

    fn ground(&self) -> Option<&GroundParams> {
        self.params().ground.as_ref()
    }

    fn idle_input(&self) -> Actuation {
        Actuation::default()
    }

    #[inline]
    fn set_rotors(&self, input: &mut Actuation, _: usize, thrust: f64, torque_body: Vector3<f64>) {
        (input.thrust, input.torque_body) = (thrust, torque_body);
    }

    #[inline]
    fn set_air_at_vehicle(&self, input: &mut Actuation, _: usize, air: Vector3<f64>) {
        input.air.at_vehicle = air;
    }

    #[inline]
    fn set_air_at_load(&self, input: &mut Actuation, air: Vector3<f64>) {
        input.air.at_load = air;
    }

    #[inline]
    fn derivative_into(&self, state: &State, input: &Actuation, out: &mut StateDerivative) {
        *out = self.derivative(state, input);
    }

    #[inline]
    fn step_in_place(
        &self,
        integrator: &Integrator,
        state: &mut State,
        input: &Actuation,
        start: &StateDerivative,
        dt: f64,
        cables: &mut [CableStep],
    ) -> Result<(), DynamicsError> {
        let (jerk, slack_onset) = Dynamics::step_in_place(self, integrator, state, input, start, dt)?;
        cables[0] = CableStep { jerk, slack_onset };
        Ok(())
    }

    #[inline]
    fn vehicle_states<'a>(&self, state: &'a State, _: &'a mut VehicleStates) -> &'a [State] {
        std::slice::from_ref(state)
    }

    #[inline]
    fn load(&self, state: &State) -> (Vector3<f64>, Vector3<f64>) {
        let l = self.params().load.cable_length;
        (state.load_position(l), state.load_velocity(l))
    }

    #[inline]
    fn tensions<'a>(&self, derivative: &'a StateDerivative) -> &'a [f64] {
        std::slice::from_ref(&derivative.cable_tension)
    }

    fn release(&self, state: &mut State) {
        *state = state.released();
    }

    fn cut_cable(&self, state: &mut State, _: usize) {
        *state = state.released();
    }

    #[inline]
    fn measured(&self, _: &State, measured: &[State]) -> State {
        measured[0]
    }

    #[inline]
    fn check(&self, state: &State, derivative: &StateDerivative) -> Result<(), Fault> {
        let fail = |quantity, value| Err(Fault::Quantity { quantity, value });
        // Squared norms: no square root at every step for bounds that are almost never reached.
        if state.velocity.norm_squared() > MAX_SPEED * MAX_SPEED {
            return fail("speed", state.velocity.norm());
        }
        if state.angular_velocity_body.norm_squared() > MAX_ANGULAR_SPEED * MAX_ANGULAR_SPEED {
            return fail("angular speed", state.angular_velocity_body.norm());
        }
        if state.position.norm_squared() > MAX_DISTANCE * MAX_DISTANCE {
            return fail("distance from origin", state.position.norm());
        }
        if !derivative.cable_tension.is_finite() {
            return fail("cable tension", derivative.cable_tension);
        }
        if derivative.cable_tension < 0.0 {
            // The rigid cable would have to push: the taut-cable model no longer holds.
            return fail(
                "cable tension (negative: the cable would go slack; [cable] model = \"hybrid\" lets it)",
                derivative.cable_tension,
            );
        }
        let cable_length = self.params().load.cable_length;
        let distance = cable_length + state.cable_extension;
        if distance < MIN_LOAD_DISTANCE_FRACTION * cable_length {
            return fail("vehicle-to-load distance (the slack load reached the vehicle)", distance);
        }
        Ok(())
    }
}

impl Plant for TeamModel {
    type State = TeamState;
    type Input = TeamInput;

    fn vehicle_count(&self) -> usize {
        self.params().vehicles.len()
    }

    fn vehicles(&self) -> &[VehicleParams] {
        &self.params().vehicles
    }

    fn ground(&self) -> Option<&GroundParams> {
        TeamModel::ground(self)
    }

    fn idle_input(&self) -> TeamInput {
        TeamInput::none(self.vehicle_count())
    }

    fn set_rotors(&self, input: &mut TeamInput, i: usize, thrust: f64, torque_body: Vector3<f64>) {
        (input.thrusts[i], input.torques_body[i]) = (thrust, torque_body);
    }

    fn set_air_at_vehicle(&self, input: &mut TeamInput, i: usize, air: Vector3<f64>) {
        input.air_at_vehicles[i] = air;
    }

    fn set_air_at_load(&self, input: &mut TeamInput, air: Vector3<f64>) {
        input.air_at_load = air;
    }

    fn derivative_into(&self, state: &TeamState, input: &TeamInput, out: &mut TeamDerivative) {
        TeamModel::derivative_into(self, state, input, out);
    }

    fn step_in_place(
        &self,
        integrator: &Integrator,
        state: &mut TeamState,
        input: &TeamInput,
        start: &TeamDerivative,
        dt: f64,
        cables: &mut [CableStep],
    ) -> Result<(), DynamicsError> {
        // A team's cables are rigid or elastic: no event is located inside a step.
        cables.fill(CableStep::default());
        TeamModel::step_in_place(self, integrator, state, input, start, dt)
    }

    fn vehicle_states<'a>(&self, state: &'a TeamState, room: &'a mut VehicleStates) -> &'a [State] {
        let lengths = &self.params().cable_lengths;
        let n = state.members.len();
        for (i, view) in room[..n].iter_mut().enumerate() {
            *view = state.vehicle_state(i, lengths[i]);
        }
        &room[..n]
    }

    fn load(&self, state: &TeamState) -> (Vector3<f64>, Vector3<f64>) {
        (state.load_position, state.load_velocity)
    }

    fn tensions<'a>(&self, derivative: &'a TeamDerivative) -> &'a [f64] {
        &derivative.tensions
    }

    fn release(&self, state: &mut TeamState) {
        state.load_released = true;
    }

    fn cut_cable(&self, state: &mut TeamState, i: usize) {
        state.cut_cable(i);
    }

    /// Each vehicle's own measurement of itself and of its cable (attitude, rates, cable
    /// direction and extension), and the load where the vehicles see it on average: each
    /// sees it at the far end of its measured cable, x̂_i + (l_i + ê_i) n̂_i.
    fn measured(&self, truth: &TeamState, measured: &[State]) -> TeamState {
        let lengths = &self.params().cable_lengths;
        let n = measured.len() as f64;
        let (mut load_position, mut load_velocity) = (Vector3::zeros(), Vector3::zeros());
        for (view, &l) in measured.iter().zip(lengths) {
            load_position += view.load_position(l);
            load_velocity += view.load_velocity(l);
        }
        TeamState {
            load_position: load_position / n,
            load_velocity: load_velocity / n,
            members: measured.iter().map(crate::team::Member::of_vehicle).collect(),
            load_released: truth.load_released,
            // A cut cable is cut whatever the sensors say.
            cut_cables: truth.cut_cables,
        }
    }

    fn check(&self, state: &TeamState, derivative: &TeamDerivative) -> Result<(), Fault> {
        let fail = |quantity, value| Err(Fault::Quantity { quantity, value });
        if state.load_velocity.norm_squared() > MAX_SPEED * MAX_SPEED {
            return fail("load speed", state.load_velocity.norm());
        }
        for member in &state.members {
            if member.angular_velocity_body.norm_squared() > MAX_ANGULAR_SPEED * MAX_ANGULAR_SPEED {
                return fail("angular speed", member.angular_velocity_body.norm());
            }
        }
        if let Some((cable, tension)) = derivative.slackest()
            && (tension < 0.0 || tension.is_nan())
        {
            return Err(Fault::CablePushes { cable, tension });
        }
        let lengths = &self.params().cable_lengths;
        let joined = state.members.iter().zip(lengths).enumerate().filter(|(i, _)| !state.cut_cables.contains(*i));
        for (_, (member, &l)) in joined {
            let distance = l + member.cable_extension;
            if distance < MIN_LOAD_DISTANCE_FRACTION * l {
                return fail("vehicle-to-load distance (a slack load reached its vehicle)", distance);
            }
        }
        Ok(())
    }
}
