//! # slung-control
//!
//! The controller of Pizetta, Brandão & Sarcinelli-Filho (IEEE Access 2020, section IV):
//! partial feedback linearization with tanh-saturated gains and the load as a modelled
//! disturbance, plus the mission it flies and the closed loop that flies it.
//!
//! Units are SI (m, s, kg, N, rad; gains in the units of the law they belong to); the world
//! frame is z up. Main types:
//! - [`PflController`] with [`PflGains`] (the paper's controller), [`GeometricController`]
//!   (a geometric SE(3) baseline), [`LoadGeometricController`] (geometric control of the load
//!   through the cable, Sreenath–Lee–Kumar), [`OpenLoopController`] (a replayed schedule), all
//!   behind the [`Controller`] trait;
//! - [`Mission`] and [`Hover`] behind the [`Reference`] trait;
//! - [`Sensor`] (ideal, or seeded noise and latency, or GPS + IMU navigation errors);
//! - [`Release`]: letting the load go, at a time, over the target or as an air drop aimed
//!   from the measured state ([`DropAim`]), the controller told or noticing it itself
//!   ([`LoadLossDetector`]);
//! - [`TeamLoadGeometric`] and [`TeamPfl`] behind the [`TeamController`] trait: several
//!   vehicles carrying one load, the load tracked through the cables held in a
//!   [`TeamFormation`] (Lee, Sreenath & Kumar), or each vehicle flying its place with the PFL;
//! - [`ClosedLoop`], one loop for every plant (one vehicle's model, a team's: [`Flown`]), which
//!   steps plant and controller ([`Pilot`]) at their own rates and reports every step to an
//!   [`Observer`] ([`StepRecord`]); an optional [`ForceField`] (the avoidance field) feeds the
//!   controller's external-force input and a [`Guidance`] replaces its reference.
//!
//! ```
//! use nalgebra::Vector3;
//! use slung_control::{ClosedLoop, Flight, Mission, MissionParams, MissionStart, PflController, PflGains, RunEnd, Timing};
//! use slung_dynamics::{CABLE_LENGTH_L1, SlungLoadModel, State, SystemParams};
//!
//! let params = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
//! let mission = Mission::try_new(MissionParams::default(), MissionStart { height: 0.9, yaw: 0.0 }).unwrap();
//! let mut controller = PflController::try_new(params.clone(), PflGains::default()).unwrap();
//! let timing = Timing { duration: mission.end_time(), ..Timing::default() };
//! let sim = ClosedLoop::new(SlungLoadModel::new(params), timing).unwrap();
//! let start = State::hover(Vector3::new(-1.6, 0.0, 0.9));
//! let RunEnd::Completed { state } = sim.run(Flight::new(&mut controller, &mission, start)).unwrap() else {
//!     panic!("stopped early")
//! };
//! assert!((state.position - Vector3::new(1.6, 0.0, 1.5)).norm() < 0.05);
//! ```

mod attitude;
mod closed_loop;
mod controller;
mod error;
mod fault;
mod geometric;
mod guidance;
mod load_geometric;
mod open_loop;
mod pfl;
mod pilot;
mod record;
mod reference;
mod release;
mod sensor;
mod team;
mod team_pfl;

pub use attitude::{AttitudeLoop, AttitudeSetpoint, SecondOrder};
pub use closed_loop::{ClosedLoop, Divergence, Flight, FlightParts, LoopError, Physics, Stepper, Timing};
pub use controller::{ControlOutput, Controller};
pub use error::ControlError;
pub use fault::{FaultKind, FaultResponse, FaultTrigger, InjectedFault, StruckFault};
pub use geometric::{GeometricController, GeometricGains};
pub use guidance::{ForceField, Guidance, Viewpoint};
pub use load_geometric::{LoadGeometricController, LoadGeometricGains};
pub use open_loop::{OpenLoopCommand, OpenLoopController, ScheduleEntry};
pub use pfl::{LoadCompensation, PflController, PflGains, PflVariant, TanhGains, euler_matrix, saturated_acceleration};
pub use pilot::{Flown, Pilot};
pub use record::{Motion, Observer, RunEnd, StepRecord, Watch};
pub use reference::{
    Hover, Mission, MissionParams, MissionPhase, MissionStart, Reference, ReferenceSample, wrap_angle,
};
pub use release::{DetectorParams, DropAim, LoadLossDetector, Notice, Release, ReleaseTrigger};
pub use sensor::{NavigationErrors, Sensor, SensorParams};
pub use team::{MAX_SPREAD_DEG, TeamCommand, TeamController, TeamFormation, TeamLoadGeometric, TeamOpenLoop};
pub use team_pfl::{TeamPfl, VehicleRepulsion};
