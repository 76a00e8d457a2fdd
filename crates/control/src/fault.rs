//! Faults injected into a run: a rotor that loses force, a cable that snaps, a vehicle whose
//! rotors all stop, a gust. Each strikes at a physics step, or where the tracked body (the
//! vehicle, a team's load) passes a distance along a line, measured at a control tick; a
//! told controller is informed as it strikes ([`crate::Pilot::fault`]).
//!
//! What each does to the plant, from the step it strikes at:
//! - a rotor's force is clipped at `force_factor` of its limit (linearly from the full limit
//!   over `ramp_s`), after its motor's lag: what the damaged propeller can give;
//! - a snapped cable is cut in the model ([`slung_dynamics::Plant::cut_cable`]): one vehicle's
//!   load falls free, a team's hangs from the cables that remain;
//! - a stopped vehicle's four rotors give nothing;
//! - a gust adds its velocity to the air at every body (through the model's drag), held for
//!   its duration.

use nalgebra::{Vector2, Vector3};
use slung_dynamics::{Plant, RotorAllocation, RotorForces, State};

/// What breaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// Rotor `rotor` (0–3, as in the allocation) of vehicle `vehicle` keeps `force_factor`
    /// (in [0, 1]) of its force limit, reached linearly over `ramp_s` s (0: at once).
    Rotor {
        /// The vehicle's index in the plant's order.
        vehicle: usize,
        /// The rotor, 0–3.
        rotor: usize,
        /// What is left of its force limit, in [0, 1].
        force_factor: f64,
        /// Time over which the limit falls to it, s.
        ramp_s: f64,
    },
    /// Vehicle `vehicle`'s cable snaps.
    CableSnap {
        /// The vehicle's index.
        vehicle: usize,
    },
    /// Every rotor of vehicle `vehicle` stops.
    VehicleStop {
        /// The vehicle's index.
        vehicle: usize,
    },
    /// The air moves at `velocity` (world, m/s) on top of the wind for `duration_s` s (to the
    /// end of the run if none).
    Gust {
        /// The gust's velocity, world, m/s.
        velocity: Vector3<f64>,
        /// How long it blows, s.
        duration_s: Option<f64>,
    },
}

impl FaultKind {
    /// The vehicle it strikes, if one.
    pub fn vehicle(&self) -> Option<usize> {
        match *self {
            Self::Rotor { vehicle, .. } | Self::CableSnap { vehicle } | Self::VehicleStop { vehicle } => Some(vehicle),
            Self::Gust { .. } => None,
        }
    }

    /// The vehicle it takes out of the team's carrying, if one: a snapped cable's, a stopped
    /// vehicle.
    pub fn lost_vehicle(&self) -> Option<usize> {
        match *self {
            Self::CableSnap { vehicle } | Self::VehicleStop { vehicle } => Some(vehicle),
            Self::Rotor { .. } | Self::Gust { .. } => None,
        }
    }
}

/// What a controller does to the plant on learning of a fault, besides its commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FaultResponse {
    /// Nothing: it flies on with the fault.
    #[default]
    Fly,
    /// It lets go of vehicle `i`'s cable at the cable's hook on the load (a stopped vehicle's:
    /// falling past the load on its cable, the vehicle would jerk the load and the team when
    /// the cable straightened below it).
    LetGoCable(usize),
    /// It gives vehicle `i` up: lets go of its cable and stops its rotors (a vehicle that can
    /// no longer carry its share, its fall clear of the team the safer end).
    GiveUp(usize),
}

/// When a fault strikes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultTrigger {
    /// At the start of this physics step.
    AtStep(u64),
    /// At the first control tick at which the tracked body, measured, is `distance` m or more
    /// along the line from `start` in the unit `direction` (world x–y).
    Along {
        /// Where the distance is counted from, m.
        start: Vector2<f64>,
        /// The line's unit direction.
        direction: Vector2<f64>,
        /// The distance, m.
        distance: f64,
    },
}

/// A fault of a run: what, when, and whether the controller is told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InjectedFault {
    /// What breaks.
    pub kind: FaultKind,
    /// When.
    pub trigger: FaultTrigger,
    /// Whether the controller is informed as it strikes (else nothing tells it).
    pub told: bool,
}

/// A fault as it strikes: its index in the loop's list ([`crate::ClosedLoop::faults`]) and
/// what it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StruckFault {
    /// Its index in the loop's list.
    pub index: usize,
    /// The fault.
    pub fault: InjectedFault,
}

/// A rotor's limit at a fault, as the loop applies it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RotorLimit {
    pub(crate) vehicle: usize,
    pub(crate) rotor: usize,
    factor: f64,
    ramp_s: f64,
    since: f64,
}

impl RotorLimit {
    /// The fraction of the limit left at `time` (s).
    pub(crate) fn factor_at(&self, time: f64) -> f64 {
        if self.ramp_s > 0.0 && time < self.since + self.ramp_s {
            1.0 - (1.0 - self.factor) * (time - self.since) / self.ramp_s
        } else {
            self.factor
        }
    }
}

/// What the faults struck so far do to the plant: rotor limits and the gust.
#[derive(Debug, Clone, Default)]
pub(crate) struct FaultEffects {
    pub(crate) rotor_limits: Vec<RotorLimit>,
    /// The gust's velocity (world, m/s) and the time it ends, s.
    pub(crate) gust: Option<(Vector3<f64>, f64)>,
}

impl FaultEffects {
    /// Clips the `applied` rotor forces (N, one set per vehicle) at the failed rotors' limits
    /// at `time` (s), and sets each such vehicle's thrust and torque in `input` again.
    #[cold]
    #[inline(never)]
    pub(crate) fn limit_rotors<P: Plant>(
        &self,
        model: &P,
        allocations: &[RotorAllocation],
        input: &mut P::Input,
        applied: &mut [RotorForces],
        time: f64,
    ) {
        let mut struck = 0u8;
        for failed in &self.rotor_limits {
            let (i, limit) = (failed.vehicle, model.vehicles()[failed.vehicle].rotor_force_max);
            let force = &mut applied[i].0[failed.rotor];
            *force = force.min(limit * failed.factor_at(time));
            struck |= 1 << i;
        }
        // Each struck vehicle's wrench once, from all its clipped rotors.
        for i in (0..applied.len()).filter(|i| struck & (1 << i) != 0) {
            let (thrust, torque) = allocations[i].wrench(&applied[i]);
            model.set_rotors(input, i, thrust, torque);
        }
    }

    /// The gust blowing at `time` (s), if one.
    pub(crate) fn gust_at(&self, time: f64) -> Option<Vector3<f64>> {
        self.gust.filter(|&(_, until)| time < until).map(|(velocity, _)| velocity)
    }

    /// What `kind`, striking at `time` (s), adds: returns whether the plant's cable `i` is to
    /// be cut.
    pub(crate) fn strike(&mut self, kind: &FaultKind, time: f64) -> Option<usize> {
        match *kind {
            FaultKind::Rotor { vehicle, rotor, force_factor, ramp_s } => {
                self.rotor_limits.push(RotorLimit { vehicle, rotor, factor: force_factor, ramp_s, since: time });
            }
            FaultKind::VehicleStop { vehicle } => {
                self.rotor_limits.extend((0..4).map(|rotor| RotorLimit {
                    vehicle,
                    rotor,
                    factor: 0.0,
                    ramp_s: 0.0,
                    since: time,
                }));
            }
            FaultKind::Gust { velocity, duration_s } => {
                self.gust = Some((velocity, duration_s.map_or(f64::INFINITY, |d| time + d)));
            }
            FaultKind::CableSnap { vehicle } => return Some(vehicle),
        }
        None
    }
}

/// A cable measured this much longer than its length has snapped, m: a taut cable stretches a
/// few millimetres at most (an elastic one's jerk) and a rigid one not at all.
const SNAPPED_STRETCH: f64 = 0.05;

/// A cable this much slack that is shortening faster than [`FALLING_SPEED`] is a vehicle
/// falling onto the load, m.
const FALLING_SLACK: f64 = 0.1;

/// How fast a falling vehicle's cable shortens at least, m/s (a team sets its load down with
/// its cables slackening at the climb speed, a few tenths of a metre a second).
const FALLING_SPEED: f64 = 0.5;

/// A vehicle is noticed lost at this many control ticks in a row of looking lost (one
/// noisy measurement is no fault).
const TICKS_TO_NOTICE: u8 = 2;

/// Notices, at each control tick, the faults a controller is not told of, from each vehicle's
/// measured state (its position and its cable's measured length, as the release detector
/// reads them): a cable measured [`SNAPPED_STRETCH`] longer than its length has snapped (the
/// vehicle is farther from the load than the cable reaches: about 0.1 s of the load's or the
/// vehicle's drift), and a cable [`FALLING_SLACK`] slack and shortening faster than
/// [`FALLING_SPEED`] is a vehicle whose rotors have stopped, falling (about 0.15 s of free
/// fall from a cable 25° out). Each at the [`TICKS_TO_NOTICE`]th tick in a row, once per
/// vehicle. A failed rotor is noticed only if the vehicle falls; a gust, never.
#[derive(Debug, Clone, Default)]
pub(crate) struct FaultDetector {
    /// Per vehicle, the ticks in a row it has looked lost.
    seen: [u8; slung_dynamics::MAX_TEAM],
    /// Bit i: vehicle i noticed lost.
    noticed: u8,
    /// Whether the loop let the load go (a release, not a fault: the cable is no longer
    /// measured).
    released: bool,
}

impl FaultDetector {
    /// The load has been let go by the run's release: its distance is no fault's.
    pub(crate) fn load_let_go(&mut self) {
        self.released = true;
    }

    /// At a control tick, from each vehicle's `measured` state: the faults noticed now,
    /// written over `out` (cleared first), one per vehicle at most.
    pub(crate) fn notice(&mut self, measured: &[State], out: &mut Vec<FaultKind>) {
        out.clear();
        for (vehicle, v) in measured.iter().enumerate() {
            if self.noticed & (1 << vehicle) != 0 {
                continue;
            }
            let looks = if v.cable_extension > SNAPPED_STRETCH && !self.released {
                Some(FaultKind::CableSnap { vehicle })
            } else if v.cable_extension < -FALLING_SLACK && v.cable_extension_rate < -FALLING_SPEED {
                Some(FaultKind::VehicleStop { vehicle })
            } else {
                None
            };
            let Some(kind) = looks else {
                self.seen[vehicle] = 0;
                continue;
            };
            self.seen[vehicle] += 1;
            if self.seen[vehicle] >= TICKS_TO_NOTICE {
                self.noticed |= 1 << vehicle;
                out.push(kind);
            }
        }
    }
}

/// The faults of a run in progress: which have struck, and the next step one is due at.
#[derive(Debug, Clone)]
pub(crate) struct FaultProgress {
    faults: Vec<InjectedFault>,
    scheduled: Vec<Option<u64>>,
    struck: Vec<bool>,
    /// The earliest scheduled step not yet struck (u64::MAX: none), so that a run without
    /// faults pays one comparison a step.
    next_due: u64,
    /// Whether any fault waits for a place along its line.
    any_along: bool,
}

impl FaultProgress {
    pub(crate) fn new(faults: &[InjectedFault]) -> Self {
        let scheduled: Vec<Option<u64>> = faults
            .iter()
            .map(|f| match f.trigger {
                FaultTrigger::AtStep(step) => Some(step),
                FaultTrigger::Along { .. } => None,
            })
            .collect();
        let next_due = scheduled.iter().flatten().copied().min().unwrap_or(u64::MAX);
        let any_along = faults.iter().any(|f| matches!(f.trigger, FaultTrigger::Along { .. }));
        Self { faults: faults.to_vec(), struck: vec![false; faults.len()], scheduled, next_due, any_along }
    }

    /// At a control tick (`step`), from the tracked body's measured state: schedules, at this
    /// step, each fault whose place along its line has been reached.
    pub(crate) fn at_tick(&mut self, step: u64, tracked: &State) {
        for (fault, scheduled) in self.faults.iter().zip(&mut self.scheduled) {
            if let (None, FaultTrigger::Along { start, direction, distance }) = (*scheduled, fault.trigger)
                && (tracked.position.xy() - start).dot(&direction) >= distance
            {
                *scheduled = Some(step);
                self.next_due = self.next_due.min(step);
            }
        }
    }

    /// The faults that strike at the start of `step`, by index, written over `out` (cleared
    /// first).
    pub(crate) fn due(&mut self, step: u64, out: &mut Vec<StruckFault>) {
        out.clear();
        if step < self.next_due {
            return;
        }
        for (i, (scheduled, struck)) in self.scheduled.iter().zip(&mut self.struck).enumerate() {
            if !*struck && *scheduled == Some(step) {
                *struck = true;
                out.push(StruckFault { index: i, fault: self.faults[i] });
            }
        }
        self.next_due = self
            .scheduled
            .iter()
            .zip(&self.struck)
            .filter_map(|(s, struck)| s.filter(|_| !struck))
            .min()
            .unwrap_or(u64::MAX);
    }

    /// Whether the run has any fault.
    #[inline]
    pub(crate) fn any(&self) -> bool {
        !self.faults.is_empty()
    }

    /// Whether a fault waits for a place along its line (else [`FaultProgress::at_tick`] has
    /// nothing to do).
    pub(crate) fn waits_along(&self) -> bool {
        self.any_along
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ramped_rotor_limit_falls_linearly_to_its_factor() {
        let mut effects = FaultEffects::default();
        effects.strike(&FaultKind::Rotor { vehicle: 0, rotor: 2, force_factor: 0.4, ramp_s: 2.0 }, 1.0);
        let limit = effects.rotor_limits[0];
        assert_eq!(limit.factor_at(1.0), 1.0);
        assert!((limit.factor_at(2.0) - 0.7).abs() < 1e-15);
        assert_eq!(limit.factor_at(3.0), 0.4);
        assert_eq!(limit.factor_at(30.0), 0.4);
    }

    /// A vehicle whose cable reads 6 cm long is noticed snapped at the second tick in a row;
    /// one whose cable is 15 cm slack and shortening at 1 m/s, stopped; one slack but
    /// shortening slowly (a team setting its load down), or long for a single tick, is not;
    /// and after the run's release a long cable is no fault.
    #[test]
    fn the_detector_notices_a_snapped_cable_and_a_falling_vehicle_at_the_second_tick() {
        let view = |extension: f64, rate: f64| State {
            cable_extension: extension,
            cable_extension_rate: rate,
            ..State::hover(Vector3::new(0.0, 0.0, 2.0))
        };
        let mut detector = FaultDetector::default();
        let mut out = Vec::new();
        let looks = [view(0.06, 0.0), view(-0.15, -1.0), view(-0.15, -0.3), view(0.0, 0.0)];
        detector.notice(&looks, &mut out);
        assert!(out.is_empty(), "one tick is no fault: {out:?}");
        detector.notice(&looks, &mut out);
        assert_eq!(out, [FaultKind::CableSnap { vehicle: 0 }, FaultKind::VehicleStop { vehicle: 1 }]);
        detector.notice(&looks, &mut out);
        assert!(out.is_empty(), "each once: {out:?}");
        // A single long reading between normal ones starts the count again.
        let mut detector = FaultDetector::default();
        detector.notice(&[view(0.06, 0.0)], &mut out);
        detector.notice(&[view(0.0, 0.0)], &mut out);
        detector.notice(&[view(0.06, 0.0)], &mut out);
        assert!(out.is_empty(), "{out:?}");
        let mut released = FaultDetector::default();
        released.load_let_go();
        for _ in 0..3 {
            released.notice(&[view(0.5, 2.0)], &mut out);
            assert!(out.is_empty(), "a released load's distance: {out:?}");
        }
    }

    #[test]
    fn faults_strike_once_at_their_step_and_along_their_line() {
        let faults = [
            InjectedFault { kind: FaultKind::CableSnap { vehicle: 1 }, trigger: FaultTrigger::AtStep(5), told: true },
            InjectedFault {
                kind: FaultKind::VehicleStop { vehicle: 0 },
                trigger: FaultTrigger::Along { start: Vector2::zeros(), direction: Vector2::x(), distance: 2.0 },
                told: false,
            },
        ];
        let mut progress = FaultProgress::new(&faults);
        let mut out = Vec::new();
        let struck: Vec<Vec<usize>> = (0..8)
            .map(|step| {
                if step == 6 {
                    progress.at_tick(step, &State::hover(Vector3::new(2.0, 0.0, 1.0)));
                }
                progress.due(step, &mut out);
                out.iter().map(|s| s.index).collect()
            })
            .collect();
        assert_eq!(struck, [vec![], vec![], vec![], vec![], vec![], vec![0], vec![1], vec![]]);
        progress.at_tick(7, &State::hover(Vector3::new(3.0, 0.0, 1.0)));
        progress.due(7, &mut out);
        assert!(out.is_empty(), "struck once");
    }
}
