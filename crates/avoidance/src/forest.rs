//! A set of obstacles with a uniform-grid spatial index, so that a query costs the same in a
//! forest of 100,000 trunks as in one of ten: only the cells around the query point are read.
//!
//! Obstacles are stored in a canonical order (by position, then size), so the same obstacles
//! given in any order produce bit-identical queries, forces and results.

use std::cmp::Ordering;

use nalgebra::{Vector2, Vector3};

use crate::parry_boundary::{PlacedShape, placed};
use crate::{AvoidanceError, Obstacle};

/// At most this many grid cells; a larger area gets larger cells.
const MAX_CELLS: usize = 1 << 22;

/// Obstacles plus their index.
pub struct Forest {
    obstacles: Vec<Obstacle>,
    /// Position of each stored obstacle in the caller's original list.
    original_index: Vec<usize>,
    shapes: Vec<PlacedShape>,
    grid: Grid,
    max_footprint_radius: f64,
}

impl std::fmt::Debug for Forest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Forest")
            .field("obstacles", &self.obstacles.len())
            .field("cell_size", &self.grid.cell_size)
            .finish()
    }
}

/// Compressed grid: the obstacles of cell c are `items[offsets[c]..offsets[c + 1]]`.
struct Grid {
    origin: Vector2<f64>,
    cell_size: f64,
    columns: usize,
    rows: usize,
    offsets: Vec<u32>,
    items: Vec<u32>,
}

fn canonical_order(a: &Obstacle, b: &Obstacle) -> Ordering {
    let key = |o: &Obstacle| [o.centre().x, o.centre().y, o.footprint_radius(), o.height()];
    key(a).iter().zip(key(b).iter()).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(Ordering::Equal)
}

impl Forest {
    /// Indexes `obstacles` with grid cells of about `cell_size` m (use the sensing range).
    pub fn try_new(obstacles: Vec<Obstacle>, cell_size: f64) -> Result<Self, AvoidanceError> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(AvoidanceError::InvalidParameter {
                name: "cell_size",
                value: cell_size,
                reason: "must be > 0",
            });
        }
        for (index, o) in obstacles.iter().enumerate() {
            o.validate(index)?;
        }
        let mut order: Vec<usize> = (0..obstacles.len()).collect();
        order.sort_by(|&a, &b| canonical_order(&obstacles[a], &obstacles[b]));
        let sorted: Vec<Obstacle> = order.iter().map(|&i| obstacles[i]).collect();
        let max_footprint_radius = sorted.iter().map(Obstacle::footprint_radius).fold(0.0, f64::max);
        let grid = Grid::build(&sorted, cell_size);
        let shapes = sorted.iter().map(placed).collect();
        Ok(Self { obstacles: sorted, original_index: order, shapes, grid, max_footprint_radius })
    }

    /// A forest with no obstacles.
    pub fn empty() -> Self {
        // Cannot fail: no obstacles to reject and a positive cell size.
        Self::try_new(Vec::new(), 1.0).expect("empty forest")
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.obstacles.len()
    }

    /// True when there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }

    /// Obstacles in canonical order.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The caller's index of stored obstacle `i`.
    pub fn original_index(&self, i: usize) -> usize {
        self.original_index[i]
    }

    /// Indices (canonical, increasing) of obstacles whose footprint comes within `radius` m of
    /// `point` in the horizontal plane. Appends to `out` after clearing it.
    pub fn near(&self, point: &Vector2<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        if self.obstacles.is_empty() {
            return;
        }
        let reach = radius + self.max_footprint_radius;
        let g = &self.grid;
        let cell = |v: f64, origin: f64, n: usize| (((v - origin) / g.cell_size).floor().max(0.0) as usize).min(n - 1);
        let (c0, c1) = (cell(point.x - reach, g.origin.x, g.columns), cell(point.x + reach, g.origin.x, g.columns));
        let (r0, r1) = (cell(point.y - reach, g.origin.y, g.rows), cell(point.y + reach, g.origin.y, g.rows));
        for row in r0..=r1 {
            let base = row * g.columns;
            let start = g.offsets[base + c0] as usize;
            let end = g.offsets[base + c1 + 1] as usize;
            for &item in &g.items[start..end] {
                let o = &self.obstacles[item as usize];
                if (o.centre() - point).norm() - o.footprint_radius() < radius {
                    out.push(item as usize);
                }
            }
        }
        out.sort_unstable();
    }

    /// Distance from a sphere to obstacle `i` (0 when touching), m.
    pub fn distance_to_sphere(&self, i: usize, centre: &Vector3<f64>, radius: f64) -> f64 {
        match &self.obstacles[i] {
            Obstacle::Trunk(t) => crate::cylinder::sphere_distance(t, centre, radius),
            Obstacle::Box(b) => crate::cuboid::sphere_distance(b, centre, radius),
        }
    }

    /// Distance along the unit `direction` from `origin` to obstacle `i`, if within `max` m.
    pub fn cast_ray(&self, i: usize, origin: &Vector3<f64>, direction: &Vector3<f64>, max: f64) -> Option<f64> {
        self.shapes[i].cast_ray(origin, direction, max)
    }

    /// Distance from a segment to obstacle `i` (0 when touching), m.
    pub fn distance_to_segment(&self, i: usize, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        match &self.obstacles[i] {
            Obstacle::Trunk(t) => {
                crate::cylinder::segment_distance(t, a, b).unwrap_or_else(|| self.shapes[i].distance_to_segment(a, b))
            }
            Obstacle::Box(cuboid) => crate::cuboid::segment_distance(cuboid, a, b),
        }
    }

    /// The first pair of obstacles whose footprints overlap (original indices), if any.
    pub fn first_overlap(&self) -> Option<(usize, usize)> {
        let mut near = Vec::new();
        let mut found: Option<(usize, usize)> = None;
        for (i, o) in self.obstacles.iter().enumerate() {
            self.near(&o.centre(), o.footprint_radius(), &mut near);
            for &j in near.iter().filter(|&&j| j != i) {
                let pair = {
                    let (a, b) = (self.original_index[i], self.original_index[j]);
                    (a.min(b), a.max(b))
                };
                if found.is_none_or(|f| pair < f) {
                    found = Some(pair);
                }
            }
        }
        found
    }

    /// Whether the point lies inside (or on) any obstacle's footprint, with a `margin` m.
    pub fn contains(&self, point: &Vector2<f64>, margin: f64) -> Option<usize> {
        let mut near = Vec::new();
        self.near(point, margin.max(0.0) + 1e-12, &mut near);
        near.first().map(|&i| self.original_index[i])
    }
}

impl Grid {
    fn build(obstacles: &[Obstacle], requested: f64) -> Self {
        if obstacles.is_empty() {
            return Self {
                origin: Vector2::zeros(),
                cell_size: requested,
                columns: 1,
                rows: 1,
                offsets: vec![0, 0],
                items: vec![],
            };
        }
        let (mut min, mut max) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
        for o in obstacles {
            min = min.inf(&o.centre());
            max = max.sup(&o.centre());
        }
        let extent = max - min;
        let mut cell_size = requested;
        // In f64, so that an enormous extent cannot overflow the count.
        let cells = |s: f64| ((extent.x / s).floor() + 1.0) * ((extent.y / s).floor() + 1.0);
        while cells(cell_size) > MAX_CELLS as f64 {
            cell_size *= 2.0;
        }
        let columns = (extent.x / cell_size).floor() as usize + 1;
        let rows = (extent.y / cell_size).floor() as usize + 1;
        let cell_of = |o: &Obstacle| {
            let c = o.centre() - min;
            let (col, row) = ((c.x / cell_size) as usize, (c.y / cell_size) as usize);
            row.min(rows - 1) * columns + col.min(columns - 1)
        };
        // Counting sort into cells; items stay in increasing index order inside each cell.
        let mut offsets = vec![0u32; columns * rows + 1];
        for o in obstacles {
            offsets[cell_of(o) + 1] += 1;
        }
        for c in 0..columns * rows {
            offsets[c + 1] += offsets[c];
        }
        let mut fill = offsets.clone();
        let mut items = vec![0u32; obstacles.len()];
        for (i, o) in obstacles.iter().enumerate() {
            let c = cell_of(o);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Self { origin: min, cell_size, columns, rows, offsets, items }
    }
}
