//! Closed-loop behaviour of the PFL controller on the plant (issue #3's acceptance tests).

use std::ops::ControlFlow;

use nalgebra::{Vector2, Vector3};
use slung_control::{
    ClosedLoop, Flight, GeometricController, GeometricGains, Hover, LoadCompensation, Mission, MissionParams,
    MissionPhase, MissionStart, Observer, PflController, PflGains, Pilot, Reference, Sensor, SensorParams, StepRecord,
    Timing,
};
use slung_dynamics::{CABLE_LENGTH_L1, CABLE_LENGTH_L2, LoadAngles, SlungLoadModel, State, SystemParams};

/// Collects what the tests assert on.
#[derive(Default)]
struct Trace {
    time: Vec<f64>,
    position: Vec<Vector3<f64>>,
    velocity: Vec<Vector3<f64>>,
    swing: Vec<f64>,
    tilt: Vec<f64>,
}

impl Observer for Trace {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        self.time.push(r.time);
        self.position.push(r.vehicle().position);
        self.velocity.push(r.vehicle().velocity);
        self.swing.push(r.vehicle().swing_angle());
        self.tilt.push(r.vehicle().tilt_angle());
        ControlFlow::Continue(())
    }
}

fn fly(
    params: &SystemParams,
    controller: &mut dyn Pilot<SlungLoadModel>,
    reference: &dyn Reference,
    start: State,
    timing: Timing,
) -> Trace {
    let sim = ClosedLoop::new(SlungLoadModel::new(params.clone()), timing).expect("valid timing");
    let mut trace = Trace::default();
    sim.run(Flight::new(controller, reference, start).observer(&mut trace)).expect("run diverged");
    trace
}

#[test]
fn hover_from_an_offset_converges_without_large_overshoot() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let target = Vector3::new(0.0, 0.0, 1.5);
    let start = State::hover(Vector3::new(-0.5, 0.3, 1.2));
    let mut controller = PflController::try_new(params.clone(), PflGains::default()).unwrap();
    let trace = fly(
        &params,
        &mut controller,
        &Hover { position: target, yaw: 0.0 },
        start,
        Timing { duration: 15.0, ..Timing::default() },
    );
    let final_error = (trace.position.last().unwrap() - target).norm();
    // Overshoot: how far past the target each axis goes, against its initial offset.
    let overshoot_x = trace.position.iter().map(|p| p.x - target.x).fold(f64::MIN, f64::max) / 0.5;
    let overshoot_y = trace.position.iter().map(|p| target.y - p.y).fold(f64::MIN, f64::max) / 0.3;
    let overshoot_z = trace.position.iter().map(|p| p.z - target.z).fold(f64::MIN, f64::max) / 0.3;
    println!(
        "hover: final error {final_error:.2e} m, overshoot x {overshoot_x:.3} y {overshoot_y:.3} z {overshoot_z:.3}"
    );
    assert!(final_error < 0.005, "final error {final_error} m");
    // Stated bound: at most 12% of the initial offset on any axis (measured: 10.7% in y).
    assert!(overshoot_x < 0.12 && overshoot_y < 0.12 && overshoot_z < 0.12);
}

/// Seconds after release until the swing stays below `threshold` for good (∞ if never).
fn settle_time(trace: &Trace, threshold: f64) -> f64 {
    match trace.swing.iter().rposition(|s| *s >= threshold) {
        Some(i) if i + 1 < trace.swing.len() => trace.time[i + 1],
        Some(_) => f64::INFINITY,
        None => 0.0,
    }
}

fn load_stabilisation(compensation: LoadCompensation, swing_feedback: bool, cable_length: f64) -> (f64, Trace) {
    let params = SystemParams::ardrone_paper(cable_length);
    let position = Vector3::new(0.0, 0.0, 1.5);
    let start = State::hover(position).with_load_angles(LoadAngles { theta: 30f64.to_radians(), phi: 0.0 });
    let gains = PflGains { load_compensation: compensation, swing_feedback, ..PflGains::default() };
    let mut controller = PflController::try_new(params.clone(), gains).unwrap();
    let trace = fly(
        &params,
        &mut controller,
        &Hover { position, yaw: 0.0 },
        start,
        Timing { duration: 30.0, ..Timing::default() },
    );
    (settle_time(&trace, 2f64.to_radians()), trace)
}

/// Seconds to settle below 2° from 30°, one change at a time from the default (full load
/// compensation with swing feedback), for both cable lengths; measured, asserted within 10%.
/// Both matter: with l1 the swing feedback does most of the work (12.6 s without it); with
/// the short l2, cancelling the cable's pull matters as much (8.0 s with the weight only).
#[test]
fn load_stabilisation_the_swing_feedback_settles_and_the_compensation_shortens() {
    for (cable_length, measured) in
        [(CABLE_LENGTH_L1, [2.201, 4.496, 12.602]), (CABLE_LENGTH_L2, [4.046, 8.021, 7.130])]
    {
        let (full, trace) = load_stabilisation(LoadCompensation::Full, true, cable_length);
        let (static_weight, _) = load_stabilisation(LoadCompensation::StaticWeight, true, cable_length);
        let (no_swing, _) = load_stabilisation(LoadCompensation::Full, false, cable_length);
        let drift = trace.position.iter().map(|p| (p - Vector3::new(0.0, 0.0, 1.5)).norm()).fold(0.0, f64::max);
        println!(
            "stabilisation l = {cable_length}: below 2° after {full:.3} s (default), {static_weight:.3} s (weight only), {no_swing:.3} s (no swing feedback); max drift {drift:.3} m"
        );
        for (got, expected) in [full, static_weight, no_swing].into_iter().zip(measured) {
            assert!((got - expected).abs() <= 0.1 * expected, "{got} s against {expected} s measured");
        }
    }
}

struct MissionFigures {
    cross_track_rms: f64,
    speed_error: f64,
    peak_swing_deg: f64,
    arrival_error: f64,
    peak_tilt_deg: f64,
}

/// Flies start → target; a diagonal line makes the cross-track error non-trivial.
fn obstacle_free_mission(
    cable_length: f64,
    control_period: f64,
    controller: &mut dyn Pilot<SlungLoadModel>,
    start_xy: Vector2<f64>,
    target_xy: Vector2<f64>,
) -> MissionFigures {
    let params = SystemParams::ardrone_paper(cable_length);
    let start_height = 0.2 + cable_length;
    let mission_params = MissionParams { start: start_xy, target: target_xy, ..MissionParams::default() };
    let mission = Mission::try_new(mission_params, MissionStart { height: start_height, yaw: 0.0 }).unwrap();
    let start = State::hover(Vector3::new(start_xy.x, start_xy.y, start_height));
    let timing = Timing { duration: mission.end_time(), control_period, ..Timing::default() };
    let trace = fly(&params, controller, &mission, start, timing);
    let (c0, c1) = mission.cruise_window();
    let cruise: Vec<usize> = (0..trace.time.len()).filter(|&i| trace.time[i] >= c0 && trace.time[i] <= c1).collect();
    assert_eq!(mission.phase_at(0.5 * (c0 + c1)), MissionPhase::Cruise);
    let d = mission.direction();
    let cross_track = |p: &Vector3<f64>| (p.xy() - start_xy).perp(&d);
    let cross_track_rms =
        (cruise.iter().map(|&i| cross_track(&trace.position[i]).powi(2)).sum::<f64>() / cruise.len() as f64).sqrt();
    let mean_speed = cruise.iter().map(|&i| trace.velocity[i].xy().dot(&d)).sum::<f64>() / cruise.len() as f64;
    MissionFigures {
        cross_track_rms,
        speed_error: (mean_speed - mission.cruise_speed()).abs() / mission.cruise_speed(),
        peak_swing_deg: trace.swing.iter().cloned().fold(0.0, f64::max).to_degrees(),
        arrival_error: (trace.position.last().unwrap() - Vector3::new(target_xy.x, target_xy.y, 1.5)).norm(),
        peak_tilt_deg: trace.tilt.iter().cloned().fold(0.0, f64::max).to_degrees(),
    }
}

/// An obstacle-free mission along the paper's line and along a diagonal, at 30 and 100 Hz.
/// Measured (cross-track RMS; speed error; peak swing; arrival error; peak tilt) and asserted
/// with stated margins: cross-track within 2× its measured value (round-off on the paper's
/// axis-aligned line, 1.3e-5 m on the diagonal), the rest within 10%. The speed error is the
/// acceleration and deceleration ramps' share of the cruise, not a tracking error.
#[test]
fn obstacle_free_mission_tracks_the_line_at_30_and_100_hz() {
    let paper_line = (Vector2::new(-1.6, 0.0), Vector2::new(1.6, 0.0));
    let diagonal = (Vector2::new(-1.0, -1.2), Vector2::new(1.5, 1.4));
    let cases = [
        (30.0, paper_line, [1e-15, 0.02454, 2.531, 0.00700, 1.724]),
        (100.0, paper_line, [1e-15, 0.02453, 2.539, 0.00697, 1.703]),
        (30.0, diagonal, [1.318e-5, 0.02148, 2.531, 0.00673, 1.725]),
        (100.0, diagonal, [7.193e-6, 0.02146, 2.538, 0.00671, 1.703]),
    ];
    for (rate_hz, (start, target), measured) in cases {
        let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        let mut controller = PflController::try_new(params, PflGains::default()).unwrap();
        let f = obstacle_free_mission(CABLE_LENGTH_L1, 1.0 / rate_hz, &mut controller, start, target);
        println!(
            "mission l1 @ {rate_hz} Hz to {target:?}: cross-track RMS {:.3e} m, speed error {:.5}, peak swing {:.3}°, arrival error {:.5} m, peak tilt {:.3}°",
            f.cross_track_rms, f.speed_error, f.peak_swing_deg, f.arrival_error, f.peak_tilt_deg
        );
        let [cross_track, speed, swing, arrival, tilt] = measured;
        assert!(f.cross_track_rms <= 2.0 * cross_track, "cross-track RMS {:e} m", f.cross_track_rms);
        for (name, got, expected) in [
            ("speed error", f.speed_error, speed),
            ("peak swing", f.peak_swing_deg, swing),
            ("arrival error", f.arrival_error, arrival),
            ("peak tilt", f.peak_tilt_deg, tilt),
        ] {
            assert!((got - expected).abs() <= 0.1 * expected, "{rate_hz} Hz: {name} {got} against {expected} measured");
        }
    }
}

#[test]
fn geometric_baseline_flies_the_same_mission() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let mut controller = GeometricController::try_new(params, GeometricGains::default()).unwrap();
    let f = obstacle_free_mission(
        CABLE_LENGTH_L1,
        1.0 / 30.0,
        &mut controller,
        Vector2::new(-1.6, 0.0),
        Vector2::new(1.6, 0.0),
    );
    println!(
        "geometric l1: cross-track RMS {:.4} m, speed error {:.4}, peak swing {:.2}°, arrival error {:.4} m",
        f.cross_track_rms, f.speed_error, f.peak_swing_deg, f.arrival_error
    );
    // Measured 0.0106 m and 5.03°; asserted within 20% and 10%.
    assert!(f.arrival_error <= 1.2 * 0.0106, "arrival error {} m", f.arrival_error);
    assert!((f.peak_swing_deg - 5.03).abs() <= 0.1 * 5.03, "peak swing {}°", f.peak_swing_deg);
}

#[test]
fn noisy_delayed_sensor_still_delivers() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let mission = Mission::try_new(MissionParams::default(), MissionStart { height: 1.1, yaw: 0.0 }).unwrap();
    let sim = ClosedLoop::new(
        SlungLoadModel::new(params.clone()),
        Timing { duration: mission.end_time(), ..Timing::default() },
    )
    .unwrap();
    let sensor_params = SensorParams {
        position_std: 0.002,
        velocity_std: 0.01,
        attitude_std: 0.2f64.to_radians(),
        angular_velocity_std: 0.01,
        cable_direction_std: 0.5f64.to_radians(),
        cable_direction_rate_std: 0.02,
        latency_s: 0.01,
        ..SensorParams::default()
    };
    let run = |seed| {
        let mut controller = PflController::try_new(params.clone(), PflGains::default()).unwrap();
        let mut trace = Trace::default();
        let mut sensor = Sensor::new(sensor_params, seed);
        let start = State::hover(Vector3::new(-1.6, 0.0, 1.1));
        sim.run(Flight::new(&mut controller, &mission, start).sensor(&mut sensor).observer(&mut trace)).unwrap();
        trace
    };
    let a = run(3);
    let error = (a.position.last().unwrap() - Vector3::new(1.6, 0.0, 1.5)).norm();
    println!("noisy sensor: arrival error {error:.4} m");
    // Noise-free 0.0070 m; with the noise, seeds 0 to 11 end 0.0020 to 0.0152 m away (0.0096 m
    // for this one): bounded just above that spread.
    assert!(error < 0.02, "arrival error {error} m");
    // Same seed, same run; another seed, another run.
    assert_eq!(a.position, run(3).position);
    assert_ne!(a.position, run(4).position);
}

/// The rotor forces each physics step applied, and when.
#[derive(Default)]
struct Forces(Vec<(u64, [f64; 4])>);

impl Observer for Forces {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        self.0.push((r.step, r.controls[0].rotor_forces.0.into()));
        ControlFlow::Continue(())
    }
}

/// The drone as flown: the onboard attitude loop updates every 5 ms of simulated time at
/// 200 Hz, whatever the 30 Hz outer loop does between (issue #24: it was re-triggered at every
/// outer tick, at uneven 2 and 3 ms intervals). Counted over 3 s (601 updates at steps 0, 5,
/// …, 3000), and the rotor forces change only at those steps.
#[test]
fn the_attitude_loop_updates_at_its_own_rate_whatever_the_outer_rate() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let hover = Hover { position: Vector3::new(0.0, 0.0, 1.5), yaw: 0.0 };
    let timing = Timing { duration: 3.0, ..Timing::default() };
    let inertia = params.vehicle.inertia;
    let closed_loop = ClosedLoop::new(SlungLoadModel::new(params.clone()), timing)
        .unwrap()
        .with_attitude_loop(slung_control::AttitudeLoop::default(), &[inertia])
        .unwrap();
    let mut controller = PflController::try_new(params, PflGains::default()).unwrap();
    let mut forces = Forces::default();
    let start = State::hover(hover.position).with_load_angles(LoadAngles { theta: 0.3, phi: -0.2 });
    let (initial, mut parts) = Flight::new(&mut controller, &hover, start).observer(&mut forces).into_parts();
    let mut stepper = closed_loop.stepper(initial);
    while stepper.step(&mut parts).unwrap().is_continue() {}
    assert_eq!(stepper.attitude_updates(), 601);
    assert_eq!(stepper.control_ticks(), 91);
    let changes: Vec<u64> = forces.0.windows(2).filter(|w| w[0].1 != w[1].1).map(|w| w[1].0).collect();
    assert!(changes.len() > 100, "the swinging load keeps the loop busy: {} changes", changes.len());
    assert!(changes.iter().all(|step| step % 5 == 0), "forces changed between updates: {changes:?}");
}

/// An attitude loop faster than the physics, or whose period is not a whole number of physics
/// steps, is an error naming its key: it would be rounded to another rate.
#[test]
fn an_attitude_loop_rate_that_the_physics_cannot_keep_is_an_error() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let inertia = params.vehicle.inertia;
    for (rate_hz, says) in [(1e9, "faster than the physics"), (300.0, "not a whole number of physics steps")] {
        let closed_loop = ClosedLoop::new(SlungLoadModel::new(params.clone()), Timing::default()).unwrap();
        let attitude_loop = slung_control::AttitudeLoop { rate_hz, ..Default::default() };
        let error = closed_loop.with_attitude_loop(attitude_loop, &[inertia]).unwrap_err();
        assert_eq!(error.key(), Some("controller.attitude_loop.rate_hz"));
        assert!(error.to_string().contains(says), "{error}");
    }
}

/// A vehicle started in the air with lagged motors starts trimmed: its motors at the force the
/// first command asks for, not at rest (issue #24: it fell at t = 0, and a rigid cable went
/// slack at step 0 in a wind). Hovering from rest with a 30 ms lag, it moves less than 1 mm in
/// 0.5 s; with the motors at rest it would drop centimetres before they spin up.
#[test]
fn lagged_motors_start_at_the_first_command() {
    let mut params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    params.vehicle.motor_time_constant = 0.03;
    let hover = Hover { position: Vector3::new(0.0, 0.0, 1.5), yaw: 0.0 };
    let mut controller = PflController::try_new(params.clone(), PflGains::default()).unwrap();
    let trace = fly(
        &params,
        &mut controller,
        &hover,
        State::hover(hover.position),
        Timing { duration: 0.5, ..Timing::default() },
    );
    let worst = trace.position.iter().map(|p| (p - hover.position).norm()).fold(0.0, f64::max);
    assert!(worst < 1e-3, "moved {worst} m");
}
