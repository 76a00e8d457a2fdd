//! The top view of an environment as an RGB image (Gymnasium's `rgb_array` render mode): a
//! square window centred on the vehicle, x to the right, y up, trunks brown, the line blue,
//! the target green, the vehicle dark blue, the load (below it) red.

use nalgebra::Vector2;
use slung_avoidance::Obstacle;

use crate::env::episode::EnvCore;

/// Half the side of the window, m.
const HALF_WINDOW: f64 = 6.0;

/// The top view of `env`, `size` × `size` pixels, as rows of RGB bytes.
pub fn top_view(env: &EnvCore, size: usize) -> Vec<u8> {
    let mut image = vec![245u8; size * size * 3];
    let state = env.state();
    let centre = state.position.xy();
    let scale = size as f64 / (2.0 * HALF_WINDOW);
    let to_pixel = |p: Vector2<f64>| {
        let q = (p - centre) * scale;
        (0.5 * size as f64 + q.x, 0.5 * size as f64 - q.y)
    };
    let disk = |image: &mut [u8], p: Vector2<f64>, radius_m: f64, rgb: [u8; 3]| {
        let (cx, cy) = to_pixel(p);
        let r = (radius_m * scale).max(1.5);
        let (x0, x1) = ((cx - r).floor().max(0.0) as usize, ((cx + r).ceil().max(0.0) as usize).min(size));
        let (y0, y1) = ((cy - r).floor().max(0.0) as usize, ((cy + r).ceil().max(0.0) as usize).min(size));
        for y in y0..y1 {
            for x in x0..x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    image[(y * size + x) * 3..][..3].copy_from_slice(&rgb);
                }
            }
        }
    };
    let (start, target) = env.line();
    // The line, as a row of small dots.
    let length = (target.xy() - start).norm();
    let steps = (length * scale) as usize;
    for i in 0..=steps {
        let p = start + (target.xy() - start) * (i as f64 / steps.max(1) as f64);
        if (p - centre).abs().max() < HALF_WINDOW + 1.0 {
            disk(&mut image, p, 0.0, [120, 150, 230]);
        }
    }
    disk(&mut image, target.xy(), 0.25, [40, 170, 60]);
    for o in env.forest().obstacles() {
        if (o.centre() - centre).abs().max() < HALF_WINDOW + o.footprint_radius() {
            let radius = match o {
                Obstacle::Trunk(t) => t.radius,
                Obstacle::Box(_) => o.footprint_radius(),
            };
            disk(&mut image, o.centre(), radius, [120, 80, 40]);
        }
    }
    // The load hangs below the vehicle: drawn over it, as seen from above.
    let load = state.load_position(env.scenario().params().load.cable_length);
    disk(&mut image, centre, 0.26, [31, 60, 180]);
    disk(&mut image, load.xy(), 0.05, [214, 39, 40]);
    image
}
