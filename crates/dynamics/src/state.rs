//! The evolving state of the coupled system, and outputs derived from it.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// State of the vehicle and its slung load, all in the world frame (z up) unless named.
///
/// The attitude is a unit quaternion and the cable a unit vector, so there is no
/// singularity anywhere in the state: Euler angles and the paper's load angles are
/// derived outputs ([`State::euler_angles`], [`State::load_angles`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Vehicle centre of mass ξ = (x, y, z), m.
    pub position: Vector3<f64>,
    /// Vehicle velocity ξ̇, m/s.
    pub velocity: Vector3<f64>,
    /// Attitude: `v_world = world_from_body * v_body` (the paper's rotation matrix 𝓡, eq. 7).
    pub world_from_body: UnitQuaternion<f64>,
    /// Body angular velocity Ω in the body frame, rad/s.
    pub angular_velocity_body: Vector3<f64>,
    /// Unit vector from the vehicle to the load (−Λ in the paper's eq. 5).
    pub cable_direction: Vector3<f64>,
    /// Time derivative of `cable_direction`, 1/s; always orthogonal to it.
    pub cable_direction_rate: Vector3<f64>,
    /// Distance from vehicle to load minus the cable length, m: exactly 0 while the cable is
    /// taut (always, for the paper's rigid cable), negative while slack, positive while an
    /// elastic cable stretches.
    #[serde(default)]
    pub cable_extension: f64,
    /// Time derivative of `cable_extension`, m/s.
    #[serde(default)]
    pub cable_extension_rate: f64,
    /// Whether the load has been let go ([`State::released`]): no cable joins the bodies any
    /// more, and `cable_direction` and `cable_extension` only locate the free-flying load from
    /// the vehicle.
    #[serde(default)]
    pub load_released: bool,
}

/// The paper's two load angles (eq. 5): ξ_c = ξ − l Λ with
/// Λ = (sin θ_c cos φ_c, sin φ_c, cos θ_c cos φ_c). Both zero with the load straight below.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoadAngles {
    /// θ_c, rad: swing in the world x–z plane; positive puts the load towards −x.
    pub theta: f64,
    /// φ_c, rad: swing towards −y when positive.
    pub phi: f64,
}

impl LoadAngles {
    /// The cable direction (vehicle → load) for these angles: −Λ.
    pub fn cable_direction(&self) -> Vector3<f64> {
        let (st, ct) = slung_math::sin_cos(self.theta);
        let (sp, cp) = slung_math::sin_cos(self.phi);
        -Vector3::new(st * cp, sp, ct * cp)
    }
}

impl State {
    /// At rest at `position`, level, load hanging straight down.
    pub fn hover(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            world_from_body: UnitQuaternion::identity(),
            angular_velocity_body: Vector3::zeros(),
            cable_direction: -Vector3::z(),
            cable_direction_rate: Vector3::zeros(),
            cable_extension: 0.0,
            cable_extension_rate: 0.0,
            load_released: false,
        }
    }

    /// The same state with the load let go: bodies, positions and velocities unchanged (the
    /// release is no impulse), from now on two free bodies.
    pub fn released(mut self) -> Self {
        self.load_released = true;
        self
    }

    /// The same state with the load displaced to `angles` and the cable at rest relative
    /// to the vehicle.
    pub fn with_load_angles(mut self, angles: LoadAngles) -> Self {
        self.cable_direction = angles.cable_direction();
        self.cable_direction_rate = Vector3::zeros();
        self
    }

    /// Load position ξ_c = ξ + (l + e) n, m, for a cable of length l = `cable_length`.
    #[inline]
    pub fn load_position(&self, cable_length: f64) -> Vector3<f64> {
        self.position + (cable_length + self.cable_extension) * self.cable_direction
    }

    /// Load velocity ξ̇ + (l + e) ṅ + ė n, m/s.
    #[inline]
    pub fn load_velocity(&self, cable_length: f64) -> Vector3<f64> {
        let v = self.velocity + (cable_length + self.cable_extension) * self.cable_direction_rate;
        // The branch keeps the taut cable's arithmetic exactly that of the paper's model.
        if self.cable_extension_rate == 0.0 { v } else { v + self.cable_extension_rate * self.cable_direction }
    }

    /// Whether the cable is slack (the load closer to the vehicle than the cable length).
    pub fn cable_slack(&self) -> bool {
        self.cable_extension < 0.0
    }

    /// Whether a cable joins vehicle and load and is taut: carried, not slack.
    pub fn cable_pulls_load(&self) -> bool {
        !self.load_released && !self.cable_slack()
    }

    /// Whether the state is on the rigid cable's taut manifold: e = ė = 0 exactly.
    pub fn cable_on_taut_manifold(&self) -> bool {
        self.cable_extension == 0.0 && self.cable_extension_rate == 0.0
    }

    /// The same state with the load at `load_position` (world, m) moving at `load_velocity`
    /// (m/s), for a cable of length `cable_length` (m): the cable direction points at the load
    /// and the extension is its distance minus the length (negative: slack). Use it for a load
    /// resting on the ground or thrown; the distance must be positive.
    pub fn with_load_at(mut self, load_position: Vector3<f64>, load_velocity: Vector3<f64>, cable_length: f64) -> Self {
        let offset = load_position - self.position;
        let distance = offset.norm().max(1e-9);
        self.cable_direction = offset / distance;
        self.cable_extension = distance - cable_length;
        let relative = load_velocity - self.velocity;
        self.cable_extension_rate = relative.dot(&self.cable_direction);
        self.cable_direction_rate = (relative - self.cable_extension_rate * self.cable_direction) / distance;
        self
    }

    /// Roll φ, pitch θ, yaw ψ (ZYX: `world_from_body = Rz(ψ) Ry(θ) Rx(φ)`, paper eq. 7), rad.
    pub fn euler_angles(&self) -> Vector3<f64> {
        let (roll, pitch, yaw) = slung_math::rotation::euler_angles(&self.world_from_body);
        Vector3::new(roll, pitch, yaw)
    }

    /// Euler-angle rates (φ̇, θ̇, ψ̇) from the body rates: η̇ = W_η⁻¹ Ω (paper eq. 3), rad/s.
    /// Singular at pitch ±90°, which the controller never commands.
    pub fn euler_rates(&self) -> Vector3<f64> {
        let eta = self.euler_angles();
        let (sp, cp) = slung_math::sin_cos(eta.x);
        let (st, ct) = slung_math::sin_cos(eta.y);
        let w = &self.angular_velocity_body;
        let yaw_rate = (sp * w.y + cp * w.z) / ct;
        Vector3::new(w.x + st * yaw_rate, cp * w.y - sp * w.z, yaw_rate)
    }

    /// The paper's load angles θ_c, φ_c (eq. 5).
    pub fn load_angles(&self) -> LoadAngles {
        let lambda = -self.cable_direction;
        LoadAngles { theta: slung_math::atan2(lambda.x, lambda.z), phi: slung_math::asin(lambda.y.clamp(-1.0, 1.0)) }
    }

    /// Rates of the paper's load angles (θ̇_c, φ̇_c), rad/s.
    pub fn load_angle_rates(&self) -> (f64, f64) {
        let lambda = -self.cable_direction;
        let lambda_rate = -self.cable_direction_rate;
        let horizontal = lambda.x * lambda.x + lambda.z * lambda.z;
        let theta_rate = (lambda_rate.x * lambda.z - lambda.x * lambda_rate.z) / horizontal;
        let phi_rate = lambda_rate.y / horizontal.sqrt();
        (theta_rate, phi_rate)
    }

    /// Angle between the cable and the downward vertical, rad: the load's swing.
    ///
    /// Below 45° from the sine (the cable's horizontal extent), above it from the cosine: the
    /// arc cosine of a cosine near 1 loses half its digits (a 10⁻¹⁶ error in the cosine is a
    /// 10⁻⁸ rad error in the angle), and the arc sine of a small sine is also the cheaper one.
    pub fn swing_angle(&self) -> f64 {
        let n = &self.cable_direction;
        if n.z < -std::f64::consts::FRAC_1_SQRT_2 {
            slung_math::asin((n.x * n.x + n.y * n.y).sqrt().min(1.0))
        } else {
            slung_math::acos((-n.z).clamp(-1.0, 1.0))
        }
    }

    /// Angle between the body z axis and the world z axis, rad: the vehicle's tilt.
    pub fn tilt_angle(&self) -> f64 {
        slung_math::acos(self.tilt_cosine().clamp(-1.0, 1.0))
    }

    /// Cosine of [`State::tilt_angle`]: the world z component of the body z axis. Cheaper
    /// than the angle where only the order matters (the largest tilt has the smallest cosine).
    pub fn tilt_cosine(&self) -> f64 {
        self.body_z().z
    }

    /// The body z axis b₃ = 𝓡 e₃ in the world frame (the thrust's direction).
    ///
    /// The same value, to the bit, as rotating e₃ by the quaternion (`t = 2 q⃗ × e₃`,
    /// `e₃ + w t + q⃗ × t`), with its multiplications by the zeros and ones of e₃ left out: it is
    /// needed at every evaluation of the model.
    #[inline]
    pub fn body_z(&self) -> Vector3<f64> {
        body_z(&self.world_from_body)
    }

    /// Name of the first non-finite part of the state, if any.
    pub fn first_non_finite(&self) -> Option<&'static str> {
        // Fast path, once per step: a sum of finite values is finite unless it overflows, and
        // any NaN or infinity makes it non-finite; only then is each part looked at.
        // Summed as a tree of short independent chains rather than one long one.
        let sum3 = |v: &Vector3<f64>| (v.x + v.y) + v.z;
        let q = &self.world_from_body.coords;
        let sum = ((sum3(&self.position) + sum3(&self.velocity)) + ((q.x + q.y) + (q.z + q.w)))
            + ((sum3(&self.angular_velocity_body) + sum3(&self.cable_direction))
                + (sum3(&self.cable_direction_rate) + (self.cable_extension + self.cable_extension_rate)));
        if sum.is_finite() {
            return None;
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&self.position) {
            Some("position")
        } else if !finite(&self.velocity) {
            Some("velocity")
        } else if !self.world_from_body.coords.iter().all(|x| x.is_finite()) {
            Some("attitude")
        } else if !finite(&self.angular_velocity_body) {
            Some("angular_velocity_body")
        } else if !finite(&self.cable_direction) {
            Some("cable_direction")
        } else if !finite(&self.cable_direction_rate) {
            Some("cable_direction_rate")
        } else if !(self.cable_extension.is_finite() && self.cable_extension_rate.is_finite()) {
            Some("cable_extension")
        } else {
            None
        }
    }

    /// Back onto the constraint manifold: unit quaternion, unit cable direction, and a cable
    /// rate orthogonal to the direction. Integrators call this after every step, which keeps
    /// the constraint drift at round-off level without changing the method's order.
    pub fn projected(mut self) -> Self {
        // One division and a multiplication per component rather than a division per component.
        let q = self.world_from_body.into_inner().coords;
        self.world_from_body = UnitQuaternion::new_unchecked(nalgebra::Quaternion::from(q * (1.0 / q.norm())));
        self.cable_direction *= 1.0 / self.cable_direction.norm();
        let n = self.cable_direction;
        self.cable_direction_rate -= n * n.dot(&self.cable_direction_rate);
        self
    }
}

/// Time derivative of [`State`], plus the cable tension found on the way.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateDerivative {
    /// ξ̇, m/s.
    pub velocity: Vector3<f64>,
    /// ξ̈, m/s².
    pub acceleration: Vector3<f64>,
    /// q̇ of the attitude quaternion (as a plain 4-vector), 1/s.
    pub attitude_rate: Quaternion<f64>,
    /// Ω̇ in the body frame, rad/s².
    pub angular_acceleration_body: Vector3<f64>,
    /// ṅ, 1/s.
    pub cable_direction_rate: Vector3<f64>,
    /// n̈, 1/s².
    pub cable_direction_acceleration: Vector3<f64>,
    /// ė, m/s.
    pub cable_extension_rate: f64,
    /// ë, m/s².
    pub cable_extension_acceleration: f64,
    /// Cable tension T, N (negative means the rigid-cable model no longer holds).
    pub cable_tension: f64,
}

/// R e₃ for `world_from_body` (see [`State::body_z`]): shared with a team's members.
#[inline]
pub(crate) fn body_z(world_from_body: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = world_from_body.coords;
    let (i, j, k, w) = (q.x, q.y, q.z, q.w);
    let (tx, ty) = (j * 2.0, -i * 2.0);
    Vector3::new(tx * w - k * ty, ty * w + k * tx, (i * ty - j * tx) + 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_swing_is_accurate_at_every_angle() {
        use std::f64::consts::FRAC_PI_4;
        // From 1e-7 rad to 170°, either side of the 45° switch: the angle to a few ulps. The arc
        // cosine alone would be 1e-8 rad off at the smallest, a relative error of 0.1.
        for &theta in &[1e-7, 1e-5, 1e-3, 0.1, FRAC_PI_4 - 1e-7, FRAC_PI_4 + 1e-7, 1.2, 3.0] {
            for &azimuth in &[0.0, 1.0, -2.5] {
                let (st, ct) = slung_math::sin_cos(theta);
                let mut state = State::hover(Vector3::zeros());
                state.cable_direction = Vector3::new(st * slung_math::cos(azimuth), st * slung_math::sin(azimuth), -ct);
                let swing = state.swing_angle();
                assert!((swing - theta).abs() <= 4.0 * f64::EPSILON * theta, "θ = {theta}: {swing}");
            }
        }
    }

    #[test]
    fn body_z_is_the_rotation_of_e3_to_the_bit() {
        // Attitudes over the whole sphere, from a fixed lattice of Euler angles.
        for a in 0..7 {
            for b in 0..7 {
                for c in 0..7 {
                    let (roll, pitch, yaw) = (0.9 * f64::from(a) - 2.7, 0.45 * f64::from(b) - 1.35, f64::from(c) - 3.0);
                    let mut state = State::hover(Vector3::zeros());
                    state.world_from_body = slung_math::rotation::from_euler_angles(roll, pitch, yaw);
                    let rotated = state.world_from_body * Vector3::z();
                    assert_eq!(state.body_z(), rotated, "roll {roll}, pitch {pitch}, yaw {yaw}");
                }
            }
        }
    }

    #[test]
    fn load_angles_round_trip() {
        let angles = LoadAngles { theta: 0.3, phi: -0.2 };
        let state = State::hover(Vector3::zeros()).with_load_angles(angles);
        let back = state.load_angles();
        assert_relative_eq!(back.theta, 0.3, epsilon = 1e-14);
        assert_relative_eq!(back.phi, -0.2, epsilon = 1e-14);
        assert_relative_eq!(state.cable_direction.norm(), 1.0, epsilon = 1e-15);
        // Positive θ_c puts the load towards −x (ξ_c = ξ − lΛ).
        assert!(state.cable_direction.x < 0.0);
    }

    #[test]
    fn load_angle_rates_match_finite_differences() {
        let angles = |t: f64| LoadAngles { theta: 0.2 + 0.5 * t, phi: -0.1 + 0.3 * t };
        let n = |t: f64| angles(t).cable_direction();
        let h = 1e-6;
        let mut state = State::hover(Vector3::zeros()).with_load_angles(angles(0.0));
        state.cable_direction_rate = (n(h) - n(-h)) / (2.0 * h);
        let (theta_rate, phi_rate) = state.load_angle_rates();
        assert_relative_eq!(theta_rate, 0.5, epsilon = 1e-7);
        assert_relative_eq!(phi_rate, 0.3, epsilon = 1e-7);
    }

    #[test]
    fn euler_rates_invert_paper_eq_3() {
        let (roll, pitch, yaw) = (0.2, -0.3, 1.1);
        let mut state = State::hover(Vector3::zeros());
        state.world_from_body = slung_math::rotation::from_euler_angles(roll, pitch, yaw);
        let eta_dot = Vector3::new(0.4, -0.7, 0.9);
        let (sp, cp) = slung_math::sin_cos(roll);
        let (st, ct) = slung_math::sin_cos(pitch);
        let w_eta = nalgebra::Matrix3::new(1.0, 0.0, -st, 0.0, cp, sp * ct, 0.0, -sp, cp * ct);
        state.angular_velocity_body = w_eta * eta_dot;
        assert_relative_eq!(state.euler_rates(), eta_dot, epsilon = 1e-12);
    }
}
