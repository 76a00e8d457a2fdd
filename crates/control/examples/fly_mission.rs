//! Flies the paper's mission in plain Rust, no TOML: build the parts, hand them to the loop,
//! watch it with an observer. Run: `cargo run --release -p slung-control --example fly_mission`.

use std::ops::ControlFlow;

use nalgebra::{Vector2, Vector3};
use slung_control::{
    ClosedLoop, Flight, Mission, MissionParams, MissionStart, Observer, PflController, PflGains, RunEnd, StepRecord,
    Timing,
};
use slung_dynamics::{CABLE_LENGTH_L1, SlungLoadModel, State, SystemParams};

/// Prints the state once a second and keeps the largest load swing.
struct Printer {
    peak_swing: f64,
}

impl Observer for Printer {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        self.peak_swing = self.peak_swing.max(r.vehicle().swing_angle());
        if r.step.is_multiple_of(1000) {
            let p = r.vehicle().position;
            println!(
                "t = {:5.1} s  position = ({:6.3}, {:6.3}, {:5.3}) m  swing = {:5.2}°  tension = {:.3} N",
                r.time,
                p.x,
                p.y,
                p.z,
                r.vehicle().swing_angle().to_degrees(),
                r.tensions[0]
            );
        }
        ControlFlow::Continue(())
    }
}

fn main() {
    let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
    let mission_params = MissionParams {
        start: Vector2::new(0.0, 0.0),
        target: Vector2::new(4.0, 3.0),
        forward_speed: 0.5,
        ..MissionParams::default()
    };
    let start_height = params.load.cable_length + 0.3;
    let mission =
        Mission::try_new(mission_params, MissionStart { height: start_height, yaw: 0.0 }).expect("valid mission");
    let mut controller = PflController::try_new(params.clone(), PflGains::default()).expect("valid gains");
    let timing = Timing { duration: mission.end_time(), ..Timing::default() };
    let sim = ClosedLoop::new(SlungLoadModel::new(params), timing).expect("valid timing");
    let mut printer = Printer { peak_swing: 0.0 };
    let start = State::hover(Vector3::new(0.0, 0.0, start_height));
    match sim.run(Flight::new(&mut controller, &mission, start).observer(&mut printer)) {
        Ok(RunEnd::Completed { state }) => println!(
            "arrived {:.4} m from the target, peak swing {:.2}°",
            (state.position - Vector3::new(4.0, 3.0, 1.5)).norm(),
            printer.peak_swing.to_degrees()
        ),
        Ok(RunEnd::Stopped { reason, .. }) => println!("stopped: {reason}"),
        Err(e) => println!("failed: {e}"),
    }
}
