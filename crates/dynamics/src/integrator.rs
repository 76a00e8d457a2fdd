//! Time integrators, as strategies chosen by value (never by flags), over any
//! [`Integrable`] state: a vehicle and its load ([`State`]) or a team ([`crate::TeamState`]).
//!
//! Every method integrates the state as a point of ℝⁿ (for [`State`], ℝ²¹: position,
//! velocity, quaternion, body rates, cable direction and rate, cable extension and rate) and
//! then projects it back onto the constraint manifold ([`Integrable::project`]), which keeps
//! unit quaternions, unit cable directions and rates orthogonal to them at round-off level.
//! The input is held constant over a step (zero-order hold).

use nalgebra::Quaternion;
use serde::{Deserialize, Serialize};

use crate::error::DynamicsError;
use crate::state::{State, StateDerivative};

/// A state the integrators can step: a point of ℝⁿ with a manifold to project back on.
pub trait Integrable: Clone {
    /// Its time derivative (its default value is only storage that a stage overwrites).
    type Derivative: Clone + Default + std::fmt::Debug;

    /// Overwrites `out` with `self + h Σ wᵢ kᵢ` over `terms` (wᵢ, kᵢ), without projection.
    /// In place, as the derivative is: a team's state and derivative are most of a kilobyte
    /// each, and returning them by value cost its step a copy per stage.
    fn advance_into(&self, terms: &[(f64, &Self::Derivative)], h: f64, out: &mut Self);

    /// Puts the state back on its constraint manifold (in place: a team's state is most of a
    /// kilobyte, and moving it in and out cost its step more than the projection).
    fn project(&mut self);

    /// The first part of the state that is not finite, by name.
    fn first_non_finite(&self) -> Option<&'static str>;

    /// Largest component-wise difference from `other`, scaled by the tolerances (≤ 1:
    /// within them), for step-size control.
    fn error_norm(&self, other: &Self, tol: &DormandPrinceTolerances) -> f64;
}

/// The largest |xᵢ − yᵢ| / (absolute + relative max(|xᵢ|, |yᵢ|)) over `x` and `y`, and `worst`.
pub fn scaled_difference(worst: f64, x: &[f64], y: &[f64], tol: &DormandPrinceTolerances) -> f64 {
    x.iter().zip(y).fold(worst, |worst, (xi, yi)| {
        let scale = tol.absolute + tol.relative * xi.abs().max(yi.abs());
        worst.max((xi - yi).abs() / scale)
    })
}

/// Error tolerances of the adaptive Dormand–Prince method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DormandPrinceTolerances {
    /// Relative tolerance per state component.
    pub relative: f64,
    /// Absolute tolerance per state component (in the component's SI unit).
    pub absolute: f64,
}

impl Default for DormandPrinceTolerances {
    fn default() -> Self {
        Self { relative: 1e-10, absolute: 1e-12 }
    }
}

/// A one-step integration method.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Explicit Euler, order 1. For convergence studies only.
    Euler,
    /// Heun's method (explicit trapezoid), order 2.
    Heun,
    /// Classical fourth-order Runge–Kutta: the default.
    #[default]
    Rk4,
    /// Dormand–Prince 5(4) with adaptive sub-steps inside each step: an accuracy reference.
    DormandPrince(DormandPrinceTolerances),
}

impl Integrable for State {
    type Derivative = StateDerivative;

    fn advance_into(&self, terms: &[(f64, &StateDerivative)], h: f64, out: &mut State) {
        let mut next = *self;
        let mut q = self.world_from_body.into_inner().coords;
        for (weight, k) in terms {
            let c = weight * h;
            next.position += c * k.velocity;
            next.velocity += c * k.acceleration;
            q += c * k.attitude_rate.coords;
            next.angular_velocity_body += c * k.angular_acceleration_body;
            next.cable_direction += c * k.cable_direction_rate;
            next.cable_direction_rate += c * k.cable_direction_acceleration;
            next.cable_extension += c * k.cable_extension_rate;
            next.cable_extension_rate += c * k.cable_extension_acceleration;
        }
        // Renormalised by `projected`; the unchecked wrap only holds the raw 4-vector meanwhile.
        next.world_from_body = nalgebra::Unit::new_unchecked(Quaternion::from(q));
        *out = next;
    }

    fn project(&mut self) {
        *self = State::projected(*self);
    }

    fn first_non_finite(&self) -> Option<&'static str> {
        State::first_non_finite(self)
    }

    fn error_norm(&self, b: &State, tol: &DormandPrinceTolerances) -> f64 {
        let a = self;
        let mut worst = scaled_difference(0.0, a.position.as_slice(), b.position.as_slice(), tol);
        worst = scaled_difference(worst, a.velocity.as_slice(), b.velocity.as_slice(), tol);
        worst = scaled_difference(worst, a.world_from_body.coords.as_slice(), b.world_from_body.coords.as_slice(), tol);
        worst = scaled_difference(worst, a.angular_velocity_body.as_slice(), b.angular_velocity_body.as_slice(), tol);
        worst = scaled_difference(worst, a.cable_direction.as_slice(), b.cable_direction.as_slice(), tol);
        worst = scaled_difference(worst, a.cable_direction_rate.as_slice(), b.cable_direction_rate.as_slice(), tol);
        scaled_difference(
            worst,
            &[a.cable_extension, a.cable_extension_rate],
            &[b.cable_extension, b.cable_extension_rate],
            tol,
        )
    }
}

/// A non-finite part of a stepped state is an error of the step (of length `dt`).
fn check<S: Integrable>(state: &S, dt: f64) -> Result<(), DynamicsError> {
    match state.first_non_finite() {
        Some(quantity) => Err(DynamicsError::NonFinite { quantity, dt }),
        None => Ok(()),
    }
}

impl Integrator {
    /// Advances `state` by `dt` seconds along `derivative`, which overwrites its second
    /// argument with the system's time derivative at its first (the input held constant over
    /// the step). A model is stepped through [`Dynamics::step`](crate::Dynamics::step), which
    /// also handles its discrete events.
    pub fn step<S: Integrable>(
        &self,
        derivative: impl Fn(&S, &mut S::Derivative),
        state: &S,
        dt: f64,
    ) -> Result<S, DynamicsError> {
        let mut start = S::Derivative::default();
        derivative(state, &mut start);
        self.step_from(derivative, state, &start, dt)
    }

    /// [`Integrator::step`] given `start`, the derivative at `state` (which a caller that
    /// needed it anyway has): every method's first stage is that derivative, so it is not
    /// evaluated again. The result is the same to the bit.
    pub fn step_from<S: Integrable>(
        &self,
        derivative: impl Fn(&S, &mut S::Derivative),
        state: &S,
        start: &S::Derivative,
        dt: f64,
    ) -> Result<S, DynamicsError> {
        let mut next = state.clone();
        self.step_in_place(derivative, &mut next, start, dt)?;
        Ok(next)
    }

    /// [`Integrator::step_from`] that overwrites `state` with the stepped state (left as it
    /// was on an error): the same values, without moving a state out through a `Result`.
    pub fn step_in_place<S: Integrable>(
        &self,
        derivative: impl Fn(&S, &mut S::Derivative),
        state: &mut S,
        start: &S::Derivative,
        dt: f64,
    ) -> Result<(), DynamicsError> {
        let f = &derivative;
        // Every stage is advanced into this one state, and each method leaves its step's result
        // in it, projected.
        let mut next = state.clone();
        match self {
            Self::Euler => {
                state.advance_into(&[(1.0, start)], dt, &mut next);
                next.project();
            }
            Self::Heun => {
                let mut k2 = S::Derivative::default();
                state.advance_into(&[(1.0, start)], dt, &mut next);
                f(&next, &mut k2);
                state.advance_into(&[(0.5, start), (0.5, &k2)], dt, &mut next);
                next.project();
            }
            Self::Rk4 => rk4(f, state, start, dt, &mut next),
            Self::DormandPrince(tol) => dormand_prince(f, state, start, dt, tol, &mut next)?,
        }
        check(&next, dt)?;
        state.clone_from(&next);
        Ok(())
    }
}

/// The classical Runge–Kutta step from `state` into `next`, projected.
fn rk4<S: Integrable>(f: &impl Fn(&S, &mut S::Derivative), state: &S, k1: &S::Derivative, dt: f64, next: &mut S) {
    let (mut k2, mut k3, mut k4) = (S::Derivative::default(), S::Derivative::default(), S::Derivative::default());
    state.advance_into(&[(0.5, k1)], dt, next);
    f(next, &mut k2);
    state.advance_into(&[(0.5, &k2)], dt, next);
    f(next, &mut k3);
    state.advance_into(&[(1.0, &k3)], dt, next);
    f(next, &mut k4);
    state.advance_into(&[(1.0 / 6.0, k1), (1.0 / 3.0, &k2), (1.0 / 3.0, &k3), (1.0 / 6.0, &k4)], dt, next);
    next.project();
}

/// Dormand–Prince 5(4) sub-steps from `state` over `dt` into `y` (a copy of `state` on entry),
/// each accepted one projected.
fn dormand_prince<S: Integrable>(
    f: &impl Fn(&S, &mut S::Derivative),
    state: &S,
    start: &S::Derivative,
    dt: f64,
    tol: &DormandPrinceTolerances,
    y: &mut S,
) -> Result<(), DynamicsError> {
    // Butcher tableau of Dormand & Prince (1980).
    const A21: f64 = 1.0 / 5.0;
    const A3: [f64; 2] = [3.0 / 40.0, 9.0 / 40.0];
    const A4: [f64; 3] = [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0];
    const A5: [f64; 4] = [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0];
    const A6: [f64; 5] = [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0];
    const B: [f64; 6] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0];
    const E: [f64; 7] =
        [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];
    let min_step = dt * 1e-9;
    let mut t = 0.0;
    let mut h = dt;
    let (mut stage, mut fifth, mut fourth) = (state.clone(), state.clone(), state.clone());
    // The first stage at y: the caller's derivative until the first accepted sub-step moves y.
    let mut k1 = start.clone();
    let mut k = [(); 6].map(|_| S::Derivative::default());
    let [k2, k3, k4, k5, k6, k7] = &mut k;
    while t < dt {
        h = h.min(dt - t);
        y.advance_into(&[(A21, &k1)], h, &mut stage);
        f(&stage, k2);
        y.advance_into(&[(A3[0], &k1), (A3[1], k2)], h, &mut stage);
        f(&stage, k3);
        y.advance_into(&[(A4[0], &k1), (A4[1], k2), (A4[2], k3)], h, &mut stage);
        f(&stage, k4);
        y.advance_into(&[(A5[0], &k1), (A5[1], k2), (A5[2], k3), (A5[3], k4)], h, &mut stage);
        f(&stage, k5);
        y.advance_into(&[(A6[0], &k1), (A6[1], k2), (A6[2], k3), (A6[3], k4), (A6[4], k5)], h, &mut stage);
        f(&stage, k6);
        y.advance_into(&[(B[0], &k1), (B[2], k3), (B[3], k4), (B[4], k5), (B[5], k6)], h, &mut fifth);
        f(&fifth, k7);
        y.advance_into(&[(E[0], &k1), (E[2], k3), (E[3], k4), (E[4], k5), (E[5], k6), (E[6], k7)], h, &mut fourth);
        let err = fifth.error_norm(&fourth, tol);
        if !err.is_finite() {
            return Err(DynamicsError::NonFinite { quantity: "dormand-prince error estimate", dt: h });
        }
        if err <= 1.0 {
            t += h;
            fifth.project();
            // The accepted sub-step becomes y; y's old storage is the next fifth-order stage.
            std::mem::swap(y, &mut fifth);
            check(y, h)?;
            if t < dt {
                f(y, &mut k1);
            }
        }
        let factor = if err == 0.0 { 5.0 } else { (0.9 * slung_math::powf(err, -0.2)).clamp(0.2, 5.0) };
        h *= factor;
        if h < min_step && t < dt {
            return Err(DynamicsError::StepSizeUnderflow { step: h, min_step });
        }
    }
    Ok(())
}
