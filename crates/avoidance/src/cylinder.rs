//! Exact distances to a trunk, a vertical cylinder standing on the ground (z from 0 to its
//! height), in closed form: they replace the iterative GJK distance of parry where the closed
//! form is exact, which is every sphere and every segment that lies within the trunk's height.

use nalgebra::{Vector2, Vector3};

use crate::Trunk;

/// Distance from a sphere of `radius` at `centre` to the trunk, 0 when touching or inside:
/// the horizontal gap outside the trunk's circle and the vertical gap above its top (or below
/// the ground) are the legs of the distance to the cylinder's surface.
pub(crate) fn sphere_distance(trunk: &Trunk, centre: &Vector3<f64>, radius: f64) -> f64 {
    let horizontal = ((centre.xy() - trunk.centre).norm() - trunk.radius).max(0.0);
    let vertical = if centre.z > trunk.height {
        centre.z - trunk.height
    } else if centre.z < 0.0 {
        -centre.z
    } else {
        0.0
    };
    (slung_math::hypot(horizontal, vertical) - radius).max(0.0)
}

/// Distance from the segment `a`–`b` to the trunk, 0 when touching, when both ends lie within
/// the trunk's height (the nearest points are then level with each other, and the distance is
/// that of the segment's ground projection to the trunk's circle); `None` otherwise.
pub(crate) fn segment_distance(trunk: &Trunk, a: &Vector3<f64>, b: &Vector3<f64>) -> Option<f64> {
    let within = |z: f64| (0.0..=trunk.height).contains(&z);
    if !(within(a.z) && within(b.z)) {
        return None;
    }
    Some((point_to_segment(&trunk.centre, &a.xy(), &b.xy()) - trunk.radius).max(0.0))
}

/// Distance in the plane from `p` to the segment `a`–`b`.
fn point_to_segment(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let ab = b - a;
    let length_squared = ab.norm_squared();
    let s = if length_squared > 0.0 { ((p - a).dot(&ab) / length_squared).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * s - p).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Obstacle;
    use crate::parry_boundary::placed;

    /// The closed forms agree with parry's GJK distance wherever they apply, over seeded
    /// random spheres and segments around a trunk, to GJK's own convergence on a cylinder's
    /// support map: 1e-7 relative (measured: 3.5e-8 at worst, GJK always the larger); and the
    /// segment's with the nearest of 20,001 points along it to 1e-6 m.
    #[test]
    fn closed_forms_match_gjk() {
        let trunk = Trunk { centre: Vector2::new(1.0, -2.0), radius: 0.3, height: 4.0 };
        let shape = placed(&Obstacle::Trunk(trunk));
        let mut uniform = crate::test_support::uniform_stream(0x9E37_79B9_7F4A_7C15);
        let (mut spheres, mut segments) = (0, 0);
        for _ in 0..2000 {
            let p = Vector3::new(uniform(-2.0, 4.0), uniform(-5.0, 1.0), uniform(-1.0, 6.0));
            let r = uniform(0.01, 0.5);
            let exact = sphere_distance(&trunk, &p, r);
            assert!((exact - shape.distance_to_sphere(&p, r)).abs() < 1e-7 * (1.0 + exact), "sphere at {p}, r = {r}");
            spheres += 1;
            let q = p + Vector3::new(uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-1.5, 0.0));
            if let Some(exact) = segment_distance(&trunk, &p, &q) {
                let gjk = shape.distance_to_segment(&p, &q);
                let sampled = (0..=20_000)
                    .map(|k| {
                        let point = p + (q - p) * (f64::from(k) / 20_000.0);
                        sphere_distance(&trunk, &point, 0.0)
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!((exact - sampled).abs() < 1e-6, "segment {p}–{q}: {exact} against sampled {sampled}");
                assert!((exact - gjk).abs() < 1e-7 * (1.0 + exact), "segment {p}–{q}: {exact} against {gjk}");
                segments += 1;
            }
        }
        assert!(spheres == 2000 && segments > 300, "{segments} segments within the height");
        // A segment that leaves the trunk's height has no closed form here.
        assert_eq!(segment_distance(&trunk, &Vector3::new(0.0, 0.0, 3.0), &Vector3::new(0.0, 0.0, 5.0)), None);
    }
}
