//! How avoidance reaches the closed loop: a horizontal [`ForceField`] the controller realises,
//! a local planner's [`Guidance`] that replaces the reference, and the [`Viewpoint`]s onboard
//! sensors (a LIDAR) look from. This crate knows nothing of obstacles: any field or planner
//! plugs in.

use nalgebra::{Vector2, Vector3};
use slung_dynamics::State;

use crate::reference::{Reference, ReferenceSample};

/// Where an onboard sensor is at a control tick: where its vehicle believes it is and where it
/// really is. A sensor that measures relative to the vehicle (a LIDAR's rays) looks from the
/// true place; what it finds is placed relative to the believed one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewpoint {
    /// Where the vehicle believes it is (measured), world, m.
    pub measured: Vector3<f64>,
    /// Where it is, world, m.
    pub truth: Vector3<f64>,
}

/// A horizontal force field the controller realises on top of its tracking (paper section V).
pub trait ForceField {
    /// Looks around from `viewpoints` (one per vehicle) at the start of a control tick,
    /// facing the unit horizontal `heading`: a field over what onboard sensors see (a LIDAR's
    /// local map) scans here, once, before the tick's [`ForceField::force`] calls. A field
    /// over a map of the world ignores it (the default).
    fn sense(&self, viewpoints: &[Viewpoint], heading: &Vector2<f64>) {
        let _ = (viewpoints, heading);
    }

    /// Force at the measured `position` (world, m) and `velocity` (m/s) of a body travelling
    /// along the unit horizontal `heading`; world x–y, N.
    fn force(&self, position: &Vector3<f64>, velocity: &Vector3<f64>, heading: &Vector2<f64>) -> Vector2<f64>;
}

/// A local planner: replaces, at each control tick, the reference the controller tracks by one
/// it plans around what the vehicles sense. The nominal reference stays the mission; the
/// guided one is what the controller, the log and the metrics see.
pub trait Guidance {
    /// The reference to track at `time` (s), given the `nominal` reference and the `measured`
    /// state of the body it is for (the vehicle; a team's load). `viewpoints` are where the
    /// onboard sensors are (one per vehicle), as in [`ForceField::sense`].
    fn guide(
        &mut self,
        time: f64,
        nominal: &dyn Reference,
        measured: &State,
        viewpoints: &[Viewpoint],
    ) -> ReferenceSample;
}

/// Unit horizontal direction of travel: the reference velocity's, else the reference yaw's.
pub(crate) fn heading(reference: &ReferenceSample) -> Vector2<f64> {
    let v = reference.velocity.xy();
    if v.norm() > 1e-6 {
        v.normalize()
    } else {
        Vector2::new(slung_math::cos(reference.yaw), slung_math::sin(reference.yaw))
    }
}
