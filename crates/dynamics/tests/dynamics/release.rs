//! The released load against closed-form results: once let go it flies a parabola whatever
//! the cable model was, the vehicle under the thrust that held both climbs at m_c g / m, energy
//! and momentum stay those of two free bodies, and the load comes to rest on the ground.

use approx::assert_relative_eq;
use nalgebra::Vector3;
use slung_dynamics::{
    Actuation, CABLE_LENGTH_L1, CableModel, Dynamics, GroundParams, Integrator, LoadAngles, SlungLoadModel, State,
    SystemParams,
};

fn params_with(cable: CableModel) -> SystemParams {
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    params.load.cable = cable;
    params
}

fn fly(model: &SlungLoadModel, mut state: State, input: &Actuation, seconds: f64, dt: f64) -> State {
    for _ in 0..(seconds / dt).round() as usize {
        let start = model.derivative(&state, input);
        model.step_in_place(&Integrator::Rk4, &mut state, input, &start, dt).unwrap();
    }
    state
}

/// Released while swinging: the load leaves on the tangent with its velocity at the instant
/// of release, ξ_c(t) = ξ_c0 + v_c0 t − g t² e₃ / 2, and the vehicle, still given the thrust
/// (m + m_c) g, accelerates up at m_c g / m; for each cable model alike.
#[test]
fn a_released_load_flies_a_parabola_and_the_vehicle_climbs_at_its_weight_over_the_vehicle_mass() {
    let elastic = CableModel::Elastic { stiffness: 400.0, damping: 0.5 };
    for cable in [CableModel::Rigid, CableModel::Hybrid, elastic] {
        let params = params_with(cable);
        let model = SlungLoadModel::new(params.clone());
        let (l, g, m, m_c) = (params.load.cable_length, params.gravity, params.vehicle.mass, params.load.mass);
        let mut swinging =
            State::hover(Vector3::new(0.0, 0.0, 2.0)).with_load_angles(LoadAngles { theta: 0.3, phi: -0.2 });
        swinging.cable_direction_rate = Vector3::new(0.4, 0.7, 0.0);
        let swinging = swinging.projected();
        let released = swinging.released();
        let (load0, load_velocity0) = (released.load_position(l), released.load_velocity(l));
        let input = Actuation::hover(&params);
        let t = 0.4;
        let after = fly(&model, released, &input, t, 1e-3);
        let load = load0 + load_velocity0 * t - Vector3::z() * 0.5 * g * t * t;
        assert_relative_eq!(after.load_position(l), load, epsilon = 1e-9);
        assert_relative_eq!(after.load_velocity(l), load_velocity0 - Vector3::z() * g * t, epsilon = 1e-9);
        let climb = 0.5 * (m_c * g / m) * t * t;
        assert_relative_eq!(after.position, Vector3::new(0.0, 0.0, 2.0 + climb), epsilon = 1e-9);
        assert_eq!(model.derivative(&after, &input).cable_tension, 0.0);
        assert!(after.load_released);
    }
}

/// With no thrust both bodies fall freely: the mechanical energy is constant and the total
/// momentum changes at the total weight, to the integrator's accuracy, while the relative
/// motion (which the state carries in the cable's coordinates) is a straight line.
#[test]
fn released_bodies_in_free_fall_keep_their_energy_and_their_separation_grows_linearly() {
    let params = params_with(CableModel::Rigid);
    let model = SlungLoadModel::new(params.clone());
    let l = params.load.cable_length;
    let mut state = State::hover(Vector3::new(0.0, 0.0, 5.0)).with_load_angles(LoadAngles { theta: 0.5, phi: 0.1 });
    state.cable_direction_rate = Vector3::new(0.0, 1.5, 0.0);
    let state = state.projected().released();
    let relative0 = state.load_position(l) - state.position;
    let relative_velocity = state.load_velocity(l) - state.velocity;
    let energy0 = model.mechanical_energy(&state);
    let none = Actuation::default();
    let t = 0.5;
    let after = fly(&model, state, &none, t, 1e-3);
    assert_relative_eq!(model.mechanical_energy(&after), energy0, epsilon = 1e-9);
    assert_relative_eq!(after.load_position(l) - after.position, relative0 + relative_velocity * t, epsilon = 1e-9);
}

/// The released load falls onto the ground and rests there, sunk by m_c g / k_g, its cable
/// gone: the vehicle overhead is not pulled down however far it climbs.
#[test]
fn a_released_load_comes_to_rest_on_the_ground() {
    let mut params = params_with(CableModel::Hybrid);
    params.ground = Some(GroundParams::default());
    let model = SlungLoadModel::new(params.clone());
    let (l, g, m_c) = (params.load.cable_length, params.gravity, params.load.mass);
    let ground = params.ground.unwrap();
    let state = State::hover(Vector3::new(0.0, 0.0, 1.5)).released();
    let vehicle_only = Actuation { thrust: params.vehicle.mass * g, ..Actuation::default() };
    let after = fly(&model, state, &vehicle_only, 3.0, 1e-3);
    assert_relative_eq!(after.load_position(l).z, ground.load_clearance - m_c * g / ground.stiffness, epsilon = 1e-7);
    assert!(after.load_velocity(l).norm() < 1e-6);
    assert_relative_eq!(after.position, Vector3::new(0.0, 0.0, 1.5), epsilon = 1e-12);
}
