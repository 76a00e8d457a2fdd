//! Why a run touched a trunk: the local geometry at its first contact, classified so that
//! failures can be counted by cause (issue #17). The classes are tested in order, and the
//! first that holds names the case:
//! 1. **behind**: the touched obstacle is behind the vehicle's direction of travel at contact,
//!    so the vehicle moved sideways or back into it (typically returning to the line after
//!    passing it);
//! 2. **narrow gap**: another obstacle stands within [`NARROW_GAP`] of the touched one
//!    (surface to surface, less than the vehicle's width with a margin) and the vehicle is
//!    between them;
//! 3. **wall**: at least [`WALL_COUNT`] obstacles stand in the [`WALL_AHEAD`] m ahead of the
//!    vehicle within [`WALL_HALF_WIDTH`] m of its path, the touched one included;
//! 4. **late**: the touched obstacle came within the field's sensing range less than
//!    [`LATE_S`] s before the contact;
//! 5. **other**.
//!
//! The thresholds are choices, stated here and in `docs/avoidance.md`; the tests build one
//! case of each.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use slung_avoidance::{Body, Obstacle, Touched};

use crate::error::SimError;
use crate::scenario::Scenario;

/// Surface-to-surface gap below which two obstacles make a narrow gap: the vehicle's width
/// (2 × 0.26 m) and 0.1 m, m.
pub const NARROW_GAP: f64 = 0.62;
/// How far ahead a wall is looked for, m.
pub const WALL_AHEAD: f64 = 2.5;
/// How far either side of the path a wall is looked for, m.
pub const WALL_HALF_WIDTH: f64 = 1.5;
/// Obstacles that make a wall.
pub const WALL_COUNT: usize = 3;
/// A trunk sensed less than this long before the contact was sensed late, s.
pub const LATE_S: f64 = 1.0;

/// The class of a contact's local geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// The obstacle was behind the vehicle's direction of travel.
    Behind,
    /// The vehicle was between two obstacles closer than its width.
    NarrowGap,
    /// Many obstacles stood ahead across the path.
    Wall,
    /// The obstacle was sensed less than [`LATE_S`] before the contact.
    Late,
    /// None of the above.
    Other,
}

/// A run's first contact with an obstacle and its class.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactCase {
    /// When, s.
    pub time: f64,
    /// Which body touched.
    pub body: Body,
    /// The obstacle, by its index in the scenario.
    pub obstacle: usize,
    /// The swing of the cable from the vertical then, degrees.
    pub swing_deg: f64,
    /// The class of the local geometry.
    pub kind: ContactKind,
}

/// The vehicle at one logged instant: time (s), horizontal position (m) and velocity (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulation time, s.
    pub t: f64,
    /// Horizontal position, m.
    pub position: Vector2<f64>,
    /// Horizontal velocity, m/s.
    pub velocity: Vector2<f64>,
}

/// The class of a contact with `obstacles[index]` at `time` (s), from the vehicle's `samples`
/// up to it (the last one at the contact), for a field that senses obstacles within
/// `sensing_range` m.
pub fn classify(
    obstacles: &[Obstacle],
    index: usize,
    sensing_range: f64,
    samples: &[Sample],
    time: f64,
) -> ContactKind {
    let Some(last) = samples.last() else { return ContactKind::Other };
    let touched = &obstacles[index];
    let heading = if last.velocity.norm() > 1e-6 { last.velocity.normalize() } else { Vector2::x() };
    let left = Vector2::new(-heading.y, heading.x);
    let to = |centre: Vector2<f64>| centre - last.position;
    if to(touched.centre()).dot(&heading) < 0.0 {
        return ContactKind::Behind;
    }
    let gap = |other: &Obstacle| {
        (other.centre() - touched.centre()).norm() - other.footprint_radius() - touched.footprint_radius()
    };
    let between = obstacles
        .iter()
        .enumerate()
        .any(|(j, other)| j != index && gap(other) < NARROW_GAP && to(other.centre()).dot(&to(touched.centre())) < 0.0);
    if between {
        return ContactKind::NarrowGap;
    }
    let ahead = obstacles
        .iter()
        .filter(|o| {
            let d = to(o.centre());
            let along = d.dot(&heading);
            along > -o.footprint_radius() && along <= WALL_AHEAD && d.dot(&left).abs() <= WALL_HALF_WIDTH
        })
        .count();
    if ahead >= WALL_COUNT {
        return ContactKind::Wall;
    }
    let sensed =
        samples.iter().find(|s| (s.position - touched.centre()).norm() - touched.footprint_radius() <= sensing_range);
    match sensed {
        Some(s) if time - s.t < LATE_S => ContactKind::Late,
        _ => ContactKind::Other,
    }
}

impl Scenario {
    /// Flies the scenario with `seed` and classifies its first contact with an obstacle
    /// (none when the run touched nothing, or only the ground).
    pub fn contact_case(&self, seed: u64) -> Result<Option<ContactCase>, SimError> {
        let mut trace = self.trace();
        let summary = self.simulation().seed(seed).observer(&mut trace).run()?;
        let Some(contact) = summary.contact.first_contact else { return Ok(None) };
        let Touched::Obstacle(index) = contact.touched else { return Ok(None) };
        let samples: Vec<Sample> = trace
            .states
            .iter()
            .map(|s| Sample { t: s.t, position: Vector2::new(s.x, s.y), velocity: Vector2::new(s.vx, s.vy) })
            .collect();
        // The contact names the obstacle by its place in the scenario; `obstacles()` is in the
        // forest's canonical order (issue #17: the first classification read the wrong trunk).
        let forest = self.forest();
        let canonical = (0..forest.len()).find(|&i| forest.original_index(i) == index).unwrap_or(index);
        let kind = classify(self.obstacles(), canonical, self.field().sensing_range, &samples, contact.time);
        let swing_deg = summary.contact.swing_at_contact_deg.unwrap_or(f64::NAN);
        Ok(Some(ContactCase { time: contact.time, body: contact.body, obstacle: index, swing_deg, kind }))
    }
}

#[cfg(test)]
mod tests {
    use slung_avoidance::Trunk;

    use super::*;

    /// Regression (issue #17): the contact names the trunk by its place in the scenario, and
    /// the classification must look at that trunk, not at the one in that place of the forest's
    /// canonical order. Listed first, the trunk on the line sorts second (by x).
    #[test]
    fn the_classified_trunk_is_the_touched_one_whatever_the_canonical_order() {
        let text = "name = \"order\"\n[mission]\nstart = [0.0, 0.0]\ntarget = [8.0, 0.0]\nforward_speed = 0.5\n\
            [avoidance]\nkind = \"none\"\n\
            [[obstacles]]\nshape = \"trunk\"\ncentre = [5.0, 0.0]\nradius = 0.15\nheight = 10.0\n\
            [[obstacles]]\nshape = \"trunk\"\ncentre = [2.0, 3.0]\nradius = 0.15\nheight = 10.0\n";
        let scenario = Scenario::from_toml_named(text, "order").unwrap();
        assert_eq!(scenario.forest().original_index(0), 1, "the listed order is not the canonical one");
        let case = scenario.contact_case(0).unwrap().unwrap();
        assert_eq!(case.obstacle, 0);
        // The trunk on the line, ahead, alone and sensed in time (the other one is behind).
        assert_eq!(case.kind, ContactKind::Other);
    }

    fn trunk(x: f64, y: f64) -> Obstacle {
        Obstacle::Trunk(Trunk { centre: Vector2::new(x, y), radius: 0.15, height: 10.0 })
    }

    /// Flying +x at 1 m/s from x = −10, touching trunk 0 when at `at`.
    fn samples(at: Vector2<f64>, velocity: Vector2<f64>) -> Vec<Sample> {
        (0..=100)
            .map(|k| {
                let t = 0.1 * f64::from(k);
                Sample { t, position: at + velocity * (t - 10.0), velocity }
            })
            .collect()
    }

    #[test]
    fn each_class_from_its_geometry() {
        let east = Vector2::new(1.0, 0.0);
        let at = Vector2::new(-0.4, 0.0);
        // Alone ahead, sensed long before: other.
        assert_eq!(classify(&[trunk(0.0, 0.0)], 0, 3.0, &samples(at, east), 10.0), ContactKind::Other);
        // Touched beside and behind the vehicle, which is moving on past it: behind.
        let passing = Vector2::new(0.8, 0.6);
        assert_eq!(
            classify(&[trunk(0.0, 0.0)], 0, 3.0, &samples(Vector2::new(0.3, -0.3), passing), 10.0),
            ContactKind::Behind
        );
        // A second trunk 0.5 m (surface) across the vehicle: a narrow gap.
        let gap = [trunk(0.0, 0.4), trunk(0.0, -0.4)];
        assert_eq!(classify(&gap, 0, 3.0, &samples(Vector2::new(-0.05, 0.0), east), 10.0), ContactKind::NarrowGap);
        // Three trunks ahead across the path, wide apart: a wall.
        let wall = [trunk(0.0, 0.0), trunk(0.8, 1.2), trunk(1.5, -1.0)];
        assert_eq!(classify(&wall, 0, 3.0, &samples(at, east), 10.0), ContactKind::Wall);
        // Sensed only 0.5 s before the contact (a 0.9 m range): late.
        assert_eq!(classify(&[trunk(0.0, 0.0)], 0, 0.9, &samples(at, east), 10.0), ContactKind::Late);
    }
}
