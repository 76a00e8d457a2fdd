//! The transcendental functions of every slung result path, in pure Rust.
//!
//! `f64::sin`, `atan2`, `exp`, … call the platform's math library, whose last bits differ
//! between glibc, musl, macOS and Windows; one differing bit in a chaotic closed loop changes a
//! run's log. Every slung crate computes them here instead, on [`libm`] (a Rust port of musl's
//! libm), so a scenario and a seed give the same bits on every platform. `sqrt`, `abs`,
//! `mul_add` and the arithmetic operators are exact or correctly rounded by IEEE 754 and stay
//! as they are.
//!
//! Beside the scalar functions: the rotation conversions slung needs ([`rotation`], Z-Y-X
//! Euler angles, rotation vectors, shortest arcs) and normal draws ([`normal`]), which nalgebra
//! and rand_distr would otherwise compute with the platform's functions. The workspace's
//! `clippy.toml` forbids the platform versions, so a new call cannot slip in.
//!
//! Angles are in radians.
//!
//! ```
//! use nalgebra::Vector3;
//! use slung_math::rotation::{euler_angles, from_euler_angles};
//!
//! assert_eq!(slung_math::sin(0.0), 0.0);
//! assert!((slung_math::atan2(1.0, 1.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
//!
//! // Roll, pitch, yaw (Z-Y-X): a quaternion and back.
//! let attitude = from_euler_angles(0.1, -0.2, 0.3);
//! let (roll, pitch, yaw) = euler_angles(&attitude);
//! assert!((Vector3::new(roll, pitch, yaw) - Vector3::new(0.1, -0.2, 0.3)).amax() < 1e-15);
//! ```

pub mod normal;
pub mod rotation;

/// Sine of `x` (radians).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of `x` (radians).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// Sine and cosine of `x` (radians), in that order.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// Tangent of `x` (radians).
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// Arcsine of `x`, in [−π/2, π/2]; NaN outside [−1, 1].
#[inline]
pub fn asin(x: f64) -> f64 {
    libm::asin(x)
}

/// Arccosine of `x`, in [0, π]; NaN outside [−1, 1].
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}

/// Arctangent of `x`, in (−π/2, π/2).
#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

/// The angle of the point (`x`, `y`) from the positive x axis, in (−π, π].
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// Hyperbolic tangent of `x`.
#[inline]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
}

/// e raised to `x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// Natural logarithm of `x`.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// `x` raised to the real power `y`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// √(x² + y²) without overflow or underflow on the way.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// The functions are the ones they are named after, near their special values.
    #[test]
    fn special_values() {
        assert_eq!(sin(0.0), 0.0);
        assert_eq!(cos(0.0), 1.0);
        assert!((sin(FRAC_PI_2) - 1.0).abs() < 1e-16);
        assert!((cos(PI) + 1.0).abs() < 1e-16);
        assert!((tan(FRAC_PI_4) - 1.0).abs() < 2e-16);
        assert!((asin(1.0) - FRAC_PI_2).abs() < 1e-16);
        assert!((acos(-1.0) - PI).abs() < 1e-16);
        assert!((atan(1.0) - FRAC_PI_4).abs() < 1e-16);
        assert!((atan2(-1.0, -1.0) + 3.0 * FRAC_PI_4).abs() < 1e-15);
        assert!((tanh(1.0) - 0.761_594_155_955_764_9).abs() < 1e-16);
        assert!((exp(1.0) - std::f64::consts::E).abs() < 1e-15);
        assert!((ln(std::f64::consts::E) - 1.0).abs() < 1e-16);
        assert_eq!(powf(2.0, 10.0), 1024.0);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        let (s, c) = sin_cos(0.7);
        assert_eq!((s, c), (sin(0.7), cos(0.7)));
        assert!(asin(1.5).is_nan());
    }

    /// The bits are libm's, whatever the platform: these values were computed by this crate and
    /// pinned, so a change of implementation (or a platform call sneaking back in on a platform
    /// whose libm rounds differently) fails here before it moves a golden hash.
    #[test]
    fn pinned_bits() {
        let cases: [(&str, f64, u64); 6] = [
            ("sin(1e6)", sin(1.0e6), 0xbfd6664b2568d867),
            ("cos(2.5)", cos(2.5), 0xbfe9a2f7ef858b7d),
            ("atan2(0.3, -0.7)", atan2(0.3, -0.7), 0x4005e4c36ca0118a),
            ("exp(-3.7)", exp(-3.7), 0x3f99511fc6871044),
            ("tanh(0.42)", tanh(0.42), 0x3fd9674ee60feef4),
            ("ln(7.25)", ln(7.25), 0x3fffb22e98a1c24e),
        ];
        for (name, value, bits) in cases {
            assert_eq!(value.to_bits(), bits, "{name} = {value:e} (bits {:#018x})", value.to_bits());
        }
    }
}
