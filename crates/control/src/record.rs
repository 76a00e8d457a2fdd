//! What a run shows its observers at every physics step, whatever it flies: [`StepRecord`],
//! each vehicle's part a slice in the plant's order (one entry for one vehicle), and the
//! [`Observer`] trait.

use std::ops::ControlFlow;

use nalgebra::{Vector2, Vector3};
use slung_dynamics::{CableStep, RotorForces, State};

use crate::controller::ControlOutput;
use crate::reference::ReferenceSample;

/// Everything known at one physics step, handed to the observers. Per-vehicle values are
/// slices of one entry per vehicle, in the plant's order (a team's `[[vehicles]]` order).
#[derive(Debug, Clone, Copy)]
pub struct StepRecord<'a> {
    /// Step index, from 0.
    pub step: u64,
    /// Simulation time, s.
    pub time: f64,
    /// Each vehicle's true state at `time`, as one vehicle's model holds it (its cable to the
    /// load). For one vehicle, the plant's state itself.
    pub vehicles: &'a [State],
    /// The load's true position, world, m.
    pub load_position: Vector3<f64>,
    /// The load's true velocity, world, m/s.
    pub load_velocity: Vector3<f64>,
    /// The true motion of the body the reference is for: the vehicle, or a team's load.
    pub tracked: Motion<'a>,
    /// Each cable's tension, N.
    pub tensions: &'a [f64],
    /// Each vehicle's latest command (held between ticks).
    pub controls: &'a [ControlOutput],
    /// Rotor forces applied to each vehicle during this step (after motor lag and the rotors'
    /// limits), N.
    pub applied_rotor_forces: &'a [RotorForces],
    /// Each cable's located events during the step that led to this state (a hybrid cable's
    /// jerk and slack onset, with their times relative to the step start).
    pub cables: &'a [CableStep],
    /// Reference at the latest control tick: the vehicle's, or a team's load's.
    pub reference: &'a ReferenceSample,
    /// Force-field output at the latest control tick, world x–y, N.
    pub field_force: &'a Vector2<f64>,
    /// Whether the controller ran at this step.
    pub control_tick: bool,
    /// Whether the load was let go at the start of this step.
    pub released: bool,
    /// Per vehicle: whether it learnt at this step (a control tick) that the load is gone
    /// (told, or its detector noticing).
    pub release_noticed: &'a [bool],
    /// The faults that struck at the start of this step.
    pub faults_struck: &'a [crate::StruckFault],
    /// The faults the controller noticed at this step, not told of them (at control ticks
    /// only; docs/control.md, "Noticing a fault").
    pub faults_noticed: &'a [crate::FaultKind],
    /// The vehicles the controller gave up at this step, after a fault (their cables let go,
    /// their rotors stopped: [`crate::FaultResponse::GiveUp`]).
    pub vehicles_given_up: &'a [usize],
}

/// A body's position (m), velocity (m/s) and acceleration (m/s²), world frame.
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    /// Position, m.
    pub position: &'a Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: &'a Vector3<f64>,
    /// Acceleration, m/s².
    pub acceleration: &'a Vector3<f64>,
}

impl StepRecord<'_> {
    /// The first vehicle's true state: for one vehicle, the plant's state.
    pub fn vehicle(&self) -> &State {
        &self.vehicles[0]
    }
}

/// Watches a run step by step (logging, metrics, collision checks) and may stop it.
pub trait Observer {
    /// Called at every physics step, before the step is taken. `Break` ends the run.
    fn observe(&mut self, record: &StepRecord<'_>) -> ControlFlow<String>;
}

impl Observer for () {
    fn observe(&mut self, _: &StepRecord<'_>) -> ControlFlow<String> {
        ControlFlow::Continue(())
    }
}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe(&mut self, record: &StepRecord<'_>) -> ControlFlow<String> {
        self.0.observe(record)?;
        self.1.observe(record)
    }
}

impl<T: Observer + ?Sized> Observer for &mut T {
    fn observe(&mut self, record: &StepRecord<'_>) -> ControlFlow<String> {
        (**self).observe(record)
    }
}

/// An absent observer watches nothing.
impl<T: Observer> Observer for Option<T> {
    fn observe(&mut self, record: &StepRecord<'_>) -> ControlFlow<String> {
        self.as_mut().map_or(ControlFlow::Continue(()), |o| o.observe(record))
    }
}

/// Observers in order; the first to break ends the run.
impl<T: Observer> Observer for Vec<T> {
    fn observe(&mut self, record: &StepRecord<'_>) -> ControlFlow<String> {
        self.iter_mut().try_for_each(|o| o.observe(record))
    }
}

/// A closure that watches as an observer does: `Watch(|r| …)`.
pub struct Watch<F>(pub F);

impl<F: FnMut(&StepRecord<'_>) -> ControlFlow<String>> Observer for Watch<F> {
    fn observe(&mut self, record: &StepRecord<'_>) -> ControlFlow<String> {
        (self.0)(record)
    }
}

/// How a run ended, with the plant's state `S` at its end.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd<S = State> {
    /// The full duration was simulated.
    Completed {
        /// Final state.
        state: S,
    },
    /// The observer stopped the run.
    Stopped {
        /// Time of the stop, s.
        time: f64,
        /// The observer's reason.
        reason: String,
        /// State at the stop.
        state: S,
    },
}

impl<S> RunEnd<S> {
    /// The state the run ended in.
    pub fn state(&self) -> &S {
        match self {
            Self::Completed { state } | Self::Stopped { state, .. } => state,
        }
    }
}
