//! Clearance and collision monitoring of the vehicle (a sphere), the load (a sphere) and the
//! cable (a segment) against every nearby obstacle and the ground (z = 0).

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::Forest;

/// Sizes of the bodies that must not touch anything.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyGeometry {
    /// Radius of the sphere enclosing the vehicle, m (AR.Drone 2.0 with indoor hull:
    /// 0.52 m across, so 0.26 m).
    pub vehicle_radius: f64,
    /// Radius of the load, m (the paper's polystyrene sphere, about 0.05 m).
    pub load_radius: f64,
}

impl Default for BodyGeometry {
    fn default() -> Self {
        Self { vehicle_radius: 0.26, load_radius: 0.05 }
    }
}

/// Which body touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Body {
    /// The quadrotor, a sphere of `vehicle_radius` around its centre of mass.
    Vehicle,
    /// The load, a sphere of `load_radius`.
    Load,
    /// The cable, the segment from the vehicle to the load.
    Cable,
}

/// What was touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Touched {
    /// An obstacle, by its index in the scenario.
    Obstacle(usize),
    /// The ground plane.
    Ground,
    /// Another vehicle of a team, by its index in the team's order.
    Vehicle(usize),
}

/// The first contact of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Simulation time, s.
    pub time: f64,
    /// Which body.
    pub body: Body,
    /// With what.
    pub touched: Touched,
    /// Whose body, in a team: the vehicle's index in the team's order (the load is the team's;
    /// none for one vehicle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<usize>,
}

/// Clearances at one instant, m (∞ where nothing is within the monitor's range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearances {
    /// Vehicle sphere to the nearest obstacle.
    pub vehicle: f64,
    /// Load sphere to the nearest obstacle.
    pub load: f64,
    /// Cable segment to the nearest obstacle.
    pub cable: f64,
    /// Vehicle sphere to the ground.
    pub vehicle_ground: f64,
    /// Load sphere to the ground.
    pub load_ground: f64,
}

impl Clearances {
    /// No obstacle and no ground within range: every clearance +∞.
    pub fn unbounded() -> Self {
        Self {
            vehicle: f64::INFINITY,
            load: f64::INFINITY,
            cable: f64::INFINITY,
            vehicle_ground: f64::INFINITY,
            load_ground: f64::INFINITY,
        }
    }

    /// Each clearance the smaller of the two.
    pub fn min(&self, other: &Self) -> Self {
        Self {
            vehicle: self.vehicle.min(other.vehicle),
            load: self.load.min(other.load),
            cable: self.cable.min(other.cable),
            vehicle_ground: self.vehicle_ground.min(other.vehicle_ground),
            load_ground: self.load_ground.min(other.load_ground),
        }
    }
}

/// Travel of the vehicle, m, between two spatial queries of the monitor for nearby obstacles.
const NEAR_MARGIN: f64 = 1.0;

/// Kept off every margin of a quiet stretch, m: far above the rounding of the bounds it stands
/// for (positions of 10³ m round at 10⁻¹³ m), so a skipped step is one the full pass would
/// also have skipped.
const QUIET_GUARD: f64 = 1e-9;

/// Where a step found no obstacle that could matter, and by how much: until vehicle and load
/// have moved enough to use that up, no obstacle can matter and the monitor does no per-obstacle
/// work (see [`ClearanceMonitor::clearances`]).
#[derive(Debug, Clone, Copy)]
struct Quiet {
    vehicle: Vector3<f64>,
    load: Vector3<f64>,
    /// The smallest margin of any skip condition over the nearby obstacles, m.
    margin: f64,
}

/// Watches clearances over a run; call [`ClearanceMonitor::update`] at every physics step.
#[derive(Debug, Clone)]
pub struct ClearanceMonitor {
    geometry: BodyGeometry,
    /// Obstacles farther than this from the vehicle (plus the cable length) are not measured, m.
    range: f64,
    minimum: Clearances,
    first_contact: Option<Contact>,
    /// Obstacles within `near_reach` m of `near_anchor` (x–y), a superset of those within
    /// reach of the bodies while the vehicle stays near the anchor: the spatial query then
    /// runs once per [`NEAR_MARGIN`] of travel rather than at every step.
    near: Vec<usize>,
    near_anchor: Vector2<f64>,
    near_reach: f64,
    /// Whether the ground is a modelled contact (touching it is then no collision).
    ground_is_modelled: bool,
    /// Set by a step at which every nearby obstacle was skipped.
    quiet: Option<Quiet>,
    /// Whether a cable joins vehicle and load (not once the load is let go).
    cable: bool,
    /// Whether this monitor measures the load (not when another one does).
    load: bool,
    /// Whether it measures the vehicle (not once the vehicle is lost to a fault).
    vehicle: bool,
}

impl ClearanceMonitor {
    /// A monitor for bodies of `geometry`, measuring obstacles within `range` m.
    pub fn new(geometry: BodyGeometry, range: f64) -> Self {
        Self {
            geometry,
            range,
            minimum: Clearances::unbounded(),
            first_contact: None,
            near: Vec::new(),
            near_anchor: Vector2::zeros(),
            near_reach: f64::NEG_INFINITY,
            ground_is_modelled: false,
            quiet: None,
            cable: true,
            load: true,
            vehicle: true,
        }
    }

    /// The same monitor of the vehicle and its cable only, another measuring the load: a
    /// team's vehicles share one load, which one monitor measures for all. Its load clearances
    /// stay ∞ and the load is never its contact.
    pub fn without_load(mut self) -> Self {
        self.load = false;
        self
    }

    /// From now on no cable joins vehicle and load (the load has been let go): the cable is
    /// no longer measured, and what the bodies pass between is no contact.
    pub fn drop_cable(&mut self) {
        self.cable = false;
    }

    /// From now on the vehicle is lost to a fault (its rotors stopped): neither it nor its
    /// cable is measured, what it meets being the fault's doing; the load still is, by the
    /// monitor that measures it. Pass the load's position as the vehicle's from then on.
    pub fn drop_vehicle(&mut self) {
        self.vehicle = false;
        self.cable = false;
        // A vehicle of radius −∞ is infinitely far from everything: every bound on it is +∞
        // and its exact distance is never needed, with no test in the loop over obstacles.
        self.geometry.vehicle_radius = f64::NEG_INFINITY;
    }

    /// Whether it still measures anything (a lost vehicle's monitor without the load does not).
    pub fn measures(&self) -> bool {
        self.vehicle || self.load
    }

    /// The same monitor for a run whose model has a ground contact: bodies may rest on the
    /// ground, so touching it is not reported (obstacles still are).
    pub fn with_ground_contact(mut self) -> Self {
        self.ground_is_modelled = true;
        self
    }

    /// Clearances now and the first body found touching an obstacle (with the obstacle's index
    /// in the scenario). Without recording them; but values that cannot beat the minimum
    /// recorded so far may be lower bounds rather than exact distances. A monitor that never
    /// records (no [`ClearanceMonitor::update`]) gives the exact distances: a bound only skips
    /// an obstacle that cannot be nearer than one already measured.
    pub fn clearances(
        &mut self,
        forest: &Forest,
        vehicle: &Vector3<f64>,
        load: &Vector3<f64>,
    ) -> (Clearances, Option<(Body, usize)>) {
        let g = self.geometry;
        let mut now = Clearances {
            vehicle_ground: vehicle.z - g.vehicle_radius,
            load_ground: if self.load { load.z - g.load_radius } else { f64::INFINITY },
            ..Clearances::unbounded()
        };
        // Every skip condition below compares a horizontal gap with a floor or a reach. Moving
        // the vehicle by a and the load by b shrinks each gap, and grows each reach, by at
        // most 2a + b (the cable's spread changes by at most a + b), and the floors (run
        // minima) only fall: while 2a + b stays under the margin of a step that skipped
        // everything, every obstacle would be skipped again.
        if let Some(q) = self.quiet {
            let moved = 2.0 * (vehicle - q.vehicle).norm() + (load - q.load).norm();
            if moved < q.margin {
                return (now, None);
            }
            self.quiet = None;
        }
        let reach = (load - vehicle).norm() + g.vehicle_radius.max(g.load_radius) + self.range;
        // Every obstacle within `reach` of the vehicle now is within `near_reach` of the anchor
        // while the vehicle has moved less than the difference (triangle inequality).
        let mut anchor_gap = (vehicle.xy() - self.near_anchor).norm() + reach;
        if anchor_gap > self.near_reach {
            self.near_anchor = vehicle.xy();
            self.near_reach = reach + NEAR_MARGIN;
            forest.near(&self.near_anchor, self.near_reach, &mut self.near);
            anchor_gap = reach;
        }
        // The smallest margin of the skip conditions, the spatial query's first (it must not
        // be due): −∞ once an obstacle is measured.
        let mut margin = self.near_reach - anchor_gap;
        let mut touching = None;
        let floor = self.minimum;
        let spread = (load.xy() - vehicle.xy()).norm();
        for &i in &self.near {
            let o = &forest.obstacles()[i];
            let footprint = o.footprint_radius();
            let vehicle_gap = (vehicle.xy() - o.centre()).norm() - footprint;
            if vehicle_gap >= reach {
                // In the cached superset but out of range now: as if not queried.
                margin = margin.min(vehicle_gap - reach);
                continue;
            }
            // The whole system lies within `spread` of the vehicle horizontally: when no body
            // can come nearer than its run minimum (nor touch), the obstacle changes nothing.
            let vehicle_bound = vehicle_gap - g.vehicle_radius;
            let cable_bound = vehicle_gap - spread;
            let load_bound = cable_bound - g.load_radius;
            // Without a cable, or without the load, its floor is no condition (+∞ of margin),
            // nor is the load's touching.
            let cable_margin = if self.cable { cable_bound - floor.cable } else { f64::INFINITY };
            let (load_margin, load_touch) =
                if self.load { (load_bound - floor.load, load_bound) } else { (f64::INFINITY, f64::INFINITY) };
            if vehicle_bound >= floor.vehicle
                && load_margin >= 0.0
                && cable_margin >= 0.0
                && vehicle_bound.min(load_touch) > 0.0
            {
                margin = margin
                    .min(vehicle_bound - floor.vehicle)
                    .min(load_margin)
                    .min(cable_margin)
                    .min(vehicle_bound.min(load_touch));
                continue;
            }
            margin = f64::NEG_INFINITY;
            // The horizontal gap to the obstacle's enclosing circle bounds every 3-D distance from
            // below: when it cannot beat the run's minimum (and so cannot be a contact either),
            // the exact distance is not needed.
            let gap = |p: &Vector3<f64>| (p.xy() - o.centre()).norm() - footprint;
            let segment_gap = {
                let (a, b) = (vehicle.xy(), load.xy());
                let ab = b - a;
                let s = ((o.centre() - a).dot(&ab) / ab.norm_squared().max(1e-300)).clamp(0.0, 1.0);
                (a + ab * s - o.centre()).norm() - footprint
            };
            let exact_or_bound =
                |bound: f64, best: f64, exact: &dyn Fn() -> f64| if bound < best { exact() } else { bound };
            let v = exact_or_bound(vehicle_bound, floor.vehicle.min(now.vehicle), &|| {
                forest.distance_to_sphere(i, vehicle, g.vehicle_radius)
            });
            let l = if self.load {
                exact_or_bound(gap(load) - g.load_radius, floor.load.min(now.load), &|| {
                    forest.distance_to_sphere(i, load, g.load_radius)
                })
            } else {
                f64::INFINITY
            };
            let c = if self.cable {
                exact_or_bound(segment_gap, floor.cable.min(now.cable), &|| {
                    forest.distance_to_segment(i, vehicle, load)
                })
            } else {
                f64::INFINITY
            };
            now.vehicle = now.vehicle.min(v);
            now.load = now.load.min(l);
            now.cable = now.cable.min(c);
            if touching.is_none() {
                let original = forest.original_index(i);
                touching = if v <= 0.0 {
                    Some((Body::Vehicle, original))
                } else if l <= 0.0 {
                    Some((Body::Load, original))
                } else if c <= 0.0 {
                    Some((Body::Cable, original))
                } else {
                    None
                };
            }
        }
        if margin - QUIET_GUARD > 0.0 {
            self.quiet = Some(Quiet { vehicle: *vehicle, load: *load, margin: margin - QUIET_GUARD });
        }
        (now, touching)
    }

    /// Records the clearances at time `t`; returns the first contact when it happens now.
    pub fn update(&mut self, forest: &Forest, t: f64, vehicle: &Vector3<f64>, load: &Vector3<f64>) -> Option<Contact> {
        let (now, touching) = self.clearances(forest, vehicle, load);
        self.minimum = self.minimum.min(&now);
        if self.first_contact.is_some() {
            return None;
        }
        let contact = if let Some((body, index)) = touching {
            Some(Contact { time: t, body, touched: Touched::Obstacle(index), vehicle: None })
        } else if self.ground_is_modelled {
            None
        } else if now.vehicle_ground <= 0.0 {
            Some(Contact { time: t, body: Body::Vehicle, touched: Touched::Ground, vehicle: None })
        } else if now.load_ground <= 0.0 {
            Some(Contact { time: t, body: Body::Load, touched: Touched::Ground, vehicle: None })
        } else {
            None
        };
        self.first_contact = contact;
        contact
    }

    /// Smallest clearances seen so far.
    pub fn minimum(&self) -> Clearances {
        self.minimum
    }

    /// The first contact, if any.
    pub fn first_contact(&self) -> Option<Contact> {
        self.first_contact
    }
}
