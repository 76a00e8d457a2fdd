//! The observation of the vehicle's state, relative to the line and the target, and of the
//! trunks around it.
//!
//! **Observation** (`19 + 4 K` numbers, `K = nearest_trunks`): height z; velocity (3); roll,
//! pitch and yaw relative to the line (3); body rates p, q, r (3); cable direction n and its
//! rate ṅ (3 + 3); target minus vehicle position (3); then the K nearest trunks within
//! `sensing_range` (the scenario's `avoidance.sensing_range`), nearest surface first, each as
//! (x, y of its centre relative to the vehicle, surface distance, radius), padded with (0, 0,
//! `sensing_range`, 0). SI units, rad.

use nalgebra::{Vector2, Vector3};
use slung_avoidance::Forest;
use slung_control::wrap_angle;
use slung_dynamics::State;

/// What an observation is taken with.
pub(crate) struct Observer {
    /// Trunks in the observation.
    pub(crate) nearest_trunks: usize,
    /// Trunks farther than this are not observed, m (the scenario's `avoidance.sensing_range`).
    pub(crate) sensing_range: f64,
    near: Vec<usize>,
}

impl Observer {
    /// An observer of `nearest_trunks` trunks within `sensing_range` (m).
    pub(crate) fn new(nearest_trunks: usize, sensing_range: f64) -> Self {
        Self { nearest_trunks, sensing_range, near: Vec::new() }
    }

    /// The observation of `state` flying towards `target` (m) along a line of yaw `line_yaw`
    /// (rad) through `forest`.
    pub(crate) fn observe(&mut self, s: &State, target: &Vector3<f64>, line_yaw: f64, forest: &Forest) -> Vec<f32> {
        let euler = s.euler_angles();
        let to_target = target - s.position;
        let mut out: Vec<f32> = Vec::with_capacity(19 + 4 * self.nearest_trunks);
        let mut push = |values: &[f64]| out.extend(values.iter().map(|&v| v as f32));
        push(&[s.position.z]);
        push(s.velocity.as_slice());
        push(&[euler.x, euler.y, wrap_angle(euler.z - line_yaw)]);
        push(s.angular_velocity_body.as_slice());
        push(s.cable_direction.as_slice());
        push(s.cable_direction_rate.as_slice());
        push(to_target.as_slice());
        self.trunks(&s.position.xy(), forest, &mut out);
        out
    }

    /// Appends the `nearest_trunks` trunks of `forest` nearest `here` (x, y, m), as the
    /// observation has them (module doc), to `out`: a team's vehicle observes them as one
    /// vehicle does.
    pub(crate) fn trunks(&mut self, here: &Vector2<f64>, forest: &Forest, out: &mut Vec<f32>) {
        let mut push = |values: &[f64]| out.extend(values.iter().map(|&v| v as f32));
        let here = *here;
        forest.near(&here, self.sensing_range, &mut self.near);
        let obstacles = forest.obstacles();
        let surface = |i: usize| (obstacles[i].centre() - here).norm() - obstacles[i].footprint_radius();
        self.near.sort_by(|&a, &b| surface(a).total_cmp(&surface(b)).then(a.cmp(&b)));
        for k in 0..self.nearest_trunks {
            match self.near.get(k) {
                Some(&i) => {
                    let o = &obstacles[i];
                    let d = o.centre() - here;
                    push(&[d.x, d.y, surface(i), o.footprint_radius()]);
                }
                None => push(&[0.0, 0.0, self.sensing_range, 0.0]),
            }
        }
    }
}
