//! Runs a scenario: builds the parts from it, hands them to the closed loop, and watches
//! the run (metrics, clearances, log, progress, interruption).

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use nalgebra::{Vector2, Vector3};
use slung_avoidance::{ClearanceMonitor, Forest, RepulsiveField, Touched};
use slung_control::{
    ClosedLoop, Controller, ForceField, GeometricController, LoopError, Observer, OpenLoopController, PflController,
    Reference, RunEnd, Sensor, StepRecord,
};
use slung_dynamics::{GroundParams, SlungLoadModel};

use crate::log::{EventKind, EventMessage, McapLog, SceneSample, StateMessage};
use crate::scenario::{ControllerSpec, ReferenceSpec, Scenario};
use crate::summary::{CableSummary, Outcome, Summary};

/// Obstacles farther than this from every body are not measured by the monitor, m.
const MONITOR_RANGE: f64 = 5.0;

/// With a modelled ground, a vehicle meeting it faster than this has crashed rather than
/// landed, m/s (a firm landing of a small quadrotor is well under it).
const HARD_LANDING_SPEED: f64 = 1.0;

/// The avoidance field seen through the control crate's force-field interface.
pub struct FieldAdapter<'a> {
    /// The field.
    pub field: &'a RepulsiveField,
    /// The true obstacles.
    pub forest: &'a Forest,
    /// With a LIDAR, the field sees the local map of each scan instead of the true obstacles
    /// (a cell because a scan draws noise, behind the trait's `&self`).
    pub lidar: Option<std::cell::RefCell<slung_avoidance::Lidar>>,
}

impl ForceField for FieldAdapter<'_> {
    fn force(
        &self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        heading: &Vector2<f64>,
        true_position: &Vector3<f64>,
    ) -> Vector2<f64> {
        match &self.lidar {
            None => self.field.sample(self.forest, &position.xy(), &velocity.xy(), heading).force,
            Some(lidar) => {
                let mut lidar = lidar.borrow_mut();
                // The rays leave from where the vehicle is; the trunks they find are placed
                // relative to where it thinks it is, so a position error moves them with it.
                let scan = lidar.scan(self.forest, true_position, heading);
                let estimate_error = position.xy() - true_position.xy();
                let map = lidar.local_map(&scan, true_position).iter().map(|o| o.translated(&estimate_error)).collect();
                // An estimate that fails validation (never seen) leaves the map empty.
                let local = Forest::try_new(map, self.field.params.sensing_range).unwrap_or_else(|_| Forest::empty());
                self.field.sample(&local, &position.xy(), &velocity.xy(), heading).force
            }
        }
    }
}

/// The line of a mission, for metrics.
struct Line {
    start: Vector2<f64>,
    direction: Vector2<f64>,
    /// The target at cruise height (arrival).
    target: Vector3<f64>,
    /// Where the mission ends: the target at the final height (after a landing, if any).
    end: Vector3<f64>,
    cruise: (f64, f64),
    /// When the reference starts along the line, s (passages before it are transients).
    line_start: f64,
    /// Distances along the line where the reference's constant-speed part starts and ends, m.
    cruise_span: (f64, f64),
    speed: f64,
}

/// Running sums for the cruise's linear fit (times and distances offset to the first sample
/// to keep the sums well conditioned).
#[derive(Default)]
struct Fit {
    n: f64,
    t0: f64,
    s0: f64,
    st: f64,
    ss: f64,
    stt: f64,
    sss: f64,
    sts: f64,
}

impl Fit {
    fn add(&mut self, t: f64, s: f64) {
        if self.n == 0.0 {
            self.t0 = t;
            self.s0 = s;
        }
        let (x, y) = (t - self.t0, s - self.s0);
        self.n += 1.0;
        self.st += x;
        self.ss += y;
        self.stt += x * x;
        self.sss += y * y;
        self.sts += x * y;
    }

    fn r_squared(&self) -> Option<f64> {
        let n = self.n;
        let cov = n * self.sts - self.st * self.ss;
        let var_t = n * self.stt - self.st * self.st;
        let var_s = n * self.sss - self.ss * self.ss;
        (n > 2.0 && var_t > 0.0 && var_s > 0.0).then(|| cov * cov / (var_t * var_s))
    }
}

/// Everything watched during a run.
struct Watch<'a> {
    scenario: &'a Scenario,
    forest: &'a Forest,
    line: Option<Line>,
    monitor: ClearanceMonitor,
    log: Option<&'a mut McapLog>,
    log_error: Option<anyhow::Error>,
    state_every: u64,
    scene_every: u64,
    interrupt: Option<&'a AtomicBool>,
    progress: Option<indicatif::ProgressBar>,
    fit: Fit,
    /// First times the vehicle reached the start and the end of the cruise span, s.
    cruise_passage: (Option<f64>, Option<f64>),
    time_to_target: Option<f64>,
    max_left: f64,
    max_right: f64,
    peak_swing: f64,
    sum_swing_squared: f64,
    samples: u64,
    peak_tilt: f64,
    saturated_steps: u64,
    last_time: f64,
    last_position: Vector3<f64>,
    contact: Option<slung_avoidance::Contact>,
    cable: Option<CableWatch>,
}

/// Events of a cable that can go slack and of a ground vehicle and load can rest on.
#[derive(Default)]
struct CableWatch {
    summary: CableSummary,
    /// Slack, load on the ground and vehicle on the ground at the previous step (none before
    /// the first).
    previous: Option<(bool, bool, bool)>,
    load_xy: Vector2<f64>,
}

impl CableWatch {
    /// Updates with step `r` and returns the events it brought, in time order.
    fn update(
        &mut self,
        r: &StepRecord<'_>,
        load: &Vector3<f64>,
        ground: Option<&GroundParams>,
        dt: f64,
    ) -> Vec<EventMessage> {
        let slack = r.state.cable_slack();
        let on_ground = ground.is_some_and(|g| load.z <= g.load_clearance);
        let vehicle_on_ground = ground.is_some_and(|g| r.state.position.z <= g.vehicle_clearance);
        let mut events = Vec::new();
        let event = |t, event| EventMessage { t, event, impulse: 0.0, closing_speed: 0.0 };
        if let Some(j) = r.jerk {
            let s = &mut self.summary;
            s.jerks += 1;
            s.peak_jerk_impulse = s.peak_jerk_impulse.max(j.impulse);
            s.jerk_energy_lost += j.energy_lost;
            events.push(EventMessage {
                t: r.time - dt + j.time_in_step,
                event: EventKind::Jerk,
                impulse: j.impulse,
                closing_speed: j.closing_speed,
            });
        }
        if let Some((was_slack, was_on_ground, vehicle_was_on_ground)) = self.previous {
            // The ground first: a load that touches down makes the cable go slack.
            if vehicle_was_on_ground != vehicle_on_ground {
                let kind = if vehicle_on_ground { EventKind::VehicleTouchDown } else { EventKind::VehicleLiftOff };
                events.push(event(r.time, kind));
            }
            if was_on_ground && !on_ground {
                self.summary.lift_off_s.get_or_insert(r.time);
                events.push(event(r.time, EventKind::LoadLiftOff));
            } else if on_ground && !was_on_ground {
                self.summary.set_down_s = Some(r.time);
                events.push(event(r.time, EventKind::LoadTouchDown));
            }
            if slack && !was_slack {
                self.summary.slack_events += 1;
                events.push(event(r.time, EventKind::Slack));
            } else if !slack && was_slack && r.jerk.is_none() {
                events.push(event(r.time, EventKind::Taut));
            }
        }
        if slack {
            self.summary.slack_s += dt;
        }
        self.summary.peak_tension = self.summary.peak_tension.max(r.derivative.cable_tension);
        self.previous = Some((slack, on_ground, vehicle_on_ground));
        self.load_xy = load.xy();
        events
    }

    /// Whether the load rested on the ground at the last step.
    fn load_on_ground(&self) -> bool {
        self.previous.is_some_and(|(_, on_ground, _)| on_ground)
    }
}

impl Observer for Watch<'_> {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        let s = r.state;
        let l = self.scenario.params.load.cable_length;
        let load = s.load_position(l);
        self.last_time = r.time;
        self.last_position = s.position;
        // A slack cable does not swing the load: its angle says where the load lies.
        if !s.cable_slack() {
            let swing = s.swing_angle();
            self.peak_swing = self.peak_swing.max(swing);
            self.sum_swing_squared += swing * swing;
            self.samples += 1;
        }
        self.peak_tilt = self.peak_tilt.max(s.tilt_angle());
        if r.control.saturated {
            self.saturated_steps += 1;
        }
        if let Some(line) = &self.line {
            let offset = s.position.xy() - line.start;
            let along = offset.dot(&line.direction);
            let across = line.direction.perp(&offset);
            self.max_left = self.max_left.max(across);
            self.max_right = self.max_right.max(-across);
            if r.time >= line.cruise.0 && r.time <= line.cruise.1 {
                self.fit.add(r.time, along);
            }
            if self.cruise_passage.0.is_none() && along >= line.cruise_span.0 && r.time >= line.line_start {
                self.cruise_passage.0 = Some(r.time);
            }
            if self.cruise_passage.1.is_none() && along >= line.cruise_span.1 {
                self.cruise_passage.1 = Some(r.time);
            }
            if self.time_to_target.is_none()
                && (s.position - line.target).norm() <= self.scenario.success.arrival_tolerance
            {
                self.time_to_target = Some(r.time);
            }
        }
        let events = match &mut self.cable {
            Some(c) => c.update(r, &load, self.scenario.params.ground.as_ref(), self.scenario.timing.physics_dt),
            None => Vec::new(),
        };
        if let Some(log) = self.log.as_deref_mut()
            && self.log_error.is_none()
        {
            let result = (|| -> Result<()> {
                for event in &events {
                    log.event(event)?;
                }
                if r.step.is_multiple_of(self.state_every) {
                    log.state(&state_message(r, &load))?;
                }
                if r.step.is_multiple_of(self.scene_every) {
                    log.scene(&SceneSample {
                        time: r.time,
                        vehicle: s.position,
                        attitude: s.world_from_body,
                        load,
                        reference: r.reference.position,
                        repulsive: *r.field_force,
                        bodies: &self.scenario.bodies,
                    })?;
                }
                Ok(())
            })();
            if let Err(e) = result {
                self.log_error = Some(e);
                return ControlFlow::Break("the log could not be written".into());
            }
        }
        if let Some(contact) = self.monitor.update(self.forest, r.time, &s.position, &load) {
            self.contact = Some(contact);
            let what = match contact.touched {
                Touched::Obstacle(i) => format!("obstacle {i}"),
                Touched::Ground => "the ground".into(),
            };
            return ControlFlow::Break(
                format!("{:?} touched {what} at t = {:.3} s", contact.body, contact.time).to_lowercase(),
            );
        }
        if let Some(ground) = &self.scenario.params.ground
            && s.position.z <= ground.vehicle_clearance
            && -s.velocity.z > HARD_LANDING_SPEED
        {
            let contact = slung_avoidance::Contact {
                time: r.time,
                body: slung_avoidance::Body::Vehicle,
                touched: Touched::Ground,
            };
            self.contact = Some(contact);
            return ControlFlow::Break(format!(
                "vehicle hit the ground at {:.2} m/s (more than {HARD_LANDING_SPEED} m/s) at t = {:.3} s",
                -s.velocity.z, r.time
            ));
        }
        if let Some(bar) = &self.progress
            && r.step.is_multiple_of(1000)
        {
            bar.set_position(r.step);
        }
        if let Some(flag) = self.interrupt
            && r.step.is_multiple_of(64)
            && flag.load(Ordering::Relaxed)
        {
            return ControlFlow::Break("interrupted".into());
        }
        ControlFlow::Continue(())
    }
}

fn state_message(r: &StepRecord<'_>, load: &Vector3<f64>) -> StateMessage {
    let s = r.state;
    let eta = s.euler_angles();
    let angles = s.load_angles();
    let f = r.applied_rotor_forces.0;
    StateMessage {
        t: r.time,
        x: s.position.x,
        y: s.position.y,
        z: s.position.z,
        vx: s.velocity.x,
        vy: s.velocity.y,
        vz: s.velocity.z,
        roll: eta.x,
        pitch: eta.y,
        yaw: eta.z,
        p: s.angular_velocity_body.x,
        q: s.angular_velocity_body.y,
        r: s.angular_velocity_body.z,
        load_x: load.x,
        load_y: load.y,
        load_z: load.z,
        load_theta: angles.theta,
        load_phi: angles.phi,
        swing: s.swing_angle(),
        tension: r.derivative.cable_tension,
        f1: f.x,
        f2: f.y,
        f3: f.z,
        f4: f.w,
        ref_x: r.reference.position.x,
        ref_y: r.reference.position.y,
        ref_z: r.reference.position.z,
        ref_vx: r.reference.velocity.x,
        ref_vy: r.reference.velocity.y,
        ref_vz: r.reference.velocity.z,
        ref_yaw: r.reference.yaw,
        repulsive_fx: r.field_force.x,
        repulsive_fy: r.field_force.y,
    }
}

/// How to run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Where to log, if anywhere (already created, so a bad path fails before the run).
    pub log: Option<&'a mut McapLog>,
    /// Show a progress bar.
    pub progress: bool,
    /// Set to stop the run ("interrupted").
    pub interrupt: Option<&'a AtomicBool>,
}

/// The forest of a scenario, indexed.
pub fn forest_of(scenario: &Scenario) -> Result<Forest> {
    Ok(Forest::try_new(scenario.obstacles.clone(), scenario.field.sensing_range.max(1.0))?)
}

/// Runs `scenario` with `seed` (sensor noise) and returns its summary; a log error is an error.
pub fn run(scenario: &Scenario, forest: &Forest, seed: u64, options: RunOptions<'_>) -> Result<Summary> {
    let params = scenario.params.clone();
    let mut controller: Box<dyn Controller> = match &scenario.controller {
        ControllerSpec::Pfl(gains) => Box::new(PflController::new(params.clone(), gains.clone())),
        ControllerSpec::Geometric(gains) => Box::new(GeometricController::new(params.clone(), *gains)),
        ControllerSpec::OpenLoop(schedule) => Box::new(OpenLoopController::try_new(&params.vehicle, schedule)?),
    };
    let (reference, line): (&dyn Reference, Option<Line>) = match &scenario.reference {
        ReferenceSpec::Mission(m) => {
            let target = m.params().target;
            let along = |t: f64| (m.sample(t).position.xy() - m.params().start).dot(&m.direction());
            let line = Line {
                start: m.params().start,
                direction: m.direction(),
                target: Vector3::new(target.x, target.y, m.params().cruise_height),
                end: Vector3::new(target.x, target.y, m.final_height()),
                cruise: m.cruise_window(),
                line_start: m.line_window().0,
                cruise_span: (along(m.cruise_window().0), along(m.cruise_window().1)),
                speed: m.cruise_speed(),
            };
            (m, Some(line))
        }
        ReferenceSpec::Hover(h) => (h, None),
    };
    let field = RepulsiveField::new(scenario.field);
    let lidar = scenario
        .lidar
        .map(|p| std::cell::RefCell::new(slung_avoidance::Lidar::new(p, crate::batch::run_seed(seed, 0x11DA))));
    let adapter = FieldAdapter { field: &field, forest, lidar };
    let mut sim = ClosedLoop::new(SlungLoadModel::new(params), scenario.integrator, scenario.timing);
    sim.wind = scenario.wind;
    // Gusts get their own stream, decorrelated from the sensor's.
    sim.wind_seed = crate::batch::run_seed(seed, 0x5717);
    let dt = scenario.timing.physics_dt;
    let every = |rate: f64| ((1.0 / (rate * dt)).round() as u64).max(1);
    let progress = options.progress.then(|| {
        let bar = indicatif::ProgressBar::new(scenario.timing.steps());
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {bar:40} {percent:>3}% simulated, ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    });
    let mut watch = Watch {
        scenario,
        forest,
        line,
        monitor: if scenario.params.ground.is_some() {
            ClearanceMonitor::new(scenario.bodies, MONITOR_RANGE).with_ground_contact()
        } else {
            ClearanceMonitor::new(scenario.bodies, MONITOR_RANGE)
        },
        log: options.log,
        log_error: None,
        state_every: every(scenario.log.rate_hz),
        scene_every: every(scenario.log.scene_rate_hz),
        interrupt: options.interrupt,
        progress,
        fit: Fit::default(),
        cruise_passage: (None, None),
        time_to_target: None,
        max_left: 0.0,
        max_right: 0.0,
        peak_swing: 0.0,
        sum_swing_squared: 0.0,
        samples: 0,
        peak_tilt: 0.0,
        saturated_steps: 0,
        last_time: 0.0,
        last_position: scenario.initial.position,
        contact: None,
        cable: (scenario.params.load.cable.can_go_slack() || scenario.params.ground.is_some())
            .then(CableWatch::default),
    };
    let mut sensor = Sensor::new(scenario.sensor, seed);
    let result = sim.run(controller.as_mut(), reference, Some(&adapter), &mut sensor, scenario.initial, &mut watch);
    if let Some(bar) = &watch.progress {
        bar.finish_and_clear();
    }
    if let Some(e) = watch.log_error.take() {
        return Err(e);
    }
    let (outcome, reason, final_state) = match result {
        Ok(RunEnd::Completed { state }) => {
            let slow = state.velocity.norm() <= scenario.success.arrival_speed;
            let outcome = match (&watch.line, &watch.cable) {
                // With a ground and a landing, delivery is the load set down at the target.
                (Some(line), Some(cable)) if scenario.params.ground.is_some() && lands(scenario) => {
                    let close = (cable.load_xy - line.target.xy()).norm() <= scenario.success.arrival_tolerance;
                    if cable.load_on_ground() && close && slow { Outcome::Delivered } else { Outcome::TimedOut }
                }
                (Some(line), _) => {
                    let close = (state.position - line.end).norm() <= scenario.success.arrival_tolerance;
                    if close && slow { Outcome::Delivered } else { Outcome::TimedOut }
                }
                (None, _) => Outcome::Completed,
            };
            (outcome, None, Some(state))
        }
        Ok(RunEnd::Stopped { reason, state, .. }) => {
            let outcome = if watch.contact.is_some() { Outcome::Collided } else { Outcome::Interrupted };
            (outcome, Some(reason), Some(state))
        }
        Err(LoopError::Diverged(d)) => (Outcome::Diverged, Some(d.to_string()), None),
        Err(other) => (Outcome::Diverged, Some(other.to_string()), None),
    };
    let min = watch.monitor.minimum();
    let finite = |v: f64| v.is_finite().then_some(v);
    let final_position = final_state.map_or(watch.last_position, |s| s.position);
    let line = watch.line.as_ref();
    // Mean speed over the span the reference flies at constant speed, timed by the vehicle's
    // own passage: a constant lag behind the reference cancels out.
    let mean_forward_speed = match (line, watch.cruise_passage) {
        (Some(l), (Some(a), Some(b))) if b > a => Some((l.cruise_span.1 - l.cruise_span.0) / (b - a)),
        _ => None,
    };
    Ok(Summary {
        scenario: scenario.name.clone(),
        seed,
        outcome,
        reason,
        simulated_time_s: watch.last_time,
        time_to_target_s: watch.time_to_target,
        commanded_speed: line.map(|l| l.speed),
        mean_forward_speed,
        forward_speed_loss: line.and_then(|l| mean_forward_speed.map(|v| 1.0 - v / l.speed)),
        cruise_linearity_r2: line.and(watch.fit.r_squared()),
        max_deviation_left: line.map(|_| watch.max_left),
        max_deviation_right: line.map(|_| watch.max_right),
        min_clearance_vehicle: finite(min.vehicle),
        min_clearance_load: finite(min.load),
        min_clearance_cable: finite(min.cable),
        min_clearance_load_ground: min.load_ground,
        peak_swing_deg: watch.peak_swing.to_degrees(),
        rms_swing_deg: (watch.sum_swing_squared / watch.samples.max(1) as f64).sqrt().to_degrees(),
        peak_tilt_deg: watch.peak_tilt.to_degrees(),
        rotor_saturation_s: watch.saturated_steps as f64 * dt,
        final_distance_to_target: line.map(|l| (final_position - l.end).norm()),
        first_contact: watch.contact,
        cable: watch.cable.as_ref().map(|c| {
            let mut summary = c.summary;
            if !c.load_on_ground() {
                summary.set_down_s = None;
            }
            summary.set_down_distance_to_target = match (c.load_on_ground(), line) {
                (true, Some(l)) => Some((c.load_xy - l.target.xy()).norm()),
                _ => None,
            };
            summary
        }),
    })
}

/// Whether the scenario's mission lands at the target.
fn lands(scenario: &Scenario) -> bool {
    matches!(&scenario.reference, ReferenceSpec::Mission(m) if m.params().land)
}
