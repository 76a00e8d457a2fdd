//! Normal (Gaussian) draws from any `rand` generator, by Marsaglia's polar method: a uniform
//! point (u, v) in the unit disc (rejection from the square), s = u² + v², and
//! u·√(−2 ln s / s) is standard normal. It needs one logarithm and one square root per draw,
//! both pure Rust or IEEE-exact, where rand_distr's ziggurat calls the platform's `exp` and
//! `ln` in its tails. The second normal of each pair is not kept: a draw is a pure function of
//! the generator's stream, with no hidden state.

use rand::{Rng, RngExt};

/// One draw of the standard normal distribution N(0, 1).
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    loop {
        let u = 2.0 * rng.random::<f64>() - 1.0;
        let v = 2.0 * rng.random::<f64>() - 1.0;
        let s = u * u + v * v;
        // s = 0 would divide by zero and s ≥ 1 lies outside the disc; about 21% of the pairs
        // are rejected.
        if s > 0.0 && s < 1.0 {
            return u * (-2.0 * crate::ln(s) / s).sqrt();
        }
    }
}

/// The normal distribution N(mean, std²), checked once at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal {
    mean: f64,
    std: f64,
}

impl Normal {
    /// N(`mean`, `std`²), or `None` unless both are finite and `std` ≥ 0.
    pub fn new(mean: f64, std: f64) -> Option<Self> {
        (mean.is_finite() && std.is_finite() && std >= 0.0).then_some(Self { mean, std })
    }

    /// One draw: `mean + std · z` with z standard normal.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.mean + self.std * standard_normal(rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The first four moments of 200,000 draws match N(0, 1)'s (0, 1, 0, 3) within about five
    /// standard errors, and so does the fraction beyond 2σ (0.0455): a wrong factor in the
    /// transform (√(−ln s / s), say, σ = 0.71) or a draw from the square instead of the disc
    /// fails.
    #[test]
    fn moments_are_those_of_the_standard_normal() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let draws: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let moment = |k: i32| draws.iter().map(|x| x.powi(k)).sum::<f64>() / n as f64;
        let se = 1.0 / (n as f64).sqrt();
        assert!(moment(1).abs() < 5.0 * se, "mean {}", moment(1));
        assert!((moment(2) - 1.0).abs() < 5.0 * 2f64.sqrt() * se, "variance {}", moment(2));
        assert!(moment(3).abs() < 5.0 * 15f64.sqrt() * se, "third moment {}", moment(3));
        assert!((moment(4) - 3.0).abs() < 5.0 * 96f64.sqrt() * se, "fourth moment {}", moment(4));
        let tail = draws.iter().filter(|x| x.abs() > 2.0).count() as f64 / n as f64;
        assert!((tail - 0.0455).abs() < 5.0 * (0.0455f64 * 0.9545).sqrt() * se, "tail {tail}");
    }

    #[test]
    fn normal_scales_and_shifts() {
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(3), ChaCha8Rng::seed_from_u64(3));
        let normal = Normal::new(2.0, 0.5).expect("valid");
        for _ in 0..100 {
            assert_eq!(normal.sample(&mut a), 2.0 + 0.5 * standard_normal(&mut b));
        }
        assert!(Normal::new(0.0, -1.0).is_none() && Normal::new(f64::NAN, 1.0).is_none());
        assert_eq!(Normal::new(1.5, 0.0).expect("valid").sample(&mut a), 1.5);
    }
}
