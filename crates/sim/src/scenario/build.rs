//! What a single vehicle's scenario and a team's both build from their tables: a vehicle's
//! parameters, an open-loop schedule's controller, a mission's run time.

use nalgebra::Vector3;
use slung_control::{Mission, OpenLoopController};
use slung_dynamics::VehicleParams;

use crate::scenario::problem::{Problem, finite, problem};
use crate::scenario::schema::RawVehicle;

/// The open-loop controller of `schedule` for `vehicle`; a bad entry is an error at
/// `{table}.schedule[i]` (`table`: `controller`, or a team's `vehicles[i].controller`).
pub(crate) fn open_loop(
    vehicle: &VehicleParams,
    schedule: &[slung_control::ScheduleEntry],
    table: &str,
) -> Result<OpenLoopController, Problem> {
    OpenLoopController::try_new(vehicle, schedule).map_err(|e| {
        let index = match &e {
            slung_control::ControlError::BadSchedule { index, .. } => *index,
            _ => 0,
        };
        problem(format!("{table}.schedule[{index}]"), e.to_string())
    })
}

/// A vehicle's parameters from its `table`'s keys (`vehicle`, or a team's `vehicles[i]`): the
/// preset, then each key given.
pub(crate) fn vehicle_params(v: &RawVehicle, table: &str) -> Result<VehicleParams, Problem> {
    let mut vehicle = match v.preset.as_deref() {
        None | Some("ardrone2") => VehicleParams::ardrone(),
        Some("crazyflie2") => VehicleParams::crazyflie2(),
        Some(other) => {
            return Err(problem(
                format!("{table}.preset"),
                format!("unknown preset `{other}` (known: ardrone2, crazyflie2)"),
            ));
        }
    };
    let overrides: [Option<(f64, &mut f64)>; 6] = [
        v.mass.map(|x| (x, &mut vehicle.mass)),
        v.arm_length.map(|x| (x, &mut vehicle.arm_length)),
        v.yaw_moment_per_thrust.map(|x| (x, &mut vehicle.yaw_moment_per_thrust)),
        v.thrust_coefficient.map(|x| (x, &mut vehicle.thrust_coefficient)),
        v.rotor_force_max.map(|x| (x, &mut vehicle.rotor_force_max)),
        v.motor_time_constant_s.map(|x| (x, &mut vehicle.motor_time_constant)),
    ];
    for (value, field) in overrides.into_iter().flatten() {
        *field = value;
    }
    if let Some(d) = v.inertia_diagonal {
        finite(&format!("{table}.inertia_diagonal"), &d)?;
        vehicle.inertia = nalgebra::Matrix3::from_diagonal(&Vector3::from(d));
    }
    Ok(vehicle)
}

/// A mission's run without a `duration_s`: the mission and 2 s. A planner may slow down: it
/// gets the time of the mission flown at 80% of its schedule (issue #17's floor on the mean
/// speed). Released over the target once the hold is over, the load needs time to fall and
/// the vehicles to settle (2 s is the target; 5 s leaves room).
pub(crate) fn mission_duration(mission: &Mission, planner: bool, released_at_target: bool) -> f64 {
    let flown = if planner { mission.end_time() / 0.8 } else { mission.end_time() } + 2.0;
    if released_at_target { flown.max(mission.arrival_time() + mission.params().hold_s + 5.0) } else { flown }
}
