//! A run of a scenario, assembled once and stepped by its caller: [`Run`].

use std::ops::ControlFlow;

use slung_avoidance::{FieldKind, LatticePlanner, Lidar, RepulsiveField};
use slung_control::{ClosedLoop, Controller, FlightParts, Guidance, LoopError, Observer, RunEnd, Sensor, Stepper};

use crate::run::contact::ContactStop;
use crate::run::events::CableEvents;
use crate::run::field::{FieldAdapter, PlannerGuidance};
use crate::run::metrics::{Line, MissionMetrics};
use crate::run::outcome::{Delivery, LoopEnd, judge};
use crate::run::release::ReleaseMetrics;
use crate::run::seeds::{Stream, stream_seed};
use crate::run::summary::{Ending, Summary};
use crate::scenario::{ReferenceSpec, Scenario};

/// A run of a scenario in flight, owning its parts (controller, reference, field or planner,
/// sensor, the observers that make the summary, the plant), so that its caller steps it:
/// [`Simulation::run`](crate::Simulation::run) flies one to its end; a learning environment flies one control period
/// per action. Both step the same parts in the same order, so they give the same run.
///
/// `C` is the controller: the scenario's own ([`Run::new`]), or one of the caller's
/// ([`Run::flown_by`], a policy's action interface).
pub struct Run<C: Controller = Box<dyn Controller + Send + Sync>> {
    seed: u64,
    controller: C,
    reference: ReferenceSpec,
    field: FieldAdapter,
    planner: Option<PlannerGuidance>,
    sensor: Sensor,
    metrics: MissionMetrics,
    events: Option<CableEvents>,
    release: Option<ReleaseMetrics>,
    contact: ContactStop,
    stepper: Stepper<ClosedLoop>,
    end: Option<Result<RunEnd, LoopError>>,
}

impl Run {
    /// A run of `scenario` flown by its own controller, its random streams seeded from `seed`.
    pub fn new(scenario: &Scenario, seed: u64) -> Self {
        Self::flown_by(scenario, seed, scenario.controller.boxed())
    }
}

impl<C: Controller> Run<C> {
    /// A run of `scenario` whose commands come from `controller` instead of the scenario's.
    pub fn flown_by(scenario: &Scenario, seed: u64, controller: C) -> Self {
        let lidar = scenario.lidar.map(|p| Lidar::new(p, stream_seed(seed, Stream::Lidar)));
        let planning = scenario.field.kind == FieldKind::LatticePlanner;
        let (field_lidar, planner_lidar) = if planning { (None, lidar) } else { (lidar, None) };
        let forest = &scenario.forest;
        let field = FieldAdapter::new(RepulsiveField::new(scenario.field), forest.clone(), field_lidar);
        let planner = planning.then(|| {
            let planner = LatticePlanner::new(
                scenario.field.planner,
                scenario.bodies.vehicle_radius,
                scenario.field.sensing_range,
            );
            PlannerGuidance::new(planner, forest.clone(), planner_lidar, scenario.field.sensing_range)
        });
        let closed_loop = scenario.closed_loop.clone().with_wind(scenario.wind, stream_seed(seed, Stream::Gusts));
        let params = &scenario.params;
        let cable_length = params.load.cable_length;
        let physics_dt = scenario.timing.physics_dt;
        let line = scenario.mission().map(Line::of);
        Self {
            seed,
            controller,
            reference: scenario.reference.clone(),
            field,
            planner,
            sensor: Sensor::new(scenario.sensor, stream_seed(seed, Stream::Sensor)),
            metrics: MissionMetrics::new(
                line,
                scenario.success.arrival_tolerance,
                physics_dt,
                scenario.initial.position,
            ),
            events: scenario.has_cable_events().then(|| CableEvents::new(cable_length, params.ground, physics_dt)),
            release: scenario
                .release()
                .map(|r| ReleaseMetrics::new(cable_length, scenario.bodies.load_radius, r.target, r.informed)),
            contact: ContactStop::new(forest.clone(), scenario.bodies, params.ground, cable_length),
            stepper: closed_loop.into_stepper(scenario.initial),
            end: None,
        }
    }

    /// The controller (an action interface sets its next command here).
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// The loop being stepped: plant, latest reference and command, tick counts.
    pub fn stepper(&self) -> &Stepper<ClosedLoop> {
        &self.stepper
    }

    /// Whether the run has ended (by contact, divergence, a caller's observer or its duration).
    pub fn ended(&self) -> bool {
        self.end.is_some()
    }

    /// How the loop ended, once it has.
    pub fn end(&self) -> Option<&Result<RunEnd, LoopError>> {
        self.end.as_ref()
    }

    /// The contact that ended the run, if one did.
    pub fn contact(&self) -> Option<slung_avoidance::Contact> {
        self.contact.contact()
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
        let steps = self.stepper.plant().closed_loop().timing().steps();
        self.fly(&mut (), &mut (), |stepper| {
            let taken = stepper.plant().steps_taken();
            taken >= stepper.next_control_step() && taken < steps
        })
    }

    /// Flies physics steps until the run ends (returns true) or `pause` says so after a step
    /// (returns false). The parts are handed to the stepper once for the whole stretch.
    fn fly(
        &mut self,
        log: &mut dyn Observer,
        observers: &mut dyn Observer,
        mut pause: impl FnMut(&Stepper<ClosedLoop>) -> bool,
    ) -> bool {
        if self.end.is_some() {
            return true;
        }
        let Self {
            controller, reference, field, planner, sensor, metrics, events, release, contact, stepper, end, ..
        } = self;
        // The order of the observers is the order of their work at each step: metrics and events
        // count the step, the log records it, then a contact may stop the run.
        let mut watch = (((metrics, events), release), (log, (contact, observers)));
        let mut parts = FlightParts {
            controller,
            reference: reference.as_reference(),
            field: Some(&*field),
            guidance: planner.as_mut().map(|p| p as &mut dyn Guidance),
            sensor: Some(sensor),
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

    /// The summary of the ended run (of one still in flight: as if it had been stopped now),
    /// with its outcome judged by the rules of [`judge`].
    pub fn summary(&self, scenario: &Scenario) -> Summary {
        let params = &scenario.params;
        let metrics = &self.metrics;
        let (end, reason, final_position) = match &self.end {
            Some(Ok(RunEnd::Completed { state })) => {
                (LoopEnd::Completed { position: state.position, speed: state.velocity.norm() }, None, state.position)
            }
            Some(Ok(RunEnd::Stopped { reason, state, .. })) => {
                (LoopEnd::Stopped { contact: self.contact.contact().is_some() }, Some(reason.clone()), state.position)
            }
            Some(Err(LoopError::Diverged(d))) => (LoopEnd::Diverged, Some(d.to_string()), metrics.last_position()),
            Some(Err(other)) => (LoopEnd::Diverged, Some(other.to_string()), metrics.last_position()),
            None => {
                let state = self.stepper.plant().state();
                (LoopEnd::Stopped { contact: false }, Some("still in flight".into()), state.position)
            }
        };
        let final_state = match &self.end {
            Some(Ok(RunEnd::Completed { state } | RunEnd::Stopped { state, .. })) => Some(*state),
            _ => None,
        };
        let delivery = match (metrics.line(), &self.events) {
            (_, Some(events)) if let Some(target) = scenario.release().and_then(|r| r.target) => {
                Delivery::LoadReleased {
                    target,
                    load_xy: events.load_xy(),
                    load_on_ground: events.load_on_ground(),
                    load_speed: final_state.map_or(f64::INFINITY, |s| s.load_velocity(params.load.cable_length).norm()),
                }
            }
            (Some(line), Some(events)) if params.ground.is_some() && scenario.lands() => Delivery::LoadSetDown {
                target: line.target.xy(),
                load_xy: events.load_xy(),
                load_on_ground: events.load_on_ground(),
            },
            (Some(line), _) => Delivery::Vehicle { end: line.end },
            (None, _) => Delivery::NoTarget,
        };
        let success = &scenario.success;
        let outcome = judge(end, delivery, success.arrival_tolerance, success.arrival_speed);
        let ending = Ending { outcome, reason, final_position };
        let mut summary = Summary::new(scenario, self.seed, ending, metrics, self.events.as_ref(), &self.contact);
        summary.planner = self.planner.as_ref().map(PlannerGuidance::summary);
        summary.release = self.release.as_ref().map(ReleaseMetrics::summary);
        summary
    }
}
