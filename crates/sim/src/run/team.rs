//! A team's run: the [`TeamLoop`](slung_control::TeamLoop) flown with the scenario's team
//! controller, pushed around the obstacles by the scenario's repulsive field (the strongest
//! push its load or a vehicle feels), watched by one observer that measures what the summary reports per
//! vehicle and cable, stops the run at a contact (a vehicle, its cable or the load touching an
//! obstacle or the ground, each vehicle's monitor the single vehicle's; two vehicles closer
//! than two `bodies.vehicle_radius`) and applies the outcome rules: delivered is the load at
//! the target, within `success.arrival_tolerance` and slower than `success.arrival_speed`,
//! with no contact.

use std::ops::ControlFlow;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use slung_avoidance::{ClearanceMonitor, Clearances, Forest, RepulsiveField, Touched};
use slung_avoidance::{FieldKind, LatticePlanner};
use slung_control::{
    ForceField, Guidance, LoopError, Reference, TeamAvoidance, TeamObserver, TeamRunEnd, TeamStepRecord,
};
use slung_dynamics::PerVehicle;

use crate::run::contact::MONITOR_RANGE;
use crate::run::field::{FieldAdapter, PlannerGuidance};

use crate::run::outcome::Outcome;
use crate::run::seeds::{Stream, stream_seed};
use crate::run::summary::Summary;
use crate::scenario::team::TeamSpec;
use crate::scenario::{ReferenceSpec, Scenario};

/// What a team's run did, per vehicle and its cable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamSummary {
    /// Each vehicle, in the team's order.
    pub vehicles: Vec<TeamVehicleSummary>,
    /// Smallest distance between two vehicles' centres, m (none for a team of one).
    pub min_vehicle_distance_m: Option<f64>,
    /// The two vehicles that came closest (none for a team of one).
    pub closest_pair: Option<[String; 2]>,
    /// Largest distance of the load from its reference, m.
    pub peak_load_tracking_error_m: f64,
}

/// One vehicle of a team and its cable over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamVehicleSummary {
    /// The vehicle's name.
    pub name: String,
    /// Largest tilt, degrees.
    pub peak_tilt_deg: f64,
    /// Time with at least one rotor clipped at its limit, s.
    pub rotor_saturation_s: f64,
    /// Smallest tension of its cable, N.
    pub min_tension_n: f64,
    /// Largest tension of its cable, N.
    pub max_tension_n: f64,
    /// Time its cable pulled nothing (an elastic cable slack), s: 0 for a rigid cable.
    #[serde(default)]
    pub slack_s: f64,
}

/// The observer of a team's run.
struct TeamWatch<'a> {
    spec: &'a TeamSpec,
    forest: &'a Forest,
    /// One per vehicle: that vehicle, its cable and the load.
    monitors: Vec<ClearanceMonitor>,
    vehicle_radius: f64,
    physics_dt: f64,
    target: Option<Vector3<f64>>,
    arrival_tolerance: f64,
    vehicles: Vec<TeamVehicleSummary>,
    saturated_steps: Vec<u64>,
    slack_steps: Vec<u64>,
    /// Each vehicle's lowest cosine of its tilt (R e₃ · e₃): its peak tilt, taken once at the
    /// end (as one vehicle's), not an arc cosine per step.
    lowest_tilt_cosines: Vec<f64>,
    min_distance: f64,
    closest_pair: (usize, usize),
    peak_error: f64,
    peak_swing: f64,
    swing_squares: f64,
    steps: u64,
    time_to_target: Option<f64>,
    any_saturated_steps: u64,
    contact: Option<String>,
}

impl TeamWatch<'_> {
    fn observe(&mut self, r: &TeamStepRecord<'_>) -> ControlFlow<String> {
        let state = r.state;
        let lengths = &self.spec.params.cable_lengths;
        // On the stack: this runs at every physics step.
        let positions: PerVehicle<Vector3<f64>> =
            (0..state.members.len()).map(|i| state.vehicle_position(i, lengths[i])).collect();
        for (i, p) in positions.iter().enumerate() {
            for (j, q) in positions.iter().enumerate().skip(i + 1) {
                let d = (p - q).norm();
                if d < self.min_distance {
                    (self.min_distance, self.closest_pair) = (d, (i, j));
                }
            }
        }
        let mut any = false;
        for (i, m) in state.members.iter().enumerate() {
            let v = &mut self.vehicles[i];
            self.lowest_tilt_cosines[i] = self.lowest_tilt_cosines[i].min(m.body_z().z);
            let tension = r.derivative.tensions[i];
            v.min_tension_n = v.min_tension_n.min(tension);
            v.max_tension_n = v.max_tension_n.max(tension);
            self.slack_steps[i] += u64::from(tension <= 0.0);
            if r.saturated[i] {
                self.saturated_steps[i] += 1;
                any = true;
            }
        }
        self.any_saturated_steps += u64::from(any);
        self.peak_error = self.peak_error.max((state.load_position - r.reference.position).norm());
        // The swing: the load's angle from the vertical below the vehicles' centroid.
        let centroid = positions.iter().sum::<Vector3<f64>>() / positions.len() as f64;
        let below = state.load_position - centroid;
        let swing = slung_math::acos((-below.z / below.norm()).clamp(-1.0, 1.0)).to_degrees();
        self.peak_swing = self.peak_swing.max(swing);
        self.swing_squares += swing * swing;
        self.steps += 1;
        if let Some(target) = self.target
            && self.time_to_target.is_none()
            && (state.load_position - target).norm() <= self.arrival_tolerance
        {
            self.time_to_target = Some(r.time);
        }
        let (i, j) = self.closest_pair;
        let names = &self.spec.names;
        for (k, monitor) in self.monitors.iter_mut().enumerate() {
            if let Some(contact) = monitor.update(self.forest, r.time, &positions[k], &state.load_position) {
                let what = match contact.touched {
                    Touched::Obstacle(o) => format!("obstacle {o}"),
                    Touched::Ground => "the ground".into(),
                };
                let body = match contact.body {
                    slung_avoidance::Body::Vehicle => format!("vehicle `{}`", names[k]),
                    slung_avoidance::Body::Cable => format!("the cable of `{}`", names[k]),
                    slung_avoidance::Body::Load => "the load".into(),
                };
                self.contact = Some(format!("{body} touched {what} at t = {:.3} s", r.time));
                break;
            }
        }
        if self.contact.is_none() && self.min_distance < 2.0 * self.vehicle_radius {
            self.contact = Some(format!(
                "vehicles `{}` and `{}` touched at t = {:.3} s ({:.3} m apart, bodies.vehicle_radius = {} m)",
                names[i], names[j], r.time, self.min_distance, self.vehicle_radius
            ));
        }
        match &self.contact {
            Some(reason) => ControlFlow::Break(reason.clone()),
            None => ControlFlow::Continue(()),
        }
    }
}

/// Flies `scenario`'s team once, reporting each step to `observers` after the contact check,
/// and summarises the run.
pub(crate) fn fly(scenario: &Scenario, spec: &TeamSpec, seed: u64, observers: &mut [&mut dyn TeamObserver]) -> Summary {
    let reference: &dyn Reference = spec.reference.as_reference();
    let mission = match &spec.reference {
        ReferenceSpec::Mission(m) => Some(m),
        ReferenceSpec::Hover(_) => None,
    };
    let target = mission.map(|m| m.sample(m.end_time()).position);
    let n = spec.names.len();
    let mut watch = TeamWatch {
        spec,
        forest: &scenario.forest,
        // Each vehicle's monitor measures it and its cable; the first also the load, once for all.
        monitors: (0..n)
            .map(|i| {
                let monitor = ClearanceMonitor::new(scenario.bodies, MONITOR_RANGE);
                if i == 0 { monitor } else { monitor.without_load() }
            })
            .collect(),
        vehicle_radius: scenario.bodies.vehicle_radius,
        physics_dt: spec.team_loop.timing().physics_dt,
        target,
        arrival_tolerance: scenario.success.arrival_tolerance,
        vehicles: spec
            .names
            .iter()
            .map(|name| TeamVehicleSummary {
                name: name.clone(),
                peak_tilt_deg: 0.0,
                rotor_saturation_s: 0.0,
                min_tension_n: f64::INFINITY,
                max_tension_n: f64::NEG_INFINITY,
                slack_s: 0.0,
            })
            .collect(),
        saturated_steps: vec![0; n],
        slack_steps: vec![0; n],
        lowest_tilt_cosines: vec![1.0; n],
        min_distance: f64::INFINITY,
        closest_pair: (0, n.min(2) - 1),
        peak_error: 0.0,
        peak_swing: 0.0,
        swing_squares: 0.0,
        steps: 0,
        time_to_target: None,
        any_saturated_steps: 0,
        contact: None,
    };
    let mut controller = spec.controller.boxed();
    let planning = scenario.field.kind == FieldKind::LatticePlanner;
    let field = (!planning && !scenario.forest.obstacles().is_empty())
        .then(|| FieldAdapter::new(RepulsiveField::new(scenario.field), scenario.forest.clone(), None));
    let mut planner = planning.then(|| {
        // The planner's body is the whole team: the formation's footprint around the load.
        let planner = LatticePlanner::new(
            scenario.field.planner,
            spec.footprint_radius(&scenario.bodies),
            scenario.field.sensing_range,
        );
        PlannerGuidance::new(planner, scenario.forest.clone(), None, scenario.field.sensing_range)
    });
    let mut interrupted = false;
    let mut observe = |r: &TeamStepRecord<'_>| {
        watch.observe(r)?;
        for observer in observers.iter_mut() {
            if let ControlFlow::Break(reason) = observer.observe(r) {
                interrupted = true;
                return ControlFlow::Break(reason);
            }
        }
        ControlFlow::Continue(())
    };
    let team_loop = spec.team_loop.clone().with_wind(scenario.wind, stream_seed(seed, Stream::Gusts));
    let end = team_loop.run(
        spec.initial.clone(),
        controller.as_mut(),
        reference,
        TeamAvoidance {
            field: field.as_ref().map(|f| f as &dyn ForceField),
            guidance: planner.as_mut().map(|p| p as &mut dyn Guidance),
        },
        &mut observe,
    );
    let dt = watch.physics_dt;
    let duration = spec.team_loop.timing().duration;
    let (outcome, reason, time, final_state) = match end {
        Ok(TeamRunEnd::Completed { state }) => {
            let arrived = target.map(|t| {
                (state.load_position - t).norm() <= scenario.success.arrival_tolerance
                    && state.load_velocity.norm() <= scenario.success.arrival_speed
            });
            let outcome = match arrived {
                Some(true) => Outcome::Delivered,
                Some(false) => Outcome::TimedOut,
                None => Outcome::Completed,
            };
            (outcome, None, duration, Some(state))
        }
        Ok(TeamRunEnd::Stopped { time, reason, state }) => {
            let outcome = if interrupted { Outcome::Interrupted } else { Outcome::Collided };
            (outcome, Some(reason), time, Some(state))
        }
        Err(LoopError::CableSlack { cable, tension, time, step }) => (
            Outcome::Diverged,
            Some(format!(
                "diverged at t = {time:.4} s (step {step}): the cable of `{}` would push (tension {tension:.3e} N)",
                spec.names[cable]
            )),
            time,
            None,
        ),
        Err(e) => (Outcome::Diverged, Some(e.to_string()), watch.steps as f64 * dt, None),
    };
    for (i, v) in watch.vehicles.iter_mut().enumerate() {
        v.peak_tilt_deg = slung_math::acos(watch.lowest_tilt_cosines[i].clamp(-1.0, 1.0)).to_degrees();
        v.rotor_saturation_s = watch.saturated_steps[i] as f64 * dt;
        v.slack_s = watch.slack_steps[i] as f64 * dt;
    }
    let finite = |v: f64| v.is_finite().then_some(v);
    let min = watch.monitors.iter().map(ClearanceMonitor::minimum).reduce(|a, b| a.min(&b));
    let min_of = |pick: fn(&Clearances) -> f64| min.as_ref().and_then(|m| finite(pick(m)));
    let (i, j) = watch.closest_pair;
    let team = TeamSummary {
        vehicles: watch.vehicles.clone(),
        min_vehicle_distance_m: finite(watch.min_distance),
        closest_pair: (n > 1).then(|| [spec.names[i].clone(), spec.names[j].clone()]),
        peak_load_tracking_error_m: watch.peak_error,
    };
    Summary {
        scenario: scenario.name.clone(),
        seed,
        outcome,
        reason,
        simulated_time_s: time,
        time_to_target_s: watch.time_to_target,
        commanded_speed: mission.map(|m| m.params().forward_speed),
        mean_forward_speed: None,
        forward_speed_loss: None,
        cruise_linearity_r2: None,
        max_deviation_left: None,
        max_deviation_right: None,
        max_lag_behind_reference: None,
        path_length_ratio: None,
        peak_lateral_acceleration: None,
        min_clearance_vehicle: min_of(|m| m.vehicle),
        min_clearance_load: min_of(|m| m.load),
        min_clearance_cable: min_of(|m| m.cable),
        min_clearance_load_ground: min_of(|m| m.load_ground),
        peak_swing_deg: watch.peak_swing,
        rms_swing_deg: if watch.steps > 0 { (watch.swing_squares / watch.steps as f64).sqrt() } else { 0.0 },
        swing_settled_5deg_s: None,
        swing_settled_2deg_s: None,
        peak_tilt_deg: team.vehicles.iter().map(|v| v.peak_tilt_deg).fold(0.0, f64::max),
        rotor_saturation_s: watch.any_saturated_steps as f64 * dt,
        final_distance_to_target: target.zip(final_state).map(|(t, s)| (s.load_position - t).norm()),
        first_contact: None,
        swing_at_contact_deg: None,
        cable: None,
        planner: planner.as_ref().map(PlannerGuidance::summary),
        release: None,
        team: Some(team),
    }
}
