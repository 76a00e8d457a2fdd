//! What the closed loop needs of a plant beyond its physics ([`Flown`]: the body its reference
//! is for, where the avoidance field pushes it) and of what commands it ([`Pilot`]: one
//! vehicle's [`Controller`], a team's [`TeamController`]).

use nalgebra::{Vector2, Vector3};
use slung_dynamics::{Integrable, Plant, SlungLoadModel, State, StateDerivative, TeamDerivative, TeamModel, TeamState};

use crate::controller::{ControlOutput, Controller};
use crate::fault::{FaultKind, FaultResponse};
use crate::guidance::{ForceField, Viewpoint, heading};
use crate::record::Motion;
use crate::reference::ReferenceSample;
use crate::team::TeamController;

/// What commands a plant `P` at each control tick: every vehicle's [`ControlOutput`] from the
/// measured state. One vehicle's [`Controller`]s and a team's [`TeamController`]s are pilots
/// of their plants.
pub trait Pilot<P: Plant + ?Sized> {
    /// Each vehicle's command at time `t` (s), written over `out` (one per vehicle), from the
    /// `measured` state, the `reference` and the avoidance field's push `external_force_xy`
    /// (world x–y, N). (Named apart from the controllers' own `command`, so that importing
    /// both traits leaves a controller's calls unambiguous.)
    fn commands(
        &mut self,
        t: f64,
        measured: &P::State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
        out: &mut [ControlOutput],
    );

    /// The load has been let go (told, or noticed): fly without it from the next command on.
    fn lose_load(&mut self);

    /// `fault` has struck and the controller is told, or the loop has noticed it
    /// (docs/control.md, "Noticing a fault"). Returns what the controller does to the plant at
    /// once besides its commands.
    fn fault(&mut self, fault: &FaultKind) -> FaultResponse;
}

impl<C: Controller + ?Sized> Pilot<SlungLoadModel> for C {
    #[inline]
    fn commands(
        &mut self,
        t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
        out: &mut [ControlOutput],
    ) {
        out[0] = Controller::command(self, t, measured, reference, external_force_xy);
    }

    fn lose_load(&mut self) {
        Controller::release_load(self);
    }

    fn fault(&mut self, fault: &FaultKind) -> FaultResponse {
        Controller::fault(self, fault);
        FaultResponse::Fly
    }
}

impl<C: TeamController + ?Sized> Pilot<TeamModel> for C {
    fn commands(
        &mut self,
        t: f64,
        measured: &TeamState,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
        out: &mut [ControlOutput],
    ) {
        let command = TeamController::command(self, t, measured, reference, external_force_xy);
        out.copy_from_slice(&command);
    }

    fn lose_load(&mut self) {
        TeamController::release_load(self);
    }

    fn fault(&mut self, fault: &FaultKind) -> FaultResponse {
        TeamController::fault(self, fault)
    }
}

/// A plant as the closed loop flies it: the body its reference is for, and where an avoidance
/// field pushes it.
pub trait Flown: Plant {
    /// The body the reference is for, measured: the vehicle itself, or a team's load (as a
    /// state at its position and velocity). A local planner plans for it, and a release is
    /// triggered by where it is.
    fn tracked(&self, measured: &Self::State) -> State;

    /// The true motion of the body the reference is for, in `state` with its `derivative`.
    fn tracked_motion<'a>(
        &self,
        state: &'a Self::State,
        derivative: &'a <Self::State as Integrable>::Derivative,
    ) -> Motion<'a>;

    /// The avoidance `field`'s push on the `measured` plant tracking `reference` (world x–y,
    /// N), its onboard sensors at `viewpoints`.
    fn field_force(
        &self,
        field: &dyn ForceField,
        measured: &Self::State,
        reference: &ReferenceSample,
        viewpoints: &[Viewpoint],
    ) -> Vector2<f64>;
}

impl Flown for SlungLoadModel {
    #[inline]
    fn tracked(&self, measured: &State) -> State {
        *measured
    }

    #[inline]
    fn tracked_motion<'a>(&self, state: &'a State, derivative: &'a StateDerivative) -> Motion<'a> {
        Motion { position: &state.position, velocity: &state.velocity, acceleration: &derivative.acceleration }
    }

    /// Where the vehicle is, facing its direction of travel.
    fn field_force(
        &self,
        field: &dyn ForceField,
        measured: &State,
        reference: &ReferenceSample,
        viewpoints: &[Viewpoint],
    ) -> Vector2<f64> {
        let heading = heading(reference);
        field.sense(viewpoints, &heading);
        field.force(&measured.position, &measured.velocity, &heading)
    }
}

impl Flown for TeamModel {
    fn tracked(&self, measured: &TeamState) -> State {
        State { position: measured.load_position, velocity: measured.load_velocity, ..State::hover(Vector3::zeros()) }
    }

    fn tracked_motion<'a>(&self, state: &'a TeamState, derivative: &'a TeamDerivative) -> Motion<'a> {
        Motion {
            position: &state.load_position,
            velocity: &state.load_velocity,
            acceleration: &derivative.load_acceleration,
        }
    }

    /// The strongest push any part of the team feels (load or vehicle), facing the reference's
    /// yaw: a sum would cancel for a formation symmetric about an obstacle, and the load alone
    /// would let the vehicles behind it turn back onto an obstacle it has passed.
    fn field_force(
        &self,
        field: &dyn ForceField,
        measured: &TeamState,
        reference: &ReferenceSample,
        viewpoints: &[Viewpoint],
    ) -> Vector2<f64> {
        let (s, c) = slung_math::sin_cos(reference.yaw);
        let heading = Vector2::new(c, s);
        field.sense(viewpoints, &heading);
        let load = &measured.load_position;
        let mut strongest = field.force(load, &measured.load_velocity, &heading);
        for (i, &l) in self.params().cable_lengths.iter().enumerate() {
            let (x, v) = (measured.vehicle_position(i, l), measured.vehicle_velocity(i, l));
            let push = field.force(&x, &v, &heading);
            if push.norm_squared() > strongest.norm_squared() {
                strongest = push;
            }
        }
        strongest
    }
}
