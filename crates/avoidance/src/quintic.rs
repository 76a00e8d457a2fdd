//! Quintic blends: the polynomial x(t), t ∈ [0, T], that leaves (x₀, ẋ₀, ẍ₀) and arrives at
//! (x₁, 0, 0), then holds x₁. Position, rate and acceleration are continuous at both ends, so a
//! path built from them can be replanned from any of its own instants without a jump in the
//! commanded acceleration (Werling et al., ICRA 2010, use the same family for lateral moves).

/// x(t) = Σ cᵢ tⁱ on [0, T], then x₁.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Quintic {
    coefficients: [f64; 6],
    duration: f64,
    end: f64,
}

impl Quintic {
    /// From value, rate and acceleration (`start`) to rest at `end` in `duration` s (> 0).
    pub(crate) fn to_rest(start: [f64; 3], end: f64, duration: f64) -> Self {
        let [x0, v0, a0] = start;
        let t = duration;
        let (t2, t3) = (t * t, t * t * t);
        let (t4, t5) = (t3 * t, t3 * t2);
        let dx = end - x0;
        // The three end conditions x(T) = x₁, ẋ(T) = 0, ẍ(T) = 0, solved in closed form.
        let c3 = (10.0 * dx - 6.0 * v0 * t - 1.5 * a0 * t2) / t3;
        let c4 = (-15.0 * dx + 8.0 * v0 * t + 1.5 * a0 * t2) / t4;
        let c5 = (6.0 * dx - 3.0 * v0 * t - 0.5 * a0 * t2) / t5;
        Self { coefficients: [x0, v0, 0.5 * a0, c3, c4, c5], duration, end }
    }

    /// Holds `value` for ever.
    pub(crate) fn constant(value: f64) -> Self {
        Self { coefficients: [value, 0.0, 0.0, 0.0, 0.0, 0.0], duration: 0.0, end: value }
    }

    /// Value, rate and acceleration at `t` s after the start.
    pub(crate) fn eval(&self, t: f64) -> [f64; 3] {
        if t >= self.duration {
            return [self.end, 0.0, 0.0];
        }
        let t = t.max(0.0);
        let [c0, c1, c2, c3, c4, c5] = self.coefficients;
        let x = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))));
        let v = c1 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)));
        let a = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5));
        [x, v, a]
    }

    /// ∫₀ᵗ x, exact (the blend's area, then the held value's).
    pub(crate) fn integral(&self, t: f64) -> f64 {
        let t = t.max(0.0);
        let within = t.min(self.duration);
        let [c0, c1, c2, c3, c4, c5] = self.coefficients;
        let s = within;
        let area = s * (c0 + s * (c1 / 2.0 + s * (c2 / 3.0 + s * (c3 / 4.0 + s * (c4 / 5.0 + s * c5 / 6.0)))));
        area + self.end * (t - within)
    }

    /// Value at the end of the blend.
    pub(crate) fn end(&self) -> f64 {
        self.end
    }
}

#[cfg(test)]
mod tests {
    use approx::assert_abs_diff_eq;

    use super::*;

    #[test]
    fn meets_its_end_conditions_and_its_derivatives_are_consistent() {
        let q = Quintic::to_rest([0.3, -0.7, 1.9], 2.0, 2.5);
        let [x, v, a] = q.eval(0.0);
        assert_abs_diff_eq!(x, 0.3, epsilon = 1e-15);
        assert_abs_diff_eq!(v, -0.7, epsilon = 1e-15);
        assert_abs_diff_eq!(a, 1.9, epsilon = 1e-15);
        // Just before the end the polynomial itself is at rest at the end value.
        let [x, v, a] = q.eval(2.5 - 1e-9);
        assert_abs_diff_eq!(x, 2.0, epsilon = 1e-9);
        assert_abs_diff_eq!(v, 0.0, epsilon = 1e-8);
        assert_abs_diff_eq!(a, 0.0, epsilon = 1e-7);
        // Rate and acceleration are the derivatives of value and rate (central differences).
        let h = 1e-5;
        for t in [0.4, 1.1, 2.0] {
            let (lo, mid, hi) = (q.eval(t - h), q.eval(t), q.eval(t + h));
            assert_abs_diff_eq!((hi[0] - lo[0]) / (2.0 * h), mid[1], epsilon = 1e-8);
            assert_abs_diff_eq!((hi[1] - lo[1]) / (2.0 * h), mid[2], epsilon = 1e-8);
        }
    }

    #[test]
    fn integral_is_the_area_under_the_blend_and_the_hold() {
        let q = Quintic::to_rest([1.0, 0.0, 0.0], 0.4, 2.0);
        // Simpson's rule on a quintic over [0, 2] with 2,000 intervals: error ~1e-13.
        let n = 2000;
        let h = 2.0 / n as f64;
        let simpson: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * q.eval(i as f64 * h)[0]
            })
            .sum::<f64>()
            * h
            / 3.0;
        assert_abs_diff_eq!(q.integral(2.0), simpson, epsilon = 1e-12);
        // A rest-to-rest minimum-jerk blend is point-symmetric: its mean is the midpoint.
        assert_abs_diff_eq!(q.integral(2.0), 2.0 * 0.7, epsilon = 1e-14);
        assert_abs_diff_eq!(q.integral(3.0), 2.0 * 0.7 + 0.4, epsilon = 1e-14);
    }
}
