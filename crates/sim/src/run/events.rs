//! Discrete events of a slack-capable cable, of the ground and of a release: the cable going
//! slack, its jerk taut, the load and the vehicle leaving or touching the ground, the load let
//! go and the controller learning it. [`EventDetector`]
//! finds them step by step; [`CableEvents`] is the observer that sums them up for the
//! summary, and the MCAP recorder logs them.

use slung_control::FaultKind;
use std::ops::ControlFlow;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use slung_control::{Observer, StepRecord};
use slung_dynamics::{GroundParams, MAX_TEAM};

/// What happened to the cable or the load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The cable went slack: the load flies free.
    Slack,
    /// The hybrid cable straightened with an inelastic jerk.
    Jerk,
    /// An elastic cable started pulling again (no jerk).
    Taut,
    /// The load left the ground.
    LoadLiftOff,
    /// The load touched the ground.
    LoadTouchDown,
    /// The vehicle left the ground.
    VehicleLiftOff,
    /// The vehicle touched the ground.
    VehicleTouchDown,
    /// The load was let go.
    Release,
    /// The controller learnt that the load is gone (told, or noticing it).
    ReleaseNoticed,
    /// A rotor lost force (a `[[faults]]` of kind "rotor").
    RotorFailure,
    /// A cable snapped.
    CableSnap,
    /// A vehicle's rotors stopped.
    VehicleStop,
    /// A gust began.
    Gust,
    /// The controller learnt of a fault (told).
    FaultNoticed,
}

impl EventKind {
    /// The snake-case name used in logs and CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Slack => "slack",
            Self::Jerk => "jerk",
            Self::Taut => "taut",
            Self::LoadLiftOff => "load_lift_off",
            Self::LoadTouchDown => "load_touch_down",
            Self::VehicleLiftOff => "vehicle_lift_off",
            Self::VehicleTouchDown => "vehicle_touch_down",
            Self::Release => "release",
            Self::ReleaseNoticed => "release_noticed",
            Self::RotorFailure => "rotor_failure",
            Self::CableSnap => "cable_snap",
            Self::VehicleStop => "vehicle_stop",
            Self::Gust => "gust",
            Self::FaultNoticed => "fault_noticed",
        }
    }
}

/// One cable or ground event: time, kind, for a jerk its size, and in a team's run the vehicle
/// (or cable) it happened to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EventMessage {
    /// Simulation time, s: a jerk and a slack onset at their located instants inside the
    /// step, a ground contact interpolated within it, others at the step's end.
    pub t: f64,
    /// What happened.
    pub event: EventKind,
    /// Impulse along the cable, N·s (jerks; else 0).
    pub impulse: f64,
    /// Closing speed before the jerk, m/s (jerks; else 0).
    pub closing_speed: f64,
    /// In a team's run, the vehicle (and its cable) it happened to, by its index in the team's
    /// order (the log's metadata `team` names them); none for the load's events and in one
    /// vehicle's run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<usize>,
}

impl EventMessage {
    /// JSON Schema of the message.
    pub fn json_schema() -> &'static str {
        "{\"title\":\"slung.Event\",\"description\":\"Cable, ground and release events: SI units\",\"type\":\"object\",\"properties\":{\"t\":{\"type\":\"number\"},\"event\":{\"type\":\"string\",\"enum\":[\"slack\",\"jerk\",\"taut\",\"load_lift_off\",\"load_touch_down\",\"vehicle_lift_off\",\"vehicle_touch_down\",\"release\",\"release_noticed\"]},\"impulse\":{\"type\":\"number\"},\"closing_speed\":{\"type\":\"number\"},\"vehicle\":{\"type\":\"integer\",\"description\":\"a team's vehicle, by its index in the team's order\"}}}"
    }

    fn at(t: f64, event: EventKind, vehicle: Option<usize>) -> Self {
        Self { t, event, impulse: 0.0, closing_speed: 0.0, vehicle }
    }
}

/// What the slack-capable cables and the ground did over a run (a team's: any of its cables).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CableSummary {
    /// Times the cable went slack.
    pub slack_events: u32,
    /// Inelastic jerks of the hybrid cable.
    pub jerks: u32,
    /// Largest jerk impulse, N·s.
    pub peak_jerk_impulse: f64,
    /// Kinetic energy lost in jerks, J.
    pub jerk_energy_lost: f64,
    /// Time spent slack, s.
    pub slack_s: f64,
    /// Largest cable tension, N.
    pub peak_tension: f64,
    /// First time the load left the ground, s.
    pub lift_off_s: Option<f64>,
    /// Last time the load touched the ground, if it ended there, s.
    pub set_down_s: Option<f64>,
    /// Horizontal distance of the resting load from the target at the end, m.
    pub set_down_distance_to_target: Option<f64>,
}

/// Whether a vehicle's cable was slack and the vehicle rested on the ground at a step, and
/// its height (m) then.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct VehicleContacts {
    slack: bool,
    on_ground: bool,
    z: f64,
}

/// Every vehicle's contacts and whether the load rested on the ground at a step, and its
/// height (m) then.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Contacts {
    vehicles: [VehicleContacts; MAX_TEAM],
    load_on_ground: bool,
    load_z: f64,
}

/// Finds the events of each step by comparing it with the one before.
#[derive(Debug, Clone)]
pub struct EventDetector {
    ground: Option<GroundParams>,
    physics_dt: f64,
    previous: Option<Contacts>,
}

impl EventDetector {
    /// A detector for a run with this `ground` (if modelled) and physics step, s.
    pub fn new(ground: Option<GroundParams>, physics_dt: f64) -> Self {
        Self { ground, physics_dt, previous: None }
    }

    /// The events that step `r` brought, in time order.
    pub fn update(&mut self, r: &StepRecord<'_>) -> Vec<EventMessage> {
        let n = r.vehicles.len();
        // A team's events name their vehicle; one vehicle's need not.
        let who = |i: usize| (n > 1).then_some(i);
        let load = &r.load_position;
        let mut now = Contacts {
            vehicles: [VehicleContacts::default(); MAX_TEAM],
            load_on_ground: self.ground.as_ref().is_some_and(|g| load.z <= g.load_clearance),
            load_z: load.z,
        };
        for (contacts, vehicle) in now.vehicles.iter_mut().zip(r.vehicles) {
            *contacts = VehicleContacts {
                // A released load has no cable to go slack or taut.
                slack: vehicle.cable_slack() && !vehicle.load_released,
                on_ground: self.ground.as_ref().is_some_and(|g| vehicle.position.z <= g.vehicle_clearance),
                z: vehicle.position.z,
            };
        }
        let step_start = r.time - self.physics_dt;
        let jerk_time = |i: usize| r.cables[i].jerk.map(|j| step_start + j.time_in_step);
        let slack_time = |i: usize| r.cables[i].slack_onset.map(|s| step_start + s);
        // Where in the step a height crossed `level`, by linear interpolation (to O(dt²)); not
        // before a jerk in the step (which lifts the load) nor after a slack onset (which a
        // touch-down causes), so that times keep cause before effect.
        let crossed = |before: f64, after: f64, level: f64, cables: std::ops::Range<usize>| {
            let fraction = if before == after { 1.0 } else { ((before - level) / (before - after)).clamp(0.0, 1.0) };
            let mut t = step_start + self.physics_dt * fraction;
            for i in cables {
                t = jerk_time(i).map_or(t, |j| t.max(j));
                t = slack_time(i).map_or(t, |s| t.min(s));
            }
            t
        };
        let mut events = Vec::new();
        // Both at the start of the step, where they happen.
        if r.released {
            events.push(EventMessage::at(r.time, EventKind::Release, None));
        }
        for (i, _) in r.release_noticed.iter().enumerate().filter(|(_, noticed)| **noticed) {
            events.push(EventMessage::at(r.time, EventKind::ReleaseNoticed, who(i)));
        }
        for struck in r.faults_struck {
            let kind = match struck.fault.kind {
                FaultKind::Rotor { .. } => EventKind::RotorFailure,
                FaultKind::CableSnap { .. } => EventKind::CableSnap,
                FaultKind::VehicleStop { .. } => EventKind::VehicleStop,
                FaultKind::Gust { .. } => EventKind::Gust,
            };
            let vehicle = struck.fault.kind.vehicle().and_then(who);
            events.push(EventMessage::at(r.time, kind, vehicle));
            if struck.fault.told {
                events.push(EventMessage::at(r.time, EventKind::FaultNoticed, vehicle));
            }
        }
        for noticed in r.faults_noticed {
            events.push(EventMessage::at(r.time, EventKind::FaultNoticed, noticed.vehicle().and_then(who)));
        }
        for (i, cable) in r.cables.iter().enumerate() {
            if let Some(j) = cable.jerk {
                events.push(EventMessage {
                    t: step_start + j.time_in_step,
                    event: EventKind::Jerk,
                    impulse: j.impulse,
                    closing_speed: j.closing_speed,
                    vehicle: who(i),
                });
            }
        }
        if let Some(was) = self.previous {
            // The ground first: a load that touches down makes the cable go slack.
            if let Some(g) = &self.ground {
                for i in 0..n {
                    let (was, now) = (was.vehicles[i], now.vehicles[i]);
                    if was.on_ground != now.on_ground {
                        let kind = if now.on_ground { EventKind::VehicleTouchDown } else { EventKind::VehicleLiftOff };
                        events.push(EventMessage::at(
                            crossed(was.z, now.z, g.vehicle_clearance, i..i + 1),
                            kind,
                            who(i),
                        ));
                    }
                }
                if was.load_on_ground != now.load_on_ground {
                    let kind = if now.load_on_ground { EventKind::LoadTouchDown } else { EventKind::LoadLiftOff };
                    events.push(EventMessage::at(crossed(was.load_z, now.load_z, g.load_clearance, 0..n), kind, None));
                }
            }
            for (i, vehicle) in r.vehicles.iter().enumerate() {
                let (was, now) = (was.vehicles[i], now.vehicles[i]);
                // At its located instant when the model found it (also after a jerk in the same
                // step, when the cable ends the step slack as it began it).
                if let Some(t) = slack_time(i) {
                    events.push(EventMessage::at(t, EventKind::Slack, who(i)));
                } else if now.slack && !was.slack {
                    events.push(EventMessage::at(r.time, EventKind::Slack, who(i)));
                } else if !now.slack && was.slack && r.cables[i].jerk.is_none() && !vehicle.load_released {
                    events.push(EventMessage::at(r.time, EventKind::Taut, who(i)));
                }
            }
        }
        self.previous = Some(now);
        // Located inside the step, the events may come in any order (a slack onset before a
        // jerk; a jerk before the lift-off it causes). Equal times keep the order above.
        events.sort_by(|a, b| a.t.total_cmp(&b.t));
        events
    }

    /// Whether the load rested on the ground at the last step.
    pub fn load_on_ground(&self) -> bool {
        self.previous.is_some_and(|c| c.load_on_ground)
    }
}

/// Observer that sums up the cable and ground events of a run for its summary.
#[derive(Debug, Clone)]
pub struct CableEvents {
    detector: EventDetector,
    summary: CableSummary,
    load_xy: Vector2<f64>,
}

impl CableEvents {
    /// Events of a run over this `ground` (if modelled), with physics step `physics_dt` (s).
    pub fn new(ground: Option<GroundParams>, physics_dt: f64) -> Self {
        Self {
            detector: EventDetector::new(ground, physics_dt),
            summary: CableSummary::default(),
            load_xy: Vector2::zeros(),
        }
    }

    /// Whether the load rested on the ground at the last step.
    pub fn load_on_ground(&self) -> bool {
        self.detector.load_on_ground()
    }

    /// Where the load was at the last step, horizontally, m.
    pub fn load_xy(&self) -> Vector2<f64> {
        self.load_xy
    }

    /// The summary so far; `target` (x, y, m) gives the set-down distance.
    pub fn summary(&self, target: Option<Vector2<f64>>) -> CableSummary {
        let mut summary = self.summary;
        let on_ground = self.load_on_ground();
        if !on_ground {
            summary.set_down_s = None;
        }
        summary.set_down_distance_to_target = target.filter(|_| on_ground).map(|t| (self.load_xy - t).norm());
        summary
    }
}

impl Observer for CableEvents {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        let s = &mut self.summary;
        for j in r.cables.iter().filter_map(|c| c.jerk) {
            s.jerks += 1;
            s.peak_jerk_impulse = s.peak_jerk_impulse.max(j.impulse);
            s.jerk_energy_lost += j.energy_lost;
        }
        for event in self.detector.update(r) {
            match event.event {
                EventKind::LoadLiftOff => {
                    s.lift_off_s.get_or_insert(event.t);
                }
                EventKind::LoadTouchDown => s.set_down_s = Some(event.t),
                EventKind::Slack => s.slack_events += 1,
                EventKind::Jerk
                | EventKind::Taut
                | EventKind::VehicleLiftOff
                | EventKind::VehicleTouchDown
                | EventKind::Release
                | EventKind::ReleaseNoticed
                | EventKind::RotorFailure
                | EventKind::CableSnap
                | EventKind::VehicleStop
                | EventKind::Gust
                | EventKind::FaultNoticed => {}
            }
        }
        if r.vehicles.iter().any(|v| v.cable_slack()) {
            s.slack_s += self.detector.physics_dt;
        }
        for &tension in r.tensions {
            s.peak_tension = s.peak_tension.max(tension);
        }
        self.load_xy = r.load_position.xy();
        ControlFlow::Continue(())
    }
}
