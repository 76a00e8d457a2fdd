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

    /// Every public function of the crate, as its pinned cases name it.
    const FUNCTIONS: [&str; 13] =
        ["sin", "cos", "sin_cos", "tan", "asin", "acos", "atan", "atan2", "tanh", "exp", "ln", "powf", "hypot"];

    /// `(call as written, value, pinned bits)` for each `call => bits`.
    macro_rules! pinned {
        ($($call:expr => $bits:literal,)*) => { [$((stringify!($call), $call, $bits)),*] };
    }

    /// The bits are libm's, whatever the platform: these values were computed by this crate and
    /// pinned, so a change of implementation (or a platform call sneaking back in on a platform
    /// whose libm rounds differently) fails here before it moves a golden hash. Each function is
    /// pinned at several arguments, the awkward ones among them: next to 0, large (argument
    /// reduction of sin, cos, tan at 1e22, 1e15, 1e8), next to a zero or pole (sin 355, tan π/2),
    /// next to ±1 for asin and acos, every quadrant and both sides of the ±π cut for atan2,
    /// overflow and subnormal ends for exp, ln, powf and hypot, negative bases for powf. And
    /// one argument per function where glibc 2.36 (Debian 12, x86-64) rounds the other way, so
    /// that the platform's function in place of libm's fails here on Linux too.
    #[test]
    fn pinned_bits() {
        let cases: &[(&str, f64, u64)] = &pinned![
            sin(1.0e6) => 0xbfd6664b2568d867, // -3.4999350217129294e-1
            sin(3.0e-4) => 0x3f33a92a2b628f35, // 2.999999955e-4
            sin(-2.0) => 0xbfed18f6ead1b446, // -9.092974268256817e-1
            sin(355.0) => 0xbeff9bd0307d1de3, // -3.014435335948845e-5
            sin(PI) => 0x3ca1a62633145c07, // 1.2246467991473532e-16
            sin(1.0e22) => 0xbfeb453ab76bf397, // -8.522008497671888e-1
            sin(7.496) => 0x3fedf8ad029f1160, // 9.366059352110305e-1; glibc 2.36 1 ulp lower

            cos(2.5) => 0xbfe9a2f7ef858b7d, // -8.011436155469337e-1
            cos(1.0e-5) => 0x3feffffffff920c8, // 9.9999999995e-1
            cos(-7.0) => 0x3fe81ff79ed92017, // 7.539022543433046e-1
            cos(FRAC_PI_2) => 0x3c91a62633145c07, // 6.123233995736766e-17
            cos(1.0e15) => 0xbfe06c154609d33e, // -5.131937377869702e-1
            cos(9.972) => 0xbfeb53bfadab0643, // -8.539732353166943e-1; glibc 2.36 1 ulp lower

            sin_cos(0.7).0 => 0x3fe49d6e694619b8, // 6.44217687237691e-1
            sin_cos(0.7).1 => 0x3fe87996529f9d93, // 7.648421872844885e-1
            sin_cos(-1.0e10).0 => 0x3fdf334c7896a4e3, // 4.875060250875107e-1
            sin_cos(-1.0e10).1 => 0x3febf098901c931a, // 8.73119622676856e-1
            sin_cos(3.0e-9).0 => 0x3e29c511dc3a41df, // 3e-9
            sin_cos(3.0e-9).1 => 0x3ff0000000000000, // 1e0
            sin_cos(-FRAC_PI_4).0 => 0xbfe6a09e667f3bcc, // -7.071067811865475e-1
            sin_cos(-FRAC_PI_4).1 => 0x3fe6a09e667f3bcd, // 7.071067811865476e-1
            sin_cos(5.344).0 => 0xbfe9d393d9a4827a, // -8.070773363907187e-1; glibc 2.36 1 ulp lower
            sin_cos(7.088).1 => 0x3fe62f0fb70e77e6, // 6.932447982142065e-1; glibc 2.36 1 ulp lower

            tan(0.5) => 0x3fe17b4f5bf3474a, // 5.463024898437905e-1
            tan(1.0e-6) => 0x3eb0c6f7a0b5f3b3, // 1.0000000000003333e-6
            tan(1.0e-4 - FRAC_PI_2) => 0xc0c387fffee8566d, // -9.999999966661644e3
            tan(FRAC_PI_2) => 0x434d02967c31cdb5, // 1.633123935319537e16
            tan(1.0e8) => 0xc004829e83f49589, // -2.5637789067283774e0
            tan(-2.2) => 0x3ff5fb2de2b500ec, // 1.3738230567687948e0; glibc 2.36 1 ulp lower

            asin(0.5) => 0x3fe0c152382d7366, // 5.235987755982989e-1
            asin(1.0e-9) => 0x3e112e0be826d695, // 1e-9
            asin(-0.999_999_9) => 0xbff920266447a7fa, // -1.5703491131957876e0
            asin(1.0 - 1.0e-12) => 0x3ff921f9d8a53c2f, // 1.5707949125969767e0
            asin(-0.3) => 0xbfd380159e14f6ff, // -3.046926540153975e-1
            asin(-0.766) => 0xbfebec4d5f3fc0c4, // -8.725954876263349e-1; glibc 2.36 1 ulp lower

            acos(0.3) => 0x3ff441f5ecbeef59, // 1.2661036727794992e0
            acos(-0.6) => 0x4001b6e192ebbe44, // 2.214297435588181e0
            acos(1.0 - 1.0e-12) => 0x3eb7b9ef0e8f28a8, // 1.4141979198683931e-6
            acos(-1.0 + 1.0e-12) => 0x400921fa9674b4a4, // 3.1415912393918735e0
            acos(1.0e-300) => 0x3ff921fb54442d18, // 1.5707963267948966e0
            acos(0.389) => 0x3ff2bd712480b41e, // 1.1712504793060883e0; glibc 2.36 1 ulp higher

            atan(1.0e-7) => 0x3e7ad7f29abcaf2f, // 9.999999999999966e-8
            atan(0.4375) => 0x3fda64eec3cc23fd, // 4.124104415973873e-1
            atan(-3.0) => 0xbff3fc176b7a8560, // -1.2490457723982544e0
            atan(1.0e300) => 0x3ff921fb54442d18, // 1.5707963267948966e0
            atan(-0.8) => 0xbfe5977a5103ea93, // -6.747409422235527e-1
            atan(2.357) => 0x3ff2b675972adc46, // 1.1695457367875561e0; glibc 2.36 1 ulp higher

            atan2(0.3, -0.7) => 0x4005e4c36ca0118a, // 2.7367008673047097e0
            atan2(2.0, 3.0) => 0x3fe2d0ead6066395, // 5.880026035475675e-1
            atan2(-0.3, -0.7) => 0xc005e4c36ca0118a, // -2.7367008673047097e0
            atan2(-2.0, 3.0) => 0xbfe2d0ead6066395, // -5.880026035475675e-1
            atan2(1.0e-300, -1.0) => 0x400921fb54442d18, // 3.141592653589793e0
            atan2(-1.0e-300, -1.0) => 0xc00921fb54442d18, // -3.141592653589793e0
            atan2(0.0, -1.0) => 0x400921fb54442d18, // 3.141592653589793e0
            atan2(-0.0, -1.0) => 0xc00921fb54442d18, // -3.141592653589793e0
            atan2(5.0, 1.0e-10) => 0x3ff921fb5442cd40, // 1.5707963267748966e0
            atan2(-5.0, -1.0e-10) => 0xbff921fb54458cf1, // -1.5707963268148968e0
            atan2(4.801, 7.444) => 0x3fe25482a1f4dc80, // 5.728161967480361e-1; glibc 2.36 1 ulp lower

            tanh(0.42) => 0x3fd9674ee60feef4, // 3.969304320050775e-1
            tanh(1.0e-9) => 0x3e112e0be826d695, // 1e-9
            tanh(0.55) => 0x3fe00442f6419204, // 5.005202111902354e-1
            tanh(-3.0) => 0xbfefd77d111a0b00, // -9.950547536867305e-1
            tanh(19.0) => 0x3fefffffffffffff, // 9.999999999999999e-1
            tanh(-0.549) => 0xbfdffc3cce48227e, // -4.997703566046211e-1; glibc 2.36 1 ulp higher

            exp(-3.7) => 0x3f99511fc6871044, // 2.4723526470339388e-2
            exp(1.0e-10) => 0x3ff000000006df38, // 1.0000000001e0
            exp(0.5) => 0x3ffa61298e1e069c, // 1.6487212707001282e0
            exp(700.0) => 0x7f0d945df4f8ec8e, // 1.0142320547350045e304
            exp(-745.0) => 0x0000000000000001, // 5e-324
            exp(-0.346_573_590_279_972_64) => 0x3fe6a09e667f3bcc, // 7.071067811865475e-1
            exp(16.952) => 0x4175f4d35983dd4c, // 2.3022901594693467e7; glibc 2.36 1 ulp lower

            ln(7.25) => 0x3fffb22e98a1c24e, // 1.9810014688665833e0
            ln(1.0 + 1.0e-10) => 0x3ddb7cdffffa18d8, // 1.000000082690371e-10
            ln(0.999) => 0xbf5064670d979b73, // -1.0005003335835344e-3
            ln(1.0e-300) => 0xc085963447f87fb5, // -6.907755278982137e2
            ln(1.7e308) => 0x40862dd08fdc6f88, // 7.097268368932282e2
            ln(5.0e-324) => 0xc0874385446d71c3, // -7.444400719213812e2
            ln(86.083) => 0x4011d23d4b893738, // 4.4553119471072975e0; glibc 2.36 1 ulp lower

            powf(2.0, 0.5) => 0x3ff6a09e667f3bcd, // 1.4142135623730951e0
            powf(1.5, 100.0) => 0x43969194f299cdda, // 4.065611775352152e17
            powf(0.3, -2.7) => 0x4039cf20361e0165, // 2.5809085256887005e1
            powf(-2.0, 3.0) => 0xc020000000000000, // -8e0
            powf(1.000_000_1, 1.0e7) => 0x4005bf0a790ce6f2, // 2.7182816941320818e0
            powf(10.0, -300.0) => 0x01a56e1fc2f8f359, // 1e-300
            powf(-0.5, -7.0) => 0xc060000000000000, // -1.28e2
            powf(3.506, 9.655) => 0x410638a5c80a2268, // 1.8203672267557983e5; glibc 2.36 1 ulp higher

            hypot(0.1, 0.2) => 0x3fcc9f25c5bfedd9, // 2.2360679774997896e-1
            hypot(-2.5, 7.1) => 0x401e1bf0428ea595, // 7.527283706623526e0
            hypot(1.0, 1.0e-10) => 0x3ff0000000000000, // 1e0
            hypot(1.0e300, 1.0e300) => 0x7e40e4d50f99b211, // 1.4142135623730952e300
            hypot(3.0e-310, -4.0e-310) => 0x00005c0ab9347ed7, // 5e-310
            hypot(1.462, -0.061) => 0x3ff7698feb86d057, // 1.4632720184572656e0; glibc 2.36 1 ulp lower
        ];
        for &(call, value, bits) in cases {
            assert_eq!(value.to_bits(), bits, "{call} = {value:e} (bits {:#018x})", value.to_bits());
        }
        // No function is left out, and none is pinned at fewer than four arguments.
        for function in FUNCTIONS {
            let n = cases.iter().filter(|(call, ..)| call.split('(').next() == Some(function)).count();
            assert!(n >= 4, "{function} pinned at {n} arguments");
        }
    }
}
