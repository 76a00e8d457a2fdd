//! Seeded random forests: trunks scattered over a rectangle at a given density, with a
//! diameter distribution and a minimum gap between trunks, keeping some points clear.

use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use slung_math::normal::Normal;

use crate::{AvoidanceError, Obstacle, Trunk};

/// How to grow a forest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForestSpec {
    /// Seed of the random stream: same seed, same forest.
    pub seed: u64,
    /// South-west corner of the area (x, y), m.
    pub area_min: Vector2<f64>,
    /// North-east corner of the area (x, y), m.
    pub area_max: Vector2<f64>,
    /// Trunks per hectare (10,000 m²).
    pub density_per_ha: f64,
    /// Mean trunk diameter at the height of flight, m.
    pub diameter_mean: f64,
    /// Standard deviation of the diameter, m (a normal distribution, clipped to
    /// [`diameter_min`, `diameter_max`]).
    pub diameter_std: f64,
    /// Smallest diameter, m.
    pub diameter_min: f64,
    /// Largest diameter, m.
    pub diameter_max: f64,
    /// Smallest gap between two trunks' surfaces, m.
    pub min_gap: f64,
    /// Trunk height, m.
    pub height: f64,
    /// Points (x, y) that stay free of trunks, m (start and target, typically).
    pub keep_clear: Vec<Vector2<f64>>,
    /// Radius kept free around each of `keep_clear`, m.
    pub keep_clear_radius: f64,
}

impl Default for ForestSpec {
    fn default() -> Self {
        // A managed temperate forest: ~400 stems/ha of 25 cm mean diameter.
        Self {
            seed: 0,
            area_min: Vector2::new(0.0, -10.0),
            area_max: Vector2::new(100.0, 10.0),
            density_per_ha: 400.0,
            diameter_mean: 0.25,
            diameter_std: 0.08,
            diameter_min: 0.08,
            diameter_max: 0.8,
            min_gap: 1.0,
            height: 15.0,
            keep_clear: Vec::new(),
            keep_clear_radius: 2.0,
        }
    }
}

/// At most this many trunks in one generated forest.
pub const MAX_GENERATED_TRUNKS: usize = 10_000_000;

impl ForestSpec {
    fn validate(&self) -> Result<(), AvoidanceError> {
        let check = |name, value: f64, ok: bool, reason| {
            if value.is_finite() && ok { Ok(()) } else { Err(AvoidanceError::InvalidParameter { name, value, reason }) }
        };
        let size = self.area_max - self.area_min;
        check("forest.area_max.x", self.area_max.x, size.x > 0.0, "must exceed area_min.x")?;
        check("forest.area_max.y", self.area_max.y, size.y > 0.0, "must exceed area_min.y")?;
        check("forest.density_per_ha", self.density_per_ha, self.density_per_ha >= 0.0, "must be >= 0")?;
        check("forest.diameter_min", self.diameter_min, self.diameter_min > 0.0, "must be > 0")?;
        check(
            "forest.diameter_max",
            self.diameter_max,
            self.diameter_max >= self.diameter_min,
            "must be >= diameter_min",
        )?;
        check("forest.diameter_mean", self.diameter_mean, self.diameter_mean > 0.0, "must be > 0")?;
        check("forest.diameter_std", self.diameter_std, self.diameter_std >= 0.0, "must be >= 0")?;
        check("forest.min_gap", self.min_gap, self.min_gap >= 0.0, "must be >= 0")?;
        check("forest.height", self.height, self.height > 0.0, "must be > 0")?;
        check("forest.keep_clear_radius", self.keep_clear_radius, self.keep_clear_radius >= 0.0, "must be >= 0")?;
        let count = self.target_count();
        check(
            "forest.density_per_ha",
            self.density_per_ha,
            count <= MAX_GENERATED_TRUNKS as f64,
            "gives more than 10 million trunks",
        )
    }

    fn target_count(&self) -> f64 {
        let size = self.area_max - self.area_min;
        (self.density_per_ha * size.x * size.y / 10_000.0).round()
    }

    /// Grows the forest. Trunks are placed by dart throwing: each candidate is kept only if
    /// it keeps `min_gap` from every trunk already placed and stays off the keep-clear discs.
    /// Fails when the area cannot hold the asked density with that gap.
    pub fn generate(&self) -> Result<Vec<Obstacle>, AvoidanceError> {
        self.validate()?;
        let count = self.target_count() as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let diameter = Normal::new(self.diameter_mean, self.diameter_std).ok_or(AvoidanceError::InvalidParameter {
            name: "forest.diameter_std",
            value: self.diameter_std,
            reason: "not a valid normal distribution",
        })?;
        // Grid of cells no smaller than the largest exclusion distance.
        let cell = (self.diameter_max + self.min_gap).max(1e-3);
        let size = self.area_max - self.area_min;
        let columns = ((size.x / cell).ceil() as usize).max(1);
        let rows = ((size.y / cell).ceil() as usize).max(1);
        let mut grid: Vec<Vec<u32>> = vec![Vec::new(); (columns * rows).min(1 << 26)];
        let cell_of = |p: &Vector2<f64>| {
            let c = ((p.x - self.area_min.x) / cell) as usize;
            let r = ((p.y - self.area_min.y) / cell) as usize;
            (c.min(columns - 1), r.min(rows - 1))
        };
        let mut trunks: Vec<Trunk> = Vec::with_capacity(count);
        let max_attempts = 50 * count + 100;
        let mut attempts = 0;
        while trunks.len() < count && attempts < max_attempts {
            attempts += 1;
            let centre = Vector2::new(
                rng.random_range(self.area_min.x..self.area_max.x),
                rng.random_range(self.area_min.y..self.area_max.y),
            );
            let radius = 0.5 * diameter.sample(&mut rng).clamp(self.diameter_min, self.diameter_max);
            if self.keep_clear.iter().any(|k| (k - centre).norm() < self.keep_clear_radius + radius) {
                continue;
            }
            let (c, r) = cell_of(&centre);
            let mut free = true;
            'search: for rr in r.saturating_sub(1)..=(r + 1).min(rows - 1) {
                for cc in c.saturating_sub(1)..=(c + 1).min(columns - 1) {
                    for &i in &grid[rr * columns + cc] {
                        let t = &trunks[i as usize];
                        if (t.centre - centre).norm() - t.radius - radius < self.min_gap {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
            if free {
                grid[r * columns + c].push(trunks.len() as u32);
                trunks.push(Trunk { centre, radius, height: self.height });
            }
        }
        if trunks.len() < count {
            return Err(AvoidanceError::ForestTooDense {
                density_per_ha: self.density_per_ha,
                wanted: count,
                placed: trunks.len(),
                min_gap: self.min_gap,
            });
        }
        Ok(trunks.into_iter().map(Obstacle::Trunk).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forest_has_its_density_gap_and_seed() {
        let spec = ForestSpec { keep_clear: vec![Vector2::new(0.0, 0.0)], ..ForestSpec::default() };
        let a = spec.generate().unwrap();
        assert_eq!(a.len(), 80); // 400/ha over 100 m × 20 m
        for (i, x) in a.iter().enumerate() {
            assert!(x.centre().norm() >= 2.0);
            for y in &a[i + 1..] {
                let gap = (x.centre() - y.centre()).norm() - x.footprint_radius() - y.footprint_radius();
                assert!(gap >= 1.0 - 1e-12);
            }
        }
        assert_eq!(a, spec.generate().unwrap());
        assert_ne!(a, ForestSpec { seed: 1, ..spec }.generate().unwrap());
    }

    #[test]
    fn impossible_density_is_an_error() {
        let spec = ForestSpec { density_per_ha: 20_000.0, ..ForestSpec::default() };
        assert!(spec.generate().is_err());
    }
}
