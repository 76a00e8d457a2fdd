//! The simulation loop, one for every plant (one vehicle, a team): it is handed its parts
//! (the plant's model, integrator, controller, reference, optional force field, local planner,
//! sensors, observer) and steps them at their rates: the physics every `physics_dt`, the
//! controller every `control_period` with its commands held in between (zero-order hold, like
//! the AR.Drone's 30 Hz link), each vehicle's onboard attitude loop at its own rate, and each
//! vehicle's motors through their lag. It knows nothing of files.
//!
//! Each physics step, in order: every vehicle's sensor records the truth; at a control tick
//! each measures its vehicle, the release's trigger looks at the measured state, the load is
//! let go if due, the faults due strike (the told controller is informed), the reference is
//! sampled (or planned), the field pushes, the controller is told (or its vehicles notice)
//! that the load is gone, and it commands every vehicle; each onboard loop at its rate; each
//! vehicle's motors, rotor limits (a failed rotor's too) and allocation; the wind and any gust
//! at every body; the model's derivative and its validity; the observer; the integrator.

use std::borrow::Borrow;
use std::ops::ControlFlow;

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{
    CableStep, Fault, Integrable, Integrator, MAX_TEAM, MotorLag, Plant, RotorAllocation, RotorForces, SlungLoadModel,
    VehicleStates, Wind, WindParams, vehicle_states,
};

use crate::attitude::{AttitudeLoop, AttitudeSetpoint};
use crate::controller::ControlOutput;
use crate::error::ControlError;
use crate::fault::{FaultDetector, FaultEffects, FaultKind, FaultProgress, FaultResponse, InjectedFault, StruckFault};
use crate::guidance::{ForceField, Guidance, Viewpoint};
use crate::pilot::{Flown, Pilot};
use crate::record::{Observer, RunEnd, StepRecord};
use crate::reference::{Reference, ReferenceSample};
use crate::release::{Notice, Release, ReleaseProgress};
use crate::sensor::Sensor;

/// Rates and length of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timing {
    /// Physics step, s (default 1 ms).
    pub physics_dt: f64,
    /// Controller period, s (default 1/30 s, the AR.Drone's).
    pub control_period: f64,
    /// Simulated time, s.
    pub duration: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Self { physics_dt: 1e-3, control_period: 1.0 / 30.0, duration: 30.0 }
    }
}

impl Timing {
    /// Checks steps and duration; the physics step may not exceed the controller period.
    pub fn validate(&self) -> Result<(), ControlError> {
        for (name, value) in [
            ("timing.physics_dt", self.physics_dt),
            ("timing.control_period", self.control_period),
            ("timing.duration", self.duration),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ControlError::InvalidParameter { name, value });
            }
        }
        if self.physics_dt > self.control_period {
            return Err(ControlError::Timing {
                name: "timing.physics_dt",
                reason: format!(
                    "physics_dt = {} s is larger than control_period = {} s",
                    self.physics_dt, self.control_period
                ),
            });
        }
        if self.duration / self.physics_dt > 1e10 {
            return Err(ControlError::Timing {
                name: "timing.duration",
                reason: format!(
                    "duration / physics_dt = {:.3e} steps is absurd (limit 1e10)",
                    self.duration / self.physics_dt
                ),
            });
        }
        Ok(())
    }

    /// Number of physics steps in the run.
    pub fn steps(&self) -> u64 {
        (self.duration / self.physics_dt).round() as u64
    }

    /// The physics step of control tick `tick` (from 0): computed from the count, so a
    /// period that is not a whole number of steps does not drift.
    pub fn control_step(&self, tick: u64) -> u64 {
        (tick as f64 * (self.control_period / self.physics_dt)).round() as u64
    }
}

/// Numerical trouble, caught within the step it happens in.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("diverged at t = {time:.4} s (step {step}): {quantity} = {value:e}")]
pub struct Divergence {
    /// Which quantity went wrong.
    pub quantity: &'static str,
    /// Its value.
    pub value: f64,
    /// Simulation time, s.
    pub time: f64,
    /// Physics step index.
    pub step: u64,
}

/// Why a run could not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LoopError {
    /// The state blew up or left the model's validity.
    #[error(transparent)]
    Diverged(#[from] Divergence),
    /// The integrator failed otherwise.
    #[error(transparent)]
    Dynamics(slung_dynamics::DynamicsError),
    /// A rigid cable of a team would have to push (its tension is negative).
    #[error(
        "diverged at t = {time:.4} s (step {step}): cable {cable}'s tension = {tension:e} N (negative: the cable would go slack)"
    )]
    CableSlack {
        /// The cable's index, in the team's order.
        cable: usize,
        /// Its tension, N.
        tension: f64,
        /// Simulation time, s.
        time: f64,
        /// Physics step index.
        step: u64,
    },
}

impl LoopError {
    /// The model's `fault` at `time` (s), physics step `step`.
    fn of_fault(fault: Fault, time: f64, step: u64) -> Self {
        match fault {
            Fault::Quantity { quantity, value } => Self::Diverged(Divergence { quantity, value, time, step }),
            Fault::CablePushes { cable, tension } => Self::CableSlack { cable, tension, time, step },
        }
    }
}

/// No vehicle learns of a release between control ticks.
const NOT_NOTICED: [bool; MAX_TEAM] = [false; MAX_TEAM];

/// The closed loop's fixed parts: the plant, its vehicles' rotors, the integrator, the rates,
/// the wind, the onboard attitude loop and the release. Build it with [`ClosedLoop::new`],
/// adjust it with the `with_*` methods, fly it with [`ClosedLoop::run`].
#[derive(Debug, Clone)]
pub struct ClosedLoop<P: Plant = SlungLoadModel> {
    model: P,
    /// Each vehicle's rotor geometry.
    allocations: Vec<RotorAllocation>,
    integrator: Integrator,
    timing: Timing,
    wind: WindParams,
    wind_seed: u64,
    /// The onboard attitude loop, if the outer controller emits thrust and attitude only.
    attitude_loop: Option<OnboardLoop>,
    /// When the load is let go, if it is.
    release: Option<Release>,
    /// What breaks during the run.
    faults: Vec<InjectedFault>,
}

/// An attitude loop as flown on every vehicle: its law, how many physics steps apart it runs,
/// and the inertia each vehicle's onboard controller believes.
#[derive(Debug, Clone)]
struct OnboardLoop {
    law: AttitudeLoop,
    every: u64,
    inertias: Vec<Matrix3<f64>>,
}

impl<P: Plant> ClosedLoop<P> {
    /// The loop for `model`, each vehicle flown by its own rotors and motor lag, with RK4 in
    /// calm air. Fails on inconsistent `timing` or a rotor geometry that cannot be inverted.
    pub fn new(model: P, timing: Timing) -> Result<Self, ControlError> {
        timing.validate()?;
        let allocations = model.vehicles().iter().map(RotorAllocation::try_new).collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            model,
            allocations,
            integrator: Integrator::Rk4,
            timing,
            wind: WindParams::default(),
            wind_seed: 0,
            attitude_loop: None,
            release: None,
            faults: Vec::new(),
        })
    }

    /// The same loop integrated with `integrator`.
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// The same loop in `wind`, whose gusts draw from the stream `seed` (each run starts the
    /// stream over). It acts through the model's drag.
    pub fn with_wind(mut self, wind: WindParams, seed: u64) -> Self {
        self.wind = wind;
        self.wind_seed = seed;
        self
    }

    /// The same loop flown as real drones are: the outer controller's thrust and attitude
    /// setpoints, turned into rotor forces by each vehicle's onboard `attitude_loop` at its own
    /// rate, for vehicles whose onboard controllers believe they have `inertias` (one per
    /// vehicle, body frame, kg·m²). Fails on a loop slower than the controller, faster than
    /// the physics, or whose period is not a whole number of physics steps (it would run at
    /// uneven intervals), or on inertias that are not one per vehicle.
    pub fn with_attitude_loop(
        mut self,
        attitude_loop: AttitudeLoop,
        inertias: &[Matrix3<f64>],
    ) -> Result<Self, ControlError> {
        if inertias.len() != self.model.vehicle_count() {
            return Err(ControlError::InvalidParameter {
                name: "controller.model.inertia_diagonal (one per vehicle)",
                value: inertias.len() as f64,
            });
        }
        let every = attitude_loop.steps_between_updates(self.timing.physics_dt, self.timing.control_period)?;
        self.attitude_loop = Some(OnboardLoop { law: attitude_loop, every, inertias: inertias.to_vec() });
        Ok(self)
    }

    /// The same loop with the load let go as `release` says. Fails on detector settings out
    /// of range, or detectors that are not one per vehicle.
    pub fn with_release(mut self, release: Release) -> Result<Self, ControlError> {
        if let Notice::Detected(detectors) = &release.notice {
            if detectors.len() != self.model.vehicle_count() {
                return Err(ControlError::InvalidParameter {
                    name: "release.detect (one detector per vehicle)",
                    value: detectors.len() as f64,
                });
            }
            detectors.iter().try_for_each(|d| d.validate())?;
        }
        self.release = Some(release);
        Ok(self)
    }

    /// The same loop with `faults` striking during the run. Fails on a fault of a vehicle or
    /// rotor the plant does not have, or a factor, ramp or gust out of range.
    pub fn with_faults(mut self, faults: &[InjectedFault]) -> Result<Self, ControlError> {
        let n = self.model.vehicle_count();
        let bad = |name, value: f64| Err(ControlError::InvalidParameter { name, value });
        for fault in faults {
            if let Some(v) = fault.kind.vehicle()
                && v >= n
            {
                return bad("faults.vehicle (an index into the plant's vehicles)", v as f64);
            }
            match fault.kind {
                FaultKind::Rotor { rotor, force_factor, ramp_s, .. } => {
                    if rotor >= 4 {
                        return bad("faults.rotor (0-3)", rotor as f64);
                    }
                    if !(0.0..=1.0).contains(&force_factor) {
                        return bad("faults.force_factor (in [0, 1])", force_factor);
                    }
                    if !(ramp_s.is_finite() && ramp_s >= 0.0) {
                        return bad("faults.ramp_s (finite, >= 0 s)", ramp_s);
                    }
                }
                FaultKind::Gust { velocity, duration_s } => {
                    if let Some(&v) = velocity.iter().find(|v| !v.is_finite()) {
                        return bad("faults.speed (finite)", v);
                    }
                    if let Some(d) = duration_s.filter(|d| !(d.is_finite() && *d > 0.0)) {
                        return bad("faults.duration_s (finite, > 0 s)", d);
                    }
                }
                FaultKind::CableSnap { .. } | FaultKind::VehicleStop { .. } => {}
            }
        }
        self.faults = faults.to_vec();
        Ok(self)
    }

    /// What breaks during the run.
    pub fn faults(&self) -> &[InjectedFault] {
        &self.faults
    }

    /// When the load is let go, if it is.
    pub fn release(&self) -> Option<&Release> {
        self.release.as_ref()
    }

    /// The plant model the loop integrates.
    pub fn model(&self) -> &P {
        &self.model
    }

    /// Rates and duration.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// The integration method.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }
}

impl<P: Flown> ClosedLoop<P> {
    /// A run from `initial`, to be stepped by the caller ([`Stepper::step`]); [`ClosedLoop::run`]
    /// is this, stepped to its end.
    pub fn stepper(&self, initial: P::State) -> Stepper<&Self, P> {
        Stepper::new(self, initial)
    }

    /// [`ClosedLoop::stepper`], owning the loop (for a caller that keeps it, as
    /// `slung_sim::Run` does).
    pub fn into_stepper(self, initial: P::State) -> Stepper<Self, P> {
        Stepper::new(self, initial)
    }

    /// Flies `flight` until the duration is simulated or the observer stops it.
    pub fn run(&self, flight: Flight<'_, P>) -> Result<RunEnd<P::State>, LoopError> {
        let (initial, mut parts) = flight.into_parts();
        let mut stepper = self.stepper(initial);
        loop {
            if let ControlFlow::Break(end) = stepper.step(&mut parts)? {
                return Ok(end);
            }
        }
    }
}

/// A run in progress: the plant and what the loop holds between physics steps (each vehicle's
/// command, setpoint and onboard rotor forces, the latest reference and field force, the
/// controller's tick schedule, the release). Each [`Stepper::step`] is one physics step of
/// [`ClosedLoop::run`]; a caller that interleaves its own work (a learning environment between
/// two actions) steps it itself.
#[derive(Debug, Clone)]
pub struct Stepper<L: Borrow<ClosedLoop<P>>, P: Flown = SlungLoadModel> {
    physics: Physics<L, P>,
    controls: [ControlOutput; MAX_TEAM],
    setpoints: [AttitudeSetpoint; MAX_TEAM],
    /// Each onboard loop's latest rotor forces, whether they were clipped, and the forces
    /// before clipping: held between its own updates, whatever the outer controller does
    /// meanwhile.
    onboard: [(RotorForces, bool, RotorForces); MAX_TEAM],
    reference: ReferenceSample,
    field_force: Vector2<f64>,
    next_tick: u64,
    ticks: u64,
    attitude_updates: u64,
    release: ReleaseProgress,
    /// Each vehicle's measurement at the latest tick.
    measured: VehicleStates,
    /// Which vehicles learnt at this step that the load is gone.
    noticed: [bool; MAX_TEAM],
    faults: FaultProgress,
    /// The faults that struck at this step.
    struck: Vec<StruckFault>,
    /// Notices the faults the controller is not told of (none in a run without such).
    detector: Option<Box<FaultDetector>>,
    /// The faults the detector noticed at this step.
    noticed_faults: Vec<FaultKind>,
    /// Each vehicle's rotor limits as its mixer knows them, for the vehicles told of a failed
    /// rotor: their mixers give up yaw to keep within them.
    known_limits: Vec<KnownLimits>,
    /// The vehicles the controller gave up at this step ([`FaultResponse::GiveUp`]).
    given_up: Vec<usize>,
}

impl<L: Borrow<ClosedLoop<P>>, P: Flown> Stepper<L, P> {
    fn new(closed_loop: L, initial: P::State) -> Self {
        let cl = closed_loop.borrow();
        let release = ReleaseProgress::new(cl.release.as_ref(), cl.timing.control_period);
        let faults = FaultProgress::new(&cl.faults);
        let detector = cl.faults.iter().any(|f| !f.told).then(Box::default);
        Self {
            release,
            faults,
            struck: Vec::new(),
            detector,
            noticed_faults: Vec::new(),
            known_limits: Vec::new(),
            given_up: Vec::new(),
            physics: Physics::new(closed_loop, initial),
            controls: [ControlOutput::default(); MAX_TEAM],
            setpoints: [AttitudeSetpoint::default(); MAX_TEAM],
            onboard: [(RotorForces::default(), false, RotorForces::default()); MAX_TEAM],
            reference: ReferenceSample::default(),
            field_force: Vector2::zeros(),
            next_tick: 0,
            ticks: 0,
            attitude_updates: 0,
            measured: vehicle_states(),
            noticed: [false; MAX_TEAM],
        }
    }

    /// The plant: true state, time, steps taken.
    pub fn physics(&self) -> &Physics<L, P> {
        &self.physics
    }

    /// The physics step at which the controller runs next.
    pub fn next_control_step(&self) -> u64 {
        self.next_tick
    }

    /// How many times the controller has run.
    pub fn control_ticks(&self) -> u64 {
        self.ticks
    }

    /// How many times the onboard attitude loops have run (0 without one).
    pub fn attitude_updates(&self) -> u64 {
        self.attitude_updates
    }

    /// The reference at the latest control tick.
    pub fn reference(&self) -> &ReferenceSample {
        &self.reference
    }

    /// Each vehicle's latest command.
    pub fn controls(&self) -> &[ControlOutput] {
        &self.controls[..self.physics.model().vehicle_count()]
    }

    /// One physics step with `parts`: the controller at its tick, the onboard loops at their
    /// rate, the observer, then the integrator. `Break` carries how the run ended: the
    /// observer stopped it at this step, or this step was the last of the duration (observed,
    /// not integrated).
    pub fn step(&mut self, parts: &mut FlightParts<'_, P>) -> Result<ControlFlow<RunEnd<P::State>>, LoopError> {
        let Self {
            physics,
            controls,
            setpoints,
            onboard,
            reference,
            field_force,
            next_tick,
            ticks,
            attitude_updates,
            release,
            measured: measured_views,
            noticed,
            faults,
            struck,
            detector,
            noticed_faults,
            known_limits,
            given_up,
        } = self;
        let cl: &ClosedLoop<P> = physics.closed_loop.borrow();
        let model = &cl.model;
        let n = model.vehicle_count();
        let timing = cl.timing;
        let (step, time) = (physics.step, physics.step as f64 * timing.physics_dt);
        let FlightParts { controller, reference: nominal, field, guidance, sensors, observer } = parts;
        let sensors = &mut sensors[..];
        if sensors.iter().any(Sensor::keeps_history) {
            let truth = model.vehicle_states(&physics.state, &mut physics.views);
            for (sensor, view) in sensors.iter_mut().zip(truth) {
                sensor.record(time, view);
            }
        }
        let control_tick = step == *next_tick;
        let measured = control_tick.then(|| {
            let truth = model.vehicle_states(&physics.state, &mut physics.views);
            if sensors.iter().all(Sensor::is_ideal) {
                measured_views[..n].copy_from_slice(truth);
                physics.state.clone()
            } else {
                for (i, (sensor, view)) in sensors.iter_mut().zip(truth).enumerate() {
                    measured_views[i] = sensor.measure(time, view);
                }
                model.measured(&physics.state, &measured_views[..n])
            }
        });
        if let Some(measured) = &measured {
            release.at_tick(step, time, &model.tracked(measured), timing.physics_dt);
            if faults.waits_along() {
                faults.at_tick(step, &model.tracked(measured));
            }
        }
        // Let go at the start of the step, before anything acts on it: the release is exact.
        let released = release.release_now(step);
        if released {
            model.release(&mut physics.state);
            if let Some(detector) = detector.as_deref_mut() {
                detector.load_let_go();
            }
        }
        // Faults strike there too (a run without any skips them at one test).
        if faults.any() {
            strike(
                faults,
                struck,
                (step, time),
                model,
                &mut physics.state,
                (&mut physics.effects, known_limits, given_up),
                &mut **controller,
            );
        }
        // Only a tick may bring a notice, and only its step shows it (`NOT_NOTICED` between).
        if control_tick {
            noticed[..n].fill(false);
        }
        if let Some(measured) = measured {
            let truth = model.vehicle_states(&physics.state, &mut physics.views);
            let mut viewpoints = [Viewpoint { measured: Vector3::zeros(), truth: Vector3::zeros() }; MAX_TEAM];
            for (i, point) in viewpoints[..n].iter_mut().enumerate() {
                *point = Viewpoint { measured: measured_views[i].position, truth: truth[i].position };
            }
            let viewpoints = &viewpoints[..n];
            *reference = match guidance.as_deref_mut() {
                Some(guidance) => guidance.guide(time, *nominal, &model.tracked(&measured), viewpoints),
                None => nominal.sample(time),
            };
            *field_force = field.map_or(Vector2::zeros(), |f| model.field_force(f, &measured, reference, viewpoints));
            if release.notice(time, &measured_views[..n], &mut noticed[..n]) {
                controller.lose_load();
            }
            if let Some(detector) = detector.as_deref_mut() {
                let plant = (model, &mut physics.state, &mut physics.effects, time);
                notice_faults(detector, &measured_views[..n], noticed_faults, plant, given_up, &mut **controller);
            }
            controller.commands(time, &measured, reference, field_force, &mut controls[..n]);
            for (i, control) in controls[..n].iter().enumerate() {
                release.commanded(i, control.rotor_forces.0.sum(), &measured_views[i]);
                setpoints[i] = AttitudeSetpoint {
                    thrust: control.desired_force_world.norm(),
                    attitude: control.desired_attitude,
                    yaw_rate: reference.yaw_rate,
                };
            }
            *ticks += 1;
            *next_tick = timing.control_step(*ticks);
        }
        if let Some(onboard_loop) = &cl.attitude_loop {
            // At its own rate only: the outer controller's new setpoint waits for the next
            // update, as on board.
            if step.is_multiple_of(onboard_loop.every) {
                let truth = model.vehicle_states(&physics.state, &mut physics.views);
                for i in 0..n {
                    let unclipped = onboard_loop.law.unclipped_rotor_forces(
                        &truth[i],
                        &setpoints[i],
                        &onboard_loop.inertias[i],
                        &cl.allocations[i],
                    );
                    let (forces, clipped) = unclipped.saturated(model.vehicles()[i].rotor_force_max);
                    onboard[i] = (forces, clipped, unclipped);
                }
                *attitude_updates += 1;
            }
            // The onboard loop replaces the outer controller's torques with its own.
            for (control, &(forces, clipped, unclipped)) in controls[..n].iter_mut().zip(&onboard[..n]) {
                (control.rotor_forces, control.saturated, control.unclipped_rotor_forces) =
                    (forces, clipped, unclipped);
            }
        }
        if !known_limits.is_empty() {
            give_up_yaw(&mut controls[..n], known_limits);
        }
        physics.actuate(&controls[..n])?;
        let Physics { closed_loop, state, views, derivative, applied, cables, .. } = physics;
        let cl: &ClosedLoop<P> = (*closed_loop).borrow();
        let model = &cl.model;
        let (load_position, load_velocity) = model.load(state);
        let record = StepRecord {
            step,
            time,
            vehicles: model.vehicle_states(state, views),
            load_position,
            load_velocity,
            tracked: model.tracked_motion(state, derivative),
            tensions: model.tensions(derivative),
            controls: &controls[..n],
            applied_rotor_forces: &applied[..n],
            cables: &cables[..n],
            reference,
            field_force,
            control_tick,
            released,
            release_noticed: if control_tick { &noticed[..n] } else { &NOT_NOTICED[..n] },
            faults_struck: struck,
            faults_noticed: if control_tick { noticed_faults } else { &[] },
            vehicles_given_up: given_up,
        };
        if let Some(observer) = observer.as_deref_mut()
            && let ControlFlow::Break(reason) = observer.observe(&record)
        {
            return Ok(ControlFlow::Break(RunEnd::Stopped { time, reason, state: physics.state.clone() }));
        }
        if step == timing.steps() {
            return Ok(ControlFlow::Break(RunEnd::Completed { state: physics.state.clone() }));
        }
        physics.advance()?;
        Ok(ControlFlow::Continue(()))
    }
}

/// The faults due at `step` (`time` s) strike: written over `struck` by index, each doing to
/// `state` and `effects` what it does, the controller told of those it is to be.
#[cold]
#[inline(never)]
/// A vehicle told of a failed rotor has its mixer know the rotor's new limit (`known_limits`).
fn strike<P: Flown>(
    faults: &mut FaultProgress,
    struck: &mut Vec<StruckFault>,
    (step, time): (u64, f64),
    model: &P,
    state: &mut P::State,
    (effects, known_limits, given_up): (&mut Option<Box<FaultEffects>>, &mut Vec<KnownLimits>, &mut Vec<usize>),
    controller: &mut dyn Pilot<P>,
) {
    faults.due(step, struck);
    given_up.clear();
    for StruckFault { fault, .. } in struck.iter() {
        if let Some(cable) = effects.get_or_insert_default().strike(&fault.kind, time) {
            model.cut_cable(state, cable);
        }
        if let (true, FaultKind::Rotor { vehicle, rotor, force_factor, .. }) = (fault.told, fault.kind) {
            let full = model.vehicles()[vehicle].rotor_force_max;
            let at = match known_limits.iter().position(|(v, _)| *v == vehicle) {
                Some(at) => at,
                None => {
                    known_limits.push((vehicle, [full; 4]));
                    known_limits.len() - 1
                }
            };
            known_limits[at].1[rotor] = known_limits[at].1[rotor].min(force_factor * full);
        }
        if fault.told {
            let response = controller.fault(&fault.kind);
            respond(response, model, state, (effects, time), given_up);
        }
    }
}

/// Does to the plant what the controller's `response` to a fault says, at `time` (s): a
/// cable let go is cut; a vehicle given up has its cable cut and its rotors stopped, and is
/// written to `given_up`.
fn respond<P: Flown>(
    response: FaultResponse,
    model: &P,
    state: &mut P::State,
    (effects, time): (&mut Option<Box<FaultEffects>>, f64),
    given_up: &mut Vec<usize>,
) {
    match response {
        FaultResponse::Fly => {}
        FaultResponse::LetGoCable(cable) => model.cut_cable(state, cable),
        FaultResponse::GiveUp(vehicle) => {
            model.cut_cable(state, vehicle);
            effects.get_or_insert_default().strike(&FaultKind::VehicleStop { vehicle }, time);
            given_up.push(vehicle);
        }
    }
}

/// A vehicle's index and its four rotor limits as its mixer knows them, N.
type KnownLimits = (usize, [f64; 4]);

/// Each vehicle whose mixer knows of a failed rotor keeps its rotor forces within the known
/// limits by giving up yaw ([`RotorForces::giving_up_yaw`]).
#[cold]
#[inline(never)]
fn give_up_yaw(controls: &mut [ControlOutput], known_limits: &[KnownLimits]) {
    for (vehicle, limits) in known_limits {
        let control = &mut controls[*vehicle];
        // From what the controller asked for: its own clipping may have cost thrust already. A
        // controller that does not say (all zero) is mixed again from its clipped forces.
        let asked = if control.unclipped_rotor_forces == RotorForces::default() {
            control.rotor_forces
        } else {
            control.unclipped_rotor_forces
        };
        let (forces, changed) = asked.giving_up_yaw(limits);
        control.rotor_forces = forces;
        control.saturated = changed;
    }
}

/// The faults `detector` notices in the `measured` vehicles, written over `noticed`: the
/// controller learns of each as if told.
#[cold]
#[inline(never)]
fn notice_faults<P: Flown>(
    detector: &mut FaultDetector,
    measured: &[slung_dynamics::State],
    noticed: &mut Vec<FaultKind>,
    (model, state, effects, time): (&P, &mut P::State, &mut Option<Box<FaultEffects>>, f64),
    given_up: &mut Vec<usize>,
    controller: &mut dyn Pilot<P>,
) {
    detector.notice(measured, noticed);
    for kind in noticed.iter() {
        let response = controller.fault(kind);
        respond(response, model, state, (effects, time), given_up);
    }
}

/// The physical half of a [`ClosedLoop`] being stepped: the plant's state, each vehicle's
/// motor lag, the wind, what acts on the plant and its derivative now, each cable's latest
/// events. Each physics step is its actuation (what acts on the plant now, checked) then one
/// integrator step.
#[derive(Debug, Clone)]
pub struct Physics<L: Borrow<ClosedLoop<P>>, P: Plant = SlungLoadModel> {
    closed_loop: L,
    state: P::State,
    lags: [MotorLag; MAX_TEAM],
    wind: Option<Wind>,
    step: u64,
    input: P::Input,
    derivative: <P::State as Integrable>::Derivative,
    applied: [RotorForces; MAX_TEAM],
    cables: [CableStep; MAX_TEAM],
    /// Room for the vehicles' states, for a plant that does not hold them as such.
    views: VehicleStates,
    /// What the faults struck so far do: rotor limits, a gust (none before the first).
    effects: Option<Box<FaultEffects>>,
    /// Whether the motors have run: the first command sets their forces, so that a vehicle
    /// started in the air is trimmed rather than falling while its motors spin up.
    motors_started: bool,
}

impl<L: Borrow<ClosedLoop<P>>, P: Plant> Physics<L, P> {
    fn new(closed_loop: L, initial: P::State) -> Self {
        let cl = closed_loop.borrow();
        let vehicles = cl.model.vehicles();
        let lags = std::array::from_fn(|i| {
            MotorLag::new(vehicles.get(i).map_or(0.0, |v| v.motor_time_constant), RotorForces::default())
        });
        let wind = (!cl.wind.is_calm()).then(|| Wind::new(cl.wind, cl.wind_seed));
        let input = cl.model.idle_input();
        Self {
            closed_loop,
            state: initial,
            lags,
            wind,
            step: 0,
            input,
            derivative: Default::default(),
            applied: [RotorForces::default(); MAX_TEAM],
            cables: [CableStep::default(); MAX_TEAM],
            views: vehicle_states(),
            effects: None,
            motors_started: false,
        }
    }

    /// The loop this plant belongs to.
    pub fn closed_loop(&self) -> &ClosedLoop<P> {
        self.closed_loop.borrow()
    }

    /// The plant's model.
    pub fn model(&self) -> &P {
        &self.closed_loop.borrow().model
    }

    /// The true state now.
    pub fn state(&self) -> &P::State {
        &self.state
    }

    /// Physics steps taken.
    pub fn steps_taken(&self) -> u64 {
        self.step
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.closed_loop.borrow().timing.physics_dt
    }

    /// What each vehicle's commanded rotor forces (`controls`, one per vehicle) do now, through
    /// its motor lag (which this advances by one step) and its rotor limits, with the wind at
    /// every body; fails if the state has left the model's validity.
    #[inline]
    fn actuate(&mut self, controls: &[ControlOutput]) -> Result<(), LoopError> {
        let (step, time) = (self.step, self.time());
        let cl: &ClosedLoop<P> = self.closed_loop.borrow();
        let model = &cl.model;
        let dt = cl.timing.physics_dt;
        for (i, control) in controls.iter().enumerate() {
            let commanded = control.rotor_forces;
            let limit = model.vehicles()[i].rotor_force_max;
            let lag = &mut self.lags[i];
            if !self.motors_started {
                lag.forces = commanded.saturated(limit).0;
            }
            let applied = if lag.time_constant > 0.0 {
                let now = lag.forces;
                lag.advance(&commanded, dt);
                now
            } else {
                commanded
            };
            let (applied, _) = applied.saturated(limit);
            let (thrust, torque) = cl.allocations[i].wrench(&applied);
            model.set_rotors(&mut self.input, i, thrust, torque);
            self.applied[i] = applied;
        }
        self.motors_started = true;
        let effects = self.effects.as_deref();
        if let Some(effects) = effects {
            effects.limit_rotors(model, &cl.allocations, &mut self.input, &mut self.applied, time);
        }
        // Once a gust has blown, the air is set at every step: it stops when the gust ends.
        let gusty = effects.is_some_and(|e| e.gust.is_some());
        if self.wind.is_some() || gusty {
            let gust = effects.and_then(|e| e.gust_at(time));
            // The air at each body now, held over the step.
            let wind = self.wind.as_ref();
            let air = |at: &Vector3<f64>| {
                let wind = wind.map_or_else(Vector3::zeros, |w| w.velocity_at(at));
                gust.map_or(wind, |g| wind + g)
            };
            let (load, _) = model.load(&self.state);
            let vehicles = model.vehicle_states(&self.state, &mut self.views);
            for (i, vehicle) in vehicles.iter().enumerate() {
                model.set_air_at_vehicle(&mut self.input, i, air(&vehicle.position));
            }
            model.set_air_at_load(&mut self.input, air(&load));
        }
        // Each stepped state was checked finite by the integrator; the first is checked here.
        if step == 0
            && let Some(quantity) = self.state.first_non_finite()
        {
            return Err(LoopError::Diverged(Divergence { quantity, value: f64::NAN, time, step }));
        }
        model.derivative_into(&self.state, &self.input, &mut self.derivative);
        model.check(&self.state, &self.derivative).map_err(|fault| LoopError::of_fault(fault, time, step))
    }

    /// One physics step under what `actuate` found acting (its derivative is the integrator's
    /// first stage).
    fn advance(&mut self) -> Result<(), LoopError> {
        let (time, step) = (self.time(), self.step);
        let cl: &ClosedLoop<P> = self.closed_loop.borrow();
        let dt = cl.timing.physics_dt;
        if let Some(wind) = &mut self.wind {
            wind.advance(dt);
        }
        let n = cl.model.vehicle_count();
        let stepped = cl.model.step_in_place(
            &cl.integrator,
            &mut self.state,
            &self.input,
            &self.derivative,
            dt,
            &mut self.cables[..n],
        );
        stepped.map_err(|e| match e {
            slung_dynamics::DynamicsError::NonFinite { quantity, .. } => {
                LoopError::Diverged(Divergence { quantity, value: f64::NAN, time: time + dt, step: step + 1 })
            }
            other => LoopError::Dynamics(other),
        })?;
        self.step += 1;
        Ok(())
    }
}

/// What one run flies: a controller tracking a reference from an initial state, and
/// optionally an avoidance field, a local planner, sensors (ideal by default) and an observer.
///
/// ```
/// # use nalgebra::Vector3;
/// # use slung_control::{ClosedLoop, Flight, Hover, PflController, PflGains, RunEnd, Timing};
/// # use slung_dynamics::{CABLE_LENGTH_L1, SlungLoadModel, State, SystemParams};
/// let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
/// let mut controller = PflController::try_new(params.clone(), PflGains::default()).unwrap();
/// let hover = Hover { position: Vector3::new(0.0, 0.0, 1.5), yaw: 0.0 };
/// let sim = ClosedLoop::new(SlungLoadModel::new(params), Timing { duration: 5.0, ..Timing::default() }).unwrap();
/// let end = sim.run(Flight::new(&mut controller, &hover, State::hover(hover.position))).unwrap();
/// assert!(matches!(end, RunEnd::Completed { .. }));
/// ```
pub struct Flight<'a, P: Plant = SlungLoadModel> {
    initial: P::State,
    parts: FlightParts<'a, P>,
}

/// What a [`Stepper`] flies at each step: the controller, the reference it tracks, and the
/// optional field, local planner, sensors (none: the controller sees the true state) and
/// observer. A [`Flight`] is these and the initial state.
pub struct FlightParts<'a, P: Plant = SlungLoadModel> {
    /// The controller, run at every control tick.
    pub controller: &'a mut dyn Pilot<P>,
    /// The nominal reference.
    pub reference: &'a dyn Reference,
    /// A horizontal force field the controller realises.
    pub field: Option<&'a dyn ForceField>,
    /// A local planner that replaces the nominal reference.
    pub guidance: Option<&'a mut dyn Guidance>,
    /// How each vehicle sees itself and its cable: one sensor per vehicle, or none (ideal).
    pub sensors: &'a mut [Sensor],
    /// Who watches every step (and may stop the run).
    pub observer: Option<&'a mut dyn Observer>,
}

impl<'a, P: Plant> FlightParts<'a, P> {
    /// `controller` tracking `reference`, with nothing else.
    pub fn new(controller: &'a mut dyn Pilot<P>, reference: &'a dyn Reference) -> Self {
        Self { controller, reference, field: None, guidance: None, sensors: &mut [], observer: None }
    }
}

impl<'a, P: Plant> Flight<'a, P> {
    /// `controller` tracks `reference` from `initial`, with ideal sensors, no field and
    /// nobody watching.
    pub fn new(controller: &'a mut dyn Pilot<P>, reference: &'a dyn Reference, initial: P::State) -> Self {
        Self { initial, parts: FlightParts::new(controller, reference) }
    }

    /// The controller tracks the reference this local planner makes of the nominal one.
    pub fn guidance(mut self, guidance: &'a mut dyn Guidance) -> Self {
        self.parts.guidance = Some(guidance);
        self
    }

    /// The controller also realises this horizontal force field.
    pub fn field(mut self, field: &'a dyn ForceField) -> Self {
        self.parts.field = Some(field);
        self
    }

    /// The controller sees the state through these sensors, one per vehicle.
    pub fn sensors(mut self, sensors: &'a mut [Sensor]) -> Self {
        self.parts.sensors = sensors;
        self
    }

    /// Every physics step is reported to this observer (compose several as a tuple).
    pub fn observer(mut self, observer: &'a mut dyn Observer) -> Self {
        self.parts.observer = Some(observer);
        self
    }

    /// The initial state and the parts, for a [`Stepper`].
    pub fn into_parts(self) -> (P::State, FlightParts<'a, P>) {
        (self.initial, self.parts)
    }
}

impl<'a> Flight<'a, SlungLoadModel> {
    /// The controller sees the state through this sensor.
    pub fn sensor(self, sensor: &'a mut Sensor) -> Self {
        self.sensors(std::slice::from_mut(sensor))
    }
}
