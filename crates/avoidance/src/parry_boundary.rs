//! The one place that speaks parry's language: glam vectors and poses, and parry's Y-axis
//! cylinders. Everything outside this module uses nalgebra and a z-up world.

use nalgebra::Vector3;
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{self, Ray};
use parry3d_f64::shape::{Cuboid, Cylinder, Segment, Shape};

use crate::Obstacle;

/// nalgebra → glam.
pub(crate) fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// The rotation by `angle` rad about the unit `axis`, with slung-math's sine and cosine (glam's
/// constructors call the platform's).
fn about_axis(axis: Vector, angle: f64) -> Rotation {
    let (s, c) = slung_math::sin_cos(0.5 * angle);
    let v = axis * s;
    Rotation::from_xyzw(v.x, v.y, v.z, c)
}

/// A shape in the world with its pose.
pub(crate) struct PlacedShape {
    pose: Pose,
    shape: Box<dyn Shape>,
}

/// The parry shape and pose of an obstacle standing on the ground (z = 0) of a z-up world.
pub(crate) fn placed(obstacle: &Obstacle) -> PlacedShape {
    match obstacle {
        Obstacle::Trunk(t) => {
            // parry's cylinder axis is its local Y: turn it +90° about X so it stands along
            // world Z, centred at half its height.
            let pose = Pose::from_parts(
                Vector::new(t.centre.x, t.centre.y, 0.5 * t.height),
                about_axis(Vector::X, std::f64::consts::FRAC_PI_2),
            );
            PlacedShape { pose, shape: Box::new(Cylinder::new(0.5 * t.height, t.radius)) }
        }
        Obstacle::Box(b) => {
            let pose =
                Pose::from_parts(Vector::new(b.centre.x, b.centre.y, 0.5 * b.height), about_axis(Vector::Z, b.yaw));
            PlacedShape {
                pose,
                shape: Box::new(Cuboid::new(Vector::new(b.half_size.x, b.half_size.y, 0.5 * b.height))),
            }
        }
    }
}

impl PlacedShape {
    /// Distance from a sphere of `radius` at `centre` (world), 0 when touching or inside.
    #[cfg(test)]
    pub(crate) fn distance_to_sphere(&self, centre: &Vector3<f64>, radius: f64) -> f64 {
        let ball = parry3d_f64::shape::Ball::new(radius.max(1e-9));
        let pose = Pose::from_translation(to_glam(centre));
        // Ball–convex distance is always supported; an unsupported pair would be a bug here.
        query::distance(&pose, &ball, &self.pose, self.shape.as_ref()).map_or(f64::NAN, |d| d.distance)
    }

    /// Distance along the unit `direction` from `origin` (world) to the shape's surface, if the
    /// ray meets it within `max` m.
    pub(crate) fn cast_ray(&self, origin: &Vector3<f64>, direction: &Vector3<f64>, max: f64) -> Option<f64> {
        let ray = Ray::new(to_glam(origin), to_glam(direction));
        self.shape.cast_ray(&self.pose, &ray, max, true)
    }

    /// Distance from the segment `a`–`b` (world), 0 when touching.
    pub(crate) fn distance_to_segment(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let segment = Segment::new(to_glam(a), to_glam(b));
        query::distance(&Pose::IDENTITY, &segment, &self.pose, self.shape.as_ref()).map_or(f64::NAN, |d| d.distance)
    }
}
