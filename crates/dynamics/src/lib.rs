//! # slung-dynamics
//!
//! The physical core of slung: an AR.Drone 2.0 quadrotor (rigid body, X frame, four rotors)
//! carrying a point-mass load on a rigid, massless cable attached at the vehicle's centre of
//! mass, after Pizetta, Brandão & Sarcinelli-Filho, *Load Transportation by Quadrotors in
//! Crowded Workspaces*, IEEE Access 2020 (paper eqs. 1–12).
//!
//! Units are SI throughout (m, kg, s, N, rad). The world frame is east-north-up
//! style: **z up**, gravity along −z. Body frame: x forward, y left, z up along the thrust.
//! Attitude is the rotation `world_from_body`, so `v_world = world_from_body * v_body`.
//!
//! Main types:
//! - [`SystemParams`] (with [`VehicleParams`], [`LoadParams`]): fixed parameters, with the
//!   paper's Table 1 preset [`SystemParams::ardrone_paper`].
//! - [`State`]: the evolving state; [`State::hover`] builds an equilibrium.
//! - [`SlungLoadModel`]: the equations of motion, a pure function of state and [`Actuation`].
//! - [`RotorAllocation`]: the X-frame map between rotor forces and thrust + body torques.
//! - [`Integrator`]: fixed-step Euler / Heun / RK4 and adaptive Dormand–Prince 5(4).
//! - [`TeamModel`]: several vehicles carrying one load, each on its own rigid or elastic cable
//!   ([`TeamParams`], [`TeamState`]), the paper's future work.
//! - [`Plant`]: what a closed loop flies, one vehicle's model or a team's, seen through each
//!   vehicle's [`State`] and the load.
//! - Beyond the paper, all off by default: drag and wind ([`DragParams`], [`Wind`]), a cable
//!   that can go slack ([`CableModel`]) and a ground to rest on ([`GroundParams`]).
//!
//! ```
//! use slung_dynamics::{Actuation, Dynamics, Integrator, SlungLoadModel, State, SystemParams};
//! use nalgebra::Vector3;
//!
//! let params = SystemParams::ardrone_paper(slung_dynamics::CABLE_LENGTH_L1);
//! let model = SlungLoadModel::new(params.clone());
//! let mut state = State::hover(Vector3::new(0.0, 0.0, 1.5));
//! let hover = Actuation::hover(&params);
//! for _ in 0..1000 {
//!     state = Integrator::Rk4.step(|s, out| *out = model.derivative(s, &hover), &state, 1e-3).unwrap();
//! }
//! assert!((state.position.z - 1.5).abs() < 1e-9);
//! let outputs = model.evaluate(&state, &hover);
//! assert!((outputs.cable_tension - params.load.mass * params.gravity).abs() < 1e-9);
//! ```

mod aero;
mod contact;
mod error;
mod integrator;
mod model;
mod params;
mod plant;
mod rigid_body;
mod rotors;
mod state;
mod team;

pub use aero::{DragParams, Wind, WindParams, drag_force};
pub use contact::{CableJerk, CableModel, GroundParams, Stepped, jerk_taut};
pub use error::DynamicsError;
pub use integrator::{DormandPrinceTolerances, Integrable, Integrator};
pub use model::{Actuation, AirVelocity, Dynamics, ExternalForces, Outputs, SlungLoadModel, StateDerivative};
pub use params::{CABLE_LENGTH_L1, CABLE_LENGTH_L2, LoadParams, SystemParams, VehicleParams};
pub use plant::{CableStep, Fault, Plant, VehicleStates, vehicle_states};
pub use rotors::{MotorLag, RotorAllocation, RotorForces};
pub use state::{LoadAngles, State};
pub use team::{
    CutCables, MAX_TEAM, Member, MemberDerivative, PerVehicle, TeamDerivative, TeamDrag, TeamInput, TeamModel,
    TeamParams, TeamState,
};
