//! Exact distances to a box obstacle (a cuboid standing on the ground, yawed about world z),
//! in closed form, in place of parry's iterative GJK. In the box's own frame the box is the
//! axis-aligned [−hx, hx] × [−hy, hy] × [0, height], so the distance from a point is the norm of
//! its per-axis excesses; along a segment the squared distance is piecewise quadratic, with a
//! break where the segment crosses a face plane, and each piece is minimised exactly.

use nalgebra::Vector3;

use crate::BoxObstacle;

/// The box's frame: `p` relative to the footprint centre, rotated by −yaw.
fn local(cuboid: &BoxObstacle, p: &Vector3<f64>) -> Vector3<f64> {
    let (sin, cos) = slung_math::sin_cos(cuboid.yaw);
    let d = p.xy() - cuboid.centre;
    Vector3::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y, p.z)
}

/// Lower and upper faces along each axis of the box's frame.
fn bounds(cuboid: &BoxObstacle) -> ([f64; 3], [f64; 3]) {
    let h = cuboid.half_size;
    ([-h.x, -h.y, 0.0], [h.x, h.y, cuboid.height])
}

/// Distance from a sphere of `radius` at `centre` to the box, 0 when touching or inside.
pub(crate) fn sphere_distance(cuboid: &BoxObstacle, centre: &Vector3<f64>, radius: f64) -> f64 {
    let p = local(cuboid, centre);
    let (lo, hi) = bounds(cuboid);
    let excess = |k: usize| (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0);
    (Vector3::new(excess(0), excess(1), excess(2)).norm() - radius).max(0.0)
}

/// Distance from the segment `a`–`b` to the box, 0 when touching.
pub(crate) fn segment_distance(cuboid: &BoxObstacle, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let (a, b) = (local(cuboid, a), local(cuboid, b));
    let d = b - a;
    let (lo, hi) = bounds(cuboid);
    // Parameters in (0, 1) where the segment crosses a face plane: between two of them every
    // axis is below, within or above its slab throughout.
    let mut breaks = [0.0; 8];
    let mut count = 1;
    for k in 0..3 {
        if d[k] != 0.0 {
            for face in [lo[k], hi[k]] {
                let s = (face - a[k]) / d[k];
                if s > 0.0 && s < 1.0 {
                    breaks[count] = s;
                    count += 1;
                }
            }
        }
    }
    breaks[count] = 1.0;
    count += 1;
    breaks[..count].sort_by(f64::total_cmp);
    let mut best = f64::INFINITY;
    for piece in breaks[..count].windows(2) {
        let (s0, s1) = (piece[0], piece[1]);
        let middle = 0.5 * (s0 + s1);
        // Squared distance on this piece: Σ over axes outside their slab of (a_k + s d_k − face)².
        let (mut quadratic, mut linear, mut constant) = (0.0, 0.0, 0.0);
        for k in 0..3 {
            let x = a[k] + middle * d[k];
            let face = if x < lo[k] {
                lo[k]
            } else if x > hi[k] {
                hi[k]
            } else {
                continue;
            };
            let offset = a[k] - face;
            quadratic += d[k] * d[k];
            linear += 2.0 * offset * d[k];
            constant += offset * offset;
        }
        let s = if quadratic > 0.0 { (-linear / (2.0 * quadratic)).clamp(s0, s1) } else { s0 };
        let at = |s: f64| (quadratic * s + linear) * s + constant;
        best = best.min(at(s)).min(at(s0)).min(at(s1));
    }
    best.max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;
    use crate::Obstacle;
    use crate::parry_boundary::placed;

    /// The closed forms agree with parry's GJK distance to 1e-9 m (GJK is exact on a polytope
    /// up to its tolerance; measured: 8e-15 m at worst), and the segment's with the nearest of
    /// 20,001 points along it to 1e-6 m, over seeded random spheres and segments around a
    /// yawed box, many of them crossing faces, edges and the top.
    #[test]
    fn closed_forms_match_gjk() {
        let cuboid =
            BoxObstacle { centre: Vector2::new(0.5, -1.0), half_size: Vector2::new(0.3, 0.1), yaw: 0.7, height: 2.0 };
        let shape = placed(&Obstacle::Box(cuboid));
        let mut uniform = crate::test_support::uniform_stream(0x2545_F491_4F6C_DD1D);
        let mut worst: f64 = 0.0;
        let mut touching = 0;
        for _ in 0..2000 {
            let p = Vector3::new(uniform(-1.0, 2.0), uniform(-2.5, 0.5), uniform(-0.5, 3.0));
            let r = uniform(0.01, 0.3);
            let exact = sphere_distance(&cuboid, &p, r);
            worst = worst.max((exact - shape.distance_to_sphere(&p, r)).abs());
            let q = p + Vector3::new(uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-1.5, 1.0));
            let exact = segment_distance(&cuboid, &p, &q);
            touching += usize::from(exact == 0.0);
            worst = worst.max((exact - shape.distance_to_segment(&p, &q)).abs());
            let sampled = (0..=20_000)
                .map(|k| sphere_distance(&cuboid, &(p + (q - p) * (f64::from(k) / 20_000.0)), 0.0))
                .fold(f64::INFINITY, f64::min);
            assert!((exact - sampled).abs() < 1e-6, "segment {p}–{q}: {exact} against sampled {sampled}");
        }
        assert!(worst < 1e-9, "worst difference from GJK {worst:e} m");
        assert!(touching > 50, "{touching} segments through the box");
        // Vertical and degenerate segments.
        let above = Vector3::new(0.5, -1.0, 2.5);
        assert!((segment_distance(&cuboid, &above, &Vector3::new(0.5, -1.0, 3.0)) - 0.5).abs() < 1e-15);
        assert!((segment_distance(&cuboid, &above, &above) - 0.5).abs() < 1e-15);
    }
}
