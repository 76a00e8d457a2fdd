//! Reference trajectories: what the vehicle is asked to do at time t.
//!
//! The paper's mission (section II): take off to a cruise height, turn to face the target,
//! fly the straight start→target line at constant forward speed with zero lateral speed,
//! slow down and hold at the target, optionally land. Every transition is smooth enough for
//! the acceleration to be continuous: point-to-point moves follow the minimum-jerk quintic
//! s(u) = 10u³ − 15u⁴ + 6u⁵, and speed changes follow the cubic smoothstep
//! v(u) = V (3u² − 2u³).

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::ControlError;

/// The reference at one instant, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceSample {
    /// Desired position, m.
    pub position: Vector3<f64>,
    /// Desired velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Desired acceleration, m/s².
    pub acceleration: Vector3<f64>,
    /// Desired yaw ψ, rad.
    pub yaw: f64,
    /// Desired yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Desired yaw acceleration, rad/s².
    pub yaw_acceleration: f64,
}

/// A reference trajectory. Implement it to fly your own.
pub trait Reference {
    /// The reference at time `t` (s since the start of the run).
    fn sample(&self, t: f64) -> ReferenceSample;
}

/// Hold a point and a yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hover {
    /// Position to hold, m.
    pub position: Vector3<f64>,
    /// Yaw to hold, rad.
    pub yaw: f64,
}

impl Reference for Hover {
    fn sample(&self, _t: f64) -> ReferenceSample {
        ReferenceSample { position: self.position, yaw: self.yaw, ..ReferenceSample::default() }
    }
}

/// Minimum-jerk profile on [0, 1]: (s, ds/du, d²s/du²).
fn min_jerk(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let (u2, u3) = (u * u, u * u * u);
    (
        10.0 * u3 - 15.0 * u2 * u2 + 6.0 * u3 * u2,
        30.0 * u2 - 60.0 * u3 + 30.0 * u2 * u2,
        60.0 * u - 180.0 * u2 + 120.0 * u3,
    )
}

/// Mission settings, from the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionParams {
    /// Start of the line in the horizontal plane (x, y), m. The vehicle starts below it.
    pub start: Vector2<f64>,
    /// Target (x, y), m.
    pub target: Vector2<f64>,
    /// Height of the vehicle during the cruise, m.
    pub cruise_height: f64,
    /// Constant forward speed along the line, m/s.
    pub forward_speed: f64,
    /// Largest forward acceleration when speeding up or slowing down, m/s².
    pub forward_acceleration: f64,
    /// Mean climb (and descent) speed of take-off and landing, m/s.
    pub climb_speed: f64,
    /// Mean yaw rate of the turn towards the target, rad/s.
    pub turn_rate: f64,
    /// Pause after take-off and after the turn, s.
    pub settle_s: f64,
    /// Hold time at the target before landing (if `land`), s.
    pub hold_s: f64,
    /// Land at the target after the hold.
    pub land: bool,
    /// Height the landing descends to, m (default: the start height). Above the cable length
    /// the load stays in the air; below it the load is set down on the ground and the cable
    /// goes slack (with a ground contact and a slack-capable cable).
    pub land_height: Option<f64>,
}

impl Default for MissionParams {
    fn default() -> Self {
        Self {
            start: Vector2::new(-1.6, 0.0),
            target: Vector2::new(1.6, 0.0),
            cruise_height: 1.5,
            forward_speed: 0.3,
            forward_acceleration: 0.3,
            climb_speed: 0.5,
            turn_rate: 0.5,
            settle_s: 1.0,
            hold_s: 3.0,
            land: false,
            land_height: None,
        }
    }
}

/// Phases of the mission, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionPhase {
    /// Climbing to the cruise height.
    TakeOff,
    /// Turning to face the target.
    Turn,
    /// Speeding up along the line.
    Accelerate,
    /// Constant forward speed.
    Cruise,
    /// Slowing down to stop at the target.
    Decelerate,
    /// Holding at the target.
    Hold,
    /// Descending at the target.
    Land,
}

/// Where the vehicle is when a [`Mission`] starts: at rest below the line's start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MissionStart {
    /// Height of the vehicle, m (world z up).
    pub height: f64,
    /// Yaw ψ of the vehicle, rad.
    pub yaw: f64,
}

/// The paper's mission as a reference trajectory (times in s from the start of the run).
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    params: MissionParams,
    start_height: f64,
    start_yaw: f64,
    line_yaw: f64,
    /// The turn from the start's yaw to the line's, wrapped to (−π, π], rad.
    turn: f64,
    /// The yaw once turned, wrapped (what most samples give: kept rather than wrapped anew).
    turned_yaw: f64,
    length: f64,
    direction: Vector2<f64>,
    /// Speed actually flown (lower than asked when the line is too short to reach it).
    speed: f64,
    ramp_s: f64,
    t_turn: f64,
    t_cruise: f64,
    t_decelerate: f64,
    t_arrive: f64,
    t_land: f64,
    takeoff_s: f64,
    turn_s: f64,
    land_s: f64,
    land_height: f64,
}

impl Mission {
    /// A mission that starts from rest at `start` (below `params.start`).
    pub fn try_new(params: MissionParams, start: MissionStart) -> Result<Self, ControlError> {
        let MissionStart { height: start_height, yaw: start_yaw } = start;
        if !(start_height.is_finite() && start_yaw.is_finite()) {
            return Err(ControlError::InvalidParameter { name: "initial.position", value: start_height + start_yaw });
        }
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 { Ok(()) } else { Err(ControlError::InvalidParameter { name, value }) }
        };
        positive("mission.forward_speed", params.forward_speed)?;
        positive("mission.forward_acceleration", params.forward_acceleration)?;
        positive("mission.climb_speed", params.climb_speed)?;
        positive("mission.turn_rate", params.turn_rate)?;
        positive("mission.cruise_height", params.cruise_height)?;
        for (name, value) in [("mission.settle_s", params.settle_s), ("mission.hold_s", params.hold_s)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControlError::InvalidParameter { name, value });
            }
        }
        let line = params.target - params.start;
        let length = line.norm();
        if !(length.is_finite() && length > 1e-6) {
            return Err(ControlError::InvalidParameter { name: "mission.target", value: length });
        }
        let direction = line / length;
        let line_yaw = slung_math::atan2(direction.y, direction.x);
        // Cubic smoothstep: peak acceleration 1.5 V / T, distance covered V T / 2 per ramp.
        let reachable = (length * params.forward_acceleration / 1.5).sqrt();
        let speed = params.forward_speed.min(reachable);
        let ramp_s = 1.5 * speed / params.forward_acceleration;
        let cruise_s = (length - speed * ramp_s) / speed;
        let takeoff_s = (params.cruise_height - start_height).abs() / params.climb_speed;
        let land_height = params.land_height.unwrap_or(start_height);
        if !(land_height.is_finite() && land_height >= 0.0) {
            return Err(ControlError::InvalidParameter { name: "mission.land_height", value: land_height });
        }
        let land_s = (params.cruise_height - land_height).abs() / params.climb_speed;
        let turn = wrap_angle(line_yaw - start_yaw);
        let turn_s = turn.abs() / params.turn_rate;
        let t_turn = takeoff_s + params.settle_s;
        let t_accelerate = t_turn + turn_s + if turn_s > 0.0 { params.settle_s } else { 0.0 };
        let t_cruise = t_accelerate + ramp_s;
        let t_decelerate = t_cruise + cruise_s.max(0.0);
        let t_arrive = t_decelerate + ramp_s;
        Ok(Self {
            start_height,
            start_yaw,
            line_yaw,
            turn,
            turned_yaw: wrap_angle(start_yaw + turn),
            length,
            direction,
            speed,
            ramp_s,
            t_turn,
            t_cruise,
            t_decelerate,
            t_arrive,
            t_land: t_arrive + params.hold_s,
            takeoff_s,
            turn_s,
            land_s,
            land_height,
            params,
        })
    }

    /// The settings it was built from.
    pub fn params(&self) -> &MissionParams {
        &self.params
    }

    /// Start (t of the first forward motion) and end (t of arrival) of the line, s.
    pub fn line_window(&self) -> (f64, f64) {
        (self.t_cruise - self.ramp_s, self.t_arrive)
    }

    /// The constant-speed part of the line, s.
    pub fn cruise_window(&self) -> (f64, f64) {
        (self.t_cruise, self.t_decelerate)
    }

    /// Time at which the reference reaches the target, s.
    pub fn arrival_time(&self) -> f64 {
        self.t_arrive
    }

    /// Time at which the mission ends (landed, or arrival + hold), s.
    pub fn end_time(&self) -> f64 {
        if self.params.land { self.t_land + self.land_s } else { self.t_land }
    }

    /// Height the mission ends at: the landing height if it lands, else the cruise height, m.
    pub fn final_height(&self) -> f64 {
        if self.params.land { self.land_height } else { self.params.cruise_height }
    }

    /// The forward speed actually flown, m/s.
    pub fn cruise_speed(&self) -> f64 {
        self.speed
    }

    /// Unit vector from start to target, horizontal.
    pub fn direction(&self) -> Vector2<f64> {
        self.direction
    }

    /// Yaw that faces the target, rad.
    pub fn line_yaw(&self) -> f64 {
        self.line_yaw
    }

    /// Which phase the reference is in at `t`.
    pub fn phase_at(&self, t: f64) -> MissionPhase {
        let (t_accelerate, _) = self.line_window();
        if t < self.t_turn {
            MissionPhase::TakeOff
        } else if t < t_accelerate {
            MissionPhase::Turn
        } else if t < self.t_cruise {
            MissionPhase::Accelerate
        } else if t < self.t_decelerate {
            MissionPhase::Cruise
        } else if t < self.t_arrive {
            MissionPhase::Decelerate
        } else if !self.params.land || t < self.t_land {
            MissionPhase::Hold
        } else {
            MissionPhase::Land
        }
    }

    /// Distance along the line and its first two derivatives at `t`.
    fn along(&self, t: f64) -> (f64, f64, f64) {
        let (t_accelerate, _) = self.line_window();
        let (v, t_r) = (self.speed, self.ramp_s);
        if t <= t_accelerate {
            (0.0, 0.0, 0.0)
        } else if t < self.t_cruise {
            let u = (t - t_accelerate) / t_r;
            (
                v * t_r * (u.powi(3) - 0.5 * u.powi(4)),
                v * (3.0 * u * u - 2.0 * u.powi(3)),
                v / t_r * (6.0 * u - 6.0 * u * u),
            )
        } else if t < self.t_decelerate {
            (0.5 * v * t_r + v * (t - self.t_cruise), v, 0.0)
        } else if t < self.t_arrive {
            // Mirror image of the ramp up, ending at the target.
            let u = (self.t_arrive - t) / t_r;
            let remaining = v * t_r * (u.powi(3) - 0.5 * u.powi(4));
            (self.length - remaining, v * (3.0 * u * u - 2.0 * u.powi(3)), -v / t_r * (6.0 * u - 6.0 * u * u))
        } else {
            (self.length, 0.0, 0.0)
        }
    }
}

/// Angle wrapped to (−π, π].
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(2.0 * std::f64::consts::PI);
    if wrapped > std::f64::consts::PI { wrapped - 2.0 * std::f64::consts::PI } else { wrapped }
}

impl Reference for Mission {
    fn sample(&self, t: f64) -> ReferenceSample {
        let p = &self.params;
        // Height: take-off, then cruise height, then landing.
        let (z, vz, az) = if t < self.takeoff_s {
            let (s, ds, dds) = min_jerk(t / self.takeoff_s);
            let dz = p.cruise_height - self.start_height;
            (self.start_height + dz * s, dz * ds / self.takeoff_s, dz * dds / self.takeoff_s.powi(2))
        } else if p.land && t > self.t_land {
            let (s, ds, dds) = min_jerk((t - self.t_land) / self.land_s);
            let dz = self.land_height - p.cruise_height;
            if self.land_s > 0.0 {
                (p.cruise_height + dz * s, dz * ds / self.land_s, dz * dds / self.land_s.powi(2))
            } else {
                (p.cruise_height, 0.0, 0.0)
            }
        } else {
            (p.cruise_height, 0.0, 0.0)
        };
        // Yaw: turn after take-off, then face the target.
        let turn = self.turn;
        let (yaw, yaw_rate, yaw_acceleration) = if self.turn_s <= 0.0 || t >= self.t_turn + self.turn_s {
            (self.turned_yaw, 0.0, 0.0)
        } else if t <= self.t_turn {
            (wrap_angle(self.start_yaw), 0.0, 0.0)
        } else {
            let (s, ds, dds) = min_jerk((t - self.t_turn) / self.turn_s);
            (wrap_angle(self.start_yaw + turn * s), turn * ds / self.turn_s, turn * dds / self.turn_s.powi(2))
        };
        let (s, ds, dds) = self.along(t);
        let horizontal = p.start + self.direction * s;
        ReferenceSample {
            position: Vector3::new(horizontal.x, horizontal.y, z),
            velocity: Vector3::new(self.direction.x * ds, self.direction.y * ds, vz),
            acceleration: Vector3::new(self.direction.x * dds, self.direction.y * dds, az),
            yaw,
            yaw_rate,
            yaw_acceleration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn mission() -> Mission {
        let params =
            MissionParams { start: Vector2::new(0.0, 0.0), target: Vector2::new(3.0, 4.0), ..Default::default() };
        Mission::try_new(params, MissionStart::default()).unwrap()
    }

    #[test]
    fn reference_is_consistent_with_its_derivatives() {
        let landing =
            Mission::try_new(MissionParams { land: true, ..mission().params().clone() }, MissionStart::default())
                .unwrap();
        assert_eq!(landing.phase_at(landing.end_time() - 0.1), MissionPhase::Land);
        assert!(landing.sample(landing.end_time() + 1.0).position.z.abs() < 1e-12, "lands at the start height");
        for m in [mission(), landing] {
            check_derivatives(&m);
        }
    }

    fn check_derivatives(m: &Mission) {
        let h = 1e-5;
        let mut t = 0.0;
        while t < m.end_time() + 1.0 {
            let (a, b, c) = (m.sample(t - h), m.sample(t), m.sample(t + h));
            assert_relative_eq!((c.position - a.position) / (2.0 * h), b.velocity, epsilon = 1e-6);
            assert_relative_eq!((c.velocity - a.velocity) / (2.0 * h), b.acceleration, epsilon = 1e-4);
            assert_relative_eq!((c.yaw - a.yaw) / (2.0 * h), b.yaw_rate, epsilon = 1e-6);
            t += 0.0137;
        }
    }

    #[test]
    fn acceleration_is_continuous_and_cruise_is_constant_speed_with_no_lateral_speed() {
        let m = mission();
        let mut previous = m.sample(0.0).acceleration;
        let mut t = 0.0;
        while t < m.end_time() {
            let now = m.sample(t).acceleration;
            assert!((now - previous).norm() < 0.01, "acceleration jumps at t = {t}");
            previous = now;
            t += 1e-3;
        }
        let (c0, c1) = m.cruise_window();
        let mid = m.sample(0.5 * (c0 + c1));
        assert_relative_eq!(mid.velocity.xy().norm(), 0.3, epsilon = 1e-12);
        let lateral = mid.velocity.x * m.direction().y - mid.velocity.y * m.direction().x;
        assert_relative_eq!(lateral, 0.0, epsilon = 1e-12);
        assert_relative_eq!(mid.yaw, slung_math::atan2(4f64, 3.0), epsilon = 1e-12);
        let end = m.sample(m.arrival_time() + 0.1);
        assert_relative_eq!(end.position, Vector3::new(3.0, 4.0, 1.5), epsilon = 1e-12);
        assert_eq!(m.phase_at(0.5 * (c0 + c1)), MissionPhase::Cruise);
    }

    #[test]
    fn bad_mission_is_an_error() {
        let params = MissionParams { forward_speed: 0.0, ..Default::default() };
        assert!(Mission::try_new(params, MissionStart::default()).is_err());
        let params = MissionParams { target: Vector2::new(-1.6, 0.0), ..Default::default() };
        assert!(Mission::try_new(params, MissionStart::default()).is_err());
    }
}
