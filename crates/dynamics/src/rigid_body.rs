//! A vehicle's rotation as a rigid body, shared by one vehicle's model and a team's: Euler's
//! equations J Ω̇ = τ − Ω × J Ω in the body frame and the attitude's q̇ = ½ q ⊗ (0, Ω).

use nalgebra::{Matrix3, Quaternion, Vector3, Vector4};

/// A body's inertia J, its inverse, and their diagonals when J is diagonal (principal axes
/// along the body axes, as for the AR.Drone and the Crazyflie): the products then skip the
/// off-diagonal zeros.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Inertia {
    full: Matrix3<f64>,
    inverse: Matrix3<f64>,
    principal: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl Inertia {
    /// J and its inverse J⁻¹.
    pub(crate) fn new(full: Matrix3<f64>, inverse: Matrix3<f64>) -> Self {
        let diagonal = (0..3).all(|r| (0..3).all(|c| r == c || full[(r, c)] == 0.0));
        let principal = diagonal.then(|| (full.diagonal(), inverse.diagonal()));
        Self { full, inverse, principal }
    }

    /// Whether J is diagonal.
    #[cfg(test)]
    pub(crate) fn is_principal(&self) -> bool {
        self.principal.is_some()
    }

    /// Ω̇ = J⁻¹ (τ − Ω × J Ω) at body rates `w` under body torque `torque`.
    #[inline(always)]
    pub(crate) fn angular_acceleration(&self, w: &Vector3<f64>, torque: &Vector3<f64>) -> Vector3<f64> {
        match &self.principal {
            // The same values as the full products (their other terms are exact zeros).
            Some((j, j_inverse)) => j_inverse.component_mul(&(torque - w.cross(&j.component_mul(w)))),
            None => self.inverse * (torque - w.cross(&(self.full * w))),
        }
    }
}

/// q̇ = ½ q ⊗ (0, Ω) for q = (i, j, k, w) stored as nalgebra does: the Hamilton product's
/// value, to the bit, without its multiplications by the pure quaternion's zero real part.
#[inline(always)]
pub(crate) fn attitude_rate(q: &Vector4<f64>, w: &Vector3<f64>) -> Quaternion<f64> {
    let (qi, qj, qk, qw) = (q.x, q.y, q.z, q.w);
    let product = Quaternion::new(
        -(qi * w.x) - qj * w.y - qk * w.z,
        (qw * w.x + qj * w.z) - qk * w.y,
        (qw * w.y - qi * w.z) + qk * w.x,
        (qw * w.z + qi * w.y) - qj * w.x,
    );
    product * 0.5
}
