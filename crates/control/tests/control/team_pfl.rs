//! The PFL team of the paper's ref. [27] (issue #25): with one vehicle it is the single
//! vehicle's PFL law; in formation it asks for exactly the team's weight; it brings a displaced
//! load home; and its vehicle–vehicle field, eq. 21 between vehicles, holds two vehicles apart
//! whose places are closer than the field's Δ_min.

use std::ops::ControlFlow;

use approx::assert_relative_eq;
use nalgebra::{Vector2, Vector3};
use slung_control::{
    ClosedLoop, Controller, Flight, Hover, PflController, PflGains, ReferenceSample, RunEnd, StepRecord,
    TeamController, TeamFormation, TeamPfl, Timing, VehicleRepulsion, Watch,
};
use slung_dynamics::{State, SystemParams, TeamModel, TeamParams, TeamState, VehicleParams};

const LOAD_MASS: f64 = 0.3;
const CABLE: f64 = 0.5;

fn params(n: usize, load_mass: f64) -> TeamParams {
    TeamParams { vehicles: vec![VehicleParams::ardrone(); n], cable_lengths: vec![CABLE; n], load_mass, gravity: 9.81 }
}

fn team(n: usize, spread_deg: f64, repulsion: VehicleRepulsion) -> TeamPfl {
    let formation = TeamFormation::even(n, spread_deg.to_radians(), 0.0);
    TeamPfl::try_new(params(n, LOAD_MASS), PflGains::default(), formation, repulsion).unwrap()
}

fn team_loop(n: usize, duration: f64) -> ClosedLoop<TeamModel> {
    let model = TeamModel::try_new(params(n, LOAD_MASS)).unwrap();
    ClosedLoop::new(model, Timing { duration, ..Timing::default() }).unwrap()
}

fn distance(state: &TeamState, i: usize, j: usize) -> f64 {
    (state.vehicle_position(i, CABLE) - state.vehicle_position(j, CABLE)).norm()
}

fn apart(vehicles: &[State], i: usize, j: usize) -> f64 {
    (vehicles[i].position - vehicles[j].position).norm()
}

/// One vehicle, its cable hanging straight down at rest, off its place by 0.3 m and 0.2 m/s:
/// the team's law and the single vehicle's PFL give the same rotor forces (the team's modelled
/// tension m_L (ẍ_Ld + g e₃)·e₃ is the single's m_L (a + g e₃)·e₃ when the commanded
/// acceleration is horizontal).
#[test]
fn a_pfl_team_of_one_commands_what_the_single_pfl_does() {
    let load_mass = 0.1;
    let load = Vector3::new(0.3, -0.2, 1.0);
    let formation = TeamFormation::even(1, 0.0, 0.0);
    let mut team =
        TeamPfl::try_new(params(1, load_mass), PflGains::default(), formation, VehicleRepulsion::default()).unwrap();
    let start = TeamFormation::even(1, 0.0, 0.0).hover_state(&params(1, load_mass), load);
    let start = TeamState {
        load_velocity: Vector3::new(0.2, 0.1, 0.0),
        members: start
            .members
            .iter()
            .map(|m| slung_dynamics::Member {
                world_from_body: slung_math::rotation::from_euler_angles(0.05, -0.03, 0.2),
                angular_velocity_body: Vector3::new(0.1, -0.2, 0.05),
                ..*m
            })
            .collect(),
        ..start
    };
    let reference = ReferenceSample { position: Vector3::new(0.0, 0.0, 1.0), yaw: 0.1, ..Default::default() };
    let push = Vector2::new(0.3, -0.4);
    let team_command = team.command(0.0, &start, &reference, &push);

    let mut single_params = SystemParams { vehicle: VehicleParams::ardrone(), ..SystemParams::ardrone_paper(CABLE) };
    single_params.load.mass = load_mass;
    let mut single = PflController::try_new(single_params, PflGains::default()).unwrap();
    let member = &start.members[0];
    let state = State {
        position: start.vehicle_position(0, CABLE),
        velocity: start.vehicle_velocity(0, CABLE),
        world_from_body: member.world_from_body,
        angular_velocity_body: member.angular_velocity_body,
        cable_direction: member.cable_direction,
        cable_direction_rate: member.cable_direction_rate,
        cable_extension: 0.0,
        cable_extension_rate: 0.0,
        ..State::hover(Vector3::zeros())
    };
    let place = ReferenceSample { position: reference.position + Vector3::new(0.0, 0.0, CABLE), ..reference };
    let single_command = single.command(0.0, &state, &place, &push);
    assert_relative_eq!(team_command[0].rotor_forces.0, single_command.rotor_forces.0, epsilon = 1e-12);
    assert_relative_eq!(team_command[0].desired_force_world, single_command.desired_force_world, epsilon = 1e-12);
}

/// Hanging in formation at its places (50° out: farther apart than the vehicle field's Δ_D),
/// the team asks for its whole weight, Σ F_i = M g e₃, each vehicle its own plus its cable's
/// m_L g / (N cos θ); and it stays there.
#[test]
fn a_pfl_team_in_formation_asks_for_the_teams_weight_and_holds() {
    for n in [2, 3] {
        let load = Vector3::new(0.0, 0.0, 1.0);
        let start = TeamFormation::even(n, 50f64.to_radians(), 0.0).hover_state(&params(n, LOAD_MASS), load);
        let hover = Hover { position: load, yaw: 0.0 };
        let mut controller = team(n, 50.0, VehicleRepulsion::default());
        let reference = ReferenceSample { position: load, ..Default::default() };
        let command = controller.command(0.0, &start, &reference, &Vector2::zeros());
        let total: Vector3<f64> = command.iter().map(|c| c.desired_force_world).sum();
        let weight = (n as f64 * VehicleParams::ardrone().mass + LOAD_MASS) * 9.81;
        assert_relative_eq!(total, Vector3::new(0.0, 0.0, weight), epsilon = 1e-12);
        let end = team_loop(n, 5.0).run(Flight::new(&mut controller, &hover, start)).unwrap();
        let RunEnd::Completed { state } = end else { panic!("stopped") };
        assert!((state.load_position - load).norm() < 2e-3, "{n}: {:?}", state.load_position - load);
    }
}

/// Three vehicles with the load started 0.4 m and 0.3 m off its hover: the load comes back
/// within 2 cm in 15 s, and the vehicles never come within 0.55 m (their places are
/// √3 · 0.5 sin 50° = 0.663 m apart).
#[test]
fn a_displaced_pfl_team_brings_the_load_home_with_its_vehicles_apart() {
    let load = Vector3::new(0.0, 0.0, 1.5);
    let start = TeamFormation::even(3, 50f64.to_radians(), 0.0)
        .hover_state(&params(3, LOAD_MASS), load + Vector3::new(0.4, 0.0, -0.3));
    let hover = Hover { position: load, yaw: 0.0 };
    let mut closest = f64::INFINITY;
    let mut observe = Watch(|r: &StepRecord<'_>| {
        let v = r.vehicles;
        closest = closest.min(apart(v, 0, 1).min(apart(v, 1, 2)).min(apart(v, 0, 2)));
        ControlFlow::Continue(())
    });
    let mut controller = team(3, 50.0, VehicleRepulsion::default());
    let end = team_loop(3, 15.0).run(Flight::new(&mut controller, &hover, start).observer(&mut observe)).unwrap();
    let RunEnd::Completed { state } = end else { panic!("stopped") };
    assert!((state.load_position - load).norm() < 0.02, "{:?}", state.load_position - load);
    assert!(closest > 0.55, "{closest}");
}

/// Eq. 21 between two vehicles: f_max tanh(1) at Δ_min, nothing from Δ_D, along the line
/// from the other vehicle, horizontal; nothing between vehicles straight above each other.
#[test]
fn the_vehicle_field_is_eq_21_along_the_line_between_them() {
    let field = VehicleRepulsion { max_force: 2.0, min_distance: 0.5, influence_distance: 0.7 };
    let at = Vector3::new(1.0, 1.0, 1.0);
    let direction = Vector3::new(0.6, 0.8, 0.0);
    assert_relative_eq!(field.push(&at, &(at - 0.5 * direction)), 2.0 * slung_math::tanh(1.0) * direction.xy());
    assert_relative_eq!(field.push(&at, &(at - 0.6 * direction)), 2.0 * slung_math::tanh(0.5) * direction.xy());
    assert_eq!(field.push(&at, &(at - 0.7 * direction)), Vector2::zeros());
    assert_eq!(field.push(&at, &(at - Vector3::new(0.0, 0.0, 0.3))), Vector2::zeros());
    let bad = VehicleRepulsion { influence_distance: 0.4, ..field };
    assert!(bad.validate().is_err());
}

/// Two vehicles whose places are 2 · 0.5 sin 10° = 0.17 m apart: without the vehicle field
/// they close to their places; with the default field (1 N) they settle 0.330 m apart, where
/// its push balances their pull towards their places (measured). A formation planned inside
/// Δ_min is a bad formation: the field is a guard against closing in, not a shape.
#[test]
fn the_vehicle_field_holds_two_vehicles_apart_that_their_places_would_bring_together() {
    let load = Vector3::new(0.0, 0.0, 1.5);
    let start = TeamFormation::even(2, 35f64.to_radians(), 0.0).hover_state(&params(2, LOAD_MASS), load);
    let hover = Hover { position: load, yaw: 0.0 };
    let settle = |repulsion: VehicleRepulsion| {
        let mut controller = team(2, 10.0, repulsion);
        let end = team_loop(2, 15.0).run(Flight::new(&mut controller, &hover, start.clone())).unwrap();
        let RunEnd::Completed { state } = end else { panic!("stopped") };
        distance(&state, 0, 1)
    };
    let without = settle(VehicleRepulsion { max_force: 0.0, ..VehicleRepulsion::default() });
    assert!((without - 2.0 * CABLE * slung_math::sin(10f64.to_radians())).abs() < 0.02, "{without}");
    let with = settle(VehicleRepulsion::default());
    assert!((with - 0.330).abs() < 0.01, "{with}");
}
