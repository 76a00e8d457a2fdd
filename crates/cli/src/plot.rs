//! Figures from logs, the paper's kinds (Figs. 1, 2, 6–10), as SVG and PNG. The font (DejaVu
//! Sans) is compiled in, so plotting works on a machine without system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;
use slung_avoidance::{ClearanceMonitor, Forest, Obstacle};

use slung_sim::run::contact::MONITOR_RANGE;
use slung_sim::{Scenario, StateMessage};

use crate::error::BadInput;

const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (960, 600);
/// Colours per run in comparisons.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
const VEHICLE: RGBColor = RGBColor(31, 119, 180);
const LOAD: RGBColor = RGBColor(214, 39, 40);
const TRUNK: RGBColor = RGBColor(120, 80, 40);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is valid by construction; a failure would only lose the labels.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

fn plot_error<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e:?}")
}

/// A run read back from its log.
pub struct LoggedRun {
    /// Name for legends (the file stem).
    pub label: String,
    /// The scenario that produced it.
    pub scenario: Scenario,
    /// The state samples.
    pub states: Vec<StateMessage>,
}

impl LoggedRun {
    /// Reads a log: its states and the embedded scenario.
    pub fn read(path: &Path) -> Result<Self> {
        let log = crate::error::read_log(path)?;
        let toml = log.scenario_toml().map_err(BadInput::from)?.ok_or_else(|| {
            BadInput(format!("{}: the log does not embed its scenario (metadata `scenario`)", path.display()))
        })?;
        let scenario = Scenario::from_toml_named(&toml, &format!("{} (embedded scenario)", path.display()))
            .map_err(BadInput::from)?;
        let states = log.states().map_err(BadInput::from)?;
        let label = path.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
        Ok(Self { label, scenario, states })
    }

    fn line(&self) -> Option<(nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)> {
        self.scenario.mission().map(|m| (m.params().start, m.params().target))
    }
}

fn bounds(values: impl Iterator<Item = f64>, margin: f64) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * margin).max(1e-3);
    (lo - pad)..(hi + pad)
}

/// Draws `$body` (with the drawing area bound to `$root`) into `DIR/NAME.svg` and
/// `DIR/NAME.png`; a macro because the body is generic over the backend.
macro_rules! both {
    ($dir:expr, $name:expr, $size:expr, |$root:ident| $body:expr) => {{
        register_font();
        let svg = $dir.join(format!("{}.svg", $name));
        let png = $dir.join(format!("{}.png", $name));
        {
            let $root = SVGBackend::new(&svg, $size).into_drawing_area();
            $root.fill(&WHITE).map_err(plot_error)?;
            let drawn: Result<()> = $body;
            drawn?;
            $root.present().map_err(plot_error)?;
        }
        {
            let $root = BitMapBackend::new(&png, $size).into_drawing_area();
            $root.fill(&WHITE).map_err(plot_error)?;
            let drawn: Result<()> = $body;
            drawn?;
            $root.present().map_err(plot_error)?;
        }
        vec![svg, png]
    }};
}

/// The vehicle- and load-path series of one run: (label, colour, points).
type PathSeries = (String, RGBColor, Vec<(f64, f64)>);

fn top_view<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    obstacles: &[Obstacle],
    line: Option<(nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)>,
    paths: &[PathSeries],
) -> Result<()> {
    let xs = paths.iter().flat_map(|p| p.2.iter().map(|q| q.0)).chain(line.iter().flat_map(|(a, b)| [a.x, b.x]));
    let ys = paths.iter().flat_map(|p| p.2.iter().map(|q| q.1)).chain(line.iter().flat_map(|(a, b)| [a.y, b.y]));
    let (x0, y0) = (bounds(xs, 0.0), bounds(ys, 0.0));
    // Obstacles within 1.5 m of what was flown are part of the picture.
    let near = |o: &&Obstacle| {
        let c = o.centre();
        c.x > x0.start - 1.5 && c.x < x0.end + 1.5 && c.y > y0.start - 1.5 && c.y < y0.end + 1.5
    };
    let shown: Vec<&Obstacle> = obstacles.iter().filter(near).collect();
    let xs = [x0.start, x0.end]
        .into_iter()
        .chain(shown.iter().flat_map(|o| [o.centre().x - o.footprint_radius(), o.centre().x + o.footprint_radius()]));
    let ys = [y0.start, y0.end]
        .into_iter()
        .chain(shown.iter().flat_map(|o| [o.centre().y - o.footprint_radius(), o.centre().y + o.footprint_radius()]));
    let (mut x, mut y) = (bounds(xs, 0.08), bounds(ys, 0.15));
    // Equal scale on both axes, as in the paper's top views.
    let (w, h) = root.dim_in_pixel();
    let scale = ((x.end - x.start) / f64::from(w.max(1))).max((y.end - y.start) / f64::from(h.max(1)));
    let (cx, cy) = (0.5 * (x.start + x.end), 0.5 * (y.start + y.end));
    x = (cx - 0.5 * scale * f64::from(w))..(cx + 0.5 * scale * f64::from(w));
    y = (cy - 0.5 * scale * f64::from(h))..(cy + 0.5 * scale * f64::from(h));
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x.clone(), y.clone())
        .map_err(plot_error)?;
    chart.configure_mesh().x_desc("x [m]").y_desc("y [m]").label_style((FONT, 14)).draw().map_err(plot_error)?;
    let visible = |o: &&Obstacle| {
        let c = o.centre();
        x.contains(&c.x) && y.contains(&c.y)
    };
    for o in obstacles.iter().filter(visible) {
        let c = o.centre();
        let r = o.footprint_radius();
        let circle: Vec<(f64, f64)> = (0..=48)
            .map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                (c.x + r * slung_math::cos(a), c.y + r * slung_math::sin(a))
            })
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(circle, TRUNK.mix(0.8).filled()))).map_err(plot_error)?;
    }
    if let Some((a, b)) = line {
        chart
            .draw_series(DashedLineSeries::new(vec![(a.x, a.y), (b.x, b.y)], 8, 6, BLACK.stroke_width(1)))
            .map_err(plot_error)?
            .label("desired line")
            .legend(|(px, py)| PathElement::new(vec![(px, py), (px + 20, py)], BLACK));
    }
    for (label, color, points) in paths {
        let color = *color;
        chart
            .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(label.as_str())
            .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 20, py)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

/// Picks one value out of a state sample.
type Field = fn(&StateMessage) -> f64;

/// One panel of time series: (label, colour, dashed, points).
type Series = (String, RGBColor, bool, Vec<(f64, f64)>);

fn time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<()> {
    let t = bounds(series.iter().flat_map(|s| s.3.iter().map(|p| p.0)), 0.0);
    let y = bounds(series.iter().flat_map(|s| s.3.iter().map(|p| p.1)), 0.1);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 18))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(60)
        .build_cartesian_2d(t, y)
        .map_err(plot_error)?;
    chart.configure_mesh().x_desc("t [s]").y_desc(y_desc).label_style((FONT, 12)).draw().map_err(plot_error)?;
    for (label, color, dashed, points) in series {
        let color = *color;
        let drawn = if *dashed {
            chart
                .draw_series(DashedLineSeries::new(points.iter().copied(), 6, 4, color.stroke_width(1)))
                .map_err(plot_error)?
        } else {
            chart.draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2))).map_err(plot_error)?
        };
        drawn
            .label(label.as_str())
            .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 20, py)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

fn series(run: &LoggedRun, label: &str, color: RGBColor, dashed: bool, f: impl Fn(&StateMessage) -> f64) -> Series {
    (label.to_string(), color, dashed, run.states.iter().map(|s| (s.t, f(s))).collect())
}

/// Clearances (vehicle, load, cable) at every state sample, m; ∞ → not drawn.
fn clearances(run: &LoggedRun, forest: &Forest) -> [Vec<(f64, f64)>; 3] {
    let mut monitor = ClearanceMonitor::new(*run.scenario.bodies(), MONITOR_RANGE);
    let mut out: [Vec<(f64, f64)>; 3] = Default::default();
    for s in &run.states {
        let (c, _) =
            monitor.clearances(forest, &Vector3::new(s.x, s.y, s.z), &Vector3::new(s.load_x, s.load_y, s.load_z));
        for (k, v) in [c.vehicle, c.load, c.cable].into_iter().enumerate() {
            if v.is_finite() {
                out[k].push((s.t, v));
            }
        }
    }
    out
}

/// Writes the single-run figures into `dir`; returns the files written.
pub fn plot_run(run: &LoggedRun, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let forest = run.scenario.forest();
    let name = run.scenario.name();
    let mut files = Vec::new();
    let vehicle: Vec<(f64, f64)> = run.states.iter().map(|s| (s.x, s.y)).collect();
    let load: Vec<(f64, f64)> = run.states.iter().map(|s| (s.load_x, s.load_y)).collect();
    let paths = vec![("vehicle".to_string(), VEHICLE, vehicle), ("load".to_string(), LOAD, load)];
    let title = format!("{name}: top view");
    files.extend(both!(dir, "top_view", SIZE, |root| top_view(&root, &title, forest.obstacles(), run.line(), &paths)));
    files.extend(both!(dir, "positions", (960, 900), |root| {
        let panels = root.split_evenly((3, 1));
        let axes: [(&str, Field, Field, Field); 3] = [
            ("x [m]", |s| s.x, |s| s.load_x, |s| s.ref_x),
            ("y [m]", |s| s.y, |s| s.load_y, |s| s.ref_y),
            ("z [m]", |s| s.z, |s| s.load_z, |s| s.ref_z),
        ];
        for (panel, (desc, v, l, r)) in panels.iter().zip(axes) {
            time_panel(
                panel,
                &format!("{name}: {}", &desc[..1]),
                desc,
                &[
                    series(run, "vehicle", VEHICLE, false, v),
                    series(run, "load", LOAD, false, l),
                    series(run, "reference", VEHICLE, true, r),
                ],
            )?;
        }
        Ok(())
    }));
    files.extend(both!(dir, "load_angles", SIZE, |root| {
        time_panel(
            &root,
            &format!("{name}: load angles"),
            "angle [deg]",
            &[
                series(run, "θc", VEHICLE, false, |s| s.load_theta.to_degrees()),
                series(run, "φc", LOAD, false, |s| s.load_phi.to_degrees()),
            ],
        )
    }));
    let clear = clearances(run, forest);
    let direction = run.line().map(|(a, b)| (b - a).normalize());
    files.extend(both!(dir, "speed_clearance_forces", (960, 900), |root| {
        let panels = root.split_evenly((3, 1));
        let speed: Series = match direction {
            Some(d) => (
                "forward speed".into(),
                VEHICLE,
                false,
                run.states.iter().map(|s| (s.t, s.vx * d.x + s.vy * d.y)).collect(),
            ),
            None => (
                "speed".into(),
                VEHICLE,
                false,
                run.states.iter().map(|s| (s.t, (s.vx * s.vx + s.vy * s.vy).sqrt())).collect(),
            ),
        };
        let reference: Series = match direction {
            Some(d) => (
                "reference".into(),
                VEHICLE,
                true,
                run.states.iter().map(|s| (s.t, s.ref_vx * d.x + s.ref_vy * d.y)).collect(),
            ),
            None => ("reference".into(), VEHICLE, true, run.states.iter().map(|s| (s.t, 0.0)).collect()),
        };
        time_panel(&panels[0], &format!("{name}: forward speed"), "speed [m/s]", &[speed, reference])?;
        if clear.iter().all(Vec::is_empty) {
            time_panel(&panels[1], "no obstacle within 5 m", "clearance [m]", &[])?;
        } else {
            time_panel(
                &panels[1],
                &format!("{name}: clearance to the nearest obstacle"),
                "clearance [m]",
                &[
                    ("vehicle".into(), VEHICLE, false, clear[0].clone()),
                    ("load".into(), LOAD, false, clear[1].clone()),
                    ("cable".into(), PALETTE[2], false, clear[2].clone()),
                ],
            )?;
        }
        time_panel(
            &panels[2],
            &format!("{name}: rotor forces"),
            "force [N]",
            &[
                series(run, "f1", PALETTE[0], false, |s| s.f1),
                series(run, "f2", PALETTE[1], false, |s| s.f2),
                series(run, "f3", PALETTE[2], false, |s| s.f3),
                series(run, "f4", PALETTE[3], false, |s| s.f4),
            ],
        )
    }));
    let params = run.scenario.params();
    if params.load.cable.can_go_slack() || params.ground.is_some() {
        files.extend(both!(dir, "cable", (960, 900), |root| cable_panels(&root, run)));
    }
    Ok(files)
}

/// Heights, vehicle-to-load distance against the cable length, and tension: where the cable
/// goes slack, jerks taut, and where the load lifts off and is set down.
fn cable_panels<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &LoggedRun) -> Result<()> {
    let name = run.scenario.name();
    let l = run.scenario.params().load.cable_length;
    let panels = root.split_evenly((3, 1));
    time_panel(
        &panels[0],
        &format!("{name}: heights"),
        "z [m]",
        &[series(run, "vehicle", VEHICLE, false, |s| s.z), series(run, "load", LOAD, false, |s| s.load_z)],
    )?;
    let distance =
        |s: &StateMessage| ((s.x - s.load_x).powi(2) + (s.y - s.load_y).powi(2) + (s.z - s.load_z).powi(2)).sqrt();
    time_panel(
        &panels[1],
        &format!("{name}: vehicle to load (slack below the cable length)"),
        "distance [m]",
        &[series(run, "distance", VEHICLE, false, distance), series(run, "cable length", LOAD, true, |_| l)],
    )?;
    time_panel(
        &panels[2],
        &format!("{name}: cable tension"),
        "tension [N]",
        &[series(run, "tension", VEHICLE, false, |s| s.tension)],
    )
}

/// Writes overlays of several runs into `dir`: top view, along-line position, swing. With a
/// `window` (x from, x to, m), the top view shows only that stretch, to see a close pass.
pub fn plot_comparison(runs: &[LoggedRun], dir: &Path, window: Option<(f64, f64)>) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let first = runs.first().context("nothing to compare")?;
    let forest = first.scenario.forest();
    let color = |i: usize| PALETTE[i % PALETTE.len()];
    let inside = |x: f64| window.is_none_or(|(from, to)| x >= from && x <= to);
    let paths: Vec<PathSeries> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            (r.label.clone(), color(i), r.states.iter().filter(|s| inside(s.x)).map(|s| (s.x, s.y)).collect())
        })
        .collect();
    // The line, cut to the window where it crosses it.
    let line = first.line().map(|(a, b)| match window {
        Some((from, to)) if (b.x - a.x).abs() > 1e-9 => {
            let at = |x: f64| a + (b - a) * ((x - a.x) / (b.x - a.x)).clamp(0.0, 1.0);
            (at(from.max(a.x.min(b.x))), at(to.min(a.x.max(b.x))))
        }
        _ => (a, b),
    });
    let title = match window {
        Some((from, to)) => format!("vehicle paths, x from {from} to {to} m"),
        None => "vehicle paths".to_string(),
    };
    let mut files =
        both!(dir, "compare_top_view", SIZE, |root| top_view(&root, &title, forest.obstacles(), line, &paths));
    files.extend(both!(dir, "compare_x", SIZE, |root| {
        let s: Vec<Series> =
            runs.iter().enumerate().map(|(i, r)| series(r, &r.label, color(i), false, |s| s.x)).collect();
        time_panel(&root, "x against time", "x [m]", &s)
    }));
    files.extend(both!(dir, "compare_swing", SIZE, |root| {
        let s: Vec<Series> = runs
            .iter()
            .enumerate()
            .map(|(i, r)| series(r, &r.label, color(i), false, |s| s.swing.to_degrees()))
            .collect();
        time_panel(&root, "load swing", "swing [deg]", &s)
    }));
    Ok(files)
}
