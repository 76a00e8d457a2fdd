//! The feedback linearisation itself (issue #14): where the vehicle's thrust axis already
//! points where the controller wants it and no rotor saturates, the plant's acceleration
//! under the controller's rotor forces is exactly the acceleration the controller commanded,
//! whatever the load does. That holds only if the controller's estimate of the cable force,
//! T = m_c (l |ṅ|² − n·(a + g e₃)), is the plant's: a wrong model fails this test.

use nalgebra::{Vector2, Vector3};
use slung_control::{Controller, LoadCompensation, PflController, PflGains, ReferenceSample, TanhGains};
use slung_dynamics::{
    Actuation, CABLE_LENGTH_L2, Dynamics, LoadAngles, RotorAllocation, SlungLoadModel, State, SystemParams,
};

/// xorshift64*: a seeded stream of uniform numbers with no dependency.
struct Uniform(u64);

impl Uniform {
    fn next(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        lo + (hi - lo) * (bits as f64 / (1u64 << 53) as f64)
    }
}

#[test]
fn the_plant_realises_the_commanded_acceleration_exactly() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L2);
    let model = SlungLoadModel::new(params.clone());
    let allocation = RotorAllocation::try_new(&params.vehicle).unwrap();
    // The translational laws see no error (the reference is the state), and the swing law is
    // off: the commanded acceleration is the reference's feedforward alone.
    let zero = TanhGains { k1: 0.0, k2: 0.0, k3: 0.0, k4: 0.0 };
    let gains = PflGains { swing: zero, load_compensation: LoadCompensation::Full, ..PflGains::default() };
    let mut controller = PflController::try_new(params.clone(), gains).unwrap();
    let mut random = Uniform(0x5EED_1234_ABCD_0001);
    let (mut checked, mut worst) = (0, 0.0_f64);
    for _ in 0..500 {
        let mut state =
            State::hover(Vector3::new(random.next(-5.0, 5.0), random.next(-5.0, 5.0), random.next(1.0, 3.0)))
                .with_load_angles(LoadAngles { theta: random.next(-0.8, 0.8), phi: random.next(-0.8, 0.8) });
        state.velocity = Vector3::new(random.next(-2.0, 2.0), random.next(-2.0, 2.0), random.next(-1.0, 1.0));
        state.angular_velocity_body =
            Vector3::new(random.next(-1.0, 1.0), random.next(-1.0, 1.0), random.next(-1.0, 1.0));
        // A swinging load: ṅ ⊥ n, up to 3 rad/s.
        let n = state.cable_direction;
        let spin = Vector3::new(random.next(-3.0, 3.0), random.next(-3.0, 3.0), random.next(-3.0, 3.0));
        state.cable_direction_rate = spin.cross(&n);
        let yaw = random.next(-3.0, 3.0);
        state.world_from_body = slung_math::rotation::from_euler_angles(0.0, 0.0, yaw);
        let state = state.projected();
        let commanded = Vector3::new(random.next(-1.5, 1.5), random.next(-1.5, 1.5), random.next(-1.5, 1.5));
        let reference = ReferenceSample {
            position: state.position,
            velocity: state.velocity,
            acceleration: commanded,
            yaw,
            ..ReferenceSample::default()
        };
        // Tilt the vehicle to the attitude the controller asks for (the desired force does not
        // depend on the attitude), then take its command there.
        let first = controller.command(0.0, &state, &reference, &Vector2::zeros());
        let [roll, pitch, yaw] = [first.desired_attitude.x, first.desired_attitude.y, first.desired_attitude.z];
        let mut aligned = state;
        aligned.world_from_body = slung_math::rotation::from_euler_angles(roll, pitch, yaw);
        let output = controller.command(0.0, &aligned, &reference, &Vector2::zeros());
        if output.saturated {
            continue;
        }
        let actuation = Actuation::from_rotor_forces(&allocation, &output.rotor_forces);
        let acceleration = model.derivative(&aligned, &actuation).acceleration;
        let error = (acceleration - commanded).norm() / commanded.norm().max(1.0);
        worst = worst.max(error);
        checked += 1;
    }
    println!("{checked} unsaturated states, worst relative error {worst:e}");
    // Measured: 300 of the 500 (the rest ask a rotor for more than it has, or less than 0).
    assert!(checked >= 250, "only {checked} of 500 states left the rotors unsaturated");
    // Measured: 7.6e-15, round-off.
    assert!(worst < 1e-9, "the plant's acceleration differs from the commanded by {worst:e} (relative)");
}

/// The body rates' derivative of ZYX Euler angles, written out in the test (an independent
/// formulation of Ω̇ = W_η η̈ + Ẇ_η η̇): with p = φ̇ − sθ ψ̇, q = cφ θ̇ + sφ cθ ψ̇,
/// r = −sφ θ̇ + cφ cθ ψ̇, returns (W_η, Ẇ_η η̇).
fn body_rate_kinematics(eta: &Vector3<f64>, rate: &Vector3<f64>) -> (nalgebra::Matrix3<f64>, Vector3<f64>) {
    let (sf, cf) = slung_math::sin_cos(eta.x);
    let (st, ct) = slung_math::sin_cos(eta.y);
    let (df, dt, dp) = (rate.x, rate.y, rate.z);
    let w = nalgebra::Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct);
    let bias = Vector3::new(
        -ct * dt * dp,
        -sf * df * dt + cf * ct * df * dp - sf * st * dt * dp,
        -cf * df * dt - sf * ct * df * dp - cf * st * dt * dp,
    );
    (w, bias)
}

/// The rotational half of the linearisation (issue #24): at random attitudes, spinning at up
/// to 3 rad/s about every axis, with an inertia that has products (so Ω × JΩ is not small and
/// not aligned with anything), the torque the attitude law computes makes the plant's
/// angular acceleration give exactly the Euler-angle acceleration the law asked for. The PFL
/// and the onboard loop share this torque (`linearized_torque`); dropping the gyroscopic term
/// Ω × JΩ fails it by a factor.
#[test]
fn the_attitude_torque_realises_the_commanded_euler_acceleration_at_any_body_rate() {
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L2);
    params.vehicle.inertia = nalgebra::Matrix3::new(
        2.4e-3, 1.0e-4, -2.0e-4, //
        1.0e-4, 2.7e-3, 1.5e-4, //
        -2.0e-4, 1.5e-4, 4.9e-3,
    );
    let model = SlungLoadModel::new(params.clone());
    let attitude_loop = slung_control::AttitudeLoop::default();
    let mut random = Uniform(0x0A77_17DE_5EED_0002);
    let mut worst = 0.0_f64;
    for _ in 0..1000 {
        let mut state = State::hover(Vector3::new(0.0, 0.0, 2.0));
        let eta = Vector3::new(random.next(-0.6, 0.6), random.next(-0.6, 0.6), random.next(-3.0, 3.0));
        state.world_from_body = slung_math::rotation::from_euler_angles(eta.x, eta.y, eta.z);
        state.angular_velocity_body =
            Vector3::new(random.next(-3.0, 3.0), random.next(-3.0, 3.0), random.next(-3.0, 3.0));
        let setpoint = slung_control::AttitudeSetpoint {
            thrust: params.total_mass() * params.gravity,
            attitude: Vector3::new(random.next(-0.4, 0.4), random.next(-0.4, 0.4), random.next(-3.0, 3.0)),
            yaw_rate: random.next(-1.0, 1.0),
        };
        // What the law asks for (its module doc): η̈_c = ω² (η_d − η) + 2ζω (η̇_d − η̇).
        let (eta, rate) = (state.euler_angles(), state.euler_rates());
        let law = |g: slung_control::SecondOrder, error: f64, rate_error: f64| {
            g.natural_frequency.powi(2) * error + 2.0 * g.damping * g.natural_frequency * rate_error
        };
        let wrap = |a: f64| (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        let asked = Vector3::new(
            law(attitude_loop.roll_pitch, setpoint.attitude.x - eta.x, -rate.x),
            law(attitude_loop.roll_pitch, setpoint.attitude.y - eta.y, -rate.y),
            law(attitude_loop.yaw, wrap(setpoint.attitude.z - eta.z), setpoint.yaw_rate - rate.z),
        );
        let torque = attitude_loop.torque(&state, &setpoint, &params.vehicle.inertia);
        let input = Actuation { thrust: setpoint.thrust, torque_body: torque, ..Actuation::default() };
        let omega_dot = model.derivative(&state, &input).angular_acceleration_body;
        let (w, bias) = body_rate_kinematics(&eta, &rate);
        let realised = w.try_inverse().unwrap() * (omega_dot - bias);
        worst = worst.max((realised - asked).norm() / asked.norm().max(1.0));
    }
    // Measured: 6.1e-16, round-off; dropping Ω × JΩ gives 1.2 (relative).
    assert!(worst < 1e-9, "the realised Euler acceleration differs by {worst:e} (relative)");
}
