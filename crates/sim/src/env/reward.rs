//! The reward: its weights and terms, and the clearance measurement its clearance term needs
//! (the task scenario's bodies, the plant's cable).
//!
//! **Reward**, with the weights of [`RewardWeights`], each what its term can add to or take from
//! a whole episode. N is the number of control periods in `time_limit_s` (the scenario's
//! `duration_s`), so that a term paid at every step sums to at most its weight; the shaping
//! terms are capped at 1 per step.
//! - forest, each step: `progress · Δx/L` (L the line's length, start to target; Δx the
//!   step's advance along it: flying the whole line earns `progress`, and flying back pays it
//!   back, so no loop or dither earns anything) `− (swing · min((β/15°)², 1) + tilt ·
//!   min((tilt/25°)², 1) + clearance · max(0, 1 − d/margin)) / N`, where β is the swing and d
//!   the smallest clearance of vehicle, load and cable (the scenario's `[bodies]` on the
//!   plant's cable; ∞ when no trunk comes within the margin). At the end: `+ delivery` when
//!   the run delivers; `− collision` on contact, on leaving the area or on divergence.
//! - hover, each step: `(position · (1 − |p − p_hover| / 10 m) − swing · … − tilt · …) / N`
//!   (10 m: the edge of the area): holding the point for the whole episode earns `position`,
//!   so ending early forfeits what the remaining steps would pay, and every metre nearer pays.
//!   `− collision` on touching the ground or leaving the area.
//!
//! What each term is for: progress is the task; swing, tilt and clearance say how to fly it
//! (gently, upright, away from the trunks) without outweighing it; collision and delivery rank
//! the outcomes. With the defaults (100, 10, 5, 20; collision 200, delivery 100; hover: position
//! 100) a delivered forest episode scores at least 100 (1 − tolerance/L) + 100 − 35 ≈ 163, one
//! that crashes at most 100 (1 + 5 m/L) − 200 ≈ −86 (it cannot fly more than 5 m past the
//! target), and one that stays in place safely at least −35; a hover episode that holds scores
//! at least −15 and one that crashes at most −100. A test checks the ranking on scripted
//! policies over seeded forests.

use slung_avoidance::{BodyGeometry, ClearanceMonitor, Forest};
use slung_dynamics::State;

use crate::env::error::{EnvError, setting};

/// Weights of the reward terms ([module doc](self)). Each is what its term can add to or take from a
/// whole episode, so that the ranking of outcomes can be read off them: with the defaults a
/// delivery scores at least 163, an episode that stays safe at least −35 and one that crashes
/// at most −86 (forest task; hover: safe ≥ −15, crash ≤ −100).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// Progress: flying the whole line, start to target, earns this much; flying back pays it
    /// back.
    pub progress: f64,
    /// Swing: an episode at 15° or more throughout costs this much.
    pub swing: f64,
    /// Tilt: an episode at 25° or more throughout costs this much.
    pub tilt: f64,
    /// Clearance: an episode touching a trunk throughout costs this much (the shortfall below
    /// `clearance_margin`, linear).
    pub clearance: f64,
    /// Clearance below which the shortfall is penalised, m.
    pub clearance_margin: f64,
    /// Hover task: holding the point for the whole episode earns this much (each step pays its
    /// share less its distance from the point as a fraction of the area's 10 m radius).
    pub position: f64,
    /// Penalty on contact, on leaving the area, on divergence.
    pub collision: f64,
    /// Bonus on delivery.
    pub delivery: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            progress: 100.0,
            swing: 10.0,
            tilt: 5.0,
            clearance: 20.0,
            clearance_margin: 0.5,
            position: 100.0,
            collision: 200.0,
            delivery: 100.0,
        }
    }
}

impl RewardWeights {
    /// Every weight by its keyword (`reward_progress`, …, `clearance_margin`).
    pub fn keywords(&mut self) -> [(&'static str, &mut f64); 8] {
        [
            ("reward_progress", &mut self.progress),
            ("reward_swing", &mut self.swing),
            ("reward_tilt", &mut self.tilt),
            ("reward_clearance", &mut self.clearance),
            ("clearance_margin", &mut self.clearance_margin),
            ("reward_position", &mut self.position),
            ("reward_collision", &mut self.collision),
            ("reward_delivery", &mut self.delivery),
        ]
    }

    /// Checks the weights (finite) and the margin (finite and > 0); an error names the keyword.
    pub fn validate(&self) -> Result<(), EnvError> {
        let mut weights = *self;
        for (key, value) in weights.keywords() {
            if !value.is_finite() {
                return Err(setting(key, format!("= {value}: must be finite")));
            }
        }
        if self.clearance_margin <= 0.0 {
            return Err(setting("clearance_margin", format!("= {}: must be > 0", self.clearance_margin)));
        }
        Ok(())
    }
}

/// The task's own term of a step's reward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum TaskTerm {
    /// The forest task: the step's advance along the line (m) as a share of its length (m), and
    /// the smallest clearance (m; ∞ when no trunk is within the margin).
    Progress {
        /// Advance along the line in this step, m.
        advance: f64,
        /// The line's length, start to target, m.
        line_length: f64,
        /// Smallest clearance of vehicle, load and cable, m.
        clearance: f64,
    },
    /// The hover task: the distance from the point (m) as a share of the area's radius (m).
    Position {
        /// Distance from the hover point, m.
        distance: f64,
        /// Radius of the area, m.
        radius: f64,
    },
}

/// How the step ended the episode, for the outcome's terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct StepEnd {
    /// Contact, leaving the area, divergence.
    pub(crate) failed: bool,
    /// Delivered (the run's outcome).
    pub(crate) delivered: bool,
}

impl RewardWeights {
    /// One step's reward: `share` is 1/N (N the steps of the run's duration), the swing and
    /// tilt in degrees. The terms are summed in one order, so that the same settings give the
    /// same bits.
    pub(crate) fn step(&self, share: f64, swing_deg: f64, tilt_deg: f64, term: TaskTerm, end: StepEnd) -> f64 {
        // The shaping terms are capped at 1 per step, so that no run of them outweighs the
        // outcome's terms (module doc).
        let capped = |x: f64| x.min(1.0);
        let shape = self.swing * capped((swing_deg / 15.0).powi(2)) + self.tilt * capped((tilt_deg / 25.0).powi(2));
        let mut reward = -shape * share;
        match term {
            TaskTerm::Progress { advance, line_length, clearance } => {
                reward += self.progress * advance / line_length;
                if clearance.is_finite() {
                    reward -= self.clearance * share * (1.0 - clearance / self.clearance_margin).max(0.0);
                }
            }
            // Linear out to the area's edge, so that a policy far from the point still learns
            // which way is better.
            TaskTerm::Position { distance, radius } => {
                reward += self.position * share * (1.0 - capped(distance / radius))
            }
        }
        if end.failed {
            reward -= self.collision;
        } else if end.delivered {
            reward += self.delivery;
        }
        reward
    }
}

/// The clearance measurement of the reward: the scenario's bodies and the plant's cable.
pub(crate) struct Clearance {
    monitor: ClearanceMonitor,
    cable_length: f64,
    /// Farther than this from the vehicle's centre no trunk can be within the margin, m.
    reach: f64,
    near: Vec<usize>,
}

impl Clearance {
    /// The measurement for bodies `bodies` on a cable of `cable_length` (m), with the margin
    /// below which the reward pays (m).
    pub(crate) fn new(bodies: BodyGeometry, cable_length: f64, margin: f64) -> Self {
        // The vehicle and its load, on a taut cable, stay within `vehicle_radius + l +
        // load_radius` of the vehicle's centre.
        let reach = bodies.vehicle_radius + cable_length + bodies.load_radius + margin;
        Self { monitor: ClearanceMonitor::new(bodies, margin), cable_length, reach, near: Vec::new() }
    }

    /// The smallest clearance of vehicle, load and cable to a trunk of `forest` in `state`, m,
    /// or ∞ when no trunk can be within the margin.
    pub(crate) fn measure(&mut self, forest: &Forest, state: &State) -> f64 {
        forest.near(&state.position.xy(), self.reach, &mut self.near);
        if self.near.is_empty() {
            return f64::INFINITY;
        }
        let (now, _) = self.monitor.clearances(forest, &state.position, &state.load_position(self.cable_length));
        now.vehicle.min(now.load).min(now.cable)
    }
}
