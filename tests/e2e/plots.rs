//! `slung plot` and `slung compare` write the figures, as SVG and PNG.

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
    let kinds: Vec<&str> = events.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
    assert_eq!(kinds, ["vehicle_lift_off", "jerk", "load_lift_off", "load_touch_down", "slack"], "{events}");
}
