//! The avoidance field seen through the control crate's force-field interface: the paper's
//! repulsive field over the true obstacles, or over the local map of a LIDAR.

use std::cell::RefCell;

use nalgebra::{Vector2, Vector3};
use slung_avoidance::{Forest, Lidar, RepulsiveField};
use slung_control::ForceField;

/// A [`RepulsiveField`] over a [`Forest`], optionally seen through a [`Lidar`].
pub struct FieldAdapter<'a> {
    field: RepulsiveField,
    forest: &'a Forest,
    /// With a LIDAR, the field sees the local map of each scan instead of the true obstacles
    /// (in a cell because a scan draws noise, behind the trait's `&self`).
    lidar: Option<RefCell<Lidar>>,
}

impl<'a> FieldAdapter<'a> {
    /// `field` over the true obstacles of `forest`, or over what `lidar` detects of them.
    pub fn new(field: RepulsiveField, forest: &'a Forest, lidar: Option<Lidar>) -> Self {
        Self { field, forest, lidar: lidar.map(RefCell::new) }
    }
}

impl ForceField for FieldAdapter<'_> {
    fn force(
        &self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        heading: &Vector2<f64>,
        true_position: &Vector3<f64>,
    ) -> Vector2<f64> {
        match &self.lidar {
            None => self.field.sample(self.forest, &position.xy(), &velocity.xy(), heading).force,
            Some(lidar) => {
                let mut lidar = lidar.borrow_mut();
                // The rays leave from where the vehicle is; the trunks they find are placed
                // relative to where it thinks it is, so a position error moves them with it.
                let scan = lidar.scan(self.forest, true_position, heading);
                let estimate_error = position.xy() - true_position.xy();
                let map = lidar.local_map(&scan, true_position).iter().map(|o| o.translated(&estimate_error)).collect();
                // An estimate that fails validation (never seen) leaves the map empty.
                let local = Forest::try_new(map, self.field.params.sensing_range).unwrap_or_else(|_| Forest::empty());
                self.field.sample(&local, &position.xy(), &velocity.xy(), heading).force
            }
        }
    }
}
