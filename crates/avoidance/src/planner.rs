//! A local planner: a lattice of lateral-offset and speed manoeuvres around the nominal path,
//! each checked against the obstacles the vehicle senses; the cheapest one that keeps clear is
//! flown until the next replan.
//!
//! The nominal path B(τ) is the mission's reference, in its own time τ. A plan moves along it
//! at a rate κ = dτ/dt ∈ [0, 1] (1: on schedule, 0: stopped) and offsets it by d across its
//! direction of travel h (N = h turned +90°, to the left):
//!
//! ```text
//! p(t) = B(τ) + N(τ) d(t),   τ̇ = κ(t)
//! ṗ    = κ B′ + N ḋ + κ N′ d
//! p̈    = κ² B″ + κ̇ B′ + N d̈ + (2κ ḋ + κ̇ d) N′        (N″ dropped: exact on straight lines)
//! ```
//!
//! d(t) and κ(t) are quintic blends from the current plan's own value, rate and acceleration
//! to rest at a new value ([`crate::quintic`]), so replanning never makes the commanded
//! acceleration jump. The lattice crosses target offsets (the current one ± `lateral_span` in
//! `lateral_step`s, and the line itself) and blend durations with target speed factors. Each
//! candidate is sampled every `sample_period_s` over `horizon_s` and scored:
//!
//! ```text
//! J = w_o (⟨d²⟩ + d₁²) + w_a ⟨d̈²⟩ + w_s ⟨(1 − κ)²⟩ + w_c Σₖ max(0, c_pref − cₖ)² Δt + w_k (d₁ − d₁,prev)²
//! ```
//!
//! where ⟨·⟩ is the mean over the horizon, d₁ the target offset, and cₖ the clearance of the vehicle's disc (radius
//! `body_radius`) to each sensed obstacle's footprint circle at sample k. A candidate is
//! admissible when every cₖ ≥ `min_clearance` and |d̈| ≤ `lateral_acceleration_max`; when none
//! is, the one whose closest approach is farthest is flown (and the replan counts as blocked).
//! The search takes targets best first, by J's consistency and offset terms (a lower bound of
//! every cost they lead to), and stops measuring a candidate once it cannot be chosen; equal
//! costs go to the lattice's order, so it chooses what measuring every candidate would.
//! Obstacles beyond the sensing range are unknown, so the planner never plans faster than the
//! speed from which its braking blend stops within that range (the speed factors are capped).
//!
//! The load and cable hang below the vehicle and trail it by L·|a|/g horizontally in a steady
//! acceleration a: with `lateral_acceleration_max` = 1.5 m/s² and the paper's 0.505 m cable
//! that is 0.08 m, so a load of radius 0.05 m stays inside the vehicle's 0.26 m disc, and so
//! does the cable between them. Checking the disc keeps all three clear.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::quintic::Quintic;
use crate::{AvoidanceError, Obstacle};

/// Settings of the [`LatticePlanner`] (`[avoidance.planner]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerParams {
    /// Time between replans, s (the planner replans at the first control tick after it).
    pub replan_period_s: f64,
    /// How far ahead each candidate is checked, s.
    pub horizon_s: f64,
    /// Time between the samples at which a candidate is checked, s.
    pub sample_period_s: f64,
    /// Spacing of the candidate target offsets, m.
    pub lateral_step: f64,
    /// Candidate target offsets reach this far either side of the current one, m.
    pub lateral_span: f64,
    /// Largest offset from the nominal path, m.
    pub max_offset: f64,
    /// Durations of the lateral blends, s.
    pub manoeuvre_durations_s: [f64; 3],
    /// Target speed factors κ (1: the nominal schedule, 0: stop).
    pub speed_factors: [f64; 4],
    /// Smallest admissible clearance of the vehicle's disc to an obstacle, m.
    pub min_clearance: f64,
    /// Clearance below which a candidate pays `clearance_weight`, m.
    pub preferred_clearance: f64,
    /// Largest lateral acceleration of a candidate's offset, m/s².
    pub lateral_acceleration_max: f64,
    /// Acceleration along the path that sets the speed blends' durations, m/s².
    pub along_acceleration_max: f64,
    /// w_o: cost of the mean squared offset, 1/m².
    pub offset_weight: f64,
    /// w_a: cost of the mean squared lateral acceleration, 1/(m/s²)².
    pub acceleration_weight: f64,
    /// w_s: cost of the mean squared speed shortfall (1 − κ)².
    pub speed_weight: f64,
    /// w_c: cost of the clearance shortfall, 1/(m²·s).
    pub clearance_weight: f64,
    /// w_k: cost of changing the target offset, 1/m² (keeps the planner from dithering).
    pub consistency_weight: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            replan_period_s: 0.1,
            horizon_s: 4.0,
            sample_period_s: 0.1,
            lateral_step: 0.2,
            lateral_span: 3.0,
            max_offset: 6.0,
            manoeuvre_durations_s: [1.5, 2.5, 4.0],
            speed_factors: [1.0, 0.7, 0.4, 0.0],
            min_clearance: 0.1,
            preferred_clearance: 0.4,
            lateral_acceleration_max: 1.5,
            along_acceleration_max: 1.0,
            offset_weight: 0.1,
            acceleration_weight: 0.3,
            speed_weight: 2.0,
            clearance_weight: 20.0,
            consistency_weight: 0.05,
        }
    }
}

impl PlannerParams {
    /// Checks ranges: positive periods and distances, speed factors in [0, 1] with one at 1.
    pub fn validate(&self) -> Result<(), AvoidanceError> {
        let check = |name, value: f64, ok: bool, reason| {
            if value.is_finite() && ok { Ok(()) } else { Err(AvoidanceError::InvalidParameter { name, value, reason }) }
        };
        let positive = [
            ("avoidance.planner.replan_period_s", self.replan_period_s),
            ("avoidance.planner.horizon_s", self.horizon_s),
            ("avoidance.planner.sample_period_s", self.sample_period_s),
            ("avoidance.planner.lateral_step", self.lateral_step),
            ("avoidance.planner.lateral_acceleration_max", self.lateral_acceleration_max),
            ("avoidance.planner.along_acceleration_max", self.along_acceleration_max),
        ];
        for (name, value) in positive {
            check(name, value, value > 0.0, "must be > 0")?;
        }
        let non_negative = [
            ("avoidance.planner.lateral_span", self.lateral_span),
            ("avoidance.planner.max_offset", self.max_offset),
            ("avoidance.planner.min_clearance", self.min_clearance),
            ("avoidance.planner.offset_weight", self.offset_weight),
            ("avoidance.planner.acceleration_weight", self.acceleration_weight),
            ("avoidance.planner.speed_weight", self.speed_weight),
            ("avoidance.planner.clearance_weight", self.clearance_weight),
            ("avoidance.planner.consistency_weight", self.consistency_weight),
        ];
        for (name, value) in non_negative {
            check(name, value, value >= 0.0, "must be >= 0")?;
        }
        check(
            "avoidance.planner.preferred_clearance",
            self.preferred_clearance,
            self.preferred_clearance >= self.min_clearance,
            "must be at least min_clearance",
        )?;
        check(
            "avoidance.planner.sample_period_s",
            self.sample_period_s,
            self.horizon_s / self.sample_period_s <= 1000.0,
            "gives more than 1,000 samples over horizon_s",
        )?;
        check(
            "avoidance.planner.lateral_step",
            self.lateral_step,
            self.lateral_span / self.lateral_step <= 100.0,
            "gives more than 200 target offsets over lateral_span",
        )?;
        for value in self.manoeuvre_durations_s {
            check("avoidance.planner.manoeuvre_durations_s", value, value > 0.0, "must be > 0")?;
        }
        for value in self.speed_factors {
            check("avoidance.planner.speed_factors", value, (0.0..=1.0).contains(&value), "must be in [0, 1]")?;
        }
        let top = self.speed_factors.iter().copied().fold(0.0, f64::max);
        check("avoidance.planner.speed_factors", top, top == 1.0, "must include 1 (the nominal speed)")
    }
}

/// The nominal path at one instant of its own time τ, horizontal, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// B(τ), m.
    pub position: Vector2<f64>,
    /// B′(τ), m/s.
    pub velocity: Vector2<f64>,
    /// B″(τ), m/s².
    pub acceleration: Vector2<f64>,
    /// Unit direction of travel where the path stands still (|B′| ≤ [`PathPoint::STILL`]: the
    /// yaw's, say); elsewhere it is not read, as B′ gives the direction.
    pub heading: Vector2<f64>,
}

impl PathPoint {
    /// The speed |B′| at or below which the path stands still and its direction is
    /// [`PathPoint::heading`], m/s.
    pub const STILL: f64 = 1e-6;

    /// Direction of travel h and its rate dh/dτ.
    fn direction(&self) -> (Vector2<f64>, Vector2<f64>) {
        let speed = self.velocity.norm();
        if speed > Self::STILL {
            let h = self.velocity / speed;
            (h, (self.acceleration - h * h.dot(&self.acceleration)) / speed)
        } else {
            (self.heading, Vector2::zeros())
        }
    }
}

/// The planned horizontal reference at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guided {
    /// τ: where along the nominal path's own time the plan is, s.
    pub path_time: f64,
    /// κ = dτ/dt.
    pub rate: f64,
    /// κ̇, 1/s.
    pub rate_derivative: f64,
    /// d: offset to the left of the nominal path, m.
    pub offset: f64,
    /// Position, world x–y, m.
    pub position: Vector2<f64>,
    /// Velocity, m/s.
    pub velocity: Vector2<f64>,
    /// Acceleration, m/s².
    pub acceleration: Vector2<f64>,
}

/// What the planner has done so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlannerStats {
    /// Replans.
    pub replans: u64,
    /// Replans where no candidate was admissible.
    pub blocked: u64,
}

/// One plan: offset and rate blends from `start` (s), the path time τ₀ there.
#[derive(Debug, Clone, Copy)]
struct Plan {
    start: f64,
    path_time: f64,
    offset: Quintic,
    rate: Quintic,
}

impl Plan {
    fn at(&self, time: f64) -> (f64, [f64; 3], [f64; 3]) {
        let s = time - self.start;
        (self.path_time + self.rate.integral(s), self.rate.eval(s), self.offset.eval(s))
    }
}

/// One obstacle near one sample of a speed profile.
#[derive(Debug, Clone, Copy)]
struct Near {
    sample: usize,
    /// The obstacle's centre across the path (along N), m.
    lateral: f64,
    /// Its distance along the path, squared, m².
    along_squared: f64,
    /// Footprint radius plus the vehicle's, m.
    reach: f64,
}

/// One speed factor's κ blend, its cost and the obstacles near its samples.
#[derive(Debug, Clone)]
struct SpeedProfile {
    blend: Quintic,
    near: Vec<Near>,
    cost: f64,
}

impl Default for SpeedProfile {
    fn default() -> Self {
        Self { blend: Quintic::constant(1.0), near: Vec::new(), cost: 0.0 }
    }
}

/// One measured candidate: its cost, closest approach (m), place in the lattice's order and
/// blends.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    cost: f64,
    closest: f64,
    rank: usize,
    offset: Quintic,
    rate: Quintic,
}

/// Whether a candidate costing `cost` (or a lower bound of it) at `rank` could beat `best`:
/// a lower cost, or the same cost earlier in the lattice's order.
fn beats(best: Option<&Candidate>, cost: f64, rank: usize) -> bool {
    best.is_none_or(|b| cost < b.cost || (cost == b.cost && rank < b.rank))
}

/// The lattice planner (module doc): parameters, the plan being flown and scratch space.
#[derive(Debug, Clone)]
pub struct LatticePlanner {
    /// Parameters (validate them first when they come from outside).
    pub params: PlannerParams,
    body_radius: f64,
    sensing_range: f64,
    plan: Option<Plan>,
    next_replan: f64,
    stats: PlannerStats,
    profiles: Vec<SpeedProfile>,
    offsets: Vec<[f64; 2]>,
}

impl LatticePlanner {
    /// A planner for a vehicle whose disc of `body_radius` (m) must keep clear, sensing
    /// obstacles `sensing_range` (m) ahead.
    pub fn new(params: PlannerParams, body_radius: f64, sensing_range: f64) -> Self {
        Self {
            params,
            body_radius,
            sensing_range,
            plan: None,
            next_replan: f64::NEG_INFINITY,
            stats: PlannerStats::default(),
            profiles: Vec::new(),
            offsets: Vec::new(),
        }
    }

    /// Counts of replans so far.
    pub fn stats(&self) -> PlannerStats {
        self.stats
    }

    /// Whether a replan is due at `time` (s).
    pub fn due(&self, time: f64) -> bool {
        // A nanosecond's slack: control ticks counted in 1/30 s land on 0.1 s a hair early.
        time >= self.next_replan - 1e-9
    }

    /// Replans at `time` (s) from where the current plan is then, against `obstacles` (the
    /// sensed ones, world frame). `nominal` gives the nominal path at a path time τ.
    pub fn replan(&mut self, time: f64, nominal: &mut dyn FnMut(f64) -> PathPoint, obstacles: &[Obstacle]) {
        let p = self.params;
        self.next_replan = time + p.replan_period_s;
        self.stats.replans += 1;
        let current = self.plan_at(time);
        let (path_time, rate, offset) = current.at(time);
        let previous_target = current.offset.end();
        let samples = (p.horizon_s / p.sample_period_s).ceil() as usize;
        let dt = p.sample_period_s;
        let weight = 1.0 / samples as f64;
        self.speed_profiles(path_time, rate, samples, nominal, obstacles);

        // Best admissible (cost), and the fallback: the farthest closest approach. Equals go
        // to the lattice's order (target, duration, speed factor: `rank`), so the choice is
        // deterministic and does not depend on the order candidates are measured in.
        let mut best: Option<Candidate> = None;
        let mut fallback: Option<Candidate> = None;
        // The cheapest speed term: with it, a lateral cost still summing can already rule a
        // manoeuvre out (every term it adds is ≥ 0).
        let cheapest_speed = self.profiles.iter().map(|f| p.speed_weight * f.cost).fold(f64::INFINITY, f64::min);
        let targets = self.targets(offset[0]);
        // The first terms of a target's lateral cost: the target offset counts once more than
        // the mean, so that small offsets are also worth removing.
        let first_terms =
            |target: f64| p.consistency_weight * (target - previous_target).powi(2) + p.offset_weight * target * target;
        // Best first: targets by those first terms, a lower bound of every cost they lead to.
        // An early cheap candidate rules the others out sooner, and once the bound of one
        // cannot beat the best, no later one's can.
        let mut order: Vec<(f64, usize)> = targets.iter().map(|&t| first_terms(t)).zip(0..).collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let (durations, speeds) = (p.manoeuvre_durations_s.len(), self.profiles.len());
        for (first, j) in order {
            let target = targets[j];
            if best.as_ref().is_some_and(|b| first + cheapest_speed > b.cost) {
                break;
            }
            'manoeuvre: for (u, &duration) in p.manoeuvre_durations_s.iter().enumerate() {
                // Its candidates' ranks, the first one's the lowest.
                let rank = (j * durations + u) * speeds;
                if !beats(best.as_ref(), first + cheapest_speed, rank) {
                    continue;
                }
                let blend = Quintic::to_rest(offset, target, duration);
                self.offsets.clear();
                let mut lateral_cost = first;
                let mut peak_acceleration: f64 = 0.0;
                for k in 1..=samples {
                    let [d, _, a] = blend.eval(k as f64 * dt);
                    self.offsets.push([d, a]);
                    lateral_cost += (p.offset_weight * d * d + p.acceleration_weight * a * a) * weight;
                    peak_acceleration = peak_acceleration.max(a.abs());
                    if !beats(best.as_ref(), lateral_cost + cheapest_speed, rank) {
                        continue 'manoeuvre;
                    }
                }
                let smooth = peak_acceleration <= p.lateral_acceleration_max;
                for (r, profile) in self.profiles.iter().enumerate() {
                    let rank = rank + r;
                    let settled = lateral_cost + p.speed_weight * profile.cost;
                    // Once a candidate is admissible the fallback is never flown, and no cost
                    // is below its lateral and speed terms (the clearance term is ≥ 0, and
                    // rounding keeps the order): a candidate that can be neither admissible
                    // nor the best is not measured. The choice is the same to the bit.
                    if best.is_some() && !(smooth && beats(best.as_ref(), settled, rank)) {
                        continue;
                    }
                    let mut closest = f64::INFINITY;
                    let mut shortfall = 0.0;
                    for near in &profile.near {
                        let across = self.offsets[near.sample][0] - near.lateral;
                        let clearance = (near.along_squared + across * across).sqrt() - near.reach;
                        closest = closest.min(clearance);
                        shortfall += (p.preferred_clearance - clearance).max(0.0).powi(2) * dt;
                    }
                    let cost = settled + p.clearance_weight * shortfall;
                    let candidate = Candidate { cost, closest, rank, offset: blend, rate: profile.blend };
                    if smooth && closest >= p.min_clearance {
                        if beats(best.as_ref(), cost, rank) {
                            best = Some(candidate);
                        }
                    } else if fallback.as_ref().is_none_or(|f| {
                        closest > f.closest || (closest == f.closest && (cost, rank) < (f.cost, f.rank))
                    }) {
                        fallback = Some(candidate);
                    }
                }
            }
        }
        let chosen = match best {
            Some(best) => best,
            None => {
                self.stats.blocked += 1;
                // The lattice always holds candidates (the current offset is one target), so a
                // fallback exists whenever no candidate is admissible.
                fallback.expect("the lattice is never empty")
            }
        };
        self.plan = Some(Plan { start: time, path_time, offset: chosen.offset, rate: chosen.rate });
    }

    /// One [`SpeedProfile`] per speed factor: the κ blend from the current `rate` (capped at
    /// the stopping speed), its cost, and the obstacles near each of its `samples`.
    fn speed_profiles(
        &mut self,
        path_time: f64,
        rate: [f64; 3],
        samples: usize,
        nominal: &mut dyn FnMut(f64) -> PathPoint,
        obstacles: &[Obstacle],
    ) {
        let p = self.params;
        let dt = p.sample_period_s;
        let weight = 1.0 / samples as f64;
        // The speed a blend of κ must reach, scaled by how fast the nominal path goes.
        let nominal_speed = nominal(path_time).velocity.norm().max(nominal(path_time + p.horizon_s).velocity.norm());
        // Never faster than it can stop within what it senses: a blend to rest at κ = 0 peaks
        // at `along_acceleration_max` and covers v T / 2 = 1.875 v² / (2 a) before it stops.
        let room = (self.sensing_range - self.body_radius - p.min_clearance).max(0.0);
        let stopping_speed = (2.0 * p.along_acceleration_max * room / 1.875).sqrt();
        let rate_cap = if nominal_speed > stopping_speed { stopping_speed / nominal_speed } else { 1.0 };
        let reach_limit = p.preferred_clearance.max(p.min_clearance);
        self.profiles.resize_with(p.speed_factors.len(), SpeedProfile::default);
        for (profile, &factor) in self.profiles.iter_mut().zip(&p.speed_factors) {
            let target = factor.min(rate_cap);
            let duration = (1.875 * (target - rate[0]).abs() * nominal_speed / p.along_acceleration_max).max(0.5);
            let blend = Quintic::to_rest(rate, target, duration);
            profile.blend = blend;
            profile.near.clear();
            profile.cost = 0.0;
            for k in 1..=samples {
                let s = k as f64 * dt;
                let kappa = blend.eval(s)[0];
                profile.cost += (1.0 - kappa).powi(2) * weight;
                let point = nominal(path_time + blend.integral(s));
                let (h, _) = point.direction();
                let n = Vector2::new(-h.y, h.x);
                for obstacle in obstacles {
                    let relative = obstacle.centre() - point.position;
                    let along = relative.dot(&h);
                    let reach = obstacle.footprint_radius() + self.body_radius;
                    // Farther along the path than this, the obstacle cannot be nearer than
                    // the preferred clearance, whatever the offset.
                    if along.abs() < reach + reach_limit {
                        profile.near.push(Near {
                            sample: k - 1,
                            lateral: relative.dot(&n),
                            along_squared: along * along,
                            reach,
                        });
                    }
                }
            }
        }
    }

    /// Target offsets (m): the current one ± the span in steps, within `max_offset`, and the
    /// path itself.
    fn targets(&self, current: f64) -> Vec<f64> {
        let p = &self.params;
        let steps = (p.lateral_span / p.lateral_step).floor() as i64;
        let mut targets: Vec<f64> =
            (-steps..=steps).map(|j| current + j as f64 * p.lateral_step).filter(|d| d.abs() <= p.max_offset).collect();
        if current != 0.0 {
            targets.push(0.0);
        }
        targets
    }

    /// The plan being flown; before the first replan, the nominal path itself from `time`.
    fn plan_at(&self, time: f64) -> Plan {
        self.plan.unwrap_or(Plan {
            start: time,
            path_time: time,
            offset: Quintic::constant(0.0),
            rate: Quintic::constant(1.0),
        })
    }

    /// The planned reference at `time` (s), on the nominal path until the first replan. It
    /// reads `nominal` once, at the plan's path time.
    pub fn sample(&self, time: f64, nominal: &mut dyn FnMut(f64) -> PathPoint) -> Guided {
        let (path_time, rate, offset) = self.plan_at(time).at(time);
        let point = nominal(path_time);
        let (h, dh) = point.direction();
        let n = Vector2::new(-h.y, h.x);
        let dn = Vector2::new(-dh.y, dh.x);
        let [kappa, kappa_dot, _] = rate;
        let [d, d_dot, d_ddot] = offset;
        Guided {
            path_time,
            rate: kappa,
            rate_derivative: kappa_dot,
            offset: d,
            position: point.position + n * d,
            velocity: point.velocity * kappa + n * d_dot + dn * (kappa * d),
            acceleration: point.acceleration * (kappa * kappa)
                + point.velocity * kappa_dot
                + n * d_ddot
                + dn * (2.0 * kappa * d_dot + kappa_dot * d),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Trunk;

    const BODY: f64 = 0.26;
    const RANGE: f64 = 3.0;
    const TICK: f64 = 1.0 / 30.0;

    /// The nominal path: +x at `speed` from the origin.
    fn straight(speed: f64) -> impl FnMut(f64) -> PathPoint {
        move |tau| PathPoint {
            position: Vector2::new(speed * tau.max(0.0), 0.0),
            velocity: Vector2::new(if tau >= 0.0 { speed } else { 0.0 }, 0.0),
            acceleration: Vector2::zeros(),
            heading: Vector2::x(),
        }
    }

    fn trunk(x: f64, y: f64, radius: f64) -> Obstacle {
        Obstacle::Trunk(Trunk { centre: Vector2::new(x, y), radius, height: 10.0 })
    }

    /// What a perfectly tracked reference does: the planner at the controller's rate, seeing
    /// the obstacles within `RANGE` of the reference; every tick's sample.
    fn fly(planner: &mut LatticePlanner, obstacles: &[Obstacle], duration: f64) -> Vec<(f64, Guided)> {
        fly_with(planner, obstacles, duration, |planner, t, path, sensed| planner.replan(t, path, sensed))
    }

    /// [`fly`], each replan made by `replan` (given the planner, the time, the path and the
    /// obstacles sensed).
    fn fly_with(
        planner: &mut LatticePlanner,
        obstacles: &[Obstacle],
        duration: f64,
        mut replan: impl FnMut(&mut LatticePlanner, f64, &mut dyn FnMut(f64) -> PathPoint, &[Obstacle]),
    ) -> Vec<(f64, Guided)> {
        let mut path = straight(1.0);
        let mut out = Vec::new();
        let mut position = Vector2::zeros();
        for tick in 0..=(duration / TICK).round() as usize {
            let t = tick as f64 * TICK;
            if planner.due(t) {
                let sensed: Vec<Obstacle> = obstacles
                    .iter()
                    .filter(|o| (o.centre() - position).norm() - o.footprint_radius() <= RANGE)
                    .copied()
                    .collect();
                replan(planner, t, &mut path, &sensed);
            }
            let guided = planner.sample(t, &mut path);
            position = guided.position;
            out.push((t, guided));
        }
        out
    }

    fn clearance(g: &Guided, obstacles: &[Obstacle]) -> f64 {
        obstacles
            .iter()
            .map(|o| (g.position - o.centre()).norm() - o.footprint_radius() - BODY)
            .fold(f64::INFINITY, f64::min)
    }

    /// What a replan at `time` would choose by measuring every candidate of the lattice in its
    /// own order, without skipping any: the cheapest admissible one (the first of equals),
    /// else the farthest closest approach. An oracle for [`LatticePlanner::replan`]'s pruned,
    /// best-first search.
    fn full_scan(
        planner: &LatticePlanner,
        time: f64,
        path: &mut dyn FnMut(f64) -> PathPoint,
        obstacles: &[Obstacle],
    ) -> (Quintic, Quintic) {
        let mut planner = planner.clone();
        let p = planner.params;
        let current = planner.plan_at(time);
        let (path_time, rate, offset) = current.at(time);
        let samples = (p.horizon_s / p.sample_period_s).ceil() as usize;
        let (dt, weight) = (p.sample_period_s, 1.0 / samples as f64);
        planner.speed_profiles(path_time, rate, samples, path, obstacles);
        // (cost, closest approach, admissible, blends), in the lattice's order.
        let mut all = Vec::new();
        for target in planner.targets(offset[0]) {
            for &duration in &p.manoeuvre_durations_s {
                let blend = Quintic::to_rest(offset, target, duration);
                let moves: Vec<[f64; 3]> = (1..=samples).map(|k| blend.eval(k as f64 * dt)).collect();
                let mut lateral =
                    p.consistency_weight * (target - current.offset.end()).powi(2) + p.offset_weight * target * target;
                for [d, _, a] in &moves {
                    lateral += (p.offset_weight * d * d + p.acceleration_weight * a * a) * weight;
                }
                let smooth = moves.iter().all(|m| m[2].abs() <= p.lateral_acceleration_max);
                for profile in &planner.profiles {
                    let (mut closest, mut shortfall) = (f64::INFINITY, 0.0);
                    for near in &profile.near {
                        let across = moves[near.sample][0] - near.lateral;
                        let clearance = (near.along_squared + across * across).sqrt() - near.reach;
                        closest = closest.min(clearance);
                        shortfall += (p.preferred_clearance - clearance).max(0.0).powi(2) * dt;
                    }
                    let cost = lateral + p.speed_weight * profile.cost + p.clearance_weight * shortfall;
                    all.push((cost, closest, smooth && closest >= p.min_clearance, blend, profile.blend));
                }
            }
        }
        // The first strictly cheapest admissible candidate, else the first strictly farthest
        // (then cheapest) approach.
        let mut chosen: Option<&(f64, f64, bool, Quintic, Quintic)> = None;
        for c in all.iter().filter(|c| c.2) {
            if chosen.is_none_or(|k| c.0 < k.0) {
                chosen = Some(c);
            }
        }
        if chosen.is_none() {
            for c in &all {
                if chosen.is_none_or(|k| c.1 > k.1 || (c.1 == k.1 && c.0 < k.0)) {
                    chosen = Some(c);
                }
            }
        }
        let chosen = chosen.expect("the lattice is never empty");
        (chosen.3, chosen.4)
    }

    /// The planner's search skips candidates and measures them best first; it must choose what
    /// measuring all of them in the lattice's order chooses, to the bit: through seeded random
    /// forests, past a trunk on the line (whose two sides cost exactly the same: the first
    /// target in the lattice's order must win), at a wall it stops at and where it is blocked.
    #[test]
    fn the_pruned_best_first_search_chooses_what_the_full_scan_chooses() {
        use rand::{RngExt, SeedableRng};
        let on_the_line = 0.05;
        let mut layouts: Vec<Vec<Obstacle>> = vec![
            vec![trunk(6.0, 0.0, 0.15)],
            (-15..=15).map(|i| trunk(6.0, 0.6 * i as f64, 0.15)).collect(),
            vec![trunk(0.4, BODY + 0.15 + on_the_line, 0.15)],
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(25);
        for _ in 0..4 {
            layouts.push(
                (0..12)
                    .map(|_| {
                        trunk(rng.random_range(2.0..14.0), rng.random_range(-2.5..2.5), rng.random_range(0.05..0.3))
                    })
                    .collect(),
            );
        }
        let (mut replans, mut ties, mut swerves) = (0, 0, 0);
        for obstacles in &layouts {
            let mut planner = LatticePlanner::new(PlannerParams::default(), BODY, RANGE);
            fly_with(&mut planner, obstacles, 12.0, |planner, t, path, sensed| {
                let expected = full_scan(planner, t, path, sensed);
                planner.replan(t, path, sensed);
                let plan = planner.plan.unwrap();
                assert_eq!((plan.offset, plan.rate), expected, "t = {t} s among {obstacles:?}");
                replans += 1;
                swerves += usize::from(plan.offset.end() != 0.0);
                // The mirror image of the chosen target costs the same when the trunk is on the
                // line and the plan has not moved off it yet.
                ties += usize::from(obstacles.len() == 1 && plan.offset.end() < 0.0 && t < 3.0);
            });
        }
        assert_eq!(replans, 7 * 121);
        assert!(swerves > 100 && ties > 0, "{swerves} swerving replans, {ties} tied");
    }

    #[test]
    fn without_obstacles_the_plan_is_the_nominal_path() {
        let mut planner = LatticePlanner::new(PlannerParams::default(), BODY, RANGE);
        let mut path = straight(1.0);
        for (t, g) in fly(&mut planner, &[], 10.0) {
            let nominal = path(t);
            assert_eq!(
                (g.position, g.velocity, g.acceleration),
                (nominal.position, nominal.velocity, nominal.acceleration)
            );
            assert_eq!((g.rate, g.offset), (1.0, 0.0));
        }
        assert_eq!(planner.stats(), PlannerStats { replans: 101, blocked: 0 });
    }

    /// A trunk on the line is passed at full speed with the preferred clearance, within the
    /// lateral acceleration limit, and the path comes back to the line.
    #[test]
    fn a_trunk_dead_ahead_is_passed_at_speed_and_the_path_returns_to_the_line() {
        let params = PlannerParams::default();
        let obstacles = [trunk(6.0, 0.0, 0.15)];
        let mut planner = LatticePlanner::new(params, BODY, RANGE);
        let flown = fly(&mut planner, &obstacles, 20.0);
        let closest = flown.iter().map(|(_, g)| clearance(g, &obstacles)).fold(f64::INFINITY, f64::min);
        let peak_lateral = flown.iter().map(|(_, g)| g.acceleration.y.abs()).fold(0.0, f64::max);
        let slowest = flown.iter().map(|(_, g)| g.rate).fold(1.0, f64::min);
        let widest = flown.iter().map(|(_, g)| g.offset.abs()).fold(0.0, f64::max);
        // Measured: 0.322 m of clearance (the preferred 0.4 m, traded against the offset) at
        // 0.50 m/s² with a 0.73 m offset; bounds ±5%.
        assert!((closest - 0.322).abs() < 0.016, "closest approach {closest} m");
        assert!((peak_lateral - 0.50).abs() < 0.025, "{peak_lateral} m/s²");
        assert!((widest - 0.732).abs() < 0.037, "offset {widest} m");
        assert_eq!(slowest, 1.0, "nothing to slow down for");
        let (_, last) = flown.last().unwrap();
        assert!(last.offset.abs() < 1e-3 && (last.position.x - 20.0).abs() < 1e-9, "{last:?}");
        assert_eq!(planner.stats().blocked, 0);
    }

    /// A wall of trunks too close to pass between, wider than the planner may go: it stops in
    /// front of it and does not touch it.
    #[test]
    fn a_wall_it_cannot_pass_stops_it_short() {
        let obstacles: Vec<Obstacle> = (-15..=15).map(|i| trunk(6.0, 0.6 * i as f64, 0.15)).collect();
        let mut planner = LatticePlanner::new(PlannerParams::default(), BODY, RANGE);
        let flown = fly(&mut planner, &obstacles, 30.0);
        let closest = flown.iter().map(|(_, g)| clearance(g, &obstacles)).fold(f64::INFINITY, f64::min);
        let (_, last) = flown.last().unwrap();
        assert!(last.rate.abs() < 1e-9 && last.velocity.norm() < 1e-6, "still moving: {last:?}");
        // Measured: it brakes as soon as the wall is within the 3 m it senses and stops
        // 1.46 m short of it (±5%).
        assert!((closest - 1.46).abs() < 0.073, "closest approach {closest} m");
        assert!(planner.stats().blocked == 0, "braking is admissible: {:?}", planner.stats());
    }

    /// The fallback (issue #24): a trunk first sensed already within `min_clearance` of the
    /// line, 0.4 m ahead, leaves no admissible candidate. The planner says so (blocked
    /// replans), flies the candidate whose closest approach is farthest, which turns away from
    /// the trunk rather than along the line, and stops being blocked once it is clear.
    #[test]
    fn with_no_admissible_candidate_it_flies_the_farthest_approach_and_reports_it() {
        let params = PlannerParams::default();
        let on_the_line = 0.5 * params.min_clearance;
        let obstacles = [trunk(0.4, BODY + 0.15 + on_the_line, 0.15)];
        let mut planner = LatticePlanner::new(params, BODY, RANGE);
        let flown = fly(&mut planner, &obstacles, 10.0);
        let stats = planner.stats();
        assert!(stats.blocked >= 1, "{stats:?}");
        assert!(stats.blocked < stats.replans / 2, "still blocked once clear: {stats:?}");
        let closest = flown.iter().map(|(_, g)| clearance(g, &obstacles)).fold(f64::INFINITY, f64::min);
        let away = flown.iter().map(|(_, g)| g.offset).fold(0.0, f64::min);
        // Measured: 24 of 101 replans blocked; it turns away (offset down to −5.24 m) and
        // passes 0.137 m from the trunk (±5%), more than the 0.05 m of the line. Picking the
        // nearest approach instead goes through the trunk (−0.38 m).
        assert!(away < -1.0, "did not turn away: offset {away} m");
        assert!(closest > on_the_line, "closest approach {closest} m, {on_the_line} m on the line");
        assert!((closest - 0.137).abs() < 0.007, "closest approach {closest} m");
    }

    /// A replan starts from the plan's own value, rate and acceleration: the reference is
    /// continuous across it to round-off, also when it swerves and slows.
    #[test]
    fn replanning_keeps_the_reference_continuous() {
        // A trunk to swerve around, then a wall to stop at.
        let mut obstacles: Vec<Obstacle> = (-15..=15).map(|i| trunk(9.0, 0.6 * i as f64, 0.15)).collect();
        obstacles.push(trunk(4.0, 0.1, 0.15));
        let mut planner = LatticePlanner::new(PlannerParams::default(), BODY, RANGE);
        let mut path = straight(1.0);
        let mut jumps: f64 = 0.0;
        let (mut swerved, mut slowed) = (false, false);
        for tick in 0..300 {
            let t = tick as f64 * TICK;
            if planner.due(t) {
                let before = planner.sample(t, &mut path);
                planner.replan(t, &mut path, &obstacles);
                let after = planner.sample(t, &mut path);
                let jump = (after.position - before.position)
                    .norm()
                    .max((after.velocity - before.velocity).norm())
                    .max((after.acceleration - before.acceleration).norm());
                jumps = jumps.max(jump);
                swerved |= after.offset.abs() > 0.3;
                slowed |= after.rate < 0.5;
            }
        }
        assert!(swerved && slowed, "the trunk should make it swerve, the wall slow");
        assert!(jumps < 1e-12, "largest jump across a replan: {jumps}");
    }

    /// Velocity and acceleration are the derivatives of the planned position, also on a curved
    /// path at a reduced rate (where N′ matters); the acceleration drops only N″, zero on a
    /// straight line.
    #[test]
    fn velocity_and_acceleration_are_the_derivatives_of_the_position() {
        let (radius, omega) = (10.0, 0.1);
        let mut circle = move |tau: f64| {
            let (s, c) = slung_math::sin_cos(omega * tau);
            PathPoint {
                position: Vector2::new(radius * c, radius * s),
                velocity: Vector2::new(-radius * omega * s, radius * omega * c),
                acceleration: Vector2::new(-radius * omega * omega * c, -radius * omega * omega * s),
                heading: Vector2::new(-s, c),
            }
        };
        let mut planner = LatticePlanner::new(PlannerParams::default(), BODY, RANGE);
        // A trunk just inside the circle, seen from the start: the plan swerves (d ≠ 0).
        planner.replan(
            0.0,
            &mut circle,
            &[trunk(radius * slung_math::cos(0.2f64) - 0.1, radius * slung_math::sin(0.2f64), 0.2)],
        );
        let plan = planner.plan.unwrap();
        // Force a slowdown as well, so that κ and κ̇ are not trivial.
        planner.plan = Some(Plan { rate: Quintic::to_rest([1.0, 0.0, 0.0], 0.5, 3.0), ..plan });
        let h = 1e-5;
        let mut offset_seen: f64 = 0.0;
        for t in [0.7, 1.3, 2.2] {
            let (lo, mid, hi) = (
                planner.sample(t - h, &mut circle),
                planner.sample(t, &mut circle),
                planner.sample(t + h, &mut circle),
            );
            offset_seen = offset_seen.max(mid.offset.abs());
            let velocity = (hi.position - lo.position) / (2.0 * h);
            assert!((velocity - mid.velocity).norm() < 1e-8, "t = {t}: {velocity} vs {}", mid.velocity);
            let acceleration = (hi.velocity - lo.velocity) / (2.0 * h);
            // N″ = −ω² N on a circle of radius R: the dropped term is κ² ω² d.
            let dropped = mid.rate.powi(2) * omega * omega * mid.offset.abs();
            let error = (acceleration - mid.acceleration).norm();
            assert!(error < dropped * 1.01 + 1e-6, "t = {t}: error {error} vs dropped N″ term {dropped}");
        }
        assert!(offset_seen > 0.05, "the plan should swerve: {offset_seen} m");
    }
}
