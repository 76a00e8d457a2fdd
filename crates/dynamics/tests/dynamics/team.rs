//! Several vehicles, one load (issue #25): the team model against an independent formulation
//! (one vehicle: the single-vehicle model), a static equilibrium with a closed-form tension,
//! energy against the work of the thrusts, momentum in free fall, the cables' constraint, the
//! convergence order, and Dormand–Prince's error control on elastic cables (issue #37).

use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3};
use slung_dynamics::{
    Actuation, CABLE_LENGTH_L1, CABLE_LENGTH_L2, CableModel, DormandPrinceTolerances, Dynamics, ExternalForces,
    Integrable, Integrator, LoadAngles, Member, SlungLoadModel, State, SystemParams, TeamDrag, TeamInput, TeamModel,
    TeamParams, TeamState, VehicleParams,
};

fn team(lengths: &[f64]) -> TeamModel {
    TeamModel::try_new(TeamParams {
        vehicles: vec![VehicleParams::ardrone(); lengths.len()],
        cable_lengths: lengths.to_vec(),
        load_mass: 0.1,
        gravity: 9.81,
    })
    .unwrap()
}

fn member(direction: Vector3<f64>, rate: Vector3<f64>, attitude: UnitQuaternion<f64>) -> Member {
    Member {
        world_from_body: attitude,
        angular_velocity_body: Vector3::new(0.2, -0.1, 0.05),
        cable_direction: direction.normalize(),
        cable_direction_rate: rate,
        cable_extension: 0.0,
        cable_extension_rate: 0.0,
    }
}

/// Three vehicles spread around the load, cables swinging, attitudes tilted.
fn three() -> (TeamModel, TeamState, TeamInput) {
    let model = team(&[0.5, 0.6, 0.7]);
    let tilt = |r: f64, p: f64| slung_math::rotation::from_euler_angles(r, p, 0.3);
    let state = TeamState {
        load_position: Vector3::new(0.0, 0.0, 1.0),
        load_velocity: Vector3::new(0.3, -0.1, 0.05),
        members: [
            member(Vector3::new(0.4, 0.0, -1.0), Vector3::new(0.0, 0.3, 0.0), tilt(0.05, -0.1)),
            member(Vector3::new(-0.2, 0.35, -1.0), Vector3::new(0.2, 0.1, 0.0), tilt(-0.08, 0.06)),
            member(Vector3::new(-0.2, -0.35, -1.0), Vector3::new(-0.1, 0.0, 0.1), tilt(0.02, 0.09)),
        ]
        .into_iter()
        .collect(),
        load_released: false,
        cut_cables: Default::default(),
    }
    .projected();
    let mut input = TeamInput::none(3);
    input.thrusts = vec![4.6, 4.2, 4.4];
    input.torques_body = vec![Vector3::new(1e-3, 0.0, -2e-4), Vector3::new(0.0, 5e-4, 0.0), Vector3::zeros()];
    (model, state, input)
}

/// The single vehicle of `params` as a team of one, on its cable.
fn team_of_one(params: &SystemParams) -> TeamModel {
    TeamModel::try_new(TeamParams {
        vehicles: vec![params.vehicle.clone()],
        cable_lengths: vec![params.load.cable_length],
        load_mass: params.load.mass,
        gravity: params.gravity,
    })
    .unwrap()
    .with_cable(params.load.cable)
    .unwrap()
}

/// One vehicle tilted, turning and moving, its load on l1 swinging out of plane.
fn swinging() -> State {
    let mut state = State::hover(Vector3::new(0.3, -0.2, 1.5)).with_load_angles(LoadAngles { theta: 0.4, phi: -0.3 });
    state.velocity = Vector3::new(0.5, 0.1, -0.2);
    state.cable_direction_rate = Vector3::new(0.3, 1.2, -0.5);
    state.world_from_body = slung_math::rotation::from_euler_angles(0.1, 0.3, -0.2);
    state.angular_velocity_body = Vector3::new(0.4, -0.3, 0.2);
    state.projected()
}

/// One vehicle: the team's equations (tensions from a linear system in the load's
/// coordinates) and the single-vehicle model's (the tension in closed form, in the vehicle's
/// coordinates) agree on tension and accelerations for any state and input.
#[test]
fn a_team_of_one_is_the_single_vehicle_model() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let single = SlungLoadModel::new(params.clone());
    let model = team_of_one(&params);
    let state = swinging();
    let input = Actuation {
        thrust: 5.0,
        torque_body: Vector3::new(0.01, -0.005, 0.002),
        external: ExternalForces { on_vehicle: Vector3::new(0.2, 0.0, 0.1), on_load: Vector3::new(0.0, -0.1, 0.05) },
        ..Actuation::default()
    };
    let l = CABLE_LENGTH_L1;
    let as_team = TeamState {
        load_position: state.load_position(l),
        load_velocity: state.load_velocity(l),
        members: [Member {
            world_from_body: state.world_from_body,
            angular_velocity_body: state.angular_velocity_body,
            cable_direction: state.cable_direction,
            cable_direction_rate: state.cable_direction_rate,
            cable_extension: 0.0,
            cable_extension_rate: 0.0,
        }]
        .into_iter()
        .collect(),
        load_released: false,
        cut_cables: Default::default(),
    };
    let team_input = TeamInput {
        thrusts: vec![input.thrust],
        torques_body: vec![input.torque_body],
        on_vehicles: vec![input.external.on_vehicle],
        on_load: input.external.on_load,
        ..TeamInput::none(1)
    };
    let d = single.derivative(&state, &input);
    let t = model.derivative(&as_team, &team_input);
    assert_relative_eq!(t.tensions[0], d.cable_tension, epsilon = 1e-12);
    assert_relative_eq!(t.load_acceleration, d.acceleration + l * d.cable_direction_acceleration, epsilon = 1e-12);
    assert_relative_eq!(t.members[0].cable_direction_acceleration, d.cable_direction_acceleration, epsilon = 1e-12);
    assert_relative_eq!(t.members[0].angular_acceleration_body, d.angular_acceleration_body, epsilon = 1e-12);
    assert_relative_eq!(model.mechanical_energy(&as_team), single.mechanical_energy(&state), epsilon = 1e-12);
}

/// Two vehicles holding the load still between them, each cable at α from the vertical: each
/// tension is m_L g / (2 cos α), and thrusts f_i R_i e₃ = m_i g e₃ − T_i q_i hold everything
/// at rest.
#[test]
fn two_vehicles_holding_a_load_share_its_weight_over_the_cosine() {
    let model = team(&[CABLE_LENGTH_L2, CABLE_LENGTH_L2]);
    let (m, m_l, g) = (VehicleParams::ardrone().mass, 0.1, 9.81);
    let alpha: f64 = 0.5;
    let (s, c) = slung_math::sin_cos(alpha);
    let directions = [Vector3::new(s, 0.0, -c), Vector3::new(-s, 0.0, -c)];
    let tension = m_l * g / (2.0 * c);
    let mut input = TeamInput::none(2);
    let members = directions.map(|q| {
        let thrust = m * g * Vector3::z() - tension * q;
        let attitude = slung_math::rotation::rotation_between(&Vector3::z(), &thrust).unwrap();
        Member {
            world_from_body: attitude,
            angular_velocity_body: Vector3::zeros(),
            cable_direction: q,
            cable_direction_rate: Vector3::zeros(),
            cable_extension: 0.0,
            cable_extension_rate: 0.0,
        }
    });
    for (i, q) in directions.iter().enumerate() {
        input.thrusts[i] = (m * g * Vector3::z() - tension * q).norm();
    }
    let state = TeamState {
        load_position: Vector3::new(0.0, 0.0, 1.0),
        load_velocity: Vector3::zeros(),
        members: members.into_iter().collect(),
        load_released: false,
        cut_cables: Default::default(),
    };
    let d = model.derivative(&state, &input);
    for t in &d.tensions {
        assert_relative_eq!(*t, tension, epsilon = 1e-12);
    }
    assert_relative_eq!(d.load_acceleration, Vector3::zeros(), epsilon = 1e-12);
    for member in &d.members {
        assert_relative_eq!(member.cable_direction_acceleration, Vector3::zeros(), epsilon = 1e-12);
    }
}

/// Three vehicles of different masses on cables of different lengths, each swinging, with
/// forces from outside: the tensions solve the cables' constraints written as N equations in
/// the N tensions (1/m_i on the diagonal plus the Gram matrix of the q_i over m_L, an
/// independent formulation of the model's 3 × 3 solve in the load's effective mass), and
/// every body accelerates by Newton's law under them, its cable keeping its length.
#[test]
fn the_tensions_solve_every_cable_constraint_and_every_body_follows_newtons_law() {
    let (_, state, mut input) = three();
    let (masses, lengths, m_l, g) = ([0.42, 0.3, 0.55], [0.5, 0.6, 0.7], 0.1, 9.81);
    let vehicles = masses.map(|mass| VehicleParams { mass, ..VehicleParams::ardrone() }).to_vec();
    let params = TeamParams { vehicles, cable_lengths: lengths.to_vec(), load_mass: m_l, gravity: g };
    let model = TeamModel::try_new(params).unwrap();
    for (thrust, mass) in input.thrusts.iter_mut().zip(masses) {
        *thrust *= mass / VehicleParams::ardrone().mass;
    }
    input.on_load = Vector3::new(0.05, -0.02, 0.01);
    input.on_vehicles[1] = Vector3::new(-0.1, 0.2, 0.0);
    let d = model.derivative(&state, &input);
    let weight = |m: f64| m * g * Vector3::new(0.0, 0.0, -1.0);
    let free_load = (input.on_load + weight(m_l)) / m_l;
    let q = |i: usize| state.members[i].cable_direction;
    for i in 0..3 {
        let member = &state.members[i];
        let outside = input.thrusts[i] * member.body_z() + input.on_vehicles[i] + weight(masses[i]);
        let gram: f64 = (0..3).map(|j| q(i).dot(&q(j)) / m_l * d.tensions[j]).sum();
        let rate_squared = member.cable_direction_rate.norm_squared();
        let rhs = q(i).dot(&(free_load - outside / masses[i])) + lengths[i] * rate_squared;
        assert_relative_eq!(gram + d.tensions[i] / masses[i], rhs, epsilon = 1e-12);
        // The vehicle at x_L − l_i q_i: m_i ẍ_i = f_i R_i e₃ + F_i − m_i g e₃ + T_i q_i.
        let q_acceleration = d.members[i].cable_direction_acceleration;
        let vehicle_acceleration = d.load_acceleration - lengths[i] * q_acceleration;
        let force = outside + d.tensions[i] * q(i);
        assert_relative_eq!(masses[i] * vehicle_acceleration, force, epsilon = 1e-12);
        // The cable's length held: q_i·q̈_i = −|q̇_i|².
        assert_relative_eq!(q(i).dot(&q_acceleration), -rate_squared, epsilon = 1e-12);
    }
    let pull: Vector3<f64> = (0..3).map(|j| d.tensions[j] * q(j)).sum();
    assert_relative_eq!(m_l * d.load_acceleration, input.on_load + weight(m_l) - pull, epsilon = 1e-12);
    assert!(d.tensions.iter().all(|t| *t > 0.05), "every cable pulls: {:?}", d.tensions);
}

fn fly(model: &TeamModel, mut state: TeamState, input: &TeamInput, seconds: f64, dt: f64) -> TeamState {
    for _ in 0..(seconds / dt).round() as usize {
        state = model.step(&Integrator::Rk4, &state, input, dt).unwrap();
    }
    state
}

/// Flies `state` for `steps` RK4 steps of `dt` s: the mechanical energy gained, and the input's
/// work (the trapezoid of its power), J.
fn energy_and_work(model: &TeamModel, state: &mut TeamState, input: &TeamInput, dt: f64, steps: usize) -> (f64, f64) {
    let mut work = 0.0;
    let energy0 = model.mechanical_energy(state);
    for _ in 0..steps {
        let before = model.input_power(state, input);
        *state = model.step(&Integrator::Rk4, state, input, dt).unwrap();
        work += 0.5 * dt * (before + model.input_power(state, input));
    }
    (model.mechanical_energy(state) - energy0, work)
}

/// Under constant thrusts and torques the mechanical energy grows by the work they do (the
/// rigid cables do none): the trapezoid of the input power over 1 ms steps, to 10⁻⁶ J over 1 s.
#[test]
fn the_energy_of_a_team_grows_by_the_work_of_its_thrusts() {
    let (model, mut state, input) = three();
    let (gained, work) = energy_and_work(&model, &mut state, &input, 1e-3, 1000);
    assert!(gained.abs() > 0.5, "a test that moves: {gained} J");
    assert_relative_eq!(gained, work, epsilon = 1e-6);
    assert!(model.derivative(&state, &input).slackest().unwrap().1 > 0.0, "every cable stayed taut");
}

/// With no thrust the team falls freely: the total momentum changes at the total weight
/// exactly, whatever the cables do between the bodies, and the cables keep their lengths.
#[test]
fn a_falling_team_keeps_its_momentum_less_the_weight_and_its_cables_their_lengths() {
    let (model, state, _) = three();
    let none = TeamInput::none(3);
    let total = model.params().load_mass + 3.0 * VehicleParams::ardrone().mass;
    let p0 = model.momentum(&state);
    let t = 0.5;
    let after = fly(&model, state, &none, t, 1e-3);
    assert_relative_eq!(model.momentum(&after), p0 - Vector3::z() * total * 9.81 * t, epsilon = 1e-9);
    for (i, m) in after.members.iter().enumerate() {
        let l = model.params().cable_lengths[i];
        assert_relative_eq!((after.load_position - after.vehicle_position(i, l)).norm(), l, epsilon = 1e-14);
        assert!(m.cable_direction.dot(&m.cable_direction_rate).abs() < 1e-14);
    }
}

/// More vehicles than [`slung_dynamics::MAX_TEAM`] is a parameter error, not a panic.
#[test]
fn a_team_of_nine_is_refused() {
    let params = TeamParams {
        vehicles: vec![VehicleParams::ardrone(); 9],
        cable_lengths: vec![0.5; 9],
        load_mass: 0.1,
        gravity: 9.81,
    };
    let error = TeamModel::try_new(params).unwrap_err();
    assert_eq!(error.key(), Some("vehicles"));
}

/// RK4 is fourth order on the team: halving the step divides the error at 0.5 s by about 16;
/// and the adaptive Dormand–Prince steps it to within its tolerance of the same reference.
#[test]
fn the_team_converges_at_fourth_order() {
    let (model, state, input) = three();
    let reference = fly(&model, state.clone(), &input, 0.5, 1.25e-4);
    let error = |dt: f64| (fly(&model, state.clone(), &input, 0.5, dt).load_position - reference.load_position).norm();
    let (coarse, fine) = (error(4e-3), error(2e-3));
    let order = slung_math::ln(coarse / fine) / slung_math::ln(2.0);
    assert!((order - 4.0).abs() < 0.3, "order {order} ({coarse:e} → {fine:e})");
    let mut adaptive = state;
    for _ in 0..50 {
        adaptive = model.step(&Integrator::DormandPrince(Default::default()), &adaptive, &input, 1e-2).unwrap();
    }
    assert!((adaptive.load_position - reference.load_position).norm() < 1e-9);
}

/// Drag: the team's momentum changes by its thrusts, its weight and, on each body, the
/// quadratic drag −½ ρ C_d A |v − w| (v − w) of its motion through the wind w, to 10⁻¹².
/// Without drag areas the same state's momentum rate lacks exactly those forces.
#[test]
fn drag_acts_on_every_body_against_its_motion_through_the_air() {
    let (plain, state, mut input) = three();
    let areas = [0.02, 0.03, 0.04];
    let drag = TeamDrag { vehicle_drag_areas: areas.to_vec(), load_drag_area: 0.01, air_density: 1.2 };
    let model = plain.clone().with_drag(drag).unwrap();
    input.air_at_vehicles =
        vec![Vector3::new(3.0, -1.0, 0.2), Vector3::new(2.5, 0.0, 0.0), Vector3::new(3.5, 1.0, -0.1)];
    input.air_at_load = Vector3::new(3.0, 0.5, 0.0);
    let p = model.params();
    let momentum_rate = |model: &TeamModel| {
        let d = model.derivative(&state, &input);
        let mut rate = p.load_mass * d.load_acceleration;
        for (i, m) in d.members.iter().enumerate() {
            rate += p.vehicles[i].mass * (d.load_acceleration - p.cable_lengths[i] * m.cable_direction_acceleration);
        }
        rate
    };
    let push = |area: f64, v: Vector3<f64>, w: Vector3<f64>| -0.5 * 1.2 * area * (v - w).norm() * (v - w);
    let mut drag_total = push(0.01, state.load_velocity, input.air_at_load);
    for (i, area) in areas.iter().enumerate() {
        drag_total += push(*area, state.vehicle_velocity(i, p.cable_lengths[i]), input.air_at_vehicles[i]);
    }
    let difference = momentum_rate(&model) - momentum_rate(&plain);
    assert!((difference - drag_total).norm() < 1e-12 * drag_total.norm(), "{difference:?} vs {drag_total:?}");
    assert!(drag_total.norm() > 0.1, "a drag worth testing: {drag_total:?}");
    let mut wrong = TeamDrag { vehicle_drag_areas: vec![0.02, 0.03], load_drag_area: 0.01, air_density: 1.2 };
    assert!(plain.clone().with_drag(wrong.clone()).is_err(), "one area per vehicle");
    wrong.vehicle_drag_areas = vec![0.02, -0.01, 0.0];
    assert!(plain.with_drag(wrong).is_err(), "areas >= 0");
}

/// Three vehicles on elastic cables: `three()`'s state with the cables stretched by 2, 1 and
/// 3 mm and stretching or easing.
fn three_elastic(stiffness: f64, damping: f64) -> (TeamModel, TeamState, TeamInput) {
    let (model, mut state, input) = three();
    let model = model.with_cable(CableModel::Elastic { stiffness, damping }).unwrap();
    for (m, (e, rate)) in state.members.iter_mut().zip([(2e-3, 0.01), (1e-3, -0.02), (3e-3, 0.0)]) {
        m.cable_extension = e;
        m.cable_extension_rate = rate;
    }
    (model, state, input)
}

/// One vehicle on an elastic cable: the team's equations (the load's coordinates, the cable's
/// extension along q) and the single-vehicle model's (the vehicle's coordinates) agree on the
/// tension and every acceleration, stretched or slack, to 10⁻¹².
#[test]
fn an_elastic_team_of_one_is_the_single_vehicle_elastic_model() {
    let cable = CableModel::Elastic { stiffness: 400.0, damping: 1.5 };
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    params.load.cable = cable;
    let single = SlungLoadModel::new(params.clone());
    let model = team_of_one(&params);
    for (extension, rate) in [(4e-3, 0.05), (-2e-2, 0.3)] {
        let mut state = swinging();
        state.cable_extension = extension;
        state.cable_extension_rate = rate;
        let input = Actuation { thrust: 5.0, torque_body: Vector3::new(0.01, -0.005, 0.002), ..Actuation::default() };
        let rho = CABLE_LENGTH_L1 + extension;
        let (n, n_rate) = (state.cable_direction, state.cable_direction_rate);
        let as_team = TeamState {
            load_position: state.position + rho * n,
            load_velocity: state.velocity + rho * n_rate + rate * n,
            members: [Member {
                world_from_body: state.world_from_body,
                angular_velocity_body: state.angular_velocity_body,
                cable_direction: n,
                cable_direction_rate: n_rate,
                cable_extension: extension,
                cable_extension_rate: rate,
            }]
            .into_iter()
            .collect(),
            load_released: false,
            cut_cables: Default::default(),
        };
        let team_input =
            TeamInput { thrusts: vec![input.thrust], torques_body: vec![input.torque_body], ..TeamInput::none(1) };
        let d = single.derivative(&state, &input);
        let t = model.derivative(&as_team, &team_input);
        let m = &t.members[0];
        assert_relative_eq!(t.tensions[0], d.cable_tension, epsilon = 1e-12);
        assert_relative_eq!(m.cable_extension_acceleration, d.cable_extension_acceleration, epsilon = 1e-12);
        assert_relative_eq!(m.cable_direction_acceleration, d.cable_direction_acceleration, epsilon = 1e-12);
        // The load: the vehicle's acceleration plus the cable's, ë n + 2 ė ṅ + ρ n̈.
        let load = d.acceleration
            + d.cable_extension_acceleration * n
            + 2.0 * rate * n_rate
            + rho * d.cable_direction_acceleration;
        assert_relative_eq!(t.load_acceleration, load, epsilon = 1e-12);
        assert_relative_eq!(as_team.vehicle_position(0, CABLE_LENGTH_L1), state.position, epsilon = 1e-15);
        assert_relative_eq!(as_team.vehicle_velocity(0, CABLE_LENGTH_L1), state.velocity, epsilon = 1e-15);
        assert_eq!(t.tensions[0] == 0.0, extension < 0.0, "slack pulls nothing");
    }
}

/// Elastic cables without damping store what they are stretched by: kinetic, gravitational
/// and spring energy together grow by the thrusts' work, to 10⁻⁶ J over 1 s of 0.1 ms steps
/// (k = 2,000 N/m: the cables ring at tens of hertz). With damping the team ends with less.
#[test]
fn an_elastic_team_keeps_its_energy_less_what_the_damping_takes() {
    let run = |damping: f64| {
        let (model, mut state, input) = three_elastic(2000.0, damping);
        energy_and_work(&model, &mut state, &input, 1e-4, 10_000)
    };
    let (gained, work) = run(0.0);
    assert!(gained.abs() > 0.5, "a test that moves: {gained} J");
    assert_relative_eq!(gained, work, epsilon = 1e-6);
    let (gained, work) = run(2.0);
    assert!(work - gained > 1e-3, "damping dissipates: {} J", work - gained);
}

/// In free fall on elastic cables the momentum changes at the total weight exactly, whatever
/// the springs do between the bodies.
#[test]
fn a_falling_elastic_team_keeps_its_momentum_less_the_weight() {
    let (model, state, _) = three_elastic(2000.0, 1.0);
    let total = model.params().load_mass + 3.0 * VehicleParams::ardrone().mass;
    let p0 = model.momentum(&state);
    let after = fly(&model, state, &TeamInput::none(3), 0.5, 1e-4);
    assert_relative_eq!(model.momentum(&after), p0 - Vector3::z() * total * 9.81 * 0.5, epsilon = 1e-9);
}

/// Stiff elastic cables approach the rigid ones: after 0.2 s from the same taut state (every
/// rigid tension positive throughout) the load is within 10⁻⁵ m of the rigid team's at
/// k = 10⁵ N/m, and ten times stiffer shrinks the gap five times at least (it goes as the
/// static stretch T/k).
#[test]
fn stiff_elastic_cables_converge_to_rigid_ones() {
    let (rigid, state, input) = three();
    let (seconds, dt): (f64, f64) = (0.2, 2.5e-5);
    let mut taut = state.clone();
    for _ in 0..(seconds / dt).round() as usize {
        assert!(rigid.derivative(&taut, &input).slackest().unwrap().1 > 0.0, "the rigid cables pull");
        taut = rigid.step(&Integrator::Rk4, &taut, &input, dt).unwrap();
    }
    let gap = |k: f64| {
        let elastic = rigid.clone().with_cable(CableModel::Elastic { stiffness: k, damping: 0.05 * k.sqrt() }).unwrap();
        (fly(&elastic, state.clone(), &input, seconds, dt).load_position - taut.load_position).norm()
    };
    let (stiff, stiffer) = (gap(1e5), gap(1e6));
    assert!(stiff < 1e-5, "k = 1e5: {stiff} m");
    assert!(stiffer < 0.2 * stiff, "{stiff:e} → {stiffer:e}");
    assert!(rigid.clone().with_cable(CableModel::Hybrid).is_err(), "a team flies no hybrid cable");
    assert!(rigid.with_cable(CableModel::Elastic { stiffness: 0.0, damping: 0.0 }).is_err());
}

/// Dormand–Prince on elastic cables (issue #37): the step's error estimate includes each
/// cable's extension and its rate, which the fast axial modes (k = 2,000 N/m: tens of hertz;
/// taut throughout) move most. The tolerances are relative, 10⁻⁷, over an absolute 10⁻¹³:
/// about 10⁻⁷ m for the load's coordinates, 3·10⁻¹¹ m for a 0.3 mm extension. After 0.1 s in
/// 10 ms steps every extension is within 10⁻¹² m of an RK4 reference at 10 µs (which agrees
/// with one at 20 µs to 2·10⁻¹⁵ m) and every extension rate within 4·10⁻⁹ m/s: measured
/// 1.6·10⁻¹³ m and 1.2·10⁻⁹ m/s. Left out of the estimate, the extensions are held only
/// through the coordinates they move with, whose tolerances are tens to thousands of times
/// looser: 9.6·10⁻¹² m and 1.4·10⁻⁸ m/s (the rate alone left out: 2.0·10⁻¹² m; the extension
/// alone is covered by its rate here, and by the next test).
#[test]
fn dormand_prince_holds_an_elastic_teams_cable_extensions_to_their_tolerance() {
    let stiffness = 2000.0;
    let (rigid, _, _) = three();
    let (model, mut state, input) = three_elastic(stiffness, 0.0);
    // Each cable stretched 20, −20 and 10 % off what the rigid team's tension would stretch it:
    // the axial mode rings, and no cable goes slack (the tension's kink would dominate).
    let tensions = rigid.derivative(&state, &input).tensions;
    for (m, (tension, factor)) in state.members.iter_mut().zip(tensions.iter().zip([1.2, 0.8, 1.1])) {
        m.cable_extension = tension / stiffness * factor;
        m.cable_extension_rate = 0.0;
    }
    let (seconds, dt, reference_dt): (f64, f64, f64) = (0.1, 1e-2, 1e-5);
    let mut reference = state.clone();
    for _ in 0..(seconds / reference_dt).round() as usize {
        assert!(model.derivative(&reference, &input).slackest().unwrap().1 > 0.05, "every cable stays taut");
        reference = model.step(&Integrator::Rk4, &reference, &input, reference_dt).unwrap();
    }
    let tolerances = DormandPrinceTolerances { relative: 1e-7, absolute: 1e-13 };
    let mut adaptive = state;
    for _ in 0..(seconds / dt).round() as usize {
        adaptive = model.step(&Integrator::DormandPrince(tolerances), &adaptive, &input, dt).unwrap();
    }
    let worst = |of: fn(&Member) -> f64| {
        adaptive.members.iter().zip(&reference.members).map(|(a, r)| (of(a) - of(r)).abs()).fold(0.0, f64::max)
    };
    let (extension, rate) = (worst(|m| m.cable_extension), worst(|m| m.cable_extension_rate));
    assert!(extension < 1e-12, "extension off by {extension:e} m");
    assert!(rate < 4e-9, "extension rate off by {rate:e} m/s");
    let swing = reference.members.iter().map(|m| m.cable_extension.abs()).fold(0.0, f64::max);
    assert!(swing > 1e-4, "the cables stretch: {swing:e} m");
}

/// The step-size control reads every coordinate of every member: two states apart in one
/// coordinate alone, of the last member, are apart by |a − b| / (absolute + relative
/// max(|a|, |b|)) in `error_norm`, whichever coordinate it is (a coordinate left out reads 0).
#[test]
fn the_team_step_error_reads_every_coordinate() {
    let (_, state, _) = three_elastic(2000.0, 0.0);
    let tolerances = DormandPrinceTolerances::default();
    assert_eq!(state.error_norm(&state, &tolerances), 0.0);
    type Coordinate = fn(&mut TeamState) -> &mut f64;
    fn last(s: &mut TeamState) -> &mut Member {
        s.members.last_mut().unwrap()
    }
    let coordinates: [(&str, Coordinate); 8] = [
        ("load position", |s| &mut s.load_position.z),
        ("load velocity", |s| &mut s.load_velocity.x),
        ("attitude", |s| &mut last(s).world_from_body.as_mut_unchecked().coords.w),
        ("body rates", |s| &mut last(s).angular_velocity_body.y),
        ("cable direction", |s| &mut last(s).cable_direction.x),
        ("cable direction rate", |s| &mut last(s).cable_direction_rate.z),
        ("cable extension", |s| &mut last(s).cable_extension),
        ("cable extension rate", |s| &mut last(s).cable_extension_rate),
    ];
    for (name, coordinate) in coordinates {
        let mut moved = state.clone();
        let value = coordinate(&mut moved);
        let (a, b) = (*value, *value + 1e-9);
        *value = b;
        let expected = (b - a).abs() / (tolerances.absolute + tolerances.relative * a.abs().max(b.abs()));
        assert!(expected > 1.0, "{name}: a difference beyond the tolerance");
        for norm in [state.error_norm(&moved, &tolerances), moved.error_norm(&state, &tolerances)] {
            assert!((norm - expected).abs() < 1e-12 * expected, "{name}: {norm} for {expected}");
        }
    }
}

/// A cut cable: the team of three with cable 2 cut flies as the team of the other two (an
/// independent formulation: its own 3 × 3 solve) to 10⁻¹², vehicle 2 with no thrust falls
/// ballistically (x₀ + v₀ t − ½ g t² e₃) to 10⁻⁹, and the energy still grows by the thrusts' work.
#[test]
fn a_cut_cable_leaves_the_others_carrying_the_load_and_its_vehicle_free() {
    let (model, mut state, mut input) = three();
    input.thrusts[2] = 0.0;
    let l2 = model.params().cable_lengths[2];
    let (x0, v0) = (state.vehicle_position(2, l2), state.vehicle_velocity(2, l2));
    state.cut_cable(2);
    assert!(!state.load_released, "two cables still carry it");
    let pair = team(&[0.5, 0.6]);
    let mut pair_state = state.clone();
    pair_state.members.truncate(2);
    pair_state.cut_cables.remove(2);
    let pair_input = TeamInput {
        thrusts: input.thrusts[..2].to_vec(),
        torques_body: input.torques_body[..2].to_vec(),
        ..TeamInput::none(2)
    };
    let t = 0.5;
    let after = fly(&model, state.clone(), &input, t, 1e-3);
    let pair_after = fly(&pair, pair_state, &pair_input, t, 1e-3);
    assert!((after.load_position - state.load_position).norm() > 0.05, "a test that moves");
    assert_relative_eq!(after.load_position, pair_after.load_position, epsilon = 1e-12);
    for i in 0..2 {
        let l = model.params().cable_lengths[i];
        assert_relative_eq!(after.vehicle_position(i, l), pair_after.vehicle_position(i, l), epsilon = 1e-12);
    }
    let ballistic = x0 + v0 * t - 0.5 * 9.81 * t * t * Vector3::z();
    assert_relative_eq!(after.vehicle_position(2, l2), ballistic, epsilon = 1e-9);
    assert_eq!(model.derivative(&after, &input).tensions[2], 0.0);
    let (gained, work) = energy_and_work(&model, &mut state, &input, 1e-3, 1000);
    assert!(gained.abs() > 0.5, "{gained} J");
    assert_relative_eq!(gained, work, epsilon = 1e-6);
    // Cutting the last two lets the load go.
    let mut all = after;
    all.cut_cable(0);
    all.cut_cable(1);
    assert!(all.load_released);
}

/// An elastic team's cut cable pulls no more: the load and vehicle 2 then fall apart freely
/// (zero tension, whatever its stretch), and the spring's energy leaves the total.
#[test]
fn a_cut_elastic_cable_pulls_no_more() {
    let (model, mut state, input) = three_elastic(200.0, 1.0);
    state.members[2].cable_extension = 0.01;
    let stretched = model.derivative(&state, &input).tensions[2];
    assert!(stretched > 1.0, "{stretched} N");
    let before = model.mechanical_energy(&state);
    state.cut_cable(2);
    assert_eq!(model.derivative(&state, &input).tensions[2], 0.0);
    assert_relative_eq!(before - model.mechanical_energy(&state), 0.5 * 200.0 * 0.01 * 0.01, epsilon = 1e-12);
}
