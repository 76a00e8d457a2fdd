//! What the controller measures: ideal by default; optionally seeded Gaussian noise and a
//! latency, like a motion-capture system (the paper used OptiTrack), and the slowly wandering
//! errors of a GPS + IMU navigation solution ([`NavigationErrors`]), the state estimate a
//! vehicle has outdoors.
//!
//! Each navigation error e is a second-order Gauss–Markov process of standard deviation σ and
//! correlation time τ: a first-order process d low-passed once more,
//!
//! ```text
//!   d(t + Δt) = e^{−Δt/τ} d(t) + √2 σ √(1 − e^{−2Δt/τ}) ξ,    ξ ~ N(0, 1)
//!   τ ė = d − e      ⇒   autocorrelation (1 + |s|/τ) e^{−|s|/τ}
//! ```
//!
//! started from its stationary distribution. A first-order error would jump by
//! σ √(2Δt/τ) at every sample (5 cm per control tick for a 1.5 m, 60 s GPS error), a noise
//! no navigation filter puts out; the second-order one is smooth over a control period. Position error of a consumer GPS is
//! metres, correlated over about a minute; RTK brings it to centimetres. The attitude error of
//! an AHRS is a fraction of a degree in roll and pitch and a few degrees in heading; the gyro
//! adds a bias of a few mrad/s.

use std::collections::VecDeque;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use slung_dynamics::State;

use crate::ControlError;

/// Errors of a GPS + IMU navigation solution, each a Gauss–Markov process (module docs).
/// Standard deviations are per axis (world x, y, z for position and velocity; roll, pitch,
/// yaw for attitude; body axes for the gyro bias). All zero by default.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationErrors {
    /// Position error σ per world axis, m.
    pub position_std: [f64; 3],
    /// Correlation time of the position error, s.
    pub position_correlation_s: f64,
    /// Velocity error σ per world axis, m/s, on top of the position error's own rate (which
    /// the velocity estimate always carries: RMS σ_p / τ_p).
    pub velocity_std: [f64; 3],
    /// Correlation time of the velocity error, s.
    pub velocity_correlation_s: f64,
    /// Attitude error σ in roll, pitch, yaw, degrees.
    pub attitude_std_deg: [f64; 3],
    /// Correlation time of the attitude error, s.
    pub attitude_correlation_s: f64,
    /// Gyro bias σ per body axis, rad/s.
    pub gyro_bias_std: [f64; 3],
    /// Correlation time of the gyro bias, s.
    pub gyro_bias_correlation_s: f64,
}

impl NavigationErrors {
    /// A consumer GPS receiver with a MEMS IMU: position σ 1.5 m horizontal and 3 m vertical
    /// over 60 s (so its velocity errs by 0.025 m/s horizontally), attitude 0.5°/0.5°/2° over
    /// 30 s, gyro bias 5 mrad/s over 100 s.
    pub fn consumer_gps() -> Self {
        Self {
            position_std: [1.5, 1.5, 3.0],
            position_correlation_s: 60.0,
            velocity_std: [0.0; 3],
            velocity_correlation_s: 0.0,
            attitude_std_deg: [0.5, 0.5, 2.0],
            attitude_correlation_s: 30.0,
            gyro_bias_std: [0.005; 3],
            gyro_bias_correlation_s: 100.0,
        }
    }

    /// True when every error is zero.
    pub fn is_zero(&self) -> bool {
        [self.position_std, self.velocity_std, self.attitude_std_deg, self.gyro_bias_std]
            .iter()
            .all(|v| v.iter().all(|x| *x == 0.0))
    }

    fn validate(&self) -> Result<(), ControlError> {
        let groups = [
            (
                "sensor.navigation.position_std",
                self.position_std,
                "sensor.navigation.position_correlation_s",
                self.position_correlation_s,
            ),
            (
                "sensor.navigation.velocity_std",
                self.velocity_std,
                "sensor.navigation.velocity_correlation_s",
                self.velocity_correlation_s,
            ),
            (
                "sensor.navigation.attitude_std_deg",
                self.attitude_std_deg,
                "sensor.navigation.attitude_correlation_s",
                self.attitude_correlation_s,
            ),
            (
                "sensor.navigation.gyro_bias_std",
                self.gyro_bias_std,
                "sensor.navigation.gyro_bias_correlation_s",
                self.gyro_bias_correlation_s,
            ),
        ];
        for (name, std, tau_name, tau) in groups {
            if let Some(bad) = std.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(ControlError::InvalidSetting { name, value: *bad, reason: "must be finite and >= 0" });
            }
            if std.iter().any(|x| *x > 0.0) && !(tau.is_finite() && tau > 0.0) {
                return Err(ControlError::InvalidSetting {
                    name: tau_name,
                    value: tau,
                    reason: "a non-zero error needs a finite correlation time > 0 s",
                });
            }
        }
        Ok(())
    }
}

/// A vector of independent second-order Gauss–Markov errors: a first-order process `drive`
/// of spread √2 σ, low-passed with the same time constant. The result has spread σ and is
/// smooth over a control period, like the output of a navigation filter.
#[derive(Debug, Clone, Copy)]
struct GaussMarkov {
    std: Vector3<f64>,
    correlation_s: f64,
    drive: Vector3<f64>,
    value: Vector3<f64>,
}

impl GaussMarkov {
    fn new(std: [f64; 3], correlation_s: f64, rng: &mut ChaCha8Rng) -> Self {
        let std = Vector3::from(std);
        // Stationary start: Var(value) = σ², Cov(value, drive) = Var(drive)/2 = σ²; drawn as
        // value = σ ξ₁ and drive = value + σ ξ₂ (so Var(drive) = 2σ²).
        let value = std.component_mul(&standard_normal(rng));
        let drive = value + std.component_mul(&standard_normal(rng));
        Self { std, correlation_s, drive, value }
    }

    /// The error's time derivative, (d − e)/τ.
    fn rate(&self) -> Vector3<f64> {
        if self.std == Vector3::zeros() { Vector3::zeros() } else { (self.drive - self.value) / self.correlation_s }
    }

    fn advance(&mut self, dt: f64, rng: &mut ChaCha8Rng) {
        if self.std == Vector3::zeros() {
            return;
        }
        let a = slung_math::exp(-dt / self.correlation_s);
        // The low-pass stage exactly for a drive held over dt (dt ≪ τ), then the drive.
        self.value = self.drive + (self.value - self.drive) * a;
        let spread = (1.0 - a * a).max(0.0).sqrt() * std::f64::consts::SQRT_2;
        self.drive = a * self.drive + spread * self.std.component_mul(&standard_normal(rng));
    }
}

fn standard_normal(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let mut draw = || slung_math::normal::standard_normal(rng);
    Vector3::new(draw(), draw(), draw())
}

/// The navigation errors' processes and their own random stream (so that turning them on
/// does not change the white noise of a run).
#[derive(Debug, Clone)]
struct Navigation {
    rng: ChaCha8Rng,
    last_time: Option<f64>,
    position: GaussMarkov,
    velocity: GaussMarkov,
    attitude: GaussMarkov,
    gyro_bias: GaussMarkov,
}

impl Navigation {
    fn new(e: &NavigationErrors, seed: u64) -> Self {
        // A distinct stream: the seed mixed with a constant (SplitMix64's increment).
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
        let attitude_std = e.attitude_std_deg.map(f64::to_radians);
        Self {
            position: GaussMarkov::new(e.position_std, e.position_correlation_s, &mut rng),
            velocity: GaussMarkov::new(e.velocity_std, e.velocity_correlation_s, &mut rng),
            attitude: GaussMarkov::new(attitude_std, e.attitude_correlation_s, &mut rng),
            gyro_bias: GaussMarkov::new(e.gyro_bias_std, e.gyro_bias_correlation_s, &mut rng),
            last_time: None,
            rng,
        }
    }

    /// The errors at time `t`.
    fn at(&mut self, t: f64) -> [Vector3<f64>; 4] {
        let dt = self.last_time.map_or(0.0, |last| (t - last).max(0.0));
        self.last_time = Some(t);
        let rng = &mut self.rng;
        if dt > 0.0 {
            self.position.advance(dt, rng);
            self.velocity.advance(dt, rng);
            self.attitude.advance(dt, rng);
            self.gyro_bias.advance(dt, rng);
        }
        // The velocity estimate errs by the position error's rate (they come from one filter)
        // plus its own independent part.
        [self.position.value, self.position.rate() + self.velocity.value, self.attitude.value, self.gyro_bias.value]
    }
}

/// Noise levels (standard deviations, per axis) and latency of the measurements.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorParams {
    /// Position noise, m.
    pub position_std: f64,
    /// Velocity noise, m/s.
    pub velocity_std: f64,
    /// Attitude noise (small random rotation per axis), rad.
    pub attitude_std: f64,
    /// Body-rate noise, rad/s.
    pub angular_velocity_std: f64,
    /// Cable-direction noise (small random rotation per axis), rad.
    pub cable_direction_std: f64,
    /// Cable-direction-rate noise, 1/s.
    pub cable_direction_rate_std: f64,
    /// Age of every measurement when the controller gets it, s.
    pub latency_s: f64,
    /// Slowly wandering errors of a GPS + IMU navigation solution (none by default).
    pub navigation: NavigationErrors,
}

impl SensorParams {
    /// True when the sensor adds nothing and delays nothing.
    pub fn is_ideal(&self) -> bool {
        *self == Self::default()
    }

    /// Checks that every value is finite and non-negative.
    pub fn validate(&self) -> Result<(), ControlError> {
        let values = [
            ("sensor.position_std", self.position_std),
            ("sensor.velocity_std", self.velocity_std),
            ("sensor.attitude_std", self.attitude_std),
            ("sensor.angular_velocity_std", self.angular_velocity_std),
            ("sensor.cable_direction_std", self.cable_direction_std),
            ("sensor.cable_direction_rate_std", self.cable_direction_rate_std),
            ("sensor.latency_s", self.latency_s),
        ];
        for (name, value) in values {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControlError::InvalidParameter { name, value });
            }
        }
        self.navigation.validate()
    }
}

/// A sensor: its settings, its random stream and its delay line.
#[derive(Debug, Clone)]
pub struct Sensor {
    params: SensorParams,
    rng: ChaCha8Rng,
    history: VecDeque<(f64, State)>,
    navigation: Option<Navigation>,
}

impl Sensor {
    /// A sensor whose noise is drawn from a stream seeded with `seed`: same seed, same noise.
    pub fn new(params: SensorParams, seed: u64) -> Self {
        let navigation = (!params.navigation.is_zero()).then(|| Navigation::new(&params.navigation, seed));
        Self { params, rng: ChaCha8Rng::seed_from_u64(seed), history: VecDeque::new(), navigation }
    }

    /// An ideal sensor.
    pub fn ideal() -> Self {
        Self::new(SensorParams::default(), 0)
    }

    /// Whether the sensor adds nothing and delays nothing: its measurement is the truth.
    pub fn is_ideal(&self) -> bool {
        self.params.is_ideal()
    }

    /// Whether it keeps a history of true states ([`Sensor::record`]): it has a latency.
    pub fn keeps_history(&self) -> bool {
        self.params.latency_s > 0.0
    }

    /// Records the true state at time `t`; needed at every physics step when there is latency.
    pub fn record(&mut self, t: f64, truth: &State) {
        if self.params.latency_s > 0.0 {
            self.history.push_back((t, *truth));
            // Keep one sample older than the latency so there is always one to return.
            while self.history.len() > 1 && self.history[1].0 <= t - self.params.latency_s {
                self.history.pop_front();
            }
        }
    }

    /// The measurement at time `t` of the state whose current truth is `truth`.
    pub fn measure(&mut self, t: f64, truth: &State) -> State {
        if self.params.is_ideal() {
            return *truth;
        }
        let mut measured = if self.params.latency_s > 0.0 {
            self.history.iter().rev().find(|(time, _)| *time <= t - self.params.latency_s).map_or(
                // Before the first delayed sample exists, the oldest one stands in.
                self.history.front().map_or(*truth, |(_, s)| *s),
                |(_, s)| *s,
            )
        } else {
            *truth
        };
        let p = self.params;
        measured.position += self.gaussian(p.position_std);
        measured.velocity += self.gaussian(p.velocity_std);
        measured.world_from_body =
            slung_math::rotation::from_scaled_axis(&self.gaussian(p.attitude_std)) * measured.world_from_body;
        measured.angular_velocity_body += self.gaussian(p.angular_velocity_std);
        measured.cable_direction =
            slung_math::rotation::from_scaled_axis(&self.gaussian(p.cable_direction_std)) * measured.cable_direction;
        measured.cable_direction_rate += self.gaussian(p.cable_direction_rate_std);
        if let Some(navigation) = &mut self.navigation {
            let [position, velocity, attitude, gyro_bias] = navigation.at(t);
            measured.position += position;
            measured.velocity += velocity;
            let (roll, pitch, yaw) = slung_math::rotation::euler_angles(&measured.world_from_body);
            measured.world_from_body =
                slung_math::rotation::from_euler_angles(roll + attitude.x, pitch + attitude.y, yaw + attitude.z);
            measured.angular_velocity_body += gyro_bias;
        }
        measured.projected()
    }

    fn gaussian(&mut self, std: f64) -> Vector3<f64> {
        if std == 0.0 {
            return Vector3::zeros();
        }
        let mut draw = || slung_math::normal::standard_normal(&mut self.rng);
        Vector3::new(draw(), draw(), draw()) * std
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_seeded_and_has_the_asked_spread() {
        let params = SensorParams { position_std: 0.01, ..Default::default() };
        let truth = State::hover(Vector3::zeros());
        let mut a = Sensor::new(params, 7);
        let mut b = Sensor::new(params, 7);
        let mut sum_sq = 0.0;
        for i in 0..20_000 {
            let m = a.measure(i as f64, &truth);
            assert_eq!(m, b.measure(i as f64, &truth));
            sum_sq += m.position.norm_squared();
        }
        let std = (sum_sq / (3.0 * 20_000.0)).sqrt();
        assert!((std - 0.01).abs() < 3e-4, "std {std}");
    }

    #[test]
    fn navigation_errors_have_the_asked_spread_and_correlation_time() {
        let (sigma, tau, dt) = (1.5, 2.0, 0.1);
        let navigation =
            NavigationErrors { position_std: [sigma, 0.0, 0.0], position_correlation_s: tau, ..Default::default() };
        let params = SensorParams { navigation, ..Default::default() };
        let truth = State::hover(Vector3::zeros());
        let mut sensor = Sensor::new(params, 11);
        let errors: Vec<f64> = (0..200_000).map(|k| sensor.measure(k as f64 * dt, &truth).position.x).collect();
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let variance = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n;
        assert!((variance.sqrt() - sigma).abs() < 0.05 * sigma, "std {}", variance.sqrt());
        // Autocorrelation at a lag of τ: 2/e for the second-order process.
        let lag = (tau / dt).round() as usize;
        let covariance =
            errors.iter().zip(&errors[lag..]).map(|(a, b)| (a - mean) * (b - mean)).sum::<f64>() / (n - lag as f64);
        let correlation = covariance / variance;
        assert!((correlation - 2.0 * slung_math::exp(-1.0f64)).abs() < 0.05, "correlation at τ: {correlation}");
        // Smooth: one sample to the next moves by about σ Δt / τ (RMS), not the first-order
        // process's σ √(2Δt/τ).
        let step = (errors.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / n).sqrt();
        assert!((step - sigma * dt / tau).abs() < 0.2 * sigma * dt / tau, "RMS step {step}");
    }

    #[test]
    fn navigation_errors_leave_the_white_noise_alone_and_velocity_errs_by_the_position_rate() {
        let white = SensorParams { velocity_std: 0.01, cable_direction_rate_std: 0.01, ..Default::default() };
        let both = SensorParams { navigation: NavigationErrors::consumer_gps(), ..white };
        let truth = State::hover(Vector3::zeros());
        let (mut a, mut b) = (Sensor::new(white, 5), Sensor::new(both, 5));
        let dt = 0.01;
        let mut previous: Option<(Vector3<f64>, Vector3<f64>)> = None;
        for k in 0..1000 {
            let t = k as f64 * dt;
            let (ma, mb) = (a.measure(t, &truth), b.measure(t, &truth));
            // The same white noise, draw for draw (the cable is not a navigation output).
            assert_eq!(ma.cable_direction_rate, mb.cable_direction_rate);
            assert_eq!(ma.position, Vector3::zeros());
            // b's velocity error is the rate of its position error.
            let (position_error, velocity_error) = (mb.position, mb.velocity - ma.velocity);
            if let Some((p, v)) = previous {
                let finite_difference: Vector3<f64> = (position_error - p) / dt;
                assert!((finite_difference - v).norm() < 1e-3 * v.norm().max(1e-3), "{finite_difference} vs {v}");
            }
            previous = Some((position_error, velocity_error));
        }
    }

    #[test]
    fn latency_returns_the_state_that_old() {
        let params = SensorParams { latency_s: 0.05, ..Default::default() };
        let mut sensor = Sensor::new(params, 0);
        let dt = 1e-3;
        for k in 0..=200 {
            let t = k as f64 * dt;
            sensor.record(t, &State::hover(Vector3::new(t, 0.0, 0.0)));
        }
        let m = sensor.measure(0.2, &State::hover(Vector3::new(0.2, 0.0, 0.0)));
        assert!((m.position.x - 0.15).abs() < 1.01e-3, "got {}", m.position.x);
    }
}
