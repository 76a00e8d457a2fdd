//! The simulation loop. It is handed its parts (model, integrator, controller, reference,
//! optional force field, sensor, observer) and steps them at their rates: the physics every
//! `physics_dt`, the controller every `control_period` with its command held in between
//! (zero-order hold, like the AR.Drone's 30 Hz link). It knows nothing of files.

use std::borrow::Borrow;
use std::marker::PhantomData;
use std::ops::ControlFlow;

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{
    Actuation, AirVelocity, CableJerk, Dynamics, Integrator, MotorLag, RotorAllocation, RotorForces, SlungLoadModel,
    State, StateDerivative, VehicleParams, Wind, WindParams,
};

use crate::release::{Notice, Release, ReleaseProgress};
use crate::{
    AttitudeLoop, AttitudeSetpoint, ControlError, ControlOutput, Controller, Reference, ReferenceSample, Sensor,
};

/// A horizontal force field the controller realises on top of its tracking (paper section V).
pub trait ForceField {
    /// Force at the measured `position` (world, m) and `velocity` (m/s) for a vehicle
    /// travelling along the unit horizontal `heading`; world x–y, N.
    ///
    /// `true_position` is where the vehicle really is: only for simulating sensors that
    /// measure relative to the vehicle (a LIDAR casts its rays from there). A field that
    /// works from a map of the world must use the measured `position`.
    fn force(
        &self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        heading: &Vector2<f64>,
        true_position: &Vector3<f64>,
    ) -> Vector2<f64>;
}

/// A local planner: replaces, at each control tick, the reference the controller tracks by one
/// it plans around what the vehicle senses. The nominal reference stays the mission; the
/// guided one is what the controller, the log and the metrics see.
pub trait Guidance {
    /// The reference to track at `time` (s), given the `nominal` reference and the `measured`
    /// state. `true_position` is where the vehicle really is, as in [`ForceField::force`]:
    /// only for simulating sensors that measure relative to the vehicle.
    fn guide(
        &mut self,
        time: f64,
        nominal: &dyn Reference,
        measured: &State,
        true_position: &Vector3<f64>,
    ) -> ReferenceSample;
}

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

/// Everything known at one physics step, handed to the observer.
#[derive(Debug, Clone, Copy)]
pub struct StepRecord<'a> {
    /// Step index, from 0.
    pub step: u64,
    /// Simulation time, s.
    pub time: f64,
    /// True state at `time`.
    pub state: &'a State,
    /// The model's derivative at `time` under the applied rotor forces: accelerations and
    /// the cable tension.
    pub derivative: &'a StateDerivative,
    /// The controller's latest output (held between ticks).
    pub control: &'a ControlOutput,
    /// Rotor forces applied to the plant during this step, N.
    pub applied_rotor_forces: &'a RotorForces,
    /// Reference at the latest control tick.
    pub reference: &'a ReferenceSample,
    /// Force-field output at the latest control tick, world x–y, N.
    pub field_force: &'a Vector2<f64>,
    /// Whether the controller ran at this step.
    pub control_tick: bool,
    /// The cable's jerk during the step that led to this state (hybrid cable only), with
    /// its time relative to the step start.
    pub jerk: Option<CableJerk>,
    /// When the cable went slack during the step that led to this state (hybrid cable only),
    /// s after the step start, located to 1e-9 of the step.
    pub slack_onset: Option<f64>,
    /// Whether the load was let go at the start of this step.
    pub released: bool,
    /// Whether the controller learnt at this step (a control tick) that the load is gone.
    pub release_noticed: bool,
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

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    /// The full duration was simulated.
    Completed {
        /// Final state.
        state: State,
    },
    /// The observer stopped the run.
    Stopped {
        /// Time of the stop, s.
        time: f64,
        /// The observer's reason.
        reason: String,
        /// State at the stop.
        state: State,
    },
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

/// Bounds past which the state is taken to have exploded: no quadrotor flies at 1 km/s or
/// spins its airframe at 10³ rad/s (≈ 9,500 rpm).
const MAX_SPEED: f64 = 1e3;
const MAX_ANGULAR_SPEED: f64 = 1e3;
const MAX_DISTANCE: f64 = 1e7;

/// The load closer to the vehicle than this fraction of the cable length has hit it (or the
/// slack-cable equations near their singularity at zero distance).
const MIN_LOAD_DISTANCE_FRACTION: f64 = 0.1;

fn check_state(
    state: &State,
    outputs: &StateDerivative,
    cable_length: f64,
    time: f64,
    step: u64,
) -> Result<(), Divergence> {
    let fail = |quantity, value| Err(Divergence { quantity, value, time, step });
    if let Some(quantity) = state.first_non_finite() {
        return fail(quantity, f64::NAN);
    }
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
    if !outputs.cable_tension.is_finite() {
        return fail("cable tension", outputs.cable_tension);
    }
    if outputs.cable_tension < 0.0 {
        // The rigid cable would have to push: the taut-cable model no longer holds.
        return fail(
            "cable tension (negative: the cable would go slack; [cable] model = \"hybrid\" lets it)",
            outputs.cable_tension,
        );
    }
    let distance = cable_length + state.cable_extension;
    if distance < MIN_LOAD_DISTANCE_FRACTION * cable_length {
        return fail("vehicle-to-load distance (the slack load reached the vehicle)", distance);
    }
    Ok(())
}

/// The closed loop's fixed parts: the plant, its rotors, the integrator, the rates and the
/// wind. Build it with [`ClosedLoop::new`], adjust it with the `with_*` methods, fly it with
/// [`ClosedLoop::run`].
#[derive(Debug, Clone)]
pub struct ClosedLoop<M: Dynamics = SlungLoadModel> {
    model: M,
    allocation: RotorAllocation,
    rotor_force_max: f64,
    motor_time_constant: f64,
    integrator: Integrator,
    timing: Timing,
    /// Where the load hangs below the vehicle, m (the wind is sampled there).
    cable_length: f64,
    wind: WindParams,
    wind_seed: u64,
    /// The onboard attitude loop, if the outer controller emits thrust and attitude only.
    attitude_loop: Option<OnboardLoop>,
    /// When the load is let go, if it is.
    release: Option<Release>,
}

/// An attitude loop as flown: its law, how many physics steps apart it runs, and the inertia
/// the onboard controller believes.
#[derive(Debug, Clone)]
struct OnboardLoop {
    law: AttitudeLoop,
    every: u64,
    inertia: Matrix3<f64>,
}

impl ClosedLoop<SlungLoadModel> {
    /// The loop for the standard model with its own rotors and motor lag, RK4 and calm air.
    /// Fails on inconsistent `timing` or a rotor geometry that cannot be inverted.
    pub fn new(model: SlungLoadModel, timing: Timing) -> Result<Self, ControlError> {
        let vehicle = model.params().vehicle.clone();
        let cable_length = model.params().load.cable_length;
        Self::for_model(model, &vehicle, cable_length, timing)
    }
}

impl<M: Dynamics> ClosedLoop<M> {
    /// The loop for any plant `model` flown by rotors of `vehicle`, with the load
    /// `cable_length` (m) below it.
    pub fn for_model(
        model: M,
        vehicle: &VehicleParams,
        cable_length: f64,
        timing: Timing,
    ) -> Result<Self, ControlError> {
        timing.validate()?;
        Ok(Self {
            allocation: RotorAllocation::try_new(vehicle)?,
            rotor_force_max: vehicle.rotor_force_max,
            motor_time_constant: vehicle.motor_time_constant,
            cable_length,
            wind: WindParams::default(),
            wind_seed: 0,
            attitude_loop: None,
            release: None,
            model,
            integrator: Integrator::Rk4,
            timing,
        })
    }

    /// The same loop integrated with `integrator`.
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// The same loop in `wind`, whose gusts draw from the stream `seed`.
    pub fn with_wind(mut self, wind: WindParams, seed: u64) -> Self {
        self.wind = wind;
        self.wind_seed = seed;
        self
    }

    /// The same loop flown as real drones are: the outer controller's thrust and attitude
    /// setpoints, turned into rotor forces by the onboard `attitude_loop` at its own rate, for
    /// a vehicle the onboard controller believes has `inertia` (body frame, kg·m²). Fails on a
    /// loop slower than the controller, faster than the physics, or whose period is not a whole
    /// number of physics steps (it would run at uneven intervals).
    pub fn with_attitude_loop(
        mut self,
        attitude_loop: AttitudeLoop,
        inertia: Matrix3<f64>,
    ) -> Result<Self, ControlError> {
        let every = attitude_loop.steps_between_updates(self.timing.physics_dt, self.timing.control_period)?;
        self.attitude_loop = Some(OnboardLoop { law: attitude_loop, every, inertia });
        Ok(self)
    }

    /// The same loop with the load let go as `release` says. Fails on detector settings out
    /// of range.
    pub fn with_release(mut self, release: Release) -> Result<Self, ControlError> {
        if let Notice::Detected(params) = &release.notice {
            params.validate()?;
        }
        self.release = Some(release);
        Ok(self)
    }

    /// When the load is let go, if it is.
    pub fn release(&self) -> Option<&Release> {
        self.release.as_ref()
    }

    /// The plant model the loop integrates.
    pub fn model(&self) -> &M {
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

    /// The physical half of the loop, ready to step from `initial`: motor lag, rotor limits,
    /// wind, integrator and the divergence checks, without controller or reference: for a
    /// caller that chooses the rotor forces itself, step by step. [`Stepper`] is built on it.
    pub fn plant(&self, initial: State) -> Plant<&Self, M> {
        Plant::new(self, initial)
    }

    /// [`ClosedLoop::plant`], owning the loop (for a caller that keeps it).
    pub fn into_plant(self, initial: State) -> Plant<Self, M> {
        Plant::new(self, initial)
    }

    /// A run from `initial`, to be stepped by the caller ([`Stepper::step`]); [`ClosedLoop::run`]
    /// is this, stepped to its end.
    pub fn stepper(&self, initial: State) -> Stepper<&Self, M> {
        Stepper::new(self, initial)
    }

    /// [`ClosedLoop::stepper`], owning the loop (for a caller that keeps it, as
    /// `slung_sim::Run` does).
    pub fn into_stepper(self, initial: State) -> Stepper<Self, M> {
        Stepper::new(self, initial)
    }

    /// Flies `flight` until the duration is simulated or the observer stops it.
    pub fn run(&self, flight: Flight<'_>) -> Result<RunEnd, LoopError> {
        let (initial, mut parts) = flight.into_parts();
        let mut stepper = self.stepper(initial);
        loop {
            if let ControlFlow::Break(end) = stepper.step(&mut parts)? {
                return Ok(end);
            }
        }
    }
}

/// A run in progress: the plant and what the loop holds between physics steps (the
/// controller's command, the latest reference and field force, the onboard loop's rotor
/// forces, the controller's tick schedule). Each [`Stepper::step`] is one physics step of
/// [`ClosedLoop::run`]; a caller that interleaves its own work (a learning environment between
/// two actions) steps it itself.
#[derive(Debug, Clone)]
pub struct Stepper<L: Borrow<ClosedLoop<M>>, M: Dynamics = SlungLoadModel> {
    plant: Plant<L, M>,
    control: ControlOutput,
    setpoint: AttitudeSetpoint,
    /// The onboard loop's latest rotor forces and whether they were clipped: held between its
    /// own updates, whatever the outer controller does meanwhile.
    onboard: (RotorForces, bool),
    reference: ReferenceSample,
    field_force: Vector2<f64>,
    next_tick: u64,
    ticks: u64,
    attitude_updates: u64,
    release: ReleaseProgress,
}

impl<L: Borrow<ClosedLoop<M>>, M: Dynamics> Stepper<L, M> {
    fn new(closed_loop: L, initial: State) -> Self {
        let cl = closed_loop.borrow();
        let release = ReleaseProgress::new(cl.release.as_ref(), cl.timing.control_period);
        Self {
            release,
            plant: Plant::new(closed_loop, initial),
            control: ControlOutput::default(),
            setpoint: AttitudeSetpoint::default(),
            onboard: (RotorForces::default(), false),
            reference: ReferenceSample::default(),
            field_force: Vector2::zeros(),
            next_tick: 0,
            ticks: 0,
            attitude_updates: 0,
        }
    }

    /// The plant: true state, time, steps taken.
    pub fn plant(&self) -> &Plant<L, M> {
        &self.plant
    }

    /// The physics step at which the controller runs next.
    pub fn next_control_step(&self) -> u64 {
        self.next_tick
    }

    /// How many times the controller has run.
    pub fn control_ticks(&self) -> u64 {
        self.ticks
    }

    /// How many times the onboard attitude loop has run (0 without one).
    pub fn attitude_updates(&self) -> u64 {
        self.attitude_updates
    }

    /// The reference at the latest control tick.
    pub fn reference(&self) -> &ReferenceSample {
        &self.reference
    }

    /// The controller's latest output.
    pub fn control(&self) -> &ControlOutput {
        &self.control
    }

    /// One physics step with `parts`: the controller at its tick, the onboard loop at its
    /// rate, the observer, then the integrator. `Break` carries how the run ended: the
    /// observer stopped it at this step, or this step was the last of the duration (observed,
    /// not integrated).
    pub fn step(&mut self, parts: &mut FlightParts<'_>) -> Result<ControlFlow<RunEnd>, LoopError> {
        let timing = self.plant.closed_loop().timing;
        let attitude_every = self.plant.closed_loop().attitude_loop.as_ref().map(|onboard| onboard.every);
        let plant = &mut self.plant;
        let (step, time) = (plant.step, plant.time());
        let FlightParts { controller, reference, field, guidance, sensor, observer } = parts;
        if let Some(sensor) = sensor.as_deref_mut() {
            sensor.record(time, &plant.state);
        }
        let control_tick = step == self.next_tick;
        let measured = control_tick.then(|| match sensor.as_deref_mut() {
            Some(sensor) => sensor.measure(time, &plant.state),
            None => plant.state,
        });
        if let Some(measured) = &measured {
            self.release.at_tick(step, time, measured, timing.physics_dt);
        }
        // Let go at the start of the step, before anything acts on it: the release is exact.
        let released = self.release.release_now(step);
        if released {
            plant.state = plant.state.released();
        }
        let mut release_noticed = false;
        if let Some(measured) = measured {
            let state = &plant.state;
            self.reference = match guidance.as_deref_mut() {
                Some(guidance) => guidance.guide(time, *reference, &measured, &state.position),
                None => reference.sample(time),
            };
            self.field_force = field.map_or(Vector2::zeros(), |f| {
                f.force(&measured.position, &measured.velocity, &heading(&self.reference), &state.position)
            });
            release_noticed = self.release.notice(time, &measured);
            if release_noticed {
                controller.release_load();
            }
            self.control = controller.command(time, &measured, &self.reference, &self.field_force);
            self.release.commanded(self.control.rotor_forces.0.sum(), &measured);
            self.setpoint = AttitudeSetpoint {
                thrust: self.control.desired_force_world.norm(),
                attitude: self.control.desired_attitude,
                yaw_rate: self.reference.yaw_rate,
            };
            self.ticks += 1;
            self.next_tick = timing.control_step(self.ticks);
        }
        if let Some(every) = attitude_every {
            // At its own rate only: the outer controller's new setpoint waits for the next
            // update, as on board.
            if step.is_multiple_of(every) {
                self.onboard = plant.onboard_rotor_forces(&self.setpoint);
                self.attitude_updates += 1;
            }
            // The onboard loop replaces the outer controller's torques with its own.
            (self.control.rotor_forces, self.control.saturated) = self.onboard;
        }
        let now = plant.actuate(&self.control.rotor_forces)?;
        let record = StepRecord {
            step,
            time,
            state: &plant.state,
            derivative: &now.derivative,
            control: &self.control,
            applied_rotor_forces: &now.applied,
            reference: &self.reference,
            field_force: &self.field_force,
            control_tick,
            jerk: plant.jerk,
            slack_onset: plant.slack_onset,
            released,
            release_noticed,
        };
        if let Some(observer) = observer.as_deref_mut()
            && let ControlFlow::Break(reason) = observer.observe(&record)
        {
            return Ok(ControlFlow::Break(RunEnd::Stopped { time, reason, state: plant.state }));
        }
        if step == timing.steps() {
            return Ok(ControlFlow::Break(RunEnd::Completed { state: plant.state }));
        }
        plant.advance(&now)?;
        Ok(ControlFlow::Continue(()))
    }
}

/// The plant of a [`ClosedLoop`] being stepped: state, motor lag, wind and the cable's last
/// jerk. Each physics step is [`Plant::actuate`] (what acts on the plant now, checked) then
/// [`Plant::advance`] (one integrator step).
#[derive(Debug, Clone)]
pub struct Plant<L: Borrow<ClosedLoop<M>>, M: Dynamics = SlungLoadModel> {
    closed_loop: L,
    state: State,
    lag: MotorLag,
    wind: Option<Wind>,
    step: u64,
    jerk: Option<CableJerk>,
    slack_onset: Option<f64>,
    /// Whether the motors have run: the first command sets their forces, so that a vehicle
    /// started in the air is trimmed rather than falling while its motors spin up.
    motors_started: bool,
    model: PhantomData<M>,
}

/// What acts on the plant during one physics step.
#[derive(Debug, Clone, Copy)]
pub struct Acting {
    /// Rotor forces applied (after motor lag and saturation), N.
    pub applied: RotorForces,
    /// Thrust, torques and the air the bodies move through.
    pub actuation: Actuation,
    /// The model's derivative now: accelerations and the cable tension.
    pub derivative: StateDerivative,
}

impl<L: Borrow<ClosedLoop<M>>, M: Dynamics> Plant<L, M> {
    fn new(closed_loop: L, initial: State) -> Self {
        let lag = MotorLag::new(0.0, RotorForces::default());
        let mut plant = Self {
            closed_loop,
            state: initial,
            lag,
            wind: None,
            step: 0,
            jerk: None,
            slack_onset: None,
            motors_started: false,
            model: PhantomData,
        };
        plant.restart(initial);
        plant
    }

    /// Starts the plant over from `initial` at t = 0: the motors to be set by the first
    /// command, the gusts from the start of their stream (another flight on the same loop).
    pub fn restart(&mut self, initial: State) {
        let cl = self.closed_loop.borrow();
        self.lag = MotorLag::new(cl.motor_time_constant, RotorForces::default());
        self.wind = (!cl.wind.is_calm()).then(|| Wind::new(cl.wind, cl.wind_seed));
        self.state = initial;
        self.step = 0;
        self.jerk = None;
        self.slack_onset = None;
        self.motors_started = false;
    }

    /// The onboard attitude loop's rotor forces for `setpoint` now, and whether any was
    /// clipped (zero forces without an onboard loop).
    fn onboard_rotor_forces(&self, setpoint: &AttitudeSetpoint) -> (RotorForces, bool) {
        let cl = self.closed_loop.borrow();
        cl.attitude_loop.as_ref().map_or((RotorForces::default(), false), |onboard| {
            onboard.law.rotor_forces(&self.state, setpoint, &onboard.inertia, &cl.allocation, cl.rotor_force_max)
        })
    }

    /// The loop this plant belongs to.
    pub fn closed_loop(&self) -> &ClosedLoop<M> {
        self.closed_loop.borrow()
    }

    /// The true state now.
    pub fn state(&self) -> &State {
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

    /// The cable's jerk during the last step, if it had one (hybrid cable only).
    pub fn last_jerk(&self) -> Option<CableJerk> {
        self.jerk
    }

    /// What `commanded` rotor forces (N) do now, through the motor lag (which this advances
    /// by one step) and the rotor limits; fails if the state has blown up.
    pub fn actuate(&mut self, commanded: &RotorForces) -> Result<Acting, Divergence> {
        let time = self.time();
        let closed_loop: &ClosedLoop<M> = self.closed_loop.borrow();
        let dt = closed_loop.timing.physics_dt;
        if !self.motors_started {
            self.lag.forces = commanded.saturated(closed_loop.rotor_force_max).0;
            self.motors_started = true;
        }
        let applied = if self.lag.time_constant > 0.0 {
            let now = self.lag.forces;
            self.lag.advance(commanded, dt);
            now
        } else {
            *commanded
        };
        let (applied, _) = applied.saturated(closed_loop.rotor_force_max);
        let mut actuation = Actuation::from_rotor_forces(&closed_loop.allocation, &applied);
        if let Some(wind) = &self.wind {
            let load = self.state.load_position(closed_loop.cable_length);
            actuation.air =
                AirVelocity { at_vehicle: wind.velocity_at(&self.state.position), at_load: wind.velocity_at(&load) };
        }
        let derivative = closed_loop.model.derivative(&self.state, &actuation);
        check_state(&self.state, &derivative, closed_loop.cable_length, time, self.step)?;
        Ok(Acting { applied, actuation, derivative })
    }

    /// One physics step under what [`Plant::actuate`] found acting (its derivative is the
    /// integrator's first stage).
    pub fn advance(&mut self, acting: &Acting) -> Result<(), LoopError> {
        let (time, step) = (self.time(), self.step);
        let closed_loop: &ClosedLoop<M> = self.closed_loop.borrow();
        let dt = closed_loop.timing.physics_dt;
        if let Some(wind) = &mut self.wind {
            wind.advance(dt);
        }
        let model = &closed_loop.model;
        let stepped =
            model.step_in_place(&closed_loop.integrator, &mut self.state, &acting.actuation, &acting.derivative, dt);
        (self.jerk, self.slack_onset) = stepped.map_err(|e| match e {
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
/// optionally an avoidance field, a local planner, a sensor (ideal by default) and an observer.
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
pub struct Flight<'a> {
    initial: State,
    parts: FlightParts<'a>,
}

/// What a [`Stepper`] flies at each step: the controller, the reference it tracks, and the
/// optional field, local planner, sensor (none: the controller sees the true state) and
/// observer. A [`Flight`] is these and the initial state.
pub struct FlightParts<'a> {
    /// The controller, run at every control tick.
    pub controller: &'a mut dyn Controller,
    /// The nominal reference.
    pub reference: &'a dyn Reference,
    /// A horizontal force field the controller realises.
    pub field: Option<&'a dyn ForceField>,
    /// A local planner that replaces the nominal reference.
    pub guidance: Option<&'a mut dyn Guidance>,
    /// How the controller sees the state.
    pub sensor: Option<&'a mut Sensor>,
    /// Who watches every step (and may stop the run).
    pub observer: Option<&'a mut dyn Observer>,
}

impl<'a> FlightParts<'a> {
    /// `controller` tracking `reference`, with nothing else.
    pub fn new(controller: &'a mut dyn Controller, reference: &'a dyn Reference) -> Self {
        Self { controller, reference, field: None, guidance: None, sensor: None, observer: None }
    }
}

impl<'a> Flight<'a> {
    /// `controller` tracks `reference` from `initial`, with an ideal sensor, no field and
    /// nobody watching.
    pub fn new(controller: &'a mut dyn Controller, reference: &'a dyn Reference, initial: State) -> Self {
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

    /// The controller sees the state through this sensor.
    pub fn sensor(mut self, sensor: &'a mut Sensor) -> Self {
        self.parts.sensor = Some(sensor);
        self
    }

    /// Every physics step is reported to this observer (compose several as a tuple).
    pub fn observer(mut self, observer: &'a mut dyn Observer) -> Self {
        self.parts.observer = Some(observer);
        self
    }

    /// The initial state and the parts, for a [`Stepper`].
    pub fn into_parts(self) -> (State, FlightParts<'a>) {
        (self.initial, self.parts)
    }
}

/// Unit horizontal direction of travel: the reference velocity's, else the reference yaw's.
fn heading(reference: &ReferenceSample) -> Vector2<f64> {
    let v = reference.velocity.xy();
    if v.norm() > 1e-6 {
        v.normalize()
    } else {
        Vector2::new(slung_math::cos(reference.yaw), slung_math::sin(reference.yaw))
    }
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
