//! The controller interface shared by every controller in this crate.

use nalgebra::{Vector2, Vector3};
use slung_dynamics::{RotorForces, State};

use crate::ReferenceSample;

/// What a controller decides at one control tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Rotor forces to command, N, already within [0, rotor_force_max].
    pub rotor_forces: RotorForces,
    /// The world-frame force the controller wanted from the rotors, N.
    pub desired_force_world: Vector3<f64>,
    /// Desired roll, pitch, yaw, rad.
    pub desired_attitude: Vector3<f64>,
    /// The controller's estimate of the cable force on the vehicle, world frame, N.
    pub estimated_cable_force: Vector3<f64>,
    /// Whether any rotor force was clipped.
    pub saturated: bool,
    /// The rotor forces before clipping, N: what the controller asked for (a mixer that knows
    /// of a weak rotor mixes these again: [`RotorForces::giving_up_yaw`]).
    pub unclipped_rotor_forces: RotorForces,
}

/// A feedback controller. Implement it to fly your own.
pub trait Controller {
    /// Rotor-force command for time `t` (s), from the `measured` state, the `reference` and an
    /// external horizontal force `external_force_xy` (world x–y, N) to realise on top of the
    /// tracking (the avoidance field's repulsive force, paper section V).
    fn command(
        &mut self,
        t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput;

    /// The load has been let go (told at the release, or noticed): from the next command on,
    /// fly without it. A controller that models no load ignores it (the default).
    fn release_load(&mut self) {}

    /// `fault` has struck (the controller is told, or has noticed it): from the next command
    /// on, fly with it. By default a controller flies on without its load once its cable has
    /// snapped, as after a release, and ignores the rest.
    fn fault(&mut self, fault: &crate::FaultKind) {
        if matches!(fault, crate::FaultKind::CableSnap { .. }) {
            self.release_load();
        }
    }
}

/// A boxed controller flies as the one inside (a scenario's controller chosen at run time).
impl<T: Controller + ?Sized> Controller for Box<T> {
    fn command(
        &mut self,
        t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput {
        (**self).command(t, measured, reference, external_force_xy)
    }

    fn release_load(&mut self) {
        (**self).release_load();
    }

    fn fault(&mut self, fault: &crate::FaultKind) {
        (**self).fault(fault);
    }
}
