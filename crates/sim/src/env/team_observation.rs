//! Each agent's observation of a team: its own state, its cable, the load, the other vehicles
//! relative to it, the target, and the trunks around it.
//!
//! **Observation** of agent i in a team of N (`25 + 6 (N − 1) + 4 K` numbers, K =
//! `nearest_trunks`), world frame (z up), SI units, rad:
//!
//! | index | what |
//! |---|---|
//! | 0 | vehicle i's height z |
//! | 1–3 | its velocity |
//! | 4–6 | its roll, pitch, yaw (Z-Y-X; yaw from +x, the line's direction) |
//! | 7–9 | its body rates p, q, r |
//! | 10–12 | its cable's direction q_i (unit, vehicle to load) |
//! | 13–15 | the cable direction's rate q̇_i |
//! | 16–18 | the load's position minus vehicle i's |
//! | 19–21 | the load's velocity |
//! | 22–24 | the target minus the load's position (the hover point, or the line's target) |
//! | 25 + 6k … | for k = 0 … N − 2, vehicle j = (i + 1 + k) mod N: its position minus vehicle i's (3), its velocity minus vehicle i's (3) |
//! | 19 + 6N … | the K trunks nearest vehicle i within `sensing_range`, as one vehicle observes them ([`crate::env::observation`]) |
//!
//! The other vehicles come in the team's order starting after agent i, so that an agent's
//! neighbours sit at the same places whichever agent it is (one policy for every agent).

use nalgebra::Vector3;
use slung_avoidance::Forest;
use slung_dynamics::{TeamParams, TeamState};

use crate::env::observation::Observer;

/// Numbers before the other vehicles.
pub(crate) const OWN: usize = 25;

/// Numbers per other vehicle.
pub(crate) const PER_OTHER: usize = 6;

/// Every agent's observation of `state`, the target at `target` (m), the trunks of `forest`
/// through `trunks`.
pub(crate) fn observe(
    state: &TeamState,
    params: &TeamParams,
    target: &Vector3<f64>,
    forest: &Forest,
    trunks: &mut Observer,
) -> Vec<Vec<f32>> {
    let n = state.members.len();
    let lengths = &params.cable_lengths;
    let vehicles: Vec<_> = (0..n).map(|i| state.vehicle_state(i, lengths[i])).collect();
    let to_target = target - state.load_position;
    (0..n)
        .map(|i| {
            let s = &vehicles[i];
            let mut out: Vec<f32> = Vec::with_capacity(OWN + PER_OTHER * (n - 1) + 4 * trunks.nearest_trunks);
            let mut push = |values: &[f64]| out.extend(values.iter().map(|&v| v as f32));
            push(&[s.position.z]);
            push(s.velocity.as_slice());
            push(s.euler_angles().as_slice());
            push(s.angular_velocity_body.as_slice());
            push(s.cable_direction.as_slice());
            push(s.cable_direction_rate.as_slice());
            push((state.load_position - s.position).as_slice());
            push(state.load_velocity.as_slice());
            push(to_target.as_slice());
            for k in 0..n - 1 {
                let other = &vehicles[(i + 1 + k) % n];
                push((other.position - s.position).as_slice());
                push((other.velocity - s.velocity).as_slice());
            }
            trunks.trunks(&s.position.xy(), forest, &mut out);
            out
        })
        .collect()
}
