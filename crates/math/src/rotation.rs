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
/// At pitch ±π/2 (gimbal lock) only roll ∓ yaw is defined: yaw is then reported as 0. Near the
/// lock the angles still reproduce the attitude to rounding (see [`euler_angles_of_matrix`]).
pub fn euler_angles(attitude: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    euler_angles_of_matrix(&attitude.to_rotation_matrix())
}

/// |sin θ| above which [`euler_angles_of_matrix`] leaves the textbook formulas (pitch beyond
/// ±81.9°, cos θ below 0.14): they divide rounding by cos θ, 1e-13 at cos θ = 2e-3, and at the
/// lock itself leave roll and yaw the angles of rounding noise. The formulas taking over are
/// exact to rounding everywhere; the switch sits far beyond the tilt any flight reaches
/// (≤ 25°), so every flown attitude keeps the textbook formulas' bits.
const NEAR_GIMBAL_LOCK: f64 = 0.99;

/// cos θ below which the pitch is ±π/2 to rounding (a few ulps of the matrix entries): pitch
/// is then reported as ±π/2 and yaw, which is not defined, as 0.
const AT_GIMBAL_LOCK: f64 = 8.0 * f64::EPSILON;

/// (roll, pitch, yaw) of the rotation matrix `rotation`, as [`euler_angles`].
///
/// Near gimbal lock, yaw is read from the first column, (cos θ cos ψ, cos θ sin ψ, −sin θ),
/// and roll from the second row of R_z(−ψ) R = R_y(θ) R_x(φ), which is (0, cos φ, −sin φ)
/// whatever θ: every entry read is of order 1 or enters only through atan2's ratio, so the
/// angles reproduce `rotation` to rounding and pitch, atan2(sin θ, cos θ), is exact to
/// rounding too (asin loses half the digits next to ±1).
pub fn euler_angles_of_matrix(rotation: &Rotation3<f64>) -> (f64, f64, f64) {
    let m = rotation.matrix();
    // R[2,0] = −sin θ; R[2,1] = cos θ sin φ, R[2,2] = cos θ cos φ; R[1,0] = cos θ sin ψ,
    // R[0,0] = cos θ cos ψ. With cos θ > 0 it cancels inside atan2.
    let sin_pitch = -m[(2, 0)];
    if sin_pitch.abs() < NEAR_GIMBAL_LOCK {
        let pitch = crate::asin(sin_pitch);
        let roll = crate::atan2(m[(2, 1)], m[(2, 2)]);
        let yaw = crate::atan2(m[(1, 0)], m[(0, 0)]);
        return (roll, pitch, yaw);
    }
    let cos_pitch = crate::hypot(m[(0, 0)], m[(1, 0)]);
    let (pitch, yaw) = if cos_pitch < AT_GIMBAL_LOCK {
        (std::f64::consts::FRAC_PI_2.copysign(sin_pitch), 0.0)
    } else {
        (crate::atan2(sin_pitch, cos_pitch), crate::atan2(m[(1, 0)], m[(0, 0)]))
    };
    let (sin_yaw, cos_yaw) = crate::sin_cos(yaw);
    // Row 1 of R_z(−ψ) R: −sin ψ R[0,·] + cos ψ R[1,·] = (0, cos φ, −sin φ).
    let roll = crate::atan2(sin_yaw * m[(0, 2)] - cos_yaw * m[(1, 2)], cos_yaw * m[(1, 1)] - sin_yaw * m[(0, 1)]);
    (roll, pitch, yaw)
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

    /// The largest entry of the difference of two attitudes' rotation matrices.
    fn matrix_distance(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
        (a.to_rotation_matrix().matrix() - b.to_rotation_matrix().matrix()).amax()
    }

    /// Rolls and yaws over every quadrant, both signs and the ends of (−π, π].
    const ROLLS_AND_YAWS: [f64; 12] =
        [0.0, 0.3, -0.4, 1.2, -1.9, 2.5, -3.0, 3.1, std::f64::consts::PI, 1e-9, -0.7, 0.7];

    /// At the lock, pitch ±π/2 as `from_euler_angles` builds it: R[2,0] lands within an ulp or
    /// two of ∓1, on either side, and R[2,1], R[2,2], R[0,0], R[1,0] are rounding. Pitch comes
    /// back as ±π/2, yaw as 0 and roll as the one angle that reproduces the attitude. The
    /// textbook formulas alone (asin and atan2 of rounding) return a pitch 1.5e-8 off and an
    /// attitude 0.1 to 0.65 off in its matrix entries at (0.4, −π/2, 0.3) and (0.7, π/2, −0.7).
    #[test]
    fn gimbal_lock_keeps_the_attitude() {
        let half = std::f64::consts::FRAC_PI_2;
        for pitch in [-half, half] {
            for roll in ROLLS_AND_YAWS {
                for yaw in ROLLS_AND_YAWS {
                    let q = from_euler_angles(roll, pitch, yaw);
                    let (r, p, y) = euler_angles(&q);
                    let case = format!("({roll}, {pitch}, {yaw}) → ({r}, {p}, {y})");
                    assert!(r.is_finite() && p.is_finite(), "{case}");
                    assert_eq!(p, pitch, "pitch: {case}");
                    assert_eq!(y, 0.0, "yaw: {case}");
                    // At the lock R = R_z(ψ) R_y(±π/2) R_x(φ) depends on φ ∓ ψ alone.
                    // (Compared through sin(Δ/2), which is blind to whole turns.)
                    let expected = roll - pitch.signum() * yaw;
                    assert!(crate::sin(0.5 * (r - expected)).abs() < 1e-14, "roll ∓ yaw: {case}");
                    let d = matrix_distance(&from_euler_angles(r, p, y), &q);
                    assert!(d < 1e-14, "attitude off by {d:e}: {case}");
                }
            }
        }
        // Exactly at the lock: a quarter turn about y composed from exact matrix entries.
        let m = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        let (r, p, y) = euler_angles(&q);
        assert_eq!((p, y), (half, 0.0));
        assert!(matrix_distance(&from_euler_angles(r, p, y), &q) < 1e-15);
    }

    /// Next to the lock, cos θ from 1e-9 to 0.3 (on both sides of where the textbook formulas
    /// stop): pitch comes back to rounding and the angles reproduce the attitude, though yaw
    /// alone is only as defined as cos θ lets it be. At cos θ = 1e-8, sin θ rounds to ±1 and a
    /// conversion that snaps to ±π/2 there is off by 1e-8.
    #[test]
    fn next_to_gimbal_lock_keeps_the_pitch_and_the_attitude() {
        let half = std::f64::consts::FRAC_PI_2;
        // The switch to the textbook formulas is at cos θ = 0.141 (|sin θ| = 0.99).
        for offset in [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-3, 2e-3, 0.1, 0.14, 0.15, 0.3] {
            for pitch in [half - offset, offset - half] {
                for (roll, yaw) in [(0.4, 0.3), (-2.5, 1.7), (0.7, -0.7), (3.0, -3.0)] {
                    let q = from_euler_angles(roll, pitch, yaw);
                    let (r, p, y) = euler_angles(&q);
                    let case = format!("({roll}, {pitch}, {yaw}) → ({r}, {p}, {y})");
                    assert!((p - pitch).abs() < 2e-15, "pitch: {case}");
                    let d = matrix_distance(&from_euler_angles(r, p, y), &q);
                    assert!(d < 1e-14, "attitude off by {d:e}: {case}");
                }
            }
        }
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
