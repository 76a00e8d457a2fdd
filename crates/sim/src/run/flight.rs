//! A run of a scenario, assembled once and stepped by its caller: [`Run`], one for every plant
//! the scenario may fly ([`Carrier`]: one vehicle, a team).

use std::ops::ControlFlow;

use nalgebra::Vector3;
use slung_avoidance::{FieldKind, LatticePlanner, Lidar, RepulsiveField};
use slung_control::{
    ClosedLoop, Controller, FlightParts, Flown, Guidance, LoopError, Observer, Pilot, RunEnd, Sensor, Stepper,
    TeamController,
};
use slung_dynamics::{SlungLoadModel, TeamModel};

use crate::error::SimError;
use crate::run::contact::ContactStop;
use crate::run::events::CableEvents;
use crate::run::faults::FaultMetrics;
use crate::run::field::{FieldAdapter, PlannerGuidance};
use crate::run::metrics::{Line, MissionMetrics};
use crate::run::outcome::{Delivery, LoopEnd, Outcome, judge};
use crate::run::release::ReleaseMetrics;
use crate::run::seeds::{Stream, stream_seed, vehicle_stream_seed};
use crate::run::summary::Summary;
use crate::run::team::TeamMetrics;
use crate::scenario::{ReferenceSpec, Scenario};

/// What a scenario says of a plant it flies, for a [`Run`] of it.
pub struct PlantOfScenario<'a, P: Flown> {
    /// The plant's loop (model, rotors, integrator, timing, onboard loop, release), calm:
    /// each run adds its gusts.
    pub closed_loop: &'a ClosedLoop<P>,
    /// The plant's state at t = 0.
    pub initial: &'a P::State,
    /// The reference, of the vehicle or of a team's load.
    pub reference: &'a ReferenceSpec,
    /// The vehicles' names (empty for one vehicle).
    pub names: &'a [String],
    /// The radius the lattice planner keeps clear of the obstacles around the body it plans
    /// for: one vehicle's, or a team's footprint around its load, m.
    pub planner_radius: f64,
}

/// A plant a scenario can fly: one vehicle, or a team.
pub trait Carrier: Flown + Clone {
    /// The scenario's own controller of this plant.
    type Controller: Pilot<Self>;

    /// What `scenario` says of this plant, if it flies this plant.
    fn of(scenario: &Scenario) -> Option<PlantOfScenario<'_, Self>>;

    /// A fresh copy of the scenario's controller (each run flies its own).
    fn controller(scenario: &Scenario) -> Option<Self::Controller>;
}

impl Carrier for SlungLoadModel {
    type Controller = Box<dyn Controller + Send + Sync>;

    fn of(scenario: &Scenario) -> Option<PlantOfScenario<'_, Self>> {
        scenario.team().is_none().then_some(PlantOfScenario {
            closed_loop: &scenario.closed_loop,
            initial: &scenario.initial,
            reference: &scenario.reference,
            names: &[],
            planner_radius: scenario.bodies.vehicle_radius,
        })
    }

    fn controller(scenario: &Scenario) -> Option<Self::Controller> {
        scenario.team().is_none().then(|| scenario.controller.boxed())
    }
}

impl Carrier for TeamModel {
    type Controller = Box<dyn TeamController + Send + Sync>;

    fn of(scenario: &Scenario) -> Option<PlantOfScenario<'_, Self>> {
        let team = scenario.team()?;
        Some(PlantOfScenario {
            closed_loop: &team.closed_loop,
            initial: &team.initial,
            reference: &team.reference,
            names: &team.names,
            planner_radius: team.footprint_radius(&scenario.bodies),
        })
    }

    fn controller(scenario: &Scenario) -> Option<Self::Controller> {
        scenario.team().map(|team| team.controller.boxed())
    }
}

/// The observers a run is made of, each filling its section of the summary.
struct RunObservers {
    metrics: MissionMetrics,
    events: Option<CableEvents>,
    release: Option<ReleaseMetrics>,
    team: Option<TeamMetrics>,
    faults: Option<FaultMetrics>,
    contact: ContactStop,
}

/// A run of a scenario in flight, owning its parts (controller, reference, field or planner,
/// sensors, the observers that make the summary, the plant), so that its caller steps it:
/// [`Simulation::run`](crate::Simulation::run) flies one to its end; a learning environment flies one control period
/// per action. Both step the same parts in the same order, so they give the same run.
///
/// `P` is the plant: one vehicle ([`SlungLoadModel`]) or a team ([`TeamModel`]). `C` is the
/// controller: the scenario's own ([`Run::new`]), or one of the caller's ([`Run::flown_by`], a
/// policy's action interface).
pub struct Run<P: Carrier = SlungLoadModel, C: Pilot<P> = <P as Carrier>::Controller> {
    seed: u64,
    controller: C,
    reference: ReferenceSpec,
    field: FieldAdapter,
    planner: Option<PlannerGuidance>,
    /// One per vehicle, each on its own random stream.
    sensors: Vec<Sensor>,
    observers: RunObservers,
    names: Vec<String>,
    stepper: Stepper<ClosedLoop<P>, P>,
    end: Option<Result<RunEnd<P::State>, LoopError>>,
}

impl<P: Carrier> Run<P> {
    /// A run of `scenario` flown by its own controller, its random streams seeded from `seed`.
    /// Fails if the scenario flies another plant (a team's scenario is a `Run<TeamModel>`).
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        let controller =
            P::controller(scenario).ok_or_else(|| SimError::OtherPlant { scenario: scenario.name.clone() })?;
        Self::flown_by(scenario, seed, controller)
    }
}

impl<P: Carrier, C: Pilot<P>> Run<P, C> {
    /// A run of `scenario` whose commands come from `controller` instead of the scenario's.
    /// Fails if the scenario flies another plant.
    pub fn flown_by(scenario: &Scenario, seed: u64, controller: C) -> Result<Self, SimError> {
        let plant = P::of(scenario).ok_or_else(|| SimError::OtherPlant { scenario: scenario.name.clone() })?;
        let vehicles = plant.names.len().max(1);
        // Every vehicle scans with its own LIDAR, on its own noise stream.
        let lidars = scenario.lidar.map(|p| {
            (0..vehicles).map(|i| Lidar::new(p, vehicle_stream_seed(seed, Stream::Lidar, i))).collect::<Vec<_>>()
        });
        let planning = scenario.field.kind == FieldKind::LatticePlanner;
        let (field_lidars, planner_lidars) = if planning { (None, lidars) } else { (lidars, None) };
        let forest = &scenario.forest;
        let field =
            FieldAdapter::new(RepulsiveField::new(scenario.field), forest.clone(), field_lidars.unwrap_or_default());
        let planner = planning.then(|| {
            let planner =
                LatticePlanner::new(scenario.field.planner, plant.planner_radius, scenario.field.sensing_range);
            PlannerGuidance::new(
                planner,
                forest.clone(),
                planner_lidars.unwrap_or_default(),
                scenario.field.sensing_range,
            )
        });
        let closed_loop = plant.closed_loop.clone().with_wind(scenario.wind, stream_seed(seed, Stream::Gusts));
        let model = closed_loop.model();
        let ground = slung_dynamics::Plant::ground(model).copied();
        let physics_dt = scenario.timing.physics_dt;
        let line = match plant.reference {
            ReferenceSpec::Mission(m) => Some(Line::of(m)),
            ReferenceSpec::Hover(_) => None,
        };
        let start = model.tracked(plant.initial).position;
        let observers = RunObservers {
            metrics: MissionMetrics::new(line, scenario.success.arrival_tolerance, physics_dt, start),
            events: scenario.has_cable_events().then(|| CableEvents::new(ground, physics_dt)),
            release: scenario
                .release()
                .map(|r| ReleaseMetrics::new(scenario.bodies.load_radius, r.target, r.informed, plant.names)),
            team: (!plant.names.is_empty()).then(|| TeamMetrics::new(plant.names, physics_dt)),
            faults: (!closed_loop.faults().is_empty()).then(|| {
                let bodies = (scenario.bodies.vehicle_radius, scenario.bodies.load_radius);
                FaultMetrics::new(closed_loop.faults(), plant.names, scenario.params().load.cable_length, bodies)
            }),
            contact: ContactStop::new(forest.clone(), scenario.bodies, ground, plant.names),
        };
        let sensors =
            (0..vehicles).map(|i| Sensor::new(scenario.sensor, vehicle_stream_seed(seed, Stream::Sensor, i))).collect();
        Ok(Self {
            seed,
            controller,
            reference: plant.reference.clone(),
            field,
            planner,
            sensors,
            observers,
            names: plant.names.to_vec(),
            stepper: closed_loop.into_stepper(plant.initial.clone()),
            end: None,
        })
    }

    /// The controller (an action interface sets its next command here).
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// The loop being stepped: plant, latest reference and commands, tick counts.
    pub fn stepper(&self) -> &Stepper<ClosedLoop<P>, P> {
        &self.stepper
    }

    /// Whether the run has ended (by contact, divergence, a caller's observer or its duration).
    pub fn ended(&self) -> bool {
        self.end.is_some()
    }

    /// How the loop ended, once it has.
    pub fn end(&self) -> Option<&Result<RunEnd<P::State>, LoopError>> {
        self.end.as_ref()
    }

    /// The contact that ended the run, if one did.
    pub fn contact(&self) -> Option<slung_avoidance::Contact> {
        self.observers.contact.contact()
    }

    /// Flies one physics step; `log` records it after the metrics and events have counted it
    /// and before the contact stop may end the run (so the log holds the contact's step), and
    /// `observers` see it after the contact check. Returns whether the run has ended (then
    /// nothing more is flown).
    pub fn step(&mut self, log: &mut dyn Observer, observers: &mut dyn Observer) -> bool {
        self.fly(log, observers, |_| true)
    }

    /// Flies to the end of the run (see [`Run::step`] for `log` and `observers`).
    pub fn fly_to_end(&mut self, log: &mut dyn Observer, observers: &mut dyn Observer) {
        self.fly(log, observers, |_| false);
    }

    /// Flies from this control tick to the next (one command of the controller), or to the
    /// end of the run. Returns whether the run has ended. At the last tick of the duration it
    /// also flies the final step, so that a run never waits on a command it will not use.
    pub fn fly_control_period(&mut self) -> bool {
        let steps = self.stepper.physics().closed_loop().timing().steps();
        self.fly(&mut (), &mut (), |stepper| {
            let taken = stepper.physics().steps_taken();
            taken >= stepper.next_control_step() && taken < steps
        })
    }

    /// Flies physics steps until the run ends (returns true) or `pause` says so after a step
    /// (returns false). The parts are handed to the stepper once for the whole stretch.
    fn fly(
        &mut self,
        log: &mut dyn Observer,
        observers: &mut dyn Observer,
        mut pause: impl FnMut(&Stepper<ClosedLoop<P>, P>) -> bool,
    ) -> bool {
        if self.end.is_some() {
            return true;
        }
        let Self { controller, reference, field, planner, sensors, observers: own, stepper, end, .. } = self;
        let RunObservers { metrics, events, release, team, faults, contact } = own;
        // The order of the observers is the order of their work at each step: metrics and events
        // count the step, the log records it, then a contact may stop the run.
        let mut watch = (((((metrics, events), release), team), faults), (log, (contact, observers)));
        let mut parts = FlightParts {
            controller,
            reference: reference.as_reference(),
            field: Some(&*field),
            guidance: planner.as_mut().map(|p| p as &mut dyn Guidance),
            sensors,
            observer: Some(&mut watch),
        };
        loop {
            match stepper.step(&mut parts) {
                Ok(ControlFlow::Continue(())) => {
                    if pause(stepper) {
                        return false;
                    }
                }
                Ok(ControlFlow::Break(run_end)) => {
                    *end = Some(Ok(run_end));
                    return true;
                }
                Err(error) => {
                    *end = Some(Err(error));
                    return true;
                }
            }
        }
    }

    /// Ends the run now if it has delivered, judged as it stands: the rules of [`judge`] with
    /// the run's own delivery, as [`Run::summary`] applies them, as if the duration ended at
    /// this step. Returns whether it did; then the run has ended and its summary says
    /// delivered. A learning environment ends its episode here, when the task is done; a run
    /// that has ended, or has not delivered, is left as it was.
    pub fn end_if_delivered(&mut self, scenario: &Scenario) -> bool {
        if self.end.is_some() {
            return false;
        }
        // The summary's own judgement, so that there is one rule: the run is ended for the
        // judgement and resumed if it has not delivered.
        self.end = Some(Ok(RunEnd::Completed { state: self.stepper.physics().state().clone() }));
        if self.outcome(scenario) == Outcome::Delivered {
            return true;
        }
        self.end = None;
        false
    }

    /// The summary of the ended run (of one still in flight: as if it had been stopped now),
    /// with its outcome judged by the rules of [`judge`].
    pub fn summary(&self, scenario: &Scenario) -> Summary {
        let o = &self.observers;
        let (outcome, reason, final_position) = self.judged(scenario);
        let line = o.metrics.line();
        Summary {
            scenario: scenario.name.clone(),
            seed: self.seed,
            outcome,
            reason,
            simulated_time_s: o.metrics.last_time(),
            mission: o.metrics.mission_summary(outcome == Outcome::Collided),
            clearance: o.contact.clearance_summary(),
            motion: o.metrics.motion_summary(),
            final_distance_to_target: line.map(|l| (final_position - l.end).norm()),
            contact: o.contact.contact_summary(),
            cable: o.events.as_ref().map(|e| e.summary(line.map(|l| l.target.xy()))),
            planner: self.planner.as_ref().map(PlannerGuidance::summary),
            release: o.release.as_ref().map(ReleaseMetrics::summary),
            team: o.team.as_ref().map(|t| t.summary(o.contact.closest_vehicles())),
            faults: o.faults.as_ref().map(FaultMetrics::summary),
        }
    }

    /// The run's outcome as it stands: [`Run::summary`]'s, without the rest of the summary.
    pub fn outcome(&self, scenario: &Scenario) -> Outcome {
        self.judged(scenario).0
    }

    /// The run's outcome as it stands by the rules of [`judge`], with the reason and where the
    /// tracked body ended (m): what [`Run::summary`] reports of them.
    fn judged(&self, scenario: &Scenario) -> (Outcome, Option<String>, Vector3<f64>) {
        let o = &self.observers;
        let model = self.stepper.physics().model();
        let tracked = |state: &P::State| model.tracked(state);
        let (end, reason, final_position) = match &self.end {
            Some(Ok(RunEnd::Completed { state })) => {
                let body = tracked(state);
                (LoopEnd::Completed { position: body.position, speed: body.velocity.norm() }, None, body.position)
            }
            Some(Ok(RunEnd::Stopped { reason, state, .. })) => (
                LoopEnd::Stopped { contact: o.contact.contact().is_some() },
                Some(reason.clone()),
                tracked(state).position,
            ),
            Some(Err(LoopError::CableSlack { cable, tension, time, step })) => (
                LoopEnd::Diverged,
                Some(format!(
                    "diverged at t = {time:.4} s (step {step}): the cable of `{}` would push (tension {tension:.3e} N)",
                    self.names.get(*cable).map_or("?", String::as_str)
                )),
                o.metrics.last_position(),
            ),
            Some(Err(LoopError::Diverged(d))) => (LoopEnd::Diverged, Some(d.to_string()), o.metrics.last_position()),
            Some(Err(other)) => (LoopEnd::Diverged, Some(other.to_string()), o.metrics.last_position()),
            None => {
                let body = tracked(self.stepper.physics().state());
                (LoopEnd::Stopped { contact: false }, Some("still in flight".into()), body.position)
            }
        };
        let final_state = match &self.end {
            Some(Ok(end)) => Some(end.state()),
            _ => None,
        };
        let ground = slung_dynamics::Plant::ground(model).is_some();
        let line = o.metrics.line();
        let delivery = match (line, &o.events) {
            (_, Some(events)) if let Some(target) = scenario.release().and_then(|r| r.target) => {
                Delivery::LoadReleased {
                    target,
                    load_xy: events.load_xy(),
                    load_on_ground: events.load_on_ground(),
                    load_speed: final_state.map_or(f64::INFINITY, |s| slung_dynamics::Plant::load(model, s).1.norm()),
                }
            }
            (Some(line), Some(events)) if ground && scenario.lands() => Delivery::LoadSetDown {
                target: line.target.xy(),
                load_xy: events.load_xy(),
                load_on_ground: events.load_on_ground(),
            },
            (Some(line), _) => Delivery::MissionEnd { end: line.end },
            (None, _) => Delivery::NoTarget,
        };
        let success = &scenario.success;
        (judge(end, delivery, success.arrival_tolerance, success.arrival_speed), reason, final_position)
    }
}

/// A run of whichever plant a scenario flies: what a caller that takes any scenario holds.
pub enum AnyRun {
    /// One vehicle.
    Vehicle(Box<Run<SlungLoadModel>>),
    /// A team.
    Team(Box<Run<TeamModel>>),
}

impl AnyRun {
    /// A run of `scenario`, flown by its own controller, seeded from `seed`.
    pub fn new(scenario: &Scenario, seed: u64) -> Self {
        match scenario.team() {
            // Each plant's `Run::new` fails only for a scenario of the other plant.
            Some(_) => Self::Team(Box::new(Run::new(scenario, seed).unwrap_or_else(|_| unreachable!()))),
            None => Self::Vehicle(Box::new(Run::new(scenario, seed).unwrap_or_else(|_| unreachable!()))),
        }
    }

    /// Flies to the end of the run ([`Run::fly_to_end`]).
    pub fn fly_to_end(&mut self, log: &mut dyn Observer, observers: &mut dyn Observer) {
        match self {
            Self::Vehicle(run) => run.fly_to_end(log, observers),
            Self::Team(run) => run.fly_to_end(log, observers),
        }
    }

    /// The summary ([`Run::summary`]).
    pub fn summary(&self, scenario: &Scenario) -> Summary {
        match self {
            Self::Vehicle(run) => run.summary(scenario),
            Self::Team(run) => run.summary(scenario),
        }
    }
}
