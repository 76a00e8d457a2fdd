//! The paper's partial-feedback-linearization (PFL) controller (section IV, eqs. 12–20),
//! as implemented; `docs/control.md` maps each step to the paper and says where it departs.
//!
//! 1. Passive variables x, y (eq. 20): a_p = q̈_pd + K_p1 tanh(K_p2 q̃̇_p) + K_p3 tanh(K_p4 q̃_p),
//!    plus the external force F_ext realised as a saturated acceleration
//!    a_max tanh(|F_ext|/(m a_max)) along F_ext (no abrupt manoeuvres, paper section II), and,
//!    with full load compensation, a swing
//!    term a_s = K_s1 tanh(K_s2 l ṅ_xy) + K_s3 tanh(K_s4 l n_xy) that moves the attachment point
//!    towards the load and along its relative velocity (l n_xy is the load's horizontal offset
//!    from the vehicle, so the same gains suit any cable length). With it the
//!    linearised vehicle–pendulum loop has the characteristic polynomial
//!    l s⁴ + (k_d l + c) s³ + (k_p l + g + k_a) s² + k_d g s + k_p g, all four poles placeable.
//! 2. Active z (eq. 19): a_z = z̈_d + K_1 tanh(K_2 z̃̇) + K_3 tanh(K_4 z̃).
//! 3. Load as a modelled disturbance (eq. 12): the cable pulls the vehicle with T n, where the
//!    rigid cable gives T = m_c (l |ṅ|² − n·(a + g e₃)). The controller evaluates it with the
//!    measured n, ṅ and its own commanded acceleration a, and adds −T n to the force it asks of
//!    the rotors: f_d = m (a + g e₃) + F_ext − T n.
//! 4. f_d fixes the desired body axis b₃ (tilt limited to `max_tilt_deg`) and, with ψ_d, the
//!    desired roll and pitch.
//! 5. Active φ, θ, ψ (eq. 19) are feedback-linearized exactly: with η̈_c from eq. 19,
//!    τ = J (W_η η̈_c + Ẇ_η η̇) + Ω × J Ω, i.e. M_r η̈_c + C_r η̇ expressed through W_η (eq. 3).
//! 6. Rotor forces from the pseudo-inverse allocation of eq. 13, then clipped to their range.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_dynamics::{RotorAllocation, State, SystemParams};

use crate::{ControlOutput, Controller, ReferenceSample, reference::wrap_angle};

/// Gains of one tanh-saturated law a = K1 tanh(K2 ė) + K3 tanh(K4 e) (paper eqs. 19–20).
/// Near zero error it is a PD law with k_p = K3 K4 and k_d = K1 K2; far from it, K3 and K1
/// cap what position and velocity errors may ask for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TanhGains {
    /// K1: saturation of the velocity term (units of acceleration).
    pub k1: f64,
    /// K2: slope of the velocity term (1 / units of velocity).
    pub k2: f64,
    /// K3: saturation of the position term (units of acceleration).
    pub k3: f64,
    /// K4: slope of the position term (1 / units of position).
    pub k4: f64,
}

impl TanhGains {
    /// K1 tanh(K2 ė) + K3 tanh(K4 e).
    pub fn law(&self, error: f64, error_rate: f64) -> f64 {
        self.k1 * slung_math::tanh(self.k2 * error_rate) + self.k3 * slung_math::tanh(self.k4 * error)
    }

    fn is_valid(&self) -> bool {
        [self.k1, self.k2, self.k3, self.k4].iter().all(|k| k.is_finite() && *k >= 0.0)
    }
}

/// How much of the load the controller knows about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoadCompensation {
    /// The paper's: the cable force estimated from the measured load angles and rates is
    /// cancelled, and the swing is damped.
    #[default]
    Full,
    /// The load is lumped into the vehicle mass: its weight is carried, its swing ignored.
    StaticWeight,
    /// The controller knows only the vehicle mass.
    None,
}

/// Which control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PflVariant {
    /// slung's law: the paper's plus swing feedback (`swing_feedback`) and the external force
    /// realised as a saturated acceleration (`external_acceleration_max`).
    #[default]
    Slung,
    /// Eqs. 13–20 as published (typos corrected, nothing added): the cable force cancelled,
    /// no swing feedback, and the external force applied as F_ext/m, limited only by the tilt
    /// limit. `swing_feedback` and `external_acceleration_max` are then not used.
    Paper,
}

/// Gains and limits of the PFL controller. Defaults fly the paper's experiments; see
/// `docs/control.md` for how they were tuned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PflGains {
    /// Passive x law (eq. 20), m/s².
    pub x: TanhGains,
    /// Passive y law (eq. 20), m/s².
    pub y: TanhGains,
    /// Active z law (eq. 19), m/s².
    pub z: TanhGains,
    /// Active roll law (eq. 19), rad/s².
    pub roll: TanhGains,
    /// Active pitch law (eq. 19), rad/s².
    pub pitch: TanhGains,
    /// Active yaw law (eq. 19), rad/s².
    pub yaw: TanhGains,
    /// The control law: slung's (default) or the paper's as published.
    pub variant: PflVariant,
    /// Whether the swing feedback acts (slung's variant only; any load compensation). It is
    /// slung's addition to the paper's law: without it the load swings on.
    pub swing_feedback: bool,
    /// Swing feedback gains, m/s²: a_s = k1 tanh(k2 l ṅ_xy) + k3 tanh(k4 l n_xy): l n_xy is the
    /// load's horizontal offset from the vehicle, m.
    pub swing: TanhGains,
    /// Largest roll or pitch the controller asks for (θ_max = φ_max, Table 1), degrees.
    pub max_tilt_deg: f64,
    /// Saturation of the acceleration that realises the external force, m/s² (1 m/s²: the
    /// paper's 5 N would otherwise command 13 m/s², far past the 25° tilt limit, and swing
    /// the load by tens of degrees). `inf` applies F_ext/m unsaturated (the tilt limit still
    /// caps what the rotors are asked for).
    pub external_acceleration_max: f64,
    /// Which load model the controller uses.
    pub load_compensation: LoadCompensation,
}

impl Default for PflGains {
    fn default() -> Self {
        // Linearised passive loop (docs/control.md): k_p = 1.5 s⁻², k_d = 2.0 s⁻¹ with swing
        // gains on the load offset of 2.29 s⁻² and 2.86 s⁻¹ (k_a = 2.0 m/s²/rad, c = 2.5
        // m/s²/(rad/s) for l1). The angle gain stays small because its feedback passes the
        // attitude loop's lag at high frequency; scaling it with l keeps k_a/l fixed.
        // Saturation levels K1, K3 are low so that a vehicle pushed aside by the avoidance
        // field returns to the line gently (at most 0.6 m/s² from the position error).
        let horizontal = TanhGains { k1: 1.0, k2: 2.0, k3: 0.6, k4: 2.5 };
        let tilt = TanhGains { k1: 40.0, k2: 0.3, k3: 40.0, k4: 1.6 };
        Self {
            x: horizontal,
            y: horizontal,
            z: TanhGains { k1: 4.0, k2: 1.25, k3: 3.0, k4: 2.0 },
            roll: tilt,
            pitch: tilt,
            yaw: TanhGains { k1: 8.0, k2: 0.6, k3: 6.0, k4: 1.0 },
            variant: PflVariant::Slung,
            swing_feedback: true,
            swing: TanhGains { k1: 3.0, k2: 0.954, k3: 2.0, k4: 1.145 },
            max_tilt_deg: 25.0,
            external_acceleration_max: 1.0,
            load_compensation: LoadCompensation::Full,
        }
    }
}

impl PflGains {
    /// Checks that every gain is finite and non-negative and the tilt limit in (0°, 90°).
    pub fn validate(&self) -> Result<(), crate::ControlError> {
        let laws = [
            ("controller.pfl.x", &self.x),
            ("controller.pfl.y", &self.y),
            ("controller.pfl.z", &self.z),
            ("controller.pfl.roll", &self.roll),
            ("controller.pfl.pitch", &self.pitch),
            ("controller.pfl.yaw", &self.yaw),
            ("controller.pfl.swing", &self.swing),
        ];
        for (name, gains) in laws {
            if !gains.is_valid() {
                return Err(crate::ControlError::InvalidParameter { name, value: f64::NAN });
            }
        }
        if self.external_acceleration_max.is_nan() || self.external_acceleration_max <= 0.0 {
            return Err(crate::ControlError::InvalidParameter {
                name: "controller.pfl.external_acceleration_max",
                value: self.external_acceleration_max,
            });
        }
        if self.variant == PflVariant::Paper && self.load_compensation != LoadCompensation::Full {
            // The paper's law is defined by its cancellation of the cable force.
            return Err(crate::ControlError::Inconsistent {
                name: "controller.pfl.load_compensation",
                reason: "variant = \"paper\" cancels the cable force: it needs load_compensation = \"full\"",
            });
        }
        if !(self.max_tilt_deg > 0.0 && self.max_tilt_deg < 90.0) {
            return Err(crate::ControlError::InvalidParameter {
                name: "controller.pfl.max_tilt_deg",
                value: self.max_tilt_deg,
            });
        }
        Ok(())
    }
}

/// The PFL controller with the load as a modelled disturbance.
#[derive(Debug, Clone)]
pub struct PflController {
    /// Gains and limits (public: tune them in place).
    pub gains: PflGains,
    params: SystemParams,
    allocation: RotorAllocation,
    /// False once the controller knows the load is gone ([`Controller::release_load`]).
    carrying: bool,
}

impl PflController {
    /// A controller for the system `params` (its model of the plant). Fails on gains out of
    /// range or a vehicle whose rotors cannot be allocated.
    pub fn try_new(params: SystemParams, gains: PflGains) -> Result<Self, crate::ControlError> {
        gains.validate()?;
        let allocation = RotorAllocation::try_new(&params.vehicle)?;
        Ok(Self { gains, params, allocation, carrying: true })
    }

    /// Whether the controller flies with the load (false once told it is gone).
    pub fn carrying(&self) -> bool {
        self.carrying
    }

    /// The desired world force f_d and the estimated cable force, for a commanded
    /// acceleration of the vehicle `acceleration` (m/s²).
    fn desired_force(&self, measured: &State, acceleration: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let p = &self.params;
        let (m, m_c, l, g) = (p.vehicle.mass, p.load.mass, p.load.cable_length, p.gravity);
        let specific = acceleration + Vector3::new(0.0, 0.0, g);
        if !self.carrying {
            return (m * specific, Vector3::zeros());
        }
        match self.gains.load_compensation {
            // A slack cable pulls nothing (the hybrid and elastic cables of slung-dynamics).
            LoadCompensation::Full if measured.cable_slack() => (m * specific, Vector3::zeros()),
            LoadCompensation::Full => {
                let n = measured.cable_direction;
                // Rigid cable: T = m_c (l|ṅ|² − n·(a + g e₃)); a slack cable pulls nothing.
                let tension = (m_c * (l * measured.cable_direction_rate.norm_squared() - n.dot(&specific))).max(0.0);
                let cable_force = tension * n;
                (m * specific - cable_force, cable_force)
            }
            LoadCompensation::StaticWeight => ((m + m_c) * specific, Vector3::new(0.0, 0.0, -m_c * g)),
            LoadCompensation::None => (m * specific, Vector3::zeros()),
        }
    }
}

/// The acceleration `max tanh(|F|/(m max))` along `force`: linear for small forces, never
/// more than `max`; F/m when `max` is infinite.
pub fn saturated_acceleration(force: &Vector2<f64>, mass: f64, max: f64) -> Vector2<f64> {
    let norm = force.norm();
    if norm == 0.0 {
        Vector2::zeros()
    } else if max.is_infinite() {
        force / mass
    } else {
        force * (max * slung_math::tanh(norm / (mass * max)) / norm)
    }
}

/// Roll and pitch (ZYX) that point the body z axis along `axis` at yaw `yaw`.
fn roll_pitch_for_axis(axis: &Vector3<f64>, yaw: f64) -> (f64, f64) {
    let (sy, cy) = slung_math::sin_cos(yaw);
    // The axis seen from the yaw-rotated frame: (sθ cφ, −sφ, cθ cφ).
    let forward = cy * axis.x + sy * axis.y;
    let left = -sy * axis.x + cy * axis.y;
    let roll = slung_math::asin((-left).clamp(-1.0, 1.0));
    let pitch = slung_math::atan2(forward, axis.z);
    (roll, pitch)
}

/// Limits the tilt of `force` to `max_tilt` (rad) by shrinking its horizontal part.
pub(crate) fn limit_tilt(force: Vector3<f64>, max_tilt: f64) -> Vector3<f64> {
    let vertical = force.z.max(1e-3);
    let horizontal = force.xy();
    let limit = vertical * slung_math::tan(max_tilt);
    let norm = horizontal.norm();
    let horizontal = if norm > limit { horizontal * (limit / norm) } else { horizontal };
    Vector3::new(horizontal.x, horizontal.y, vertical)
}

/// Ẇ_η for η = (φ, θ, ψ) and its rate, the derivative of the paper's W_η (eq. 3).
fn euler_matrix_rate(eta: &Vector3<f64>, eta_rate: &Vector3<f64>) -> Matrix3<f64> {
    let (sp, cp) = slung_math::sin_cos(eta.x);
    let (st, ct) = slung_math::sin_cos(eta.y);
    let (dp, dt) = (eta_rate.x, eta_rate.y);
    #[rustfmt::skip]
    let w_dot = Matrix3::new(
        0.0, 0.0, -ct * dt,
        0.0, -sp * dp, cp * ct * dp - sp * st * dt,
        0.0, -cp * dp, -sp * ct * dp - cp * st * dt,
    );
    w_dot
}

/// The body torque that gives Euler angles η (rates η̇) the acceleration `eta_acceleration`
/// exactly, for a vehicle of inertia `inertia` turning at `omega` (body): the paper's
/// M_r η̈ + C_r η̇ through W_η, τ = J (W_η η̈ + Ẇ_η η̇) + Ω × J Ω.
pub(crate) fn linearized_torque(
    inertia: &Matrix3<f64>,
    omega: &Vector3<f64>,
    eta: &Vector3<f64>,
    eta_rate: &Vector3<f64>,
    eta_acceleration: &Vector3<f64>,
) -> Vector3<f64> {
    let omega_dot = euler_matrix(eta) * eta_acceleration + euler_matrix_rate(eta, eta_rate) * eta_rate;
    inertia * omega_dot + omega.cross(&(inertia * omega))
}

/// The paper's W_η (eq. 3): Ω = W_η η̇.
pub fn euler_matrix(eta: &Vector3<f64>) -> Matrix3<f64> {
    let (sp, cp) = slung_math::sin_cos(eta.x);
    let (st, ct) = slung_math::sin_cos(eta.y);
    Matrix3::new(1.0, 0.0, -st, 0.0, cp, sp * ct, 0.0, -sp, cp * ct)
}

/// Steps 1–2 (module docs): the acceleration the PFL law commands of a vehicle `measured`
/// tracking `reference`, with the swing term on the load's offset from the vehicle `swing`
/// (l n_xy and its rate, m and m/s) when given, and `external` (m/s², world x–y) added.
pub(crate) fn commanded_acceleration(
    gains: &PflGains,
    measured: &State,
    reference: &ReferenceSample,
    swing: Option<(Vector2<f64>, Vector2<f64>)>,
    external: &Vector2<f64>,
) -> Vector3<f64> {
    let position_error = reference.position - measured.position;
    let velocity_error = reference.velocity - measured.velocity;
    let mut acceleration = Vector3::new(
        reference.acceleration.x + gains.x.law(position_error.x, velocity_error.x),
        reference.acceleration.y + gains.y.law(position_error.y, velocity_error.y),
        reference.acceleration.z + gains.z.law(position_error.z, velocity_error.z),
    );
    if let Some((offset, offset_rate)) = swing {
        acceleration.x += gains.swing.law(offset.x, offset_rate.x);
        acceleration.y += gains.swing.law(offset.y, offset_rate.y);
    }
    acceleration.x += external.x;
    acceleration.y += external.y;
    acceleration
}

/// Steps 4–6 (module docs): the rotor forces that give a vehicle `measured` of `inertia` the
/// world force `force` (N, before the tilt limit) at the reference's heading, through the
/// exactly linearized attitude laws and the pseudo-inverse allocation; clipped at
/// `rotor_force_max`. The load's force estimate is left to the caller.
pub(crate) fn rotor_command(
    gains: &PflGains,
    inertia: &Matrix3<f64>,
    allocation: &RotorAllocation,
    rotor_force_max: f64,
    measured: &State,
    reference: &ReferenceSample,
    force: Vector3<f64>,
) -> ControlOutput {
    let force = limit_tilt(force, gains.max_tilt_deg.to_radians());
    let (roll_d, pitch_d) = roll_pitch_for_axis(&force.normalize(), reference.yaw);

    // 5. Active attitude laws, exactly linearized through W_η.
    let eta = measured.euler_angles();
    let eta_rate = measured.euler_rates();
    let desired_rate = Vector3::new(0.0, 0.0, reference.yaw_rate);
    let attitude_error = Vector3::new(roll_d - eta.x, pitch_d - eta.y, wrap_angle(reference.yaw - eta.z));
    let rate_error = desired_rate - eta_rate;
    let eta_acceleration = Vector3::new(
        gains.roll.law(attitude_error.x, rate_error.x),
        gains.pitch.law(attitude_error.y, rate_error.y),
        reference.yaw_acceleration + gains.yaw.law(attitude_error.z, rate_error.z),
    );
    let torque = linearized_torque(inertia, &measured.angular_velocity_body, &eta, &eta_rate, &eta_acceleration);

    // 6. Pseudo-inverse allocation (eq. 13) and rotor limits.
    let unclipped = allocation.pseudo_inverse_forces(&force, &torque, &measured.world_from_body);
    let (rotor_forces, saturated) = unclipped.saturated(rotor_force_max);
    ControlOutput {
        rotor_forces,
        desired_force_world: force,
        desired_attitude: Vector3::new(roll_d, pitch_d, reference.yaw),
        estimated_cable_force: Vector3::zeros(),
        saturated,
        unclipped_rotor_forces: unclipped,
    }
}

impl Controller for PflController {
    fn command(
        &mut self,
        _t: f64,
        measured: &State,
        reference: &ReferenceSample,
        external_force_xy: &Vector2<f64>,
    ) -> ControlOutput {
        let gains = &self.gains;
        let p = &self.params;

        // 1–2. Passive x, y and active z laws, with the swing term on the load's offset.
        let slung = gains.variant == PflVariant::Slung;
        let swing = (slung && gains.swing_feedback && self.carrying && !measured.cable_slack()).then(|| {
            let l = p.load.cable_length;
            (l * measured.cable_direction.xy(), l * measured.cable_direction_rate.xy())
        });
        let external_max = if slung { gains.external_acceleration_max } else { f64::INFINITY };
        let external = saturated_acceleration(external_force_xy, p.vehicle.mass, external_max);
        let acceleration = commanded_acceleration(gains, measured, reference, swing, &external);

        // 3–6. Force the rotors must supply, the attitude that points it, the rotors.
        let (force, estimated_cable_force) = self.desired_force(measured, &acceleration);
        let output = rotor_command(
            gains,
            &p.vehicle.inertia,
            &self.allocation,
            p.vehicle.rotor_force_max,
            measured,
            reference,
            force,
        );
        ControlOutput { estimated_cable_force, ..output }
    }

    fn release_load(&mut self) {
        self.carrying = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use slung_dynamics::CABLE_LENGTH_L1;

    #[test]
    fn roll_pitch_reproduce_the_axis_for_any_yaw() {
        let axis = Vector3::new(0.2, -0.3, 0.9).normalize();
        for yaw in [-2.5, -0.3, 0.0, 1.0, 3.0] {
            let (roll, pitch) = roll_pitch_for_axis(&axis, yaw);
            let r = slung_math::rotation::from_euler_angles(roll, pitch, yaw);
            assert_relative_eq!(r * Vector3::z(), axis, epsilon = 1e-12);
        }
    }

    #[test]
    fn euler_matrix_rate_is_the_derivative_of_w_eta() {
        let eta = |t: f64| Vector3::new(0.2 + 0.4 * t, -0.1 + 0.3 * t, 0.5 - t);
        let rate = Vector3::new(0.4, 0.3, -1.0);
        let h = 1e-6;
        let numeric = (euler_matrix(&eta(h)) - euler_matrix(&eta(-h))) / (2.0 * h);
        assert_relative_eq!(euler_matrix_rate(&eta(0.0), &rate), numeric, epsilon = 1e-8);
    }

    #[test]
    fn hover_command_carries_total_weight_level() {
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let mut controller = PflController::try_new(params.clone(), PflGains::default()).unwrap();
        let state = State::hover(Vector3::new(0.0, 0.0, 1.0));
        let reference = ReferenceSample { position: state.position, ..Default::default() };
        let out = controller.command(0.0, &state, &reference, &Vector2::zeros());
        let total: f64 = out.rotor_forces.0.sum();
        assert_relative_eq!(total, params.total_mass() * params.gravity, epsilon = 1e-12);
        assert_relative_eq!(out.estimated_cable_force, Vector3::new(0.0, 0.0, -0.05 * 9.81), epsilon = 1e-12);
        assert!(!out.saturated);
    }

    /// The external force: slung's variant realises it as a saturated acceleration
    /// (m a_max tanh(|F|/(m a_max)) of force), the paper's as F itself, until the tilt limit.
    #[test]
    fn the_paper_variant_applies_the_external_force_unsaturated() {
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let m = params.vehicle.mass;
        let state = State::hover(Vector3::new(0.0, 0.0, 1.0));
        let reference = ReferenceSample { position: state.position, ..Default::default() };
        let horizontal = |variant: PflVariant, push: f64| {
            let gains = PflGains { variant, ..PflGains::default() };
            let mut controller = PflController::try_new(params.clone(), gains).unwrap();
            controller.command(0.0, &state, &reference, &Vector2::new(0.0, push)).desired_force_world.y
        };
        assert_relative_eq!(horizontal(PflVariant::Slung, 0.5), m * slung_math::tanh(0.5 / m), epsilon = 1e-12);
        assert_relative_eq!(horizontal(PflVariant::Paper, 0.5), 0.5, epsilon = 1e-12);
        // 5 N (f_max) asks for more than the 25° tilt allows: the limit caps it.
        let capped = horizontal(PflVariant::Paper, 5.0);
        let vertical = params.total_mass() * params.gravity;
        assert_relative_eq!(capped, vertical * slung_math::tan(25f64.to_radians()), epsilon = 1e-9);
        // Inconsistent: the paper's law with the load not cancelled.
        let gains =
            PflGains { variant: PflVariant::Paper, load_compensation: LoadCompensation::None, ..PflGains::default() };
        let error = PflController::try_new(params.clone(), gains).unwrap_err();
        assert_eq!(error.key(), Some("controller.pfl.load_compensation"));
    }

    #[test]
    fn tilt_is_limited() {
        let limited = limit_tilt(Vector3::new(10.0, 0.0, 4.0), 25f64.to_radians());
        assert_relative_eq!(slung_math::atan2(limited.x, limited.z), 25f64.to_radians(), epsilon = 1e-12);
    }
}
