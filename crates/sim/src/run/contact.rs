//! The contact stop: the observer that ends a run when vehicle, load or cable touches an
//! obstacle or the ground, or when the vehicle crashes onto a modelled ground.

use std::ops::ControlFlow;
use std::sync::Arc;

use slung_avoidance::{Body, BodyGeometry, ClearanceMonitor, Clearances, Contact, Forest, Touched};
use slung_control::{Observer, StepRecord};
use slung_dynamics::GroundParams;

/// Obstacles farther than this from every body are not measured by the monitor, m.
pub const MONITOR_RANGE: f64 = 5.0;

/// With a modelled ground, a vehicle meeting it faster than this has crashed rather than
/// landed, m/s (a firm landing of a small quadrotor is well under it).
pub const HARD_LANDING_SPEED: f64 = 1.0;

/// Watches the clearances of vehicle, load and cable and stops the run at the first contact.
pub struct ContactStop {
    forest: Arc<Forest>,
    monitor: ClearanceMonitor,
    ground: Option<GroundParams>,
    cable_length: f64,
    contact: Option<Contact>,
    /// The swing of the cable from the vertical at the first contact, rad.
    swing_at_contact: Option<f64>,
}

impl ContactStop {
    /// A stop for bodies of size `bodies` among `forest`, over `ground` if modelled, with the
    /// load `cable_length` m below the vehicle.
    pub fn new(forest: Arc<Forest>, bodies: BodyGeometry, ground: Option<GroundParams>, cable_length: f64) -> Self {
        let monitor = ClearanceMonitor::new(bodies, MONITOR_RANGE);
        let monitor = if ground.is_some() { monitor.with_ground_contact() } else { monitor };
        Self { forest, monitor, ground, cable_length, contact: None, swing_at_contact: None }
    }

    /// The contact that stopped the run, if any.
    pub fn contact(&self) -> Option<Contact> {
        self.contact
    }

    /// The swing of the cable from the vertical when the run stopped at a contact, rad.
    pub fn swing_at_contact(&self) -> Option<f64> {
        self.swing_at_contact
    }

    /// The smallest clearances seen so far, m.
    pub fn minimum(&self) -> Clearances {
        self.monitor.minimum()
    }
}

impl Observer for ContactStop {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        let s = r.state;
        if r.released {
            self.monitor.drop_cable();
        }
        let load = s.load_position(self.cable_length);
        if let Some(contact) = self.monitor.update(&self.forest, r.time, &s.position, &load) {
            self.contact = Some(contact);
            self.swing_at_contact = Some(s.swing_angle());
            let what = match contact.touched {
                Touched::Obstacle(i) => format!("obstacle {i}"),
                Touched::Ground => "the ground".into(),
            };
            return ControlFlow::Break(
                format!("{:?} touched {what} at t = {:.3} s", contact.body, contact.time).to_lowercase(),
            );
        }
        if let Some(ground) = &self.ground
            && s.position.z <= ground.vehicle_clearance
            && -s.velocity.z > HARD_LANDING_SPEED
        {
            self.contact = Some(Contact { time: r.time, body: Body::Vehicle, touched: Touched::Ground });
            self.swing_at_contact = Some(s.swing_angle());
            return ControlFlow::Break(format!(
                "vehicle hit the ground at {:.2} m/s (more than {HARD_LANDING_SPEED} m/s) at t = {:.3} s",
                -s.velocity.z, r.time
            ));
        }
        ControlFlow::Continue(())
    }
}
