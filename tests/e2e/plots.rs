//! `slung plot` and `slung compare` write the figures, as SVG and PNG: a single vehicle's and
//! a team's, each drawing what its log holds (every series read back from the SVG and checked
//! against the logged samples).

use std::path::Path;

use slung::sim::LogFile;

use crate::common::{files_in, scenario_path, slung, temp_dir};

#[test]
fn plot_and_compare_write_svg_and_png_figures() {
    let dir = temp_dir();
    let d = dir.path();
    for name in ["paper-exp2", "paper-exp3"] {
        let out = slung(d, &["run", scenario_path(name).to_str().unwrap(), "-o", &format!("{name}.mcap"), "-q"]);
        assert!(out.status.success());
    }
    let out = slung(d, &["plot", "paper-exp3.mcap", "-o", "figures"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected: Vec<String> = ["load_angles", "positions", "speed_clearance_forces", "top_view"]
        .iter()
        .flat_map(|n| [format!("{n}.png"), format!("{n}.svg")])
        .collect();
    assert_eq!(files_in(&d.join("figures")), expected);
    let png = std::fs::read(d.join("figures/top_view.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(d.join("figures/top_view.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("x [m]") && svg.contains("desired line"));
    // The vehicle's path, then the load's, each the logged one.
    let states = LogFile::open(d.join("paper-exp3.mcap")).unwrap().states().unwrap();
    let lines = series_in(&svg);
    assert_eq!(lines.iter().map(|l| l.stroke.as_str()).collect::<Vec<_>>(), [BLUE, RED]);
    let axes = axes_in(&svg);
    let of = |f: fn(&slung::sim::StateMessage) -> f64| states.iter().map(f).collect::<Vec<_>>();
    assert_draws(&lines[0], &axes, &of(|s| s.x), &of(|s| s.y), "vehicle");
    assert_draws(&lines[1], &axes, &of(|s| s.load_x), &of(|s| s.load_y), "load");
    let out = slung(d, &["compare", "paper-exp2.mcap", "paper-exp3.mcap", "-o", "cmp"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(files_in(&d.join("cmp")).len(), 6);
    let svg = std::fs::read_to_string(d.join("cmp/compare_x.svg")).unwrap();
    assert!(svg.contains("paper-exp2") && svg.contains("paper-exp3"), "legends name the runs");
    // A window shows one stretch of the top view; a window that is not FROM < TO is refused.
    let out = slung(d, &["compare", "paper-exp2.mcap", "paper-exp3.mcap", "-o", "near", "--window", "0.5,1.5"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let svg = std::fs::read_to_string(d.join("near/compare_top_view.svg")).unwrap();
    assert!(svg.contains("x from 0.5 to 1.5 m"), "the title names the window");
    let out = slung(d, &["compare", "paper-exp2.mcap", "-o", "bad", "--window", "2,1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("FROM < TO"));
}

#[test]
fn a_run_with_a_slack_cable_gets_the_cable_figure_and_its_events_export() {
    let dir = temp_dir();
    let d = dir.path();
    let scenario = scenario_path("ground-take-off-set-down");
    assert!(slung(d, &["run", scenario.to_str().unwrap(), "-o", "g.mcap", "-q"]).status.success());
    let out = slung(d, &["plot", "g.mcap", "-o", "figures"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let svg = std::fs::read_to_string(d.join("figures/cable.svg")).unwrap();
    assert!(svg.contains("cable tension") && svg.contains("cable length"));
    let out = slung(d, &["export", "g.mcap", "--csv", "g.csv", "--events", "events.csv"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let events = std::fs::read_to_string(d.join("events.csv")).unwrap();
    assert_eq!(events.lines().next(), Some("t,event,impulse,closing_speed"), "a single vehicle's: no vehicle column");
    let kinds: Vec<&str> = events.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
    assert_eq!(kinds, ["vehicle_lift_off", "jerk", "load_lift_off", "load_touch_down", "slack"], "{events}");
}

/// A line of an SVG figure: its stroke colour and its points, px (y down).
struct Polyline {
    stroke: String,
    points: Vec<(f64, f64)>,
}

/// The value of attribute `name` in an element's opening tag.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let start = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    tag[start..].split('"').next()
}

/// The data series of (a part of) an SVG figure: its lines drawn 2 px wide with more points
/// than a legend's two.
fn series_in(svg: &str) -> Vec<Polyline> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|element| {
            let tag = &element[..element.find("/>")?];
            let points: Vec<(f64, f64)> = attribute(tag, "points")?
                .split_whitespace()
                .map(|p| p.split_once(',').map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap())).unwrap())
                .collect();
            let stroke = attribute(tag, "stroke")?.to_string();
            (attribute(tag, "stroke-width") == Some("2") && points.len() > 2).then_some(Polyline { stroke, points })
        })
        .collect()
}

/// One axis of a chart: value = `scale` × px + `offset`, fitted to its numbered tick labels.
struct Axis {
    scale: f64,
    offset: f64,
}

impl Axis {
    /// Least squares through (px, value) pairs.
    fn fit(ticks: &[(f64, f64)]) -> Self {
        assert!(ticks.len() >= 2, "an axis has at least two numbered ticks: {ticks:?}");
        let n = ticks.len() as f64;
        let (mp, mv) = (ticks.iter().map(|t| t.0).sum::<f64>() / n, ticks.iter().map(|t| t.1).sum::<f64>() / n);
        let spp: f64 = ticks.iter().map(|t| (t.0 - mp) * (t.0 - mp)).sum();
        let spv: f64 = ticks.iter().map(|t| (t.0 - mp) * (t.1 - mv)).sum();
        let scale = spv / spp;
        Self { scale, offset: mv - scale * mp }
    }

    fn value(&self, px: f64) -> f64 {
        self.scale * px + self.offset
    }

    /// What one pixel is worth on this axis.
    fn pixel(&self) -> f64 {
        self.scale.abs()
    }
}

/// The x and y axes of one chart, from its tick labels: the y axis's are anchored at their
/// end, the x axis's at their middle (captions and axis names are not numbers).
fn axes_in(svg: &str) -> (Axis, Axis) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for element in svg.split("<text").skip(1) {
        let Some((tag, rest)) = element.split_once('>') else { continue };
        let Ok(value) = rest.split("</text>").next().unwrap().trim().parse::<f64>() else { continue };
        let at = |name: &str| attribute(tag, name).unwrap().parse::<f64>().unwrap();
        match attribute(tag, "text-anchor") {
            Some("end") => y.push((at("y"), value)),
            Some("middle") => x.push((at("x"), value)),
            _ => {}
        }
    }
    (Axis::fit(&x), Axis::fit(&y))
}

/// `line` draws the samples (`xs[i]`, `ys[i]`), every one of them in order, each within 1.5 px
/// on both axes (points and ticks are whole pixels).
fn assert_draws(line: &Polyline, (x, y): &(Axis, Axis), xs: &[f64], ys: &[f64], what: &str) {
    assert_eq!(line.points.len(), xs.len(), "{what}: a point per sample");
    for (i, (&(px, py), (&u, &v))) in line.points.iter().zip(xs.iter().zip(ys)).enumerate() {
        let (du, dv) = ((x.value(px) - u).abs(), (y.value(py) - v).abs());
        assert!(
            du <= 1.5 * x.pixel() && dv <= 1.5 * y.pixel(),
            "{what}: sample {i} ({u}, {v}) is drawn at ({}, {})",
            x.value(px),
            y.value(py)
        );
    }
}

/// The parts of a figure of several charts, one per chart, each starting at its caption's text
/// (which holds `caption`).
fn charts<'a>(svg: &'a str, caption: &str) -> Vec<&'a str> {
    svg.split(caption).skip(1).collect()
}

/// The figures `names` as `slung plot` and `compare` write them: an SVG and a PNG each, sorted.
fn figures(names: &[&str]) -> Vec<String> {
    let mut files: Vec<String> = names.iter().flat_map(|n| [format!("{n}.png"), format!("{n}.svg")]).collect();
    files.sort();
    files
}

/// A team's logged rows, by column name.
fn team_columns(log: &Path) -> impl Fn(&str) -> Vec<f64> + use<> {
    let rows = LogFile::open(log).unwrap().team_rows().unwrap().expect("a team's log");
    move |name| rows.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

const BLUE: &str = "#1F77B4";
const GREEN: &str = "#2CA02C";
const RED: &str = "#D62728";

/// `slung plot` of a team's log (coop-two-exp3: two vehicles through experiment 3's four
/// obstacles) writes the team's figures, and no single-vehicle figure it has no data for.
/// Each series read back from the SVG is the logged one, sample by sample within 1.5 px: the
/// top view draws both vehicles' paths and the load's (over the flown range, the load from
/// the start to the target) and the four obstacles; the heights the load and both vehicles;
/// each cable's tension its own figure; the clearances the logged ones; tilt each vehicle's
/// roll and pitch; the load's tracking its progress along the line, its distance off it and
/// its height.
#[test]
fn a_teams_plot_draws_every_vehicles_path_the_loads_and_each_cables_tension() {
    let dir = temp_dir();
    let d = dir.path();
    let out = slung(d, &["run", scenario_path("coop-two-exp3").to_str().unwrap(), "-o", "team.mcap", "-q"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = slung(d, &["plot", "team.mcap", "-o", "figures"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected = ["clearances", "heights", "load_tracking", "tension_back", "tension_front", "tilt", "top_view"];
    assert_eq!(files_in(&d.join("figures")), figures(&expected));
    let column = team_columns(&d.join("team.mcap"));
    let read = |name: &str| std::fs::read_to_string(d.join("figures").join(name)).unwrap();
    let t = column("t");

    let svg = read("top_view.svg");
    let lines = series_in(&svg);
    let strokes: Vec<&str> = lines.iter().map(|l| l.stroke.as_str()).collect();
    assert_eq!(strokes, [BLUE, GREEN, RED], "front, back, then the load");
    let axes = axes_in(&svg);
    for (line, who) in lines.iter().zip(["front", "back", "load"]) {
        assert_draws(line, &axes, &column(&format!("{who}_x")), &column(&format!("{who}_y")), who);
    }
    let load_x = column("load_x");
    let (first, last) = (load_x[0], load_x.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    assert!(
        (first + 1.6).abs() < 0.01 && (last - 1.6).abs() < 0.05,
        "the load flew from -1.6 to 1.6 m: {first} to {last}"
    );
    assert_eq!(svg.matches("<polygon").count(), 4, "the four obstacles");
    assert!(svg.contains("desired line") && svg.contains("coop-two-exp3: top view"));

    let svg = read("heights.svg");
    let lines = series_in(&svg);
    assert_eq!(lines.iter().map(|l| l.stroke.as_str()).collect::<Vec<_>>(), [RED, BLUE, GREEN]);
    let axes = axes_in(&svg);
    for (line, who) in lines.iter().zip(["load", "front", "back"]) {
        assert_draws(line, &axes, &t, &column(&format!("{who}_z")), who);
    }

    for (who, stroke) in [("front", BLUE), ("back", GREEN)] {
        let svg = read(&format!("tension_{who}.svg"));
        assert!(svg.contains(&format!("cable tension of {who}")), "{who}");
        let lines = series_in(&svg);
        assert_eq!(lines.len(), 1, "{who}: one cable");
        assert_eq!(lines[0].stroke, stroke);
        assert_draws(&lines[0], &axes_in(&svg), &t, &column(&format!("{who}_tension")), who);
    }

    let clearances = LogFile::open(d.join("team.mcap")).unwrap().clearances().unwrap();
    assert!(clearances.iter().all(|c| c.vehicle.is_finite() && c.load.is_finite() && c.cable.is_finite()));
    let svg = read("clearances.svg");
    let (lines, axes) = (series_in(&svg), axes_in(&svg));
    assert_eq!(lines.len(), 3);
    let times: Vec<f64> = clearances.iter().map(|c| c.t).collect();
    for (line, (who, of)) in lines.iter().zip([
        ("nearest vehicle", (|c| c.vehicle) as fn(&slung::sim::log::clearance::ClearanceMessage) -> f64),
        ("load", |c| c.load),
        ("nearest cable", |c| c.cable),
    ]) {
        assert!(svg.contains(who));
        assert_draws(line, &axes, &times, &clearances.iter().map(of).collect::<Vec<_>>(), who);
    }

    let svg = read("tilt.svg");
    for (chart, angle) in charts(&svg, "coop-two-exp3: ").into_iter().zip(["roll", "pitch"]) {
        let lines = series_in(chart);
        assert_eq!(lines.len(), 2, "{angle}: both vehicles");
        let axes = axes_in(chart);
        for (line, who) in lines.iter().zip(["front", "back"]) {
            let degrees: Vec<f64> = column(&format!("{who}_{angle}")).iter().map(|a| a.to_degrees()).collect();
            assert_draws(line, &axes, &t, &degrees, &format!("{who} {angle}"));
        }
    }

    // The line runs from (-1.6, 0) to (1.6, 0): along it is x + 1.6, off it y.
    let svg = read("load_tracking.svg");
    let along: Vec<f64> = load_x.iter().map(|x| x + 1.6).collect();
    let tracked = [("along the line", along), ("off the line", column("load_y")), ("height", column("load_z"))];
    let parts = charts(&svg, "coop-two-exp3: load ");
    assert_eq!(parts.len(), 3);
    for (chart, (what, values)) in parts.into_iter().zip(tracked) {
        assert!(chart.starts_with(what), "{what}");
        let lines = series_in(chart);
        assert_eq!(lines.len(), 1, "{what}: the load (the reference is dashed)");
        assert_draws(&lines[0], &axes_in(chart), &t, &values, what);
    }
    assert!(svg.contains("scheduled reference"));
}

/// `slung compare` of two teams' logs (coop-two-exp3 and coop-three-line) overlays their
/// load paths in the top view, their load's x, and each cable's tension, a chart per place
/// in the teams' order (the first vehicles', the second's, the third's); each series is the
/// logged one within 1.5 px. A team that met no obstacle within range gets no clearance
/// figure. A team's log and a single vehicle's are not compared: bad input (exit 2) naming
/// both files, and nothing written.
#[test]
fn compare_overlays_teams_and_refuses_a_team_beside_a_single_vehicle() {
    let dir = temp_dir();
    let d = dir.path();
    for (name, log) in [("coop-two-exp3", "two.mcap"), ("coop-three-line", "three.mcap"), ("paper-exp1", "one.mcap")] {
        let out = slung(d, &["run", scenario_path(name).to_str().unwrap(), "-o", log, "-q"]);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    }
    let out = slung(d, &["plot", "three.mcap", "-o", "three"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let expected = ["heights", "load_tracking", "tension_ahead", "tension_left", "tension_right", "tilt", "top_view"];
    assert_eq!(files_in(&d.join("three")), figures(&expected), "no obstacle within 5 m: no clearance figure");

    let out = slung(d, &["compare", "two.mcap", "three.mcap", "-o", "cmp"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(files_in(&d.join("cmp")), figures(&["compare_tension", "compare_top_view", "compare_x"]));
    let (two, three) = (team_columns(&d.join("two.mcap")), team_columns(&d.join("three.mcap")));
    let svg = std::fs::read_to_string(d.join("cmp/compare_top_view.svg")).unwrap();
    assert!(svg.contains("load paths"));
    let lines = series_in(&svg);
    assert_eq!(lines.iter().map(|l| l.stroke.as_str()).collect::<Vec<_>>(), [BLUE, RED], "a load path per run");
    let axes = axes_in(&svg);
    assert_draws(&lines[0], &axes, &two("load_x"), &two("load_y"), "two's load");
    assert_draws(&lines[1], &axes, &three("load_x"), &three("load_y"), "three's load");

    let svg = std::fs::read_to_string(d.join("cmp/compare_tension.svg")).unwrap();
    let places = [
        vec![("two", "front"), ("three", "ahead")],
        vec![("two", "back"), ("three", "left")],
        vec![("three", "right")],
    ];
    let parts = charts(&svg, "cable tension, vehicle ");
    assert_eq!(parts.len(), 3, "a chart per place in the largest team");
    for (chart, cables) in parts.into_iter().zip(places) {
        let lines = series_in(chart);
        assert_eq!(lines.len(), cables.len(), "{cables:?}");
        let axes = axes_in(chart);
        for (line, (run, who)) in lines.iter().zip(cables) {
            assert!(chart.contains(&format!("{run}: {who}")), "the legend names {run}: {who}");
            let columns = if run == "two" { &two } else { &three };
            assert_draws(line, &axes, &columns("t"), &columns(&format!("{who}_tension")), who);
        }
    }

    for logs in [["two.mcap", "one.mcap"], ["one.mcap", "three.mcap"]] {
        let out = slung(d, &["compare", logs[0], logs[1], "-o", "mixed"]);
        assert_eq!(out.status.code(), Some(2), "{logs:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(logs.iter().all(|l| stderr.contains(l)) && stderr.contains("a team's log"), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!d.join("mixed").exists(), "nothing written");
    }
}

/// A team's JSON log (`log.encoding = "json"`) exports the same CSV and draws the same figures,
/// byte for byte, as its protobuf log: the encoding changes nothing a reader sees.
#[test]
fn a_teams_json_log_exports_and_plots_as_its_protobuf_log() {
    let dir = temp_dir();
    let d = dir.path();
    let scenario = scenario_path("coop-two-exp3");
    for (log, set) in [("protobuf", "log.encoding=\"protobuf\""), ("json", "log.encoding=\"json\"")] {
        let mcap = format!("{log}.mcap");
        let out = slung(d, &["run", scenario.to_str().unwrap(), "-o", &mcap, "-q", "--set", set]);
        assert!(out.status.success(), "{log}: {}", String::from_utf8_lossy(&out.stderr));
        let out = slung(d, &["export", &mcap, "--csv", &format!("{log}.csv")]);
        assert!(out.status.success(), "{log}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(slung(d, &["plot", &mcap, "-o", log]).status.success(), "{log}");
    }
    let read = |name: &str| std::fs::read(d.join(name)).unwrap();
    assert_ne!(read("protobuf.mcap"), read("json.mcap"), "two encodings");
    assert_eq!(read("protobuf.csv"), read("json.csv"));
    let figures = files_in(&d.join("protobuf"));
    assert_eq!(files_in(&d.join("json")), figures);
    assert_eq!(figures.len(), 14);
    for name in figures.iter().filter(|n| n.ends_with(".svg")) {
        assert!(read(&format!("protobuf/{name}")) == read(&format!("json/{name}")), "{name}");
    }
}
