//! Figures from logs, the paper's kinds (Figs. 1, 2, 6–10), as SVG and PNG. The font (DejaVu
//! Sans) is compiled in, so plotting works on a machine without system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use nalgebra::{Vector2, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;
use slung_avoidance::{ClearanceMonitor, Forest, Obstacle};

use slung_sim::log::clearance::ClearanceMessage;
use slung_sim::log::reading::TeamRows;
use slung_sim::run::contact::MONITOR_RANGE;
use slung_sim::scenario::ReferenceSpec;
use slung_sim::scenario::team::TeamSpec;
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
/// Colours of a team's vehicles: the comparisons' without the load's red, and three more (a
/// team has up to `MAX_TEAM` = 8).
const TEAM: [RGBColor; 8] = [
    PALETTE[0],
    PALETTE[2],
    PALETTE[3],
    PALETTE[4],
    PALETTE[5],
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(23, 190, 207),
];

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
    /// The log it was read from, for messages.
    pub path: PathBuf,
    /// The scenario that produced it.
    pub scenario: Scenario,
    /// What was flown: one vehicle's state samples or a team's rows.
    pub flight: Flight,
}

/// What a log holds of the flight: a single vehicle's log has `/slung/state`, a team's
/// `/slung/team` (`docs/log-format.md`).
pub enum Flight {
    /// One vehicle's state samples.
    Vehicle(Vec<StateMessage>),
    /// A team's samples and logged clearances.
    Team(TeamFlight),
}

/// A team's logged samples, by column (`slung export --csv` of a team's log), and its logged
/// clearances (`/slung/clearance`: the nearest of any vehicle, cable and the load).
pub struct TeamFlight {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// The load's position, m, per sample.
    pub load: Positions,
    /// Every vehicle, in the team's order.
    pub vehicles: Vec<VehicleTrack>,
    /// The clearances, at the scene's rate.
    pub clearances: Vec<ClearanceMessage>,
}

/// World-frame positions, m, one per sample.
pub struct Positions {
    /// x, m.
    pub x: Vec<f64>,
    /// y, m.
    pub y: Vec<f64>,
    /// z (up), m.
    pub z: Vec<f64>,
}

/// One vehicle of a team, per sample.
pub struct VehicleTrack {
    /// Its name (the prefix of its columns).
    pub name: String,
    /// Its position.
    pub position: Positions,
    /// Roll (Z-Y-X), rad.
    pub roll: Vec<f64>,
    /// Pitch, rad.
    pub pitch: Vec<f64>,
    /// Its cable's tension, N.
    pub tension: Vec<f64>,
}

impl TeamFlight {
    /// Takes a team's rows apart into named columns; a vehicle's column that is missing, or a
    /// name slung would not write (it names a figure's file), is bad input naming the log.
    fn parse(path: &Path, rows: &TeamRows, clearances: Vec<ClearanceMessage>) -> Result<Self, BadInput> {
        let column = |name: &str| {
            rows.column(name)
                .ok_or_else(|| BadInput(format!("{}: the team's rows have no column `{name}`", path.display())))
        };
        let names = rows.names();
        if names.is_empty() {
            return Err(BadInput(format!("{}: the team's columns (metadata `team`) name no vehicle", path.display())));
        }
        let positions = |prefix: &str| -> Result<Positions, BadInput> {
            Ok(Positions {
                x: column(&format!("{prefix}_x"))?,
                y: column(&format!("{prefix}_y"))?,
                z: column(&format!("{prefix}_z"))?,
            })
        };
        let vehicles = names
            .iter()
            .map(|name| {
                if !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
                    return Err(BadInput(format!(
                        "{}: vehicle `{name}` in metadata `team`: a name is ASCII letters, digits, `_` or `-`",
                        path.display()
                    )));
                }
                Ok(VehicleTrack {
                    name: name.clone(),
                    position: positions(name)?,
                    roll: column(&format!("{name}_roll"))?,
                    pitch: column(&format!("{name}_pitch"))?,
                    tension: column(&format!("{name}_tension"))?,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { t: column("t")?, load: positions("load")?, vehicles, clearances })
    }
}

impl LoggedRun {
    /// Reads a log: its states (a team's rows and clearances) and the embedded scenario.
    pub fn read(path: &Path) -> Result<Self> {
        let log = crate::error::read_log(path)?;
        let toml = log.scenario_toml().map_err(BadInput::from)?.ok_or_else(|| {
            BadInput(format!("{}: the log does not embed its scenario (metadata `scenario`)", path.display()))
        })?;
        let scenario = Scenario::from_toml_named(&toml, &format!("{} (embedded scenario)", path.display()))
            .map_err(BadInput::from)?;
        let flight = match log.team_rows().map_err(BadInput::from)? {
            Some(rows) => {
                let clearances = log.clearances().map_err(BadInput::from)?;
                Flight::Team(TeamFlight::parse(path, &rows, clearances)?)
            }
            None => Flight::Vehicle(log.states().map_err(BadInput::from)?),
        };
        let label = path.file_stem().map_or("run".into(), |s| s.to_string_lossy().into_owned());
        Ok(Self { label, path: path.to_path_buf(), scenario, flight })
    }

    /// What the run was asked to fly: a team's load reference, or the vehicle's.
    fn reference(&self) -> &ReferenceSpec {
        self.scenario.team().map_or(self.scenario.reference(), TeamSpec::reference)
    }

    fn line(&self) -> Option<(nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)> {
        match self.reference() {
            ReferenceSpec::Mission(m) => Some((m.params().start, m.params().target)),
            ReferenceSpec::Hover(_) => None,
        }
    }

    /// The horizontal path compared between runs, (t, x, y): the vehicle's, or a team's load's.
    fn compared_path(&self) -> Vec<(f64, f64, f64)> {
        match &self.flight {
            Flight::Vehicle(states) => states.iter().map(|s| (s.t, s.x, s.y)).collect(),
            Flight::Team(team) => {
                team.t.iter().zip(&team.load.x).zip(&team.load.y).map(|((&t, &x), &y)| (t, x, y)).collect()
            }
        }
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

fn series(
    states: &[StateMessage],
    label: &str,
    color: RGBColor,
    dashed: bool,
    f: impl Fn(&StateMessage) -> f64,
) -> Series {
    (label.to_string(), color, dashed, states.iter().map(|s| (s.t, f(s))).collect())
}

/// Clearances (vehicle, load, cable) over time, m: one point per finite value (∞, no
/// obstacle in range, is not drawn).
type Clearances = [Vec<(f64, f64)>; 3];

fn push_finite(out: &mut Clearances, t: f64, values: [f64; 3]) {
    for (k, v) in values.into_iter().enumerate() {
        if v.is_finite() {
            out[k].push((t, v));
        }
    }
}

/// Clearances (vehicle, load, cable) at every state sample, m.
fn clearances(scenario: &Scenario, states: &[StateMessage], forest: &Forest) -> Clearances {
    let mut monitor = ClearanceMonitor::new(*scenario.bodies(), MONITOR_RANGE);
    let mut out = Clearances::default();
    for s in states {
        let (c, _) =
            monitor.clearances(forest, &Vector3::new(s.x, s.y, s.z), &Vector3::new(s.load_x, s.load_y, s.load_z));
        push_finite(&mut out, s.t, [c.vehicle, c.load, c.cable]);
    }
    out
}

/// A panel of the three clearances, each series named by `labels`.
fn clearance_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    name: &str,
    clear: &Clearances,
    labels: [&str; 3],
) -> Result<()> {
    time_panel(
        area,
        &format!("{name}: clearance to the nearest obstacle"),
        "clearance [m]",
        &[
            (labels[0].into(), VEHICLE, false, clear[0].clone()),
            (labels[1].into(), LOAD, false, clear[1].clone()),
            (labels[2].into(), PALETTE[2], false, clear[2].clone()),
        ],
    )
}

/// Writes the single-run figures into `dir` (a team's: [`plot_team`]); returns the files
/// written.
pub fn plot_run(run: &LoggedRun, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    match &run.flight {
        Flight::Vehicle(states) => plot_vehicle(run, states, dir),
        Flight::Team(team) => plot_team(run, team, dir),
    }
}

/// One vehicle's figures: top view, positions, load angles, speed/clearance/rotor forces, and
/// the cable's where it can go slack or meet a ground.
fn plot_vehicle(run: &LoggedRun, states: &[StateMessage], dir: &Path) -> Result<Vec<PathBuf>> {
    let forest = run.scenario.forest();
    let name = run.scenario.name();
    let mut files = Vec::new();
    let vehicle: Vec<(f64, f64)> = states.iter().map(|s| (s.x, s.y)).collect();
    let load: Vec<(f64, f64)> = states.iter().map(|s| (s.load_x, s.load_y)).collect();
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
                    series(states, "vehicle", VEHICLE, false, v),
                    series(states, "load", LOAD, false, l),
                    series(states, "reference", VEHICLE, true, r),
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
                series(states, "θc", VEHICLE, false, |s| s.load_theta.to_degrees()),
                series(states, "φc", LOAD, false, |s| s.load_phi.to_degrees()),
            ],
        )
    }));
    let clear = clearances(&run.scenario, states, forest);
    let direction = run.line().map(|(a, b)| (b - a).normalize());
    files.extend(both!(dir, "speed_clearance_forces", (960, 900), |root| {
        let panels = root.split_evenly((3, 1));
        let speed: Series = match direction {
            Some(d) => (
                "forward speed".into(),
                VEHICLE,
                false,
                states.iter().map(|s| (s.t, s.vx * d.x + s.vy * d.y)).collect(),
            ),
            None => (
                "speed".into(),
                VEHICLE,
                false,
                states.iter().map(|s| (s.t, (s.vx * s.vx + s.vy * s.vy).sqrt())).collect(),
            ),
        };
        let reference: Series = match direction {
            Some(d) => (
                "reference".into(),
                VEHICLE,
                true,
                states.iter().map(|s| (s.t, s.ref_vx * d.x + s.ref_vy * d.y)).collect(),
            ),
            None => ("reference".into(), VEHICLE, true, states.iter().map(|s| (s.t, 0.0)).collect()),
        };
        time_panel(&panels[0], &format!("{name}: forward speed"), "speed [m/s]", &[speed, reference])?;
        if clear.iter().all(Vec::is_empty) {
            time_panel(&panels[1], "no obstacle within 5 m", "clearance [m]", &[])?;
        } else {
            clearance_panel(&panels[1], name, &clear, ["vehicle", "load", "cable"])?;
        }
        time_panel(
            &panels[2],
            &format!("{name}: rotor forces"),
            "force [N]",
            &[
                series(states, "f1", PALETTE[0], false, |s| s.f1),
                series(states, "f2", PALETTE[1], false, |s| s.f2),
                series(states, "f3", PALETTE[2], false, |s| s.f3),
                series(states, "f4", PALETTE[3], false, |s| s.f4),
            ],
        )
    }));
    let params = run.scenario.params();
    if params.load.cable.can_go_slack() || params.ground.is_some() {
        files.extend(both!(dir, "cable", (960, 900), |root| cable_panels(&root, run, states)));
    }
    Ok(files)
}

/// Heights, vehicle-to-load distance against the cable length, and tension: where the cable
/// goes slack, jerks taut, and where the load lifts off and is set down.
fn cable_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    run: &LoggedRun,
    states: &[StateMessage],
) -> Result<()> {
    let name = run.scenario.name();
    let l = run.scenario.params().load.cable_length;
    let panels = root.split_evenly((3, 1));
    time_panel(
        &panels[0],
        &format!("{name}: heights"),
        "z [m]",
        &[series(states, "vehicle", VEHICLE, false, |s| s.z), series(states, "load", LOAD, false, |s| s.load_z)],
    )?;
    let distance =
        |s: &StateMessage| ((s.x - s.load_x).powi(2) + (s.y - s.load_y).powi(2) + (s.z - s.load_z).powi(2)).sqrt();
    time_panel(
        &panels[1],
        &format!("{name}: vehicle to load (slack below the cable length)"),
        "distance [m]",
        &[series(states, "distance", VEHICLE, false, distance), series(states, "cable length", LOAD, true, |_| l)],
    )?;
    time_panel(
        &panels[2],
        &format!("{name}: cable tension"),
        "tension [N]",
        &[series(states, "tension", VEHICLE, false, |s| s.tension)],
    )
}

/// A series of sampled values: `values` at the times `t`.
fn sampled(
    label: impl Into<String>,
    color: RGBColor,
    dashed: bool,
    t: &[f64],
    values: impl IntoIterator<Item = f64>,
) -> Series {
    (label.into(), color, dashed, t.iter().copied().zip(values).collect())
}

/// The horizontal path of `positions`, (x, y), m.
fn horizontal(positions: &Positions) -> Vec<(f64, f64)> {
    positions.x.iter().copied().zip(positions.y.iter().copied()).collect()
}

/// A team's figures: the top view with every vehicle's path and the load's, the heights, the
/// load against its scheduled reference, the vehicles' roll and pitch, the clearances (when an
/// obstacle came within range: none are drawn otherwise), and a figure of each cable's
/// tension, `tension_NAME`. A single vehicle's rotor forces, load angles and swing are not in
/// a team's log, and neither are their figures.
pub fn plot_team(run: &LoggedRun, team: &TeamFlight, dir: &Path) -> Result<Vec<PathBuf>> {
    let name = run.scenario.name();
    let color = |i: usize| TEAM[i % TEAM.len()];
    let mut paths: Vec<PathSeries> =
        team.vehicles.iter().enumerate().map(|(i, v)| (v.name.clone(), color(i), horizontal(&v.position))).collect();
    paths.push(("load".into(), LOAD, horizontal(&team.load)));
    let title = format!("{name}: top view");
    let obstacles = run.scenario.forest().obstacles();
    let mut files = both!(dir, "top_view", SIZE, |root| top_view(&root, &title, obstacles, run.line(), &paths));
    files.extend(both!(dir, "heights", SIZE, |root| {
        let mut s = vec![sampled("load", LOAD, false, &team.t, team.load.z.iter().copied())];
        s.extend(
            team.vehicles
                .iter()
                .enumerate()
                .map(|(i, v)| sampled(v.name.as_str(), color(i), false, &team.t, v.position.z.iter().copied())),
        );
        time_panel(&root, &format!("{name}: heights"), "z [m]", &s)
    }));
    files.extend(both!(dir, "load_tracking", (960, 900), |root| load_tracking(&root, run, team)));
    files.extend(both!(dir, "tilt", SIZE, |root| {
        let panels = root.split_evenly((2, 1));
        for (panel, what) in panels.iter().zip(["roll", "pitch"]) {
            let s: Vec<Series> = team
                .vehicles
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let angle = if what == "roll" { &v.roll } else { &v.pitch };
                    sampled(v.name.as_str(), color(i), false, &team.t, angle.iter().map(|a| a.to_degrees()))
                })
                .collect();
            time_panel(panel, &format!("{name}: {what}"), &format!("{what} [deg]"), &s)?;
        }
        Ok(())
    }));
    let mut clear = Clearances::default();
    for c in &team.clearances {
        push_finite(&mut clear, c.t, [c.vehicle, c.load, c.cable]);
    }
    if !clear.iter().all(Vec::is_empty) {
        let labels = ["nearest vehicle", "load", "nearest cable"];
        files.extend(both!(dir, "clearances", SIZE, |root| clearance_panel(&root, name, &clear, labels)));
    }
    for (i, v) in team.vehicles.iter().enumerate() {
        files.extend(both!(dir, format!("tension_{}", v.name), SIZE, |root| {
            time_panel(
                &root,
                &format!("{name}: cable tension of {}", v.name),
                "tension [N]",
                &[sampled(v.name.as_str(), color(i), false, &team.t, v.tension.iter().copied())],
            )
        }));
    }
    Ok(files)
}

/// The load against its scheduled reference (the mission's or the hover's as scheduled,
/// before avoidance bends it: a team's rows hold no reference): along the mission's line,
/// off it, and in height (x, y and z without a line).
fn load_tracking<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, run: &LoggedRun, team: &TeamFlight) -> Result<()> {
    let name = run.scenario.name();
    let reference = run.reference().as_reference();
    let scheduled: Vec<Vector3<f64>> = team.t.iter().map(|&t| reference.sample(t).position).collect();
    let line = run.line().filter(|(a, b)| (b - a).norm() > 0.0);
    let (origin, along) = line.map_or((Vector2::zeros(), Vector2::x()), |(a, b)| (a, (b - a).normalize()));
    let across = Vector2::new(-along.y, along.x);
    let frame = |x: f64, y: f64| {
        let d = Vector2::new(x, y) - origin;
        [d.dot(&along), d.dot(&across)]
    };
    let load: Vec<[f64; 2]> = team.load.x.iter().zip(&team.load.y).map(|(&x, &y)| frame(x, y)).collect();
    let wanted: Vec<[f64; 2]> = scheduled.iter().map(|p| frame(p.x, p.y)).collect();
    let axes = match line {
        Some(_) => [("along the line", "along the line [m]"), ("off the line", "off the line [m]")],
        None => [("x", "x [m]"), ("y", "y [m]")],
    };
    let panels = root.split_evenly((3, 1));
    for (k, (what, desc)) in axes.into_iter().enumerate() {
        time_panel(
            &panels[k],
            &format!("{name}: load {what}"),
            desc,
            &[
                sampled("load", LOAD, false, &team.t, load.iter().map(|p| p[k])),
                sampled("scheduled reference", VEHICLE, true, &team.t, wanted.iter().map(|p| p[k])),
            ],
        )?;
    }
    time_panel(
        &panels[2],
        &format!("{name}: load height"),
        "z [m]",
        &[
            sampled("load", LOAD, false, &team.t, team.load.z.iter().copied()),
            sampled("scheduled reference", VEHICLE, true, &team.t, scheduled.iter().map(|p| p.z)),
        ],
    )
}

/// Runs of one kind, as `compare` overlays them.
enum Overlaid<'a> {
    /// Single vehicles' state samples.
    Vehicles(Vec<&'a [StateMessage]>),
    /// Teams' samples.
    Teams(Vec<&'a TeamFlight>),
}

/// The runs' flights, all of one kind: a mix of teams' logs and single vehicles' is bad
/// input naming both kinds' files.
fn of_one_kind(runs: &[LoggedRun]) -> Result<Overlaid<'_>, BadInput> {
    let (mut vehicles, mut teams) = (Vec::new(), Vec::new());
    for run in runs {
        match &run.flight {
            Flight::Vehicle(states) => vehicles.push(states.as_slice()),
            Flight::Team(team) => teams.push(team),
        }
    }
    if teams.is_empty() {
        return Ok(Overlaid::Vehicles(vehicles));
    }
    if vehicles.is_empty() {
        return Ok(Overlaid::Teams(teams));
    }
    let files = |team: bool| {
        let named: Vec<String> = runs
            .iter()
            .filter(|r| matches!(r.flight, Flight::Team(_)) == team)
            .map(|r| r.path.display().to_string())
            .collect();
        named.join(", ")
    };
    Err(BadInput(format!(
        "cannot overlay a team's log and a single vehicle's: {} (a team's) and {} (a single vehicle's); \
         compare teams with teams, single vehicles with single vehicles",
        files(true),
        files(false)
    )))
}

/// Writes overlays of several runs into `dir`: top view, along-line position, and the swing
/// of single vehicles' runs or the cables' tensions of teams' (the load's path and position
/// for teams). With a `window` (x from, x to, m), the top view shows only that stretch, to see
/// a close pass. Runs must be all teams' or all single vehicles'.
pub fn plot_comparison(runs: &[LoggedRun], dir: &Path, window: Option<(f64, f64)>) -> Result<Vec<PathBuf>> {
    let overlaid = of_one_kind(runs)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let first = runs.first().context("nothing to compare")?;
    let forest = first.scenario.forest();
    let color = |i: usize| PALETTE[i % PALETTE.len()];
    let inside = |x: f64| window.is_none_or(|(from, to)| x >= from && x <= to);
    let compared: Vec<Vec<(f64, f64, f64)>> = runs.iter().map(LoggedRun::compared_path).collect();
    let paths: Vec<PathSeries> = runs
        .iter()
        .zip(&compared)
        .enumerate()
        .map(|(i, (r, path))| {
            (r.label.clone(), color(i), path.iter().filter(|p| inside(p.1)).map(|p| (p.1, p.2)).collect())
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
    let (paths_of, x_title) = match overlaid {
        Overlaid::Vehicles(_) => ("vehicle paths", "x against time"),
        Overlaid::Teams(_) => ("load paths", "load x against time"),
    };
    let title = match window {
        Some((from, to)) => format!("{paths_of}, x from {from} to {to} m"),
        None => paths_of.to_string(),
    };
    let mut files =
        both!(dir, "compare_top_view", SIZE, |root| top_view(&root, &title, forest.obstacles(), line, &paths));
    files.extend(both!(dir, "compare_x", SIZE, |root| {
        let s: Vec<Series> = runs
            .iter()
            .zip(&compared)
            .enumerate()
            .map(|(i, (r, path))| (r.label.clone(), color(i), false, path.iter().map(|p| (p.0, p.1)).collect()))
            .collect();
        time_panel(&root, x_title, "x [m]", &s)
    }));
    match overlaid {
        Overlaid::Vehicles(states) => files.extend(both!(dir, "compare_swing", SIZE, |root| {
            let s: Vec<Series> = runs
                .iter()
                .zip(&states)
                .enumerate()
                .map(|(i, (r, states))| series(states, &r.label, color(i), false, |s| s.swing.to_degrees()))
                .collect();
            time_panel(&root, "load swing", "swing [deg]", &s)
        })),
        Overlaid::Teams(teams) => {
            // A panel per place in the teams' order: the first vehicles' cables, then the second's, ...
            let places = teams.iter().map(|t| t.vehicles.len()).max().unwrap_or(1);
            let height = u32::try_from(300 * places).unwrap_or(u32::MAX).max(600);
            files.extend(both!(dir, "compare_tension", (960, height), |root| {
                for (k, panel) in root.split_evenly((places, 1)).iter().enumerate() {
                    let s: Vec<Series> = runs
                        .iter()
                        .zip(&teams)
                        .enumerate()
                        .filter_map(|(i, (r, team))| {
                            let v = team.vehicles.get(k)?;
                            let label = format!("{}: {}", r.label, v.name);
                            Some(sampled(label, color(i), false, &team.t, v.tension.iter().copied()))
                        })
                        .collect();
                    time_panel(panel, &format!("cable tension, vehicle {} of each team", k + 1), "tension [N]", &s)?;
                }
                Ok(())
            }));
        }
    }
    Ok(files)
}
