//! Rotations from and to angles: Z-Y-X Euler angles (roll φ about x, pitch θ about y, yaw ψ
//! about z, applied in that order: R = R_z(ψ) R_y(θ) R_x(φ)), rotation vectors, and the shortest
//! arc between two directions. nalgebra's versions of these call the platform's `sin`, `atan2`
//! and `acos`; these use [`crate`]'s.

use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};

/// The attitude R = R_z(yaw) R_y(pitch) R_x(roll) as a unit quaternion.
pub fn from_euler_angles(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    let (sr, cr) = crate::sin_cos(0.5 * roll);
    let (sp, cp) = crate::sin_cos(0.5 * pitch);
    let (sy, cy) = crate::sin_cos(0.5 * yaw);
    // The product q_z(ψ) q_y(θ) q_x(φ) of the three half-angle quaternions, written out.
    UnitQuaternion::new_unchecked(Quaternion::new(
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ))
}

/// (roll, pitch, yaw) of `attitude`, with pitch in [−π/2, π/2] and roll, yaw in (−π, π].
///
/// At pitch ±π/2 (gimbal lock) only roll ∓ yaw is defined: yaw is then reported as 0.
pub fn euler_angles(attitude: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    euler_angles_of_matrix(&attitude.to_rotation_matrix())
}

/// (roll, pitch, yaw) of the rotation matrix `rotation`, as [`euler_angles`].
pub fn euler_angles_of_matrix(rotation: &Rotation3<f64>) -> (f64, f64, f64) {
    let m = rotation.matrix();
    // R[2,0] = −sin θ; R[2,1] = cos θ sin φ, R[2,2] = cos θ cos φ; R[1,0] = cos θ sin ψ,
    // R[0,0] = cos θ cos ψ. With cos θ > 0 it cancels inside atan2.
    let sin_pitch = -m[(2, 0)];
    if sin_pitch.abs() < 1.0 {
        let pitch = crate::asin(sin_pitch);
        let roll = crate::atan2(m[(2, 1)], m[(2, 2)]);
        let yaw = crate::atan2(m[(1, 0)], m[(0, 0)]);
        (roll, pitch, yaw)
    } else if sin_pitch > 0.0 {
        // θ = π/2: R[0,1] = sin(φ − ψ), R[0,2] = cos(φ − ψ).
        (crate::atan2(m[(0, 1)], m[(0, 2)]), std::f64::consts::FRAC_PI_2, 0.0)
    } else {
        // θ = −π/2: R[0,1] = −sin(φ + ψ), R[0,2] = −cos(φ + ψ).
        (crate::atan2(-m[(0, 1)], -m[(0, 2)]), -std::f64::consts::FRAC_PI_2, 0.0)
    }
}

/// The rotation by |v| rad about v's direction (the exponential map); identity for v = 0.
pub fn from_scaled_axis(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let angle = v.norm();
    if angle == 0.0 {
        return UnitQuaternion::identity();
    }
    let (s, c) = crate::sin_cos(0.5 * angle);
    UnitQuaternion::new_unchecked(Quaternion::from_parts(c, v * (s / angle)))
}

/// The shortest-arc rotation taking the direction of `from` to that of `to`, or `None` when they
/// are opposite (every half turn about a perpendicular axis would do) or one is zero.
///
/// Computed without trigonometry: the quaternion (1 + cos α, sin α n), normalised, is the
/// rotation by α about n, with cos α = â·b̂ and sin α n = â × b̂.
pub fn rotation_between(from: &Vector3<f64>, to: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let (a, b) = (from.try_normalize(0.0)?, to.try_normalize(0.0)?);
    let q = Quaternion::from_parts(1.0 + a.dot(&b), a.cross(&b));
    // Opposite directions leave q ≈ 0: no unique answer.
    (q.norm() > 1e-12).then(|| UnitQuaternion::new_normalize(q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The Euler convention is R_z(ψ) R_y(θ) R_x(φ), built from elementary rotations whose
    /// matrices are written by hand here (no angle conversion of nalgebra's involved).
    #[test]
    fn euler_angles_compose_z_y_x() {
        let (roll, pitch, yaw) = (0.3, -0.5, 2.0);
        let elementary = |axis: usize, angle: f64| {
            let (s, c) = crate::sin_cos(angle);
            let m = match axis {
                0 => nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
                1 => nalgebra::Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
                _ => nalgebra::Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            };
            Rotation3::from_matrix_unchecked(m)
        };
        let expected = elementary(2, yaw) * elementary(1, pitch) * elementary(0, roll);
        let got = from_euler_angles(roll, pitch, yaw).to_rotation_matrix();
        assert_relative_eq!(got.matrix(), expected.matrix(), epsilon = 1e-15);
    }

    #[test]
    fn euler_angles_round_trip_over_the_range() {
        for i in 0..7 {
            for j in 0..7 {
                for k in 0..7 {
                    let roll = -3.0 + 1.0 * i as f64;
                    let pitch = -1.5 + 0.5 * j as f64;
                    let yaw = -3.0 + 1.0 * k as f64;
                    let (r, p, y) = euler_angles(&from_euler_angles(roll, pitch, yaw));
                    let err = (Vector3::new(r, p, y) - Vector3::new(roll, pitch, yaw)).amax();
                    assert!(err < 1e-7, "({roll}, {pitch}, {yaw}) → ({r}, {p}, {y})");
                }
            }
        }
    }

    /// Next to gimbal lock the attitude is still reproduced, and at the lock itself (R[2,0] = ∓1
    /// exactly) with yaw folded into roll.
    #[test]
    fn gimbal_lock_keeps_the_attitude() {
        let half = std::f64::consts::FRAC_PI_2;
        for pitch in [half - 1e-6, -half + 1e-6] {
            let q = from_euler_angles(0.4, pitch, 0.3);
            let (r, p, y) = euler_angles(&q);
            assert!((p - pitch).abs() < 1e-7, "pitch {p}");
            assert!(from_euler_angles(r, p, y).angle_to(&q) < 1e-7, "({r}, {p}, {y})");
        }
        // Exactly at the lock: a half turn about y composed from exact matrix entries.
        let m = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        let (r, p, y) = euler_angles(&q);
        assert_eq!((p, y), (half, 0.0));
        assert!(from_euler_angles(r, p, y).angle_to(&q) < 1e-7);
    }

    #[test]
    fn scaled_axis_is_a_rotation_about_the_axis_by_its_length() {
        let v = Vector3::new(0.2, -0.4, 0.9);
        let q = from_scaled_axis(&v);
        assert_relative_eq!(q * v, v, epsilon = 1e-15);
        // Rotates a perpendicular vector by |v|.
        let u = v.cross(&Vector3::x()).normalize();
        assert_relative_eq!(u.dot(&(q * u)), crate::cos(v.norm()), epsilon = 1e-15);
        assert_eq!(from_scaled_axis(&Vector3::zeros()), UnitQuaternion::identity());
    }

    #[test]
    fn rotation_between_takes_one_direction_to_the_other() {
        let (a, b) = (Vector3::new(1.0, 2.0, -0.5), Vector3::new(-0.3, 0.1, 4.0));
        let q = rotation_between(&a, &b).expect("not opposite");
        assert_relative_eq!(q * a.normalize(), b.normalize(), epsilon = 1e-15);
        // The shortest arc: its axis is perpendicular to both.
        let axis = q.axis().expect("a rotation").into_inner();
        assert!(axis.dot(&a).abs() < 1e-15 && axis.dot(&b).abs() < 1e-15);
        assert!(rotation_between(&a, &-a).is_none());
        assert!(rotation_between(&a, &Vector3::zeros()).is_none());
        assert_eq!(rotation_between(&a, &(2.0 * a)), Some(UnitQuaternion::identity()));
    }
}
