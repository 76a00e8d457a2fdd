//! Several vehicles, one load (issue #25): the team's closed loop and the load-geometric team
//! controller. A hover in formation is an exact equilibrium with closed-form tensions and
//! spacing; the load is brought to its reference from a displaced start with the vehicles kept
//! apart; a cable that would push stops the run naming it.

use std::ops::ControlFlow;

use approx::assert_relative_eq;
use nalgebra::{Vector2, Vector3};
use slung_control::{
    ClosedLoop, ControlOutput, Flight, Hover, LoadGeometricGains, LoopError, Mission, MissionParams, MissionStart,
    Pilot, Reference, ReferenceSample, RunEnd, StepRecord, TeamCommand, TeamController, TeamFormation,
    TeamLoadGeometric, Timing, Watch,
};
use slung_dynamics::{RotorForces, State, TeamModel, TeamParams, TeamState, VehicleParams};

const LOAD_MASS: f64 = 0.3;
const CABLE: f64 = 0.5;
const SPREAD_DEG: f64 = 40.0;

fn params(n: usize) -> TeamParams {
    TeamParams {
        vehicles: vec![VehicleParams::ardrone(); n],
        cable_lengths: vec![CABLE; n],
        load_mass: LOAD_MASS,
        gravity: 9.81,
    }
}

fn formation(n: usize) -> TeamFormation {
    TeamFormation::even(n, SPREAD_DEG.to_radians(), 0.0)
}

/// The single vehicle's gains, the load's position and velocity gains scaled by the team's
/// mass over one AR.Drone with a 0.1 kg load's: the same stiffness per kilogram.
fn gains(n: usize) -> LoadGeometricGains {
    let single = LoadGeometricGains::default();
    let ratio = (n as f64 * VehicleParams::ardrone().mass + LOAD_MASS) / (VehicleParams::ardrone().mass + 0.1);
    LoadGeometricGains { position: single.position * ratio, velocity: single.velocity * ratio, ..single }
}

fn controller(n: usize) -> TeamLoadGeometric {
    TeamLoadGeometric::try_new(params(n), gains(n), formation(n)).unwrap()
}

fn team_loop(n: usize, duration: f64) -> ClosedLoop<TeamModel> {
    team_loop_of(params(n), duration)
}

fn team_loop_of(params: TeamParams, duration: f64) -> ClosedLoop<TeamModel> {
    ClosedLoop::new(TeamModel::try_new(params).unwrap(), Timing { duration, ..Timing::default() }).unwrap()
}

/// Flies `controller` from `start` along `reference`, every step shown to `observe`.
fn fly(
    team_loop: &ClosedLoop<TeamModel>,
    start: TeamState,
    controller: &mut dyn Pilot<TeamModel>,
    reference: &dyn Reference,
    observe: impl FnMut(&StepRecord<'_>) -> ControlFlow<String>,
) -> Result<RunEnd<TeamState>, LoopError> {
    team_loop.run(Flight::new(controller, reference, start).observer(&mut Watch(observe)))
}

fn vehicle_positions(state: &TeamState) -> Vec<Vector3<f64>> {
    (0..state.members.len()).map(|i| state.vehicle_position(i, CABLE)).collect()
}

fn closest(vehicles: &[State]) -> f64 {
    let p: Vec<Vector3<f64>> = vehicles.iter().map(|v| v.position).collect();
    closest_of(&p)
}

fn closest_pair(state: &TeamState) -> f64 {
    closest_of(&vehicle_positions(state))
}

fn closest_of(p: &[Vector3<f64>]) -> f64 {
    let mut closest = f64::INFINITY;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            closest = closest.min((p[i] - p[j]).norm());
        }
    }
    closest
}

/// Hanging in formation over the reference, at rest, the team stays put: the tensions are
/// m_L g / (N cos θ), the vehicles √3 l sin θ apart (three) or 2 l sin θ (two).
#[test]
fn a_team_hovering_in_formation_holds_the_closed_form_tensions_and_spacing() {
    for n in [2, 3] {
        let load = Vector3::new(0.0, 0.0, 1.0);
        let start = formation(n).hover_state(&params(n), load);
        let hover = Hover { position: load, yaw: 0.0 };
        let mut tensions = Vec::new();
        let observe = |r: &StepRecord<'_>| {
            tensions = r.tensions.to_vec();
            ControlFlow::Continue(())
        };
        let end = fly(&team_loop(n, 3.0), start, &mut controller(n), &hover, observe).unwrap();
        let RunEnd::Completed { state } = end else { panic!("stopped") };
        assert!((state.load_position - load).norm() < 1e-6, "{n}: load drifted {:?}", state.load_position - load);
        let theta = SPREAD_DEG.to_radians();
        for t in &tensions {
            assert_relative_eq!(*t, LOAD_MASS * 9.81 / (n as f64 * slung_math::cos(theta)), max_relative = 1e-6);
        }
        let spacing = if n == 2 { 2.0 } else { 3f64.sqrt() } * CABLE * slung_math::sin(theta);
        assert_relative_eq!(closest_pair(&state), spacing, max_relative = 1e-6);
    }
}

/// From 0.67 m off its reference, the team brings the load to the reference within 0.1 mm in
/// 12 s, tilting under 20°, its vehicles never closer than 0.54 m to one another (0.557 m in
/// formation).
#[test]
fn a_displaced_team_brings_the_load_home_and_keeps_its_vehicles_apart() {
    let n = 3;
    let reference = Vector3::new(0.0, 0.0, 1.2);
    let start = formation(n).hover_state(&params(n), reference + Vector3::new(0.6, -0.3, 0.0));
    let hover = Hover { position: reference, yaw: 0.0 };
    let mut nearest = f64::INFINITY;
    let mut peak_tilt: f64 = 0.0;
    let observe = |r: &StepRecord<'_>| {
        nearest = nearest.min(closest(r.vehicles));
        for v in r.vehicles {
            peak_tilt = peak_tilt.max(v.tilt_angle().to_degrees());
        }
        ControlFlow::Continue(())
    };
    let end = fly(&team_loop(n, 12.0), start, &mut controller(n), &hover, observe).unwrap();
    let RunEnd::Completed { state } = end else { panic!("stopped") };
    let error = (state.load_position - reference).norm();
    assert!(error < 1e-4, "load error {error} m");
    assert!(nearest > 0.54, "vehicles came within {nearest} m");
    assert!(peak_tilt < 20.0, "peak tilt {peak_tilt}°");
}

/// Along the paper's constant-speed line (its reference as the load's), three vehicles keep
/// the load within 3 cm of its reference and end within 1 mm of the goal.
#[test]
fn a_team_carries_the_load_along_the_mission_line() {
    let n = 3;
    let mission = Mission::try_new(MissionParams::default(), MissionStart { height: 0.9, yaw: 0.0 }).unwrap();
    let first = mission.sample(0.0);
    let start = formation(n).hover_state(&params(n), first.position);
    let mut worst: f64 = 0.0;
    let observe = |r: &StepRecord<'_>| {
        worst = worst.max((r.load_position - r.reference.position).norm());
        ControlFlow::Continue(())
    };
    let end = fly(&team_loop(n, mission.end_time()), start, &mut controller(n), &mission, observe).unwrap();
    let RunEnd::Completed { state } = end else { panic!("stopped") };
    let goal = mission.sample(mission.end_time()).position;
    assert!((state.load_position - goal).norm() < 1e-3, "{:?}", state.load_position - goal);
    assert!(worst < 0.03, "worst tracking error {worst} m");
}

/// A vehicle flipped over and thrusting drives itself into its cable: the rigid cable would
/// have to push, and the run stops at once naming that cable.
#[test]
fn a_cable_that_would_push_stops_the_run_naming_it() {
    struct Flipped;
    impl TeamController for Flipped {
        fn command(&mut self, _: f64, measured: &TeamState, _: &ReferenceSample, _: &Vector2<f64>) -> TeamCommand {
            let thrusting = ControlOutput { rotor_forces: RotorForces([2.0; 4].into()), ..ControlOutput::default() };
            measured.members.iter().map(|_| thrusting).collect()
        }
    }
    let mut start = formation(3).hover_state(&params(3), Vector3::new(0.0, 0.0, 1.0));
    start.members[1].world_from_body = slung_math::rotation::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
    let hover = Hover { position: Vector3::zeros(), yaw: 0.0 };
    let error = fly(&team_loop(3, 1.0), start, &mut Flipped, &hover, |_| ControlFlow::Continue(())).unwrap_err();
    assert!(matches!(error, LoopError::CableSlack { cable: 1, step: 0, .. }), "{error:?}");
    assert!(error.to_string().contains("cable 1"), "{error}");
}

/// A formation must name every vehicle once and keep its cables under 75° of spread.
#[test]
fn a_formation_that_does_not_fit_the_team_is_refused() {
    let gains = gains(3);
    assert!(TeamLoadGeometric::try_new(params(3), gains, formation(2)).is_err());
    assert!(TeamLoadGeometric::try_new(params(3), gains, TeamFormation::even(3, 74f64.to_radians(), 0.0)).is_ok());
    assert!(TeamLoadGeometric::try_new(params(3), gains, TeamFormation::even(3, 76f64.to_radians(), 0.0)).is_err());
}

/// A fan along x: one cable straight up, two 65° out ahead and behind.
fn fan() -> TeamFormation {
    let out = 65f64.to_radians();
    TeamFormation { spreads: vec![out, 0.0, out], azimuths: vec![0.0, 0.0, std::f64::consts::PI] }
}

/// Hanging in a fan at rest, the team stays put with each cable at its own angle: the middle
/// cable straight up carries m_L g / 3, each outer one m_L g / (3 cos 65°), the middle vehicle
/// 2 l sin 32.5° from the outer ones.
#[test]
fn a_fan_hovers_with_each_cable_at_its_own_angle() {
    let load = Vector3::new(0.0, 0.0, 1.0);
    let start = fan().hover_state(&params(3), load);
    let angles: Vec<f64> = start.members.iter().map(|m| slung_math::acos(-m.cable_direction.z).to_degrees()).collect();
    for (angle, planned) in angles.iter().zip([65.0, 0.0, 65.0]) {
        assert!((angle - planned).abs() < 1e-9, "{angles:?}");
    }
    let hover = Hover { position: load, yaw: 0.0 };
    let mut tensions = Vec::new();
    let observe = |r: &StepRecord<'_>| {
        tensions = r.tensions.to_vec();
        ControlFlow::Continue(())
    };
    let mut controller = TeamLoadGeometric::try_new(params(3), gains(3), fan()).unwrap();
    let end = fly(&team_loop(3, 3.0), start, &mut controller, &hover, observe).unwrap();
    let RunEnd::Completed { state } = end else { panic!("stopped") };
    assert!((state.load_position - load).norm() < 1e-6, "load drifted {:?}", state.load_position - load);
    let share = LOAD_MASS * 9.81 / 3.0;
    let outer = share / slung_math::cos(65f64.to_radians());
    for (t, expected) in tensions.iter().zip([outer, share, outer]) {
        assert_relative_eq!(*t, expected, max_relative = 1e-6);
    }
    let p = vehicle_positions(&state);
    assert_relative_eq!((p[0] - p[1]).norm(), 2.0 * CABLE * slung_math::sin(32.5f64.to_radians()), max_relative = 1e-6);
}

/// Along the mission line (x), the fan stays in file: no vehicle strays 1 cm across the line
/// from the load, the load keeps within 5 cm of its reference (4.4 cm measured; the cone of
/// `a_team_carries_the_load_along_the_mission_line` keeps 3 cm), the vehicles 0.5 m apart.
#[test]
fn a_fan_carries_the_load_along_the_line_in_file() {
    let mission = Mission::try_new(MissionParams::default(), MissionStart { height: 0.9, yaw: 0.0 }).unwrap();
    let start = fan().hover_state(&params(3), mission.sample(0.0).position);
    let (mut across, mut worst, mut nearest): (f64, f64, f64) = (0.0, 0.0, f64::INFINITY);
    let observe = |r: &StepRecord<'_>| {
        for v in r.vehicles {
            across = across.max((v.position.y - r.load_position.y).abs());
        }
        worst = worst.max((r.load_position - r.reference.position).norm());
        nearest = nearest.min(closest(r.vehicles));
        ControlFlow::Continue(())
    };
    let mut controller = TeamLoadGeometric::try_new(params(3), gains(3), fan()).unwrap();
    let end = fly(&team_loop(3, mission.end_time()), start, &mut controller, &mission, observe).unwrap();
    assert!(matches!(end, RunEnd::Completed { .. }));
    assert!(across < 0.01, "a vehicle strayed {across} m across the line");
    assert!(worst < 0.05, "worst tracking error {worst} m");
    assert!(nearest > 0.5, "vehicles came within {nearest} m");
}

/// Flown through the AR.Drone's onboard attitude loop at 200 Hz, the team still holds its
/// hover in formation to 10⁻⁶ m and brings the displaced load home within 1 mm in 12 s with
/// its vehicles apart; an attitude loop that does not divide the physics rate is refused.
#[test]
fn a_team_flown_through_the_onboard_attitude_loop_holds_and_returns() {
    let n = 3;
    let onboard = slung_control::AttitudeLoop { rate_hz: 200.0, ..Default::default() };
    let inertias = vec![VehicleParams::ardrone().inertia; n];
    let with_loop = |duration| team_loop(n, duration).with_attitude_loop(onboard, &inertias).unwrap();
    let load = Vector3::new(0.0, 0.0, 1.0);
    let hover = Hover { position: load, yaw: 0.0 };
    let start = formation(n).hover_state(&params(n), load);
    let RunEnd::Completed { state } =
        fly(&with_loop(3.0), start, &mut controller(n), &hover, |_| ControlFlow::Continue(())).unwrap()
    else {
        panic!("stopped")
    };
    assert!((state.load_position - load).norm() < 1e-6, "drifted {:?}", state.load_position - load);
    let reference = Vector3::new(0.0, 0.0, 1.2);
    let start = formation(n).hover_state(&params(n), reference + Vector3::new(0.6, -0.3, 0.0));
    let mut nearest = f64::INFINITY;
    let observe = |r: &StepRecord<'_>| {
        nearest = nearest.min(closest(r.vehicles));
        ControlFlow::Continue(())
    };
    let hover = Hover { position: reference, yaw: 0.0 };
    let RunEnd::Completed { state } = fly(&with_loop(12.0), start, &mut controller(n), &hover, observe).unwrap() else {
        panic!("stopped")
    };
    assert!((state.load_position - reference).norm() < 1e-3, "{:?}", state.load_position - reference);
    assert!(nearest > 0.5, "vehicles came within {nearest} m");
    let uneven = slung_control::AttitudeLoop { rate_hz: 300.0, ..Default::default() };
    assert!(team_loop(n, 1.0).with_attitude_loop(uneven, &inertias).is_err());
}

/// Three unequal vehicles (0.30, 0.38 and 0.50 kg, on 0.5, 0.7 and 0.9 m cables, the lightest
/// with the lightest inertia): hanging in formation at rest they stay put to 10⁻⁶ m, each
/// cable at m_L g / (N cos θ), which only holds if the law gives each vehicle its own mass and
/// cable (one vehicle's for all drifts the load by centimetres within a second); and a
/// start 0.25 m off comes home within 1 mm in 15 s with the vehicles apart.
#[test]
fn a_team_of_unequal_vehicles_on_unequal_cables_holds_and_returns() {
    let masses = [0.30, 0.38, 0.50];
    let lengths = [0.5, 0.7, 0.9];
    let vehicles: Vec<VehicleParams> = masses
        .iter()
        .map(|&m| {
            let ardrone = VehicleParams::ardrone();
            VehicleParams { mass: m, inertia: ardrone.inertia * (m / ardrone.mass), ..ardrone }
        })
        .collect();
    let team = TeamParams { vehicles, cable_lengths: lengths.to_vec(), load_mass: LOAD_MASS, gravity: 9.81 };
    let law = |team: &TeamParams| TeamLoadGeometric::try_new(team.clone(), gains(3), formation(3)).unwrap();
    let load = Vector3::new(0.0, 0.0, 1.0);
    let start = formation(3).hover_state(&team, load);
    let hover = Hover { position: load, yaw: 0.0 };
    let mut tensions = Vec::new();
    let observe = |r: &StepRecord<'_>| {
        tensions = r.tensions.to_vec();
        ControlFlow::Continue(())
    };
    let end = fly(&team_loop_of(team.clone(), 3.0), start, &mut law(&team), &hover, observe).unwrap();
    let RunEnd::Completed { state } = end else { panic!("stopped") };
    assert!((state.load_position - load).norm() < 1e-6, "the load drifted {:?}", state.load_position - load);
    let share = LOAD_MASS * 9.81 / (3.0 * slung_math::cos(SPREAD_DEG.to_radians()));
    for t in &tensions {
        assert_relative_eq!(*t, share, max_relative = 1e-6);
    }
    let reference = Vector3::new(0.0, 0.0, 1.2);
    let start = formation(3).hover_state(&team, reference + Vector3::new(0.2, -0.15, 0.0));
    let mut nearest = f64::INFINITY;
    let observe = |r: &StepRecord<'_>| {
        nearest = nearest.min(closest(r.vehicles));
        ControlFlow::Continue(())
    };
    let hover = Hover { position: reference, yaw: 0.0 };
    let end = fly(&team_loop_of(team.clone(), 15.0), start, &mut law(&team), &hover, observe).unwrap();
    let RunEnd::Completed { state } = end else { panic!("stopped") };
    assert!((state.load_position - reference).norm() < 1e-3, "{:?}", state.load_position - reference);
    assert!(nearest > 0.4, "vehicles came within {nearest} m");
}

/// The same unequal team at its formation's hover directions, each cable swinging (q̇_i across
/// q_i): along its cable, each vehicle asks for its own weight, its cable's share μ_i and that
/// cable's centripetal pull m_i l_i |q̇_i|², its own mass and length (a law reading another
/// vehicle's length or mass there is off by centinewtons).
#[test]
fn each_vehicle_of_an_unequal_team_pulls_its_own_cables_centripetal_force() {
    let masses = [0.30, 0.38, 0.50];
    let lengths = [0.5, 0.7, 0.9];
    let vehicles: Vec<VehicleParams> =
        masses.iter().map(|&m| VehicleParams { mass: m, ..VehicleParams::ardrone() }).collect();
    let team = TeamParams { vehicles, cable_lengths: lengths.to_vec(), load_mass: LOAD_MASS, gravity: 9.81 };
    let mut law = TeamLoadGeometric::try_new(team.clone(), gains(3), formation(3)).unwrap();
    let load = Vector3::new(0.0, 0.0, 1.0);
    let mut state = formation(3).hover_state(&team, load);
    for (k, member) in state.members.iter_mut().enumerate() {
        let q = member.cable_direction;
        member.cable_direction_rate =
            q.cross(&Vector3::new(0.3 + 0.2 * k as f64, -0.2, 0.1)) * (2.0 / (1.0 + k as f64));
    }
    let reference = ReferenceSample { position: load, ..ReferenceSample::default() };
    let (pulls, a_c) = law.cable_pulls(&state, &reference, &Vector2::zeros());
    let command = law.command(0.0, &state, &reference, &Vector2::zeros());
    for (i, member) in state.members.iter().enumerate() {
        let (q, q_rate) = (member.cable_direction, member.cable_direction_rate);
        let own = masses[i] * (a_c + Vector3::new(0.0, 0.0, 9.81));
        let along = (command[i].desired_force_world - own).dot(&q) - pulls[i].dot(&q);
        let centripetal = masses[i] * lengths[i] * q_rate.norm_squared();
        assert!(centripetal > 0.01, "vehicle {i}: {centripetal} N");
        assert_relative_eq!(along, centripetal, max_relative = 1e-9);
    }
}

/// A formation respaced without its lost vehicles keeps each vehicle's spread and its order
/// around the load, spaces them 2π/n apart, and turns them as little as it can: four at 0°,
/// 90°, 180°, 270° without the one at 90° go to 30°, 150°, 270° (each turn 30°, 60°, 0° less
/// their mean 30°), and two of three at 0° and 240° to 30° and 210°.
#[test]
fn a_formation_without_its_lost_vehicles_is_spaced_evenly_again_turned_least() {
    let deg = |a: &[f64]| a.iter().map(|x| x.to_degrees().rem_euclid(360.0)).collect::<Vec<_>>();
    let close = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    let four = TeamFormation { spreads: vec![0.1, 0.2, 0.3, 0.4], azimuths: deg_to_rad(&[0.0, 90.0, 180.0, 270.0]) };
    let three = four.respaced(&[0, 2, 3]);
    assert!(close(&deg(&three.azimuths), &[30.0, 150.0, 270.0]), "{:?}", deg(&three.azimuths));
    assert_eq!(three.spreads, [0.1, 0.3, 0.4]);
    let of_three = TeamFormation::even(3, 0.4, 0.0).respaced(&[0, 2]);
    assert!(close(&deg(&of_three.azimuths), &[30.0, 210.0]), "{:?}", deg(&of_three.azimuths));
    // The order around the load is kept whatever the team's order: listed 270°, 0°, 180°.
    let shuffled = TeamFormation { spreads: vec![0.3; 4], azimuths: deg_to_rad(&[270.0, 0.0, 90.0, 180.0]) };
    let kept = shuffled.respaced(&[0, 1, 3]);
    assert!(close(&deg(&kept.azimuths), &[270.0, 30.0, 150.0]), "{:?}", deg(&kept.azimuths));
}

fn deg_to_rad(degrees: &[f64]) -> Vec<f64> {
    degrees.iter().map(|d| d.to_radians()).collect()
}
