//! Aerodynamic drag and wind (off by default, so the paper's scenarios are unchanged).
//!
//! Quadratic drag on each body, relative to the air:
//!
//! ```text
//! F_drag = −½ ρ (C_d A) |v − w| (v − w)
//! ```
//!
//! with ρ the air density, C_d A the body's drag area, v its velocity and w the wind where it
//! is. The wind is a mean plus gusts, attenuated below a forest canopy:
//!
//! ```text
//! w(z, t) = (w_mean + g(t)) · c(z),    c(z) = exp(a (z/h − 1)) for z < h, 1 above
//! ```
//!
//! (the exponential canopy profile; a ≈ 2–3 for forests). Each gust component g follows the
//! Dryden longitudinal spectrum Φ(ω) = σ² (2L/πV) / (1 + (Lω/V)²): a first-order Gauss–Markov
//! process with time constant τ = L/V and standard deviation σ, discretised exactly,
//! g_{k+1} = e^{−Δt/τ} g_k + σ √(1 − e^{−2Δt/τ}) ξ_k. The lateral and vertical Dryden forms are
//! second order; one first-order form per axis is a simplification. Gusts are seeded.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Drag areas and the air density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DragParams {
    /// C_d·A of the vehicle, m² (0: no drag).
    pub vehicle_drag_area: f64,
    /// C_d·A of the load, m² (0: no drag).
    pub load_drag_area: f64,
    /// Air density ρ, kg/m³.
    pub air_density: f64,
}

impl Default for DragParams {
    fn default() -> Self {
        Self { vehicle_drag_area: 0.0, load_drag_area: 0.0, air_density: 1.225 }
    }
}

/// Quadratic drag force for a drag area (m²), air density (kg/m³) and velocity relative to
/// the air (m/s), N.
pub fn drag_force(drag_area: f64, air_density: f64, relative_velocity: &Vector3<f64>) -> Vector3<f64> {
    -0.5 * air_density * drag_area * relative_velocity.norm() * relative_velocity
}

/// Wind settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindParams {
    /// Mean wind above the canopy, world frame, m/s.
    pub mean: Vector3<f64>,
    /// Gust standard deviation per axis σ, m/s (0: no gusts).
    pub gust_std: Vector3<f64>,
    /// Dryden length scale L, m.
    pub gust_length: f64,
    /// Airspeed V in the Dryden time constant τ = L/V, m/s.
    pub gust_reference_speed: f64,
    /// Canopy height h, m (0: no canopy).
    pub canopy_height: f64,
    /// Canopy attenuation coefficient a.
    pub canopy_attenuation: f64,
}

impl Default for WindParams {
    fn default() -> Self {
        Self {
            mean: Vector3::zeros(),
            gust_std: Vector3::zeros(),
            gust_length: 50.0,
            gust_reference_speed: 5.0,
            canopy_height: 0.0,
            canopy_attenuation: 2.5,
        }
    }
}

impl WindParams {
    /// True when there is no wind at all.
    pub fn is_calm(&self) -> bool {
        self.mean == Vector3::zeros() && self.gust_std == Vector3::zeros()
    }

    /// Fraction of the wind that reaches height `z` (m) under the canopy.
    pub fn canopy_factor(&self, z: f64) -> f64 {
        if self.canopy_height > 0.0 && z < self.canopy_height {
            slung_math::exp(self.canopy_attenuation * (z.max(0.0) / self.canopy_height - 1.0))
        } else {
            1.0
        }
    }
}

/// The wind of one run: its settings, the gust state and its random stream.
#[derive(Debug, Clone)]
pub struct Wind {
    /// Mean wind, gust intensity and length scale, canopy profile.
    pub params: WindParams,
    gust: Vector3<f64>,
    rng: ChaCha8Rng,
}

impl Wind {
    /// A wind whose gusts are drawn from a stream seeded with `seed`, started in its
    /// stationary distribution.
    pub fn new(params: WindParams, seed: u64) -> Self {
        let mut wind = Self { params, gust: Vector3::zeros(), rng: ChaCha8Rng::seed_from_u64(seed) };
        let start = wind.normal();
        wind.gust = start.component_mul(&params.gust_std);
        wind
    }

    fn normal(&mut self) -> Vector3<f64> {
        let mut draw = || slung_math::normal::standard_normal(&mut self.rng);
        Vector3::new(draw(), draw(), draw())
    }

    /// Advances the gusts by `dt` s.
    pub fn advance(&mut self, dt: f64) {
        if self.params.gust_std == Vector3::zeros() {
            return;
        }
        let tau = self.params.gust_length / self.params.gust_reference_speed.max(1e-6);
        let decay = slung_math::exp(-dt / tau);
        let spread = (1.0 - decay * decay).sqrt();
        let noise = self.normal();
        self.gust = self.gust * decay + noise.component_mul(&self.params.gust_std) * spread;
    }

    /// The present gust (before canopy attenuation), m/s.
    pub fn gust(&self) -> Vector3<f64> {
        self.gust
    }

    /// Wind velocity at `position` (world, m), m/s.
    pub fn velocity_at(&self, position: &Vector3<f64>) -> Vector3<f64> {
        (self.params.mean + self.gust) * self.params.canopy_factor(position.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn drag_opposes_relative_motion_quadratically() {
        let f = drag_force(0.05, 1.2, &Vector3::new(2.0, 0.0, 0.0));
        assert_relative_eq!(f, Vector3::new(-0.5 * 1.2 * 0.05 * 4.0, 0.0, 0.0), epsilon = 1e-15);
        let g = drag_force(0.05, 1.2, &Vector3::new(4.0, 0.0, 0.0));
        assert_relative_eq!(g.x / f.x, 4.0, epsilon = 1e-12);
    }

    #[test]
    fn gusts_have_the_asked_spread_and_correlation_time_and_are_seeded() {
        let params = WindParams {
            gust_std: Vector3::new(1.0, 0.5, 0.2),
            gust_length: 10.0,
            gust_reference_speed: 5.0,
            ..Default::default()
        };
        let dt = 0.01;
        let (mut wind, mut again) = (Wind::new(params, 3), Wind::new(params, 3));
        let tau_steps = (2.0 / dt) as usize; // τ = L/V = 2 s
        let mut samples = Vec::new();
        for _ in 0..400_000 {
            wind.advance(dt);
            again.advance(dt);
            assert_eq!(wind.gust(), again.gust());
            samples.push(wind.gust());
        }
        let n = samples.len() as f64;
        let var = |k: usize| samples.iter().map(|g| g[k] * g[k]).sum::<f64>() / n;
        assert_relative_eq!(var(0).sqrt(), 1.0, max_relative = 0.05);
        assert_relative_eq!(var(1).sqrt(), 0.5, max_relative = 0.05);
        assert_relative_eq!(var(2).sqrt(), 0.2, max_relative = 0.05);
        // Autocorrelation at one time constant: e^{-1}.
        let lagged =
            samples.iter().zip(&samples[tau_steps..]).map(|(a, b)| a.x * b.x).sum::<f64>() / (n - tau_steps as f64);
        assert_relative_eq!(lagged / var(0), slung_math::exp(-1f64), epsilon = 0.03);
        assert_ne!(Wind::new(params, 4).gust(), Wind::new(params, 3).gust());
    }

    #[test]
    fn canopy_attenuates_the_wind_below_its_top() {
        let params = WindParams {
            mean: Vector3::new(5.0, 0.0, 0.0),
            canopy_height: 15.0,
            canopy_attenuation: 2.5,
            ..Default::default()
        };
        let wind = Wind::new(params, 0);
        assert_relative_eq!(wind.velocity_at(&Vector3::new(0.0, 0.0, 20.0)).x, 5.0, epsilon = 1e-12);
        assert_relative_eq!(wind.velocity_at(&Vector3::new(0.0, 0.0, 15.0)).x, 5.0, epsilon = 1e-12);
        // At 1.5 m under a 15 m canopy: exp(2.5 (0.1 − 1)) ≈ 0.105 of the wind above.
        assert_relative_eq!(
            wind.velocity_at(&Vector3::new(0.0, 0.0, 1.5)).x,
            5.0 * slung_math::exp(2.5f64 * -0.9),
            epsilon = 1e-12
        );
    }
}
