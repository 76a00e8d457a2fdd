//! Repulsive force fields around obstacles (paper section V, eq. 21).
//!
//! For each obstacle i closer than Δ_D (paper symbols → names: f_max = `max_force`,
//! Δ_min = `min_distance`, Δ_D = `influence_distance`):
//!
//! ```text
//! F_i = f_max · cos(β_i) · tanh((Δ_D − d_i) / (Δ_D − Δ_min))      (eq. 21)
//! ```
//!
//! with β_i = atan(Δy_i/Δx_i) the obstacle's bearing from the direction of travel, so
//! cos β_i = |Δ_along| / d. The paper leaves open what `docs/avoidance.md` decides here:
//! - **direction** ([`PaperDirection`]): `across` pushes perpendicular to the direction of
//!   travel, away from the obstacle's side (the default: only this reading keeps the forward
//!   speed, the paper's stated goal, since cos β is largest for an obstacle dead ahead);
//!   `away` pushes along the obstacle → vehicle line, the literal potential-field reading;
//! - **the improved field** ([`FieldKind::Anticipating`]) pushes across the direction of
//!   travel only as much as the vehicle's lateral offset falls short of the clearance it needs
//!   when it passes the obstacle: an obstacle that will be passed far enough aside does not
//!   push at all, and one on the path is started earlier and more gently;
//! - **distance** d: to the obstacle's centre (the paper's d_i = ‖p_i − ξ‖) or to its
//!   surface ([`DistanceMeasure`]);
//! - **obstacles behind** ([`PaperRear`]): cos β = |Δx|/d pushes as hard for an obstacle just
//!   passed as for one ahead; by default only obstacles ahead push (a target just past an
//!   obstacle, as in experiment 3, could not be held otherwise);
//! - **dead ahead**: an obstacle within `tie_break_width` of the line of travel is passed on the
//!   `tie_break` side (left by default), whatever round-off says;
//! - **close pairs**: obstacles whose surfaces are closer than `passage_width` are joined into
//!   one obstacle (the segment between their centres), so the vehicle goes around both
//!   instead of being squeezed between them (the paper's Figure 2).
//!
//! Only obstacles within `sensing_range` are seen: the field is built from a local map.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::{AvoidanceError, Forest, PlannerParams};

/// Which field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldKind {
    /// Eq. 21, directed by [`FieldParams::paper_direction`].
    #[default]
    Paper,
    /// Eq. 21 exactly as printed: the force along the obstacle → vehicle direction, every
    /// obstacle within Δ_D pushing (those behind too), no merged pairs, no tie-break. (The
    /// scenario also lifts the controller's `external_acceleration_max`: only the tilt limit
    /// caps the push.) The same as `paper` with `paper_direction = "away"`,
    /// `paper_rear = "symmetric"`, `tie_break_width = 0` and no pair merging.
    PaperLiteral,
    /// The improved field: pushes across the direction of travel by the predicted shortfall
    /// of the clearance at passing.
    Anticipating,
    /// No field: the [`crate::LatticePlanner`] bends the reference instead (settings in
    /// [`FieldParams::planner`]; it sees obstacles within `sensing_range`).
    LatticePlanner,
    /// No avoidance.
    None,
}

/// What eq. 21 does with obstacles behind the vehicle (its cos β = |Δx|/d is symmetric).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperRear {
    /// Obstacles already passed do not push (continuous: cos β = 0 abeam).
    #[default]
    Ignore,
    /// Obstacles behind push as hard as those ahead (|Δx| as printed).
    Symmetric,
}

/// Direction of eq. 21's force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperDirection {
    /// Perpendicular to the direction of travel, to the vehicle's side of the obstacle.
    #[default]
    Across,
    /// Along the line from the obstacle to the vehicle (a classic potential field).
    Away,
}

/// Where d_i is measured to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistanceMeasure {
    /// The obstacle's centre (the paper).
    #[default]
    Centre,
    /// The obstacle's surface (its enclosing circle).
    Surface,
}

/// A side of the line of travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Left of the direction of travel (the paper's experiment 3 goes left).
    #[default]
    Left,
    /// Right of it.
    Right,
}

/// Parameters of a field. Defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldParams {
    /// Which field.
    pub kind: FieldKind,
    /// Direction of the paper field's force.
    pub paper_direction: PaperDirection,
    /// Whether obstacles behind push in the paper field.
    pub paper_rear: PaperRear,
    /// f_max, N.
    pub max_force: f64,
    /// Δ_min, m: the closest acceptable distance.
    pub min_distance: f64,
    /// Δ_D, m: the force starts below this distance.
    pub influence_distance: f64,
    /// Where distances are measured to.
    pub distance_to: DistanceMeasure,
    /// Obstacles farther than this (centre distance minus footprint radius) are unknown, m.
    pub sensing_range: f64,
    /// Obstacles whose surfaces are closer than this act as one, m.
    pub passage_width: f64,
    /// Side taken when an obstacle is exactly on the line of travel.
    pub tie_break: Side,
    /// Obstacles within this lateral distance of the line of travel are passed on the
    /// `tie_break` side (with `paper_direction = "away"`, treated as this far aside), m.
    pub tie_break_width: f64,
    /// Anticipating field: how far ahead (along the direction of travel) obstacles start
    /// to push, m.
    pub look_ahead: f64,
    /// Anticipating field: lateral clearance sought beyond `min_distance`, m.
    pub clearance_margin: f64,
    /// Anticipating field: shortfall of lateral clearance that gives 76% of `max_force`, m.
    pub shortfall_scale: f64,
    /// Anticipating field: longest time over which the lateral velocity is extrapolated to
    /// predict the offset at passing, s.
    pub prediction_horizon_s: f64,
    /// The lattice planner's settings (`[avoidance.planner]`, used with `kind = "lattice_planner"`).
    pub planner: PlannerParams,
}

impl Default for FieldParams {
    fn default() -> Self {
        Self {
            kind: FieldKind::Paper,
            paper_direction: PaperDirection::Across,
            paper_rear: PaperRear::Ignore,
            max_force: 5.0,
            min_distance: 0.9,
            influence_distance: 1.1,
            distance_to: DistanceMeasure::Centre,
            sensing_range: 3.0,
            passage_width: 0.8,
            tie_break: Side::Left,
            tie_break_width: 0.1,
            look_ahead: 2.5,
            clearance_margin: 0.1,
            shortfall_scale: 0.3,
            prediction_horizon_s: 2.0,
            planner: PlannerParams::default(),
        }
    }
}

impl FieldParams {
    /// The improved field with otherwise default (paper) parameters.
    pub fn anticipating() -> Self {
        Self { kind: FieldKind::Anticipating, ..Self::default() }
    }

    /// The parameters the field acts with: [`FieldKind::PaperLiteral`] is the paper field with
    /// every reading of eq. 21 taken literally.
    fn effective(&self) -> Self {
        match self.kind {
            FieldKind::PaperLiteral => Self {
                kind: FieldKind::Paper,
                paper_direction: PaperDirection::Away,
                paper_rear: PaperRear::Symmetric,
                tie_break_width: 0.0,
                ..*self
            },
            _ => *self,
        }
    }

    /// Checks ranges: positive distances, Δ_min < Δ_D ≤ sensing range.
    pub fn validate(&self) -> Result<(), AvoidanceError> {
        let check = |name, value: f64, ok: bool, reason| {
            if value.is_finite() && ok { Ok(()) } else { Err(AvoidanceError::InvalidParameter { name, value, reason }) }
        };
        check("avoidance.max_force", self.max_force, self.max_force >= 0.0, "must be >= 0")?;
        check("avoidance.min_distance", self.min_distance, self.min_distance >= 0.0, "must be >= 0")?;
        check(
            "avoidance.influence_distance",
            self.influence_distance,
            self.influence_distance > self.min_distance,
            "must exceed min_distance",
        )?;
        check(
            "avoidance.sensing_range",
            self.sensing_range,
            self.sensing_range >= self.influence_distance,
            "must be at least influence_distance",
        )?;
        check("avoidance.passage_width", self.passage_width, self.passage_width >= 0.0, "must be >= 0")?;
        check("avoidance.tie_break_width", self.tie_break_width, self.tie_break_width >= 0.0, "must be >= 0")?;
        check(
            "avoidance.look_ahead",
            self.look_ahead,
            self.look_ahead > self.min_distance,
            "must exceed min_distance",
        )?;
        check(
            "avoidance.look_ahead",
            self.look_ahead,
            self.look_ahead <= self.sensing_range,
            "must not exceed sensing_range",
        )?;
        check("avoidance.clearance_margin", self.clearance_margin, self.clearance_margin >= 0.0, "must be >= 0")?;
        check("avoidance.shortfall_scale", self.shortfall_scale, self.shortfall_scale > 0.0, "must be > 0")?;
        check(
            "avoidance.prediction_horizon_s",
            self.prediction_horizon_s,
            self.prediction_horizon_s >= 0.0,
            "must be >= 0",
        )?;
        self.planner.validate()
    }
}

/// Field output at one point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FieldSample {
    /// Total force, world x–y, N.
    pub force: Vector2<f64>,
    /// Number of obstacle groups pushing.
    pub active: usize,
    /// Smallest d_i among the sensed groups, m (∞ when none is sensed).
    pub nearest_distance: f64,
}

/// One sensed obstacle group: the point of it nearest the vehicle and the radius there.
#[derive(Debug, Clone, Copy)]
struct Nearest {
    point: Vector2<f64>,
    radius: f64,
}

fn nearest_on_segment(p: &Vector2<f64>, a: (Vector2<f64>, f64), b: (Vector2<f64>, f64)) -> Nearest {
    let ab = b.0 - a.0;
    let s = ((p - a.0).dot(&ab) / ab.norm_squared().max(1e-300)).clamp(0.0, 1.0);
    Nearest { point: a.0 + ab * s, radius: a.1 + (b.1 - a.1) * s }
}

/// A repulsive field: parameters plus scratch space for queries.
#[derive(Debug, Clone, Default)]
pub struct RepulsiveField {
    /// Parameters (public: change them in place).
    pub params: FieldParams,
}

impl RepulsiveField {
    /// A field with `params` (validate them first when they come from outside).
    pub fn new(params: FieldParams) -> Self {
        Self { params }
    }

    /// The force on a vehicle at `position` with `velocity`, travelling along the unit
    /// `heading` (all horizontal, world frame), from the obstacles of `forest` it can sense.
    /// Only the anticipating field uses the velocity.
    pub fn sample(
        &self,
        forest: &Forest,
        position: &Vector2<f64>,
        velocity: &Vector2<f64>,
        heading: &Vector2<f64>,
    ) -> FieldSample {
        let p = &self.params.effective();
        // Close pairs act as one except in the literal reading.
        let merge = self.params.kind != FieldKind::PaperLiteral;
        let mut out = FieldSample { nearest_distance: f64::INFINITY, ..FieldSample::default() };
        if matches!(p.kind, FieldKind::None | FieldKind::LatticePlanner) || forest.is_empty() {
            return out;
        }
        let mut sensed = Vec::new();
        forest.near(position, p.sensing_range, &mut sensed);
        if sensed.is_empty() {
            return out;
        }
        for group in self.groups(forest, &sensed, position, merge) {
            let delta = position - group.point;
            let centre_distance = delta.norm();
            let d = match p.distance_to {
                DistanceMeasure::Centre => centre_distance,
                DistanceMeasure::Surface => centre_distance - group.radius,
            };
            out.nearest_distance = out.nearest_distance.min(d);
            if centre_distance == 0.0 {
                continue;
            }
            let left = Vector2::new(-heading.y, heading.x);
            let along = delta.dot(heading);
            let lateral = delta.dot(&left);
            // Within `tie_break_width` of the line of travel the side is fixed, so that round-off
            // in an exactly symmetric case cannot choose it.
            let side = if lateral.abs() < p.tie_break_width || lateral == 0.0 {
                if p.tie_break == Side::Left { 1.0 } else { -1.0 }
            } else {
                lateral.signum()
            };
            let force = match p.kind {
                FieldKind::Paper => {
                    // `along` > 0: the obstacle is behind the vehicle.
                    if d >= p.influence_distance || (p.paper_rear == PaperRear::Ignore && along > 0.0) {
                        continue;
                    }
                    let profile =
                        slung_math::tanh((p.influence_distance - d) / (p.influence_distance - p.min_distance));
                    let magnitude = p.max_force * (along.abs() / centre_distance) * profile;
                    let direction = match p.paper_direction {
                        PaperDirection::Across => left * side,
                        PaperDirection::Away => {
                            let lateral = side * lateral.abs().max(p.tie_break_width);
                            (heading * along + left * lateral).normalize()
                        }
                    };
                    direction * magnitude
                }
                FieldKind::Anticipating => {
                    let radius = match p.distance_to {
                        DistanceMeasure::Centre => 0.0,
                        DistanceMeasure::Surface => group.radius,
                    };
                    // Predicted lateral offset when passing: the present one plus the lateral
                    // velocity over the time to pass, capped by the horizon.
                    let ahead = -along;
                    let time_to_pass = if ahead > 0.0 {
                        (ahead / velocity.dot(heading).max(1e-3)).min(p.prediction_horizon_s)
                    } else {
                        0.0
                    };
                    let predicted = lateral.abs() + side * velocity.dot(&left) * time_to_pass;
                    // How far that falls short of the clearance sought when passing.
                    let shortfall = p.min_distance + p.clearance_margin + radius - predicted;
                    // Smooth weight: 0 at `look_ahead` ahead, 1 from Δ_min ahead to abeam, back to 0
                    // once the obstacle is Δ_min/2 behind (a target just past an obstacle, as in
                    // experiment 3, must stay reachable).
                    let u = if ahead >= 0.0 {
                        ((p.look_ahead - ahead) / (p.look_ahead - p.min_distance)).clamp(0.0, 1.0)
                    } else {
                        (1.0 + 2.0 * ahead / p.min_distance).clamp(0.0, 1.0)
                    };
                    let weight = u * u * (3.0 - 2.0 * u);
                    let anticipation =
                        if shortfall > 0.0 { slung_math::tanh(shortfall / p.shortfall_scale) } else { 0.0 };
                    // Inside Δ_min the push stays on whatever the prediction says.
                    let inside = slung_math::tanh(((p.min_distance - d) / p.shortfall_scale).max(0.0));
                    let magnitude = p.max_force * weight * anticipation.max(inside);
                    if magnitude == 0.0 {
                        continue;
                    }
                    left * (side * magnitude)
                }
                FieldKind::None | FieldKind::PaperLiteral | FieldKind::LatticePlanner => continue,
            };
            out.force += force;
            out.active += 1;
        }
        out
    }

    /// Sensed obstacles joined into groups (close pairs act as one), each reduced to its
    /// point nearest `position`. Deterministic: depends only on the canonical order.
    fn groups(&self, forest: &Forest, sensed: &[usize], position: &Vector2<f64>, merge: bool) -> Vec<Nearest> {
        let obstacles = forest.obstacles();
        let k = sensed.len();
        let mut parent: Vec<usize> = (0..k).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let mut edges = Vec::new();
        for a in (0..k).filter(|_| merge) {
            for b in a + 1..k {
                let (oa, ob) = (&obstacles[sensed[a]], &obstacles[sensed[b]]);
                let gap = (oa.centre() - ob.centre()).norm() - oa.footprint_radius() - ob.footprint_radius();
                if gap < self.params.passage_width {
                    edges.push((a, b));
                    let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                    parent[ra.max(rb)] = ra.min(rb);
                }
            }
        }
        let mut best: Vec<Option<(f64, Nearest)>> = vec![None; k];
        let mut offer = |group: usize, candidate: Nearest| {
            let distance = (position - candidate.point).norm() - candidate.radius;
            if best[group].is_none_or(|(d, _)| distance < d) {
                best[group] = Some((distance, candidate));
            }
        };
        for i in 0..k {
            let o = &obstacles[sensed[i]];
            let g = root(&mut parent, i);
            offer(g, Nearest { point: o.centre(), radius: o.footprint_radius() });
        }
        for (a, b) in edges {
            let (oa, ob) = (&obstacles[sensed[a]], &obstacles[sensed[b]]);
            let g = root(&mut parent, a);
            offer(
                g,
                nearest_on_segment(
                    position,
                    (oa.centre(), oa.footprint_radius()),
                    (ob.centre(), ob.footprint_radius()),
                ),
            );
        }
        best.into_iter().flatten().map(|(_, n)| n).collect()
    }
}
