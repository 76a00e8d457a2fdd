//! The outcome rules: how a run ended, from how the loop stopped and what the observers saw.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The mission's body (the vehicle; a team's load) reached the target and stopped there
    /// with no contact (a load set down or released: the load came to rest on the ground at the
    /// target).
    Delivered,
    /// A run without a target ran its full duration with no contact.
    Completed,
    /// Vehicle, load or cable touched an obstacle or the ground.
    Collided,
    /// The state blew up or left the rigid-cable model's validity.
    Diverged,
    /// The duration ended before delivery.
    TimedOut,
    /// Stopped by the user (Ctrl-C).
    Interrupted,
}

impl Outcome {
    /// Process exit code for this outcome (see the README).
    pub fn exit_code(self) -> u8 {
        match self {
            Self::Delivered | Self::Completed => 0,
            Self::Collided | Self::TimedOut => 3,
            Self::Diverged => 4,
            Self::Interrupted => 130,
        }
    }

    /// Lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Delivered => "delivered",
            Self::Completed => "completed",
            Self::Collided => "collided",
            Self::Diverged => "diverged",
            Self::TimedOut => "timed_out",
            Self::Interrupted => "interrupted",
        }
    }
}

/// What the rules look at when the loop ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoopEnd {
    /// The whole duration was flown; the body the mission is for (the vehicle; a team's load)
    /// ends at this position (m) and speed (m/s).
    Completed {
        /// Its final position, m.
        position: Vector3<f64>,
        /// Its final speed, m/s.
        speed: f64,
    },
    /// An observer stopped the run; `contact` says whether it was a contact.
    Stopped {
        /// The stop was a contact of vehicle, load or cable.
        contact: bool,
    },
    /// The state blew up.
    Diverged,
}

/// Where a mission must end to count as delivered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delivery {
    /// A hover or open-loop run: no target, so a full run is "completed".
    NoTarget,
    /// The body the mission is for (the vehicle; a team's load) stopped at `end` (m; the
    /// target at the final height).
    MissionEnd {
        /// Where the mission ends, m.
        end: Vector3<f64>,
    },
    /// A landing over a modelled ground: the load set down at `target` (x, y, m).
    LoadSetDown {
        /// The target, horizontally, m.
        target: Vector2<f64>,
        /// Where the load was at the end, horizontally, m.
        load_xy: Vector2<f64>,
        /// Whether it rested on the ground then.
        load_on_ground: bool,
    },
    /// A released load: at rest on the ground at `target` (x, y, m), wherever the vehicle is.
    LoadReleased {
        /// The target, horizontally, m.
        target: Vector2<f64>,
        /// Where the load was at the end, horizontally, m.
        load_xy: Vector2<f64>,
        /// Whether it was on the ground then.
        load_on_ground: bool,
        /// Its speed then, m/s.
        load_speed: f64,
    },
}

impl Delivery {
    /// Whether the body the mission is for, at `position` (m) and `speed` (m/s), has delivered
    /// with the arrival tolerance (m) and speed (m/s): at `end`, slower than the speed (a
    /// landing's load set down within the tolerance). The rule of [`judge`].
    fn arrived(&self, position: Vector3<f64>, speed: f64, arrival_tolerance: f64, arrival_speed: f64) -> bool {
        let at_target = match *self {
            Delivery::NoTarget => return false,
            Delivery::MissionEnd { end } => (position - end).norm() <= arrival_tolerance,
            Delivery::LoadSetDown { target, load_xy, load_on_ground } => {
                load_on_ground && (load_xy - target).norm() <= arrival_tolerance
            }
            // Delivered by the load alone: the vehicle may fly on (an air drop in passing).
            Delivery::LoadReleased { target, load_xy, load_on_ground, load_speed } => {
                return load_on_ground && (load_xy - target).norm() <= arrival_tolerance && load_speed <= arrival_speed;
            }
        };
        at_target && speed <= arrival_speed
    }
}

/// The outcome of a run that ended as `end`, judged against `delivery` with the scenario's
/// arrival tolerance (m) and arrival speed (m/s).
pub fn judge(end: LoopEnd, delivery: Delivery, arrival_tolerance: f64, arrival_speed: f64) -> Outcome {
    match end {
        LoopEnd::Diverged => Outcome::Diverged,
        LoopEnd::Stopped { contact: true } => Outcome::Collided,
        LoopEnd::Stopped { contact: false } => Outcome::Interrupted,
        LoopEnd::Completed { .. } if delivery == Delivery::NoTarget => Outcome::Completed,
        LoopEnd::Completed { position, speed } => {
            if delivery.arrived(position, speed, arrival_tolerance, arrival_speed) {
                Outcome::Delivered
            } else {
                Outcome::TimedOut
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delivery_needs_the_target_and_a_stop_and_a_contact_is_a_collision() {
        let end = Vector3::new(1.6, 0.0, 1.5);
        let at = |dx: f64, speed: f64| LoopEnd::Completed { position: end + Vector3::new(dx, 0.0, 0.0), speed };
        let vehicle = Delivery::MissionEnd { end };
        assert_eq!(judge(at(0.09, 0.05), vehicle, 0.1, 0.1), Outcome::Delivered);
        assert_eq!(judge(at(0.11, 0.05), vehicle, 0.1, 0.1), Outcome::TimedOut);
        assert_eq!(judge(at(0.0, 0.11), vehicle, 0.1, 0.1), Outcome::TimedOut);
        assert_eq!(judge(at(5.0, 3.0), Delivery::NoTarget, 0.1, 0.1), Outcome::Completed);
        assert_eq!(judge(LoopEnd::Stopped { contact: true }, vehicle, 0.1, 0.1), Outcome::Collided);
        assert_eq!(judge(LoopEnd::Stopped { contact: false }, vehicle, 0.1, 0.1), Outcome::Interrupted);
        assert_eq!(judge(LoopEnd::Diverged, Delivery::NoTarget, 0.1, 0.1), Outcome::Diverged);
        let set_down = |load_xy: Vector2<f64>, load_on_ground| Delivery::LoadSetDown {
            target: Vector2::new(1.6, 0.0),
            load_xy,
            load_on_ground,
        };
        assert_eq!(judge(at(0.0, 0.0), set_down(Vector2::new(1.65, 0.0), true), 0.1, 0.1), Outcome::Delivered);
        assert_eq!(judge(at(0.0, 0.0), set_down(Vector2::new(1.65, 0.0), false), 0.1, 0.1), Outcome::TimedOut);
        assert_eq!(judge(at(0.0, 0.0), set_down(Vector2::new(1.8, 0.0), true), 0.1, 0.1), Outcome::TimedOut);
        // A released load: at rest on the ground at the target, the vehicle flying on.
        let released = |dx: f64, on_ground, load_speed| Delivery::LoadReleased {
            target: Vector2::new(1.6, 0.0),
            load_xy: Vector2::new(1.6 + dx, 0.0),
            load_on_ground: on_ground,
            load_speed,
        };
        assert_eq!(judge(at(3.0, 1.0), released(0.09, true, 0.0), 0.1, 0.1), Outcome::Delivered);
        assert_eq!(judge(at(3.0, 1.0), released(0.11, true, 0.0), 0.1, 0.1), Outcome::TimedOut);
        assert_eq!(judge(at(3.0, 1.0), released(0.0, false, 0.0), 0.1, 0.1), Outcome::TimedOut);
        assert_eq!(judge(at(3.0, 1.0), released(0.0, true, 0.2), 0.1, 0.1), Outcome::TimedOut);
    }

    #[test]
    fn exit_codes_follow_the_readme() {
        let codes: Vec<u8> = [
            Outcome::Delivered,
            Outcome::Completed,
            Outcome::Collided,
            Outcome::TimedOut,
            Outcome::Diverged,
            Outcome::Interrupted,
        ]
        .map(Outcome::exit_code)
        .to_vec();
        assert_eq!(codes, [0, 0, 3, 3, 4, 130]);
    }
}
