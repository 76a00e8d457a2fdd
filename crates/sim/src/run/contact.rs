//! The contact stop: the observer that ends a run when a vehicle, the load or a cable touches
//! an obstacle or the ground, when a vehicle crashes onto a modelled ground, or when two of a
//! team's vehicles touch (their centres closer than two `bodies.vehicle_radius`).

use std::ops::ControlFlow;
use std::sync::Arc;

use slung_avoidance::{Body, BodyGeometry, ClearanceMonitor, Clearances, Contact, Forest, Touched};
use slung_control::{FaultKind, Observer, StepRecord, StruckFault};
use slung_dynamics::GroundParams;

use crate::run::metrics::load_swing;
use crate::run::summary::{ClearanceSummary, ContactSummary};

/// Obstacles farther than this from every body are not measured by the monitor, m.
pub const MONITOR_RANGE: f64 = 5.0;

/// With a modelled ground, a vehicle meeting it faster than this has crashed rather than
/// landed, m/s (a firm landing of a small quadrotor is well under it).
pub const HARD_LANDING_SPEED: f64 = 1.0;

/// Watches the clearances of every vehicle, its cable and the load, and the distances between
/// vehicles, and stops the run at the first contact.
pub struct ContactStop {
    forest: Arc<Forest>,
    /// One per vehicle: it and its cable; the first also the load, once for all.
    monitors: Vec<ClearanceMonitor>,
    ground: Option<GroundParams>,
    vehicle_radius: f64,
    /// The vehicles' names, for a team's messages (empty for one vehicle).
    names: Vec<String>,
    contact: Option<Contact>,
    /// The load's swing at the first contact, rad.
    swing_at_contact: Option<f64>,
    /// The smallest squared distance between two vehicles' centres so far, m², and the pair
    /// (squared: no square root per pair and step).
    closest: Option<(f64, usize, usize)>,
    /// The vehicles lost to a fault (bit i: vehicle i's rotors stopped, or its controller gave
    /// it up): what they and their cables meet from then on is the fault's doing, reported
    /// with it, no contact of the run.
    lost: u8,
}

/// One clearance monitor per vehicle (its body and cable), the first also of the load: the
/// load is one body, measured once.
pub(crate) fn vehicle_monitors(bodies: BodyGeometry, vehicles: usize) -> Vec<ClearanceMonitor> {
    (0..vehicles)
        .map(|i| {
            let monitor = ClearanceMonitor::new(bodies, MONITOR_RANGE);
            if i == 0 { monitor } else { monitor.without_load() }
        })
        .collect()
}

impl ContactStop {
    /// A stop for bodies of size `bodies` among `forest`, over `ground` if modelled, for the
    /// vehicles `names` (empty: one vehicle).
    pub fn new(forest: Arc<Forest>, bodies: BodyGeometry, ground: Option<GroundParams>, names: &[String]) -> Self {
        let mut monitors = vehicle_monitors(bodies, names.len().max(1));
        if ground.is_some() {
            monitors = monitors.into_iter().map(ClearanceMonitor::with_ground_contact).collect();
        }
        Self {
            forest,
            monitors,
            ground,
            vehicle_radius: bodies.vehicle_radius,
            names: names.to_vec(),
            contact: None,
            swing_at_contact: None,
            closest: None,
            lost: 0,
        }
    }

    /// The contact that stopped the run, if any.
    pub fn contact(&self) -> Option<Contact> {
        self.contact
    }

    /// The smallest clearances seen so far, m (of any vehicle, cable, and the load).
    pub fn minimum(&self) -> Clearances {
        let mut monitors = self.monitors.iter().map(ClearanceMonitor::minimum);
        let first = monitors.next().unwrap_or_else(Clearances::unbounded);
        monitors.fold(first, |a, b| a.min(&b))
    }

    /// The summary's clearance section.
    pub fn clearance_summary(&self) -> ClearanceSummary {
        let min = self.minimum();
        let finite = |v: f64| v.is_finite().then_some(v);
        ClearanceSummary {
            min_clearance_vehicle: finite(min.vehicle),
            min_clearance_load: finite(min.load),
            min_clearance_cable: finite(min.cable),
            min_clearance_load_ground: finite(min.load_ground),
        }
    }

    /// The summary's contact section.
    pub fn contact_summary(&self) -> ContactSummary {
        ContactSummary { first_contact: self.contact, swing_at_contact_deg: self.swing_at_contact.map(f64::to_degrees) }
    }

    /// The smallest distance between two vehicles' centres so far (m) and the pair, by their
    /// index in the team's order (none for one vehicle).
    pub fn closest_vehicles(&self) -> Option<(f64, usize, usize)> {
        self.closest.map(|(squared, i, j)| (squared.sqrt(), i, j))
    }

    /// How vehicle `i`'s `body` is named in a message: one vehicle's body by its kind, a
    /// team's with its vehicle's name.
    fn body_name(&self, body: Body, i: usize) -> String {
        match (self.names.get(i), body) {
            (None, body) => format!("{body:?}").to_lowercase(),
            (Some(_), Body::Load) => "the load".into(),
            (Some(name), Body::Vehicle) => format!("vehicle `{name}`"),
            (Some(name), Body::Cable) => format!("the cable of `{name}`"),
        }
    }

    fn stop(&mut self, contact: Contact, r: &StepRecord<'_>, reason: String) -> ControlFlow<String> {
        self.contact = Some(contact);
        self.swing_at_contact = Some(load_swing(r));
        ControlFlow::Break(reason)
    }

    /// What the faults that struck change in the watch: a snapped cable is no longer measured,
    /// nor is a stopped vehicle or its cable.
    #[cold]
    fn strike(&mut self, struck: &[StruckFault]) {
        for s in struck {
            match s.fault.kind {
                FaultKind::CableSnap { vehicle } => self.monitors.get_mut(vehicle).map(ClearanceMonitor::drop_cable),
                FaultKind::VehicleStop { vehicle } => {
                    self.lose(vehicle);
                    None
                }
                FaultKind::Rotor { .. } | FaultKind::Gust { .. } => None,
            };
        }
    }

    /// Vehicle `i` is lost to a fault (stopped, or given up by its controller): it and its
    /// cable are watched no more.
    #[cold]
    fn lose(&mut self, i: usize) {
        self.lost |= 1 << i;
        if let Some(monitor) = self.monitors.get_mut(i) {
            monitor.drop_vehicle();
        }
    }

    /// Stops the run at vehicle `i`'s monitor's `contact`.
    #[cold]
    fn obstacle_contact(&mut self, contact: Contact, i: usize, r: &StepRecord<'_>) -> ControlFlow<String> {
        let what = match contact.touched {
            Touched::Obstacle(o) => format!("obstacle {o}"),
            Touched::Ground => "the ground".into(),
            Touched::Vehicle(j) => format!("vehicle {j}"),
        };
        let body = self.body_name(contact.body, i);
        let mut reason = format!("{body} touched {what} at t = {:.3} s", contact.time);
        if self.names.is_empty() {
            reason = reason.to_lowercase();
        }
        let contact = Contact { vehicle: (!self.names.is_empty()).then_some(i), ..contact };
        self.stop(contact, r, reason)
    }

    /// Stops the run at vehicle `i`'s hard landing.
    #[cold]
    fn hard_landing(&mut self, i: usize, r: &StepRecord<'_>) -> ControlFlow<String> {
        let contact = Contact {
            time: r.time,
            body: Body::Vehicle,
            touched: Touched::Ground,
            vehicle: (!self.names.is_empty()).then_some(i),
        };
        let reason = format!(
            "{} hit the ground at {:.2} m/s (more than {HARD_LANDING_SPEED} m/s) at t = {:.3} s",
            self.body_name(Body::Vehicle, i),
            -r.vehicles[i].velocity.z,
            r.time
        );
        self.stop(contact, r, reason)
    }

    /// A team's vehicles: the closest two so far, and a stop if they touch.
    #[inline(never)]
    fn between_vehicles(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        for (i, a) in r.vehicles.iter().enumerate() {
            for (j, b) in r.vehicles.iter().enumerate().skip(i + 1) {
                let squared = (a.position - b.position).norm_squared();
                if self.closest.is_none_or(|(d, _, _)| squared < d) {
                    self.closest = Some((squared, i, j));
                }
            }
        }
        let touching = 2.0 * self.vehicle_radius;
        match self.closest {
            Some((squared, i, j)) if squared < touching * touching => {
                let distance = squared.sqrt();
                let contact =
                    Contact { time: r.time, body: Body::Vehicle, touched: Touched::Vehicle(j), vehicle: Some(i) };
                let reason = format!(
                    "vehicles `{}` and `{}` touched at t = {:.3} s ({distance:.3} m apart, bodies.vehicle_radius = {} m)",
                    self.names[i], self.names[j], r.time, self.vehicle_radius
                );
                self.stop(contact, r, reason)
            }
            _ => ControlFlow::Continue(()),
        }
    }
}

impl Observer for ContactStop {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        if r.released {
            self.monitors.iter_mut().for_each(ClearanceMonitor::drop_cable);
        }
        if !r.faults_struck.is_empty() {
            self.strike(r.faults_struck);
        }
        for &vehicle in r.vehicles_given_up {
            self.lose(vehicle);
        }
        let lost = self.lost;
        for (i, (monitor, vehicle)) in self.monitors.iter_mut().zip(r.vehicles).enumerate() {
            // A lost vehicle's monitor measures the load alone, if it does (`drop_vehicle`).
            let position = if lost & (1 << i) == 0 {
                &vehicle.position
            } else if monitor.measures() {
                &r.load_position
            } else {
                continue;
            };
            if let Some(contact) = monitor.update(&self.forest, r.time, position, &r.load_position) {
                return self.obstacle_contact(contact, i, r);
            }
        }
        if let Some(ground) = &self.ground {
            let clearance = ground.vehicle_clearance;
            let hard = r.vehicles.iter().enumerate().position(|(i, v)| {
                lost & (1 << i) == 0 && v.position.z <= clearance && -v.velocity.z > HARD_LANDING_SPEED
            });
            if let Some(i) = hard {
                return self.hard_landing(i, r);
            }
        }
        if r.vehicles.len() > 1 {
            return self.between_vehicles(r);
        }
        ControlFlow::Continue(())
    }
}
