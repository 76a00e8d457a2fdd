//! A LIDAR-like sensor: horizontal beams cast (parry ray casts) against the trunks within
//! range and field of view. Each beam stops at the first trunk it meets, so nearer trunks hide
//! farther ones, and each range gets seeded Gaussian noise. From the hits it builds the local
//! map the paper proposes for real use (section VI-A): one circular obstacle per trunk seen,
//! its centre and radius estimated from the hit points alone.

use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use slung_math::normal::Normal;

use crate::{AvoidanceError, Forest, Obstacle, Trunk};

/// Sensor settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarParams {
    /// Largest range, m.
    pub range: f64,
    /// Field of view centred on the heading, degrees (360: all round).
    pub field_of_view_deg: f64,
    /// Number of beams spread evenly over the field of view.
    pub beams: usize,
    /// Standard deviation of each measured range, m.
    pub range_std: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        Self { range: 8.0, field_of_view_deg: 360.0, beams: 720, range_std: 0.01 }
    }
}

impl LidarParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), AvoidanceError> {
        let bad = |name, value: f64, reason| Err(AvoidanceError::InvalidParameter { name, value, reason });
        if !(self.range.is_finite() && self.range > 0.0) {
            return bad("lidar.range", self.range, "must be finite and > 0");
        }
        if !(self.field_of_view_deg > 0.0 && self.field_of_view_deg <= 360.0) {
            return bad("lidar.field_of_view_deg", self.field_of_view_deg, "must be in (0, 360]");
        }
        if !(1..=100_000).contains(&self.beams) {
            return bad("lidar.beams", self.beams as f64, "must be between 1 and 100,000");
        }
        if !(self.range_std.is_finite() && self.range_std >= 0.0) {
            return bad("lidar.range_std", self.range_std, "must be finite and >= 0");
        }
        Ok(())
    }
}

/// One beam's return.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index (in the forest's order) of the obstacle the beam met.
    pub obstacle: usize,
    /// Measured hit point in the horizontal plane, m.
    pub point: Vector2<f64>,
    /// Beam direction (unit, horizontal).
    pub direction: Vector2<f64>,
}

/// The sensor and its random stream.
#[derive(Debug, Clone)]
pub struct Lidar {
    /// Range, field of view, beams and noise of the sensor.
    pub params: LidarParams,
    rng: ChaCha8Rng,
    near: Vec<usize>,
}

impl Lidar {
    /// A sensor whose noise is drawn from a stream seeded with `seed`.
    pub fn new(params: LidarParams, seed: u64) -> Self {
        Self { params, rng: ChaCha8Rng::seed_from_u64(seed), near: Vec::new() }
    }

    /// One scan from `position` (the beams are horizontal at its height), facing `heading`
    /// (unit, horizontal).
    pub fn scan(&mut self, forest: &Forest, position: &Vector3<f64>, heading: &Vector2<f64>) -> Vec<Hit> {
        let p = self.params;
        forest.near(&position.xy(), p.range, &mut self.near);
        let mut hits = Vec::new();
        if self.near.is_empty() {
            return hits;
        }
        let fov = p.field_of_view_deg.to_radians();
        let start = slung_math::atan2(heading.y, heading.x) - 0.5 * fov;
        // A full circle has no duplicated end beam.
        let step = if p.field_of_view_deg >= 360.0 { fov / p.beams as f64 } else { fov / (p.beams.max(2) - 1) as f64 };
        let noise = Normal::new(0.0, p.range_std.max(0.0));
        // Each trunk covers an angular interval seen from the sensor: a beam is cast only at
        // the trunks whose interval holds it (an exact test, so nothing is missed).
        let spans: Vec<(usize, f64, f64)> = self
            .near
            .iter()
            .map(|&i| {
                let o = &forest.obstacles()[i];
                let offset = o.centre() - position.xy();
                let distance = offset.norm();
                let half = if distance <= o.footprint_radius() {
                    std::f64::consts::PI
                } else {
                    slung_math::asin(o.footprint_radius() / distance) + 1e-9
                };
                (i, slung_math::atan2(offset.y, offset.x), half)
            })
            .collect();
        for k in 0..p.beams {
            let angle = start + step * k as f64;
            let direction = Vector2::new(slung_math::cos(angle), slung_math::sin(angle));
            let ray = Vector3::new(direction.x, direction.y, 0.0);
            let mut nearest: Option<(f64, usize)> = None;
            for &(i, centre_angle, half) in &spans {
                let off = (angle - centre_angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                if off.abs() > half {
                    continue;
                }
                if let Some(t) = forest.cast_ray(i, position, &ray, p.range)
                    && nearest.is_none_or(|(best, _)| t < best)
                {
                    nearest = Some((t, i));
                }
            }
            if let Some((t, i)) = nearest {
                let measured = t + noise.as_ref().map_or(0.0, |n| n.sample(&mut self.rng));
                hits.push(Hit { obstacle: i, point: position.xy() + direction * measured, direction });
            }
        }
        hits
    }

    /// The local map of a scan taken from `position`: one trunk per obstacle seen.
    ///
    /// A trunk of radius r whose centre is D away fills the angle 2β with sin β = r / D. The
    /// outermost beams that hit it lie on average half a beam spacing inside its edges, so
    /// β ≈ half their angle + half a spacing. The beam nearest the bisector measures the near
    /// side, t ≈ D − r. Hence r = t sin β / (1 − sin β) and the centre lies t + r along the
    /// bisector. This uses the beam angles (exact) and one range, and has no bias of its own
    /// (a mean of the hit points would sit inside the circle). Trunk heights are unknown and
    /// taken as 100 m (trunks are never flown over).
    pub fn local_map(&self, scan: &[Hit], position: &Vector3<f64>) -> Vec<Obstacle> {
        let mut order: Vec<usize> = (0..scan.len()).collect();
        order.sort_by_key(|&k| scan[k].obstacle);
        let mut map = Vec::new();
        let spacing = self.params.field_of_view_deg.to_radians() / self.params.beams as f64;
        let origin = position.xy();
        let mut k = 0;
        while k < order.len() {
            let id = scan[order[k]].obstacle;
            let group: Vec<&Hit> = order[k..].iter().map(|&j| &scan[j]).take_while(|h| h.obstacle == id).collect();
            k += group.len();
            // Beam angles about the mean beam (no wrap-around: a trunk fills less than π).
            let mean = group.iter().map(|h| h.direction).sum::<Vector2<f64>>().normalize();
            let angle = |h: &Hit| slung_math::atan2(mean.perp(&h.direction), mean.dot(&h.direction));
            let (low, high) = group
                .iter()
                .map(|h| angle(h))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| (lo.min(a), hi.max(a)));
            let middle = 0.5 * (low + high);
            let bisector = Vector2::new(
                mean.x * slung_math::cos(middle) - mean.y * slung_math::sin(middle),
                mean.x * slung_math::sin(middle) + mean.y * slung_math::cos(middle),
            );
            let sin_half = slung_math::sin(0.5 * (high - low) + 0.5 * spacing).min(0.95);
            let nearest_beam =
                group.iter().max_by(|a, b| a.direction.dot(&bisector).total_cmp(&b.direction.dot(&bisector)));
            let Some(beam) = nearest_beam else { continue };
            let near_side = (beam.point - origin).dot(&beam.direction).max(0.0);
            let radius = (near_side * sin_half / (1.0 - sin_half)).max(0.01);
            map.push(Obstacle::Trunk(Trunk {
                centre: origin + bisector * (near_side + radius),
                radius,
                height: 100.0,
            }));
        }
        map
    }
}

/// The local maps several LIDARs made at one instant (a team's vehicles each scan), as one:
/// a trunk seen by several appears once, at the mean of the estimates whose circles overlap
/// (trunks stand apart, so only estimates of one trunk do). One map is returned as it is.
pub fn merge_local_maps(maps: Vec<Vec<Obstacle>>) -> Vec<Obstacle> {
    if maps.len() == 1 {
        return maps.into_iter().next().unwrap_or_default();
    }
    // Per trunk: the sum of the centres and radii of its estimates, and their count.
    let mut merged: Vec<(Vector2<f64>, f64, f64)> = Vec::new();
    for obstacle in maps.iter().flatten() {
        let (centre, radius) = (obstacle.centre(), obstacle.footprint_radius());
        let same =
            merged.iter_mut().find(|(sum, radii, count)| (sum / *count - centre).norm() < radii / *count + radius);
        match same {
            Some((sum, radii, count)) => {
                *sum += centre;
                *radii += radius;
                *count += 1.0;
            }
            None => merged.push((centre, radius, 1.0)),
        }
    }
    merged
        .into_iter()
        .map(|(sum, radii, count)| Obstacle::Trunk(Trunk { centre: sum / count, radius: radii / count, height: 100.0 }))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_scans_of_one_forest_merge_into_one_estimate_per_trunk() {
        let forest = Forest::try_new(vec![trunk(3.0, 1.0, 0.25), trunk(-2.0, -2.5, 0.15)], 3.0).unwrap();
        let (a, b) = (Vector3::new(0.0, 0.0, 1.5), Vector3::new(0.6, -0.4, 1.5));
        let map = |at: &Vector3<f64>, seed| {
            let mut lidar = Lidar::new(LidarParams { beams: 1440, ..LidarParams::default() }, seed);
            let scan = lidar.scan(&forest, at, &Vector2::x());
            lidar.local_map(&scan, at)
        };
        let (first, second) = (map(&a, 1), map(&b, 2));
        assert_eq!(merge_local_maps(vec![first.clone()]), first, "one map is kept as it is");
        let merged = merge_local_maps(vec![first.clone(), second.clone()]);
        assert_eq!(merged.len(), 2, "{merged:?}");
        for truth in forest.obstacles() {
            // Each trunk once, at the mean of its two estimates, within their own accuracy.
            let near = |m: &[Obstacle]| m.iter().copied().find(|o| (o.centre() - truth.centre()).norm() < 0.1).unwrap();
            let estimate = near(&merged);
            let (x, y) = (near(&first), near(&second));
            assert!((estimate.centre() - (x.centre() + y.centre()) / 2.0).norm() < 1e-12, "{estimate:?}");
            let radius = (x.footprint_radius() + y.footprint_radius()) / 2.0;
            assert!((estimate.footprint_radius() - radius).abs() < 1e-12);
            assert!((estimate.centre() - truth.centre()).norm() < 0.06);
        }
    }

    fn trunk(x: f64, y: f64, r: f64) -> Obstacle {
        Obstacle::Trunk(Trunk { centre: Vector2::new(x, y), radius: r, height: 10.0 })
    }

    #[test]
    fn nearer_trunks_hide_farther_ones_and_range_and_field_of_view_limit_what_is_seen() {
        // Behind the first trunk (seen from the origin) stands a second one; a third is out of
        // range, a fourth behind the vehicle.
        let forest = Forest::try_new(
            vec![trunk(2.0, 0.0, 0.3), trunk(4.0, 0.0, 0.2), trunk(12.0, 4.0, 0.3), trunk(-3.0, 0.0, 0.3)],
            3.0,
        )
        .unwrap();
        let at = Vector3::new(0.0, 0.0, 1.5);
        let seen = |params: LidarParams| {
            let mut lidar = Lidar::new(params, 1);
            let mut ids: Vec<usize> =
                lidar.scan(&forest, &at, &Vector2::x()).iter().map(|h| forest.original_index(h.obstacle)).collect();
            ids.sort_unstable();
            ids.dedup();
            ids
        };
        assert_eq!(seen(LidarParams::default()), vec![0, 3]);
        assert_eq!(seen(LidarParams { field_of_view_deg: 120.0, ..LidarParams::default() }), vec![0]);
        assert_eq!(seen(LidarParams { range: 15.0, ..LidarParams::default() }), vec![0, 2, 3]);
    }

    #[test]
    fn without_noise_the_local_map_has_no_bias_to_speak_of() {
        // The estimator's own error, from 0.5 m to 6 m: the angular quantisation only.
        let at = Vector3::new(0.0, 0.0, 1.5);
        for (distance, radius) in [(0.5, 0.15), (0.9, 0.15), (2.0, 0.25), (4.0, 0.1), (6.0, 0.3)] {
            let forest = Forest::try_new(vec![trunk(distance, 0.3 * distance, radius)], 3.0).unwrap();
            let mut lidar =
                Lidar::new(LidarParams { beams: 1440, range: 8.0, range_std: 0.0, ..LidarParams::default() }, 1);
            let scan = lidar.scan(&forest, &at, &Vector2::x());
            let map = lidar.local_map(&scan, &at);
            let truth = &forest.obstacles()[0];
            let centre_error = (map[0].centre() - truth.centre()).norm();
            let radius_error = (map[0].footprint_radius() - truth.footprint_radius()).abs();
            // Half a beam spacing (0.125°) at the distance, plus a millimetre.
            let bound = 0.5 * 0.25f64.to_radians() * distance * 1.044 + 1e-3;
            assert!(
                centre_error < 2.0 * bound && radius_error < 2.0 * bound,
                "{distance} m: centre {centre_error}, radius {radius_error}, bound {bound}"
            );
        }
    }

    #[test]
    fn the_local_map_finds_trunk_centres_and_radii_within_a_few_centimetres() {
        let forest = Forest::try_new(vec![trunk(3.0, 1.0, 0.25), trunk(-2.0, -2.5, 0.15)], 3.0).unwrap();
        let at = Vector3::new(0.0, 0.0, 1.5);
        let mut lidar = Lidar::new(LidarParams { beams: 1440, ..LidarParams::default() }, 7);
        let scan = lidar.scan(&forest, &at, &Vector2::x());
        let map = lidar.local_map(&scan, &at);
        assert_eq!(map.len(), 2);
        for estimated in &map {
            let truth = forest.obstacles().iter().min_by(|a, b| {
                (a.centre() - estimated.centre()).norm().total_cmp(&(b.centre() - estimated.centre()).norm())
            });
            let truth = truth.unwrap();
            assert!((truth.centre() - estimated.centre()).norm() < 0.06, "{truth:?} vs {estimated:?}");
            assert!((truth.footprint_radius() - estimated.footprint_radius()).abs() < 0.06);
        }
        // Same seed, same scan; the noise moves the points.
        let again =
            Lidar::new(LidarParams { beams: 1440, ..LidarParams::default() }, 7).scan(&forest, &at, &Vector2::x());
        assert_eq!(scan, again);
        let noiseless = Lidar::new(LidarParams { beams: 1440, range_std: 0.0, ..LidarParams::default() }, 7).scan(
            &forest,
            &at,
            &Vector2::x(),
        );
        assert_ne!(scan, noiseless);
    }
}
