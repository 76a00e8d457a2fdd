//! `[[faults]]`: a cable that snaps, a rotor that fails, a gust, each at a time or a place,
//! for one vehicle and for a team, with what followed in the summary and the events; and the
//! located errors of a bad fault.

use std::ops::ControlFlow;

use slung::control::{StepRecord, Watch};
use slung::{Outcome, Scenario, Summary};

use crate::common::{fly, run_logged, scenario_path};

/// `name`'s text with `tables` at its end.
fn with_tables(name: &str, tables: &str) -> String {
    format!("{}\n{tables}\n", std::fs::read_to_string(scenario_path(name)).unwrap())
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml_named(text, "faults.toml").unwrap_or_else(|e| panic!("{e}"))
}

fn snap(told: bool) -> Summary {
    let tables = format!("[[faults]]\nkind = \"cable_snap\"\nvehicle = \"left\"\nat_x = 1.6\ntold = {told}\n");
    fly(&scenario(&with_tables("coop-three-line", &tables)))
}

/// coop-three-line's `left` cable snaps at mid-line (x = 1.6 m along the 3.2 m line): told, the
/// load-geometric law shares the load over the two left and delivers it; not told, the law
/// notices the cable gone at the second control tick after it reads 5 cm long (a few tenths of
/// a second) and does the same, the load straying farther meanwhile.
#[test]
fn a_told_team_carries_its_load_on_the_cables_left_after_one_snaps() {
    let told = snap(true);
    assert_eq!(told.outcome, Outcome::Delivered, "{:?}", told.reason);
    let fault = &told.faults.as_ref().unwrap()[0];
    assert_eq!((fault.kind.as_str(), fault.vehicle.as_deref()), ("cable_snap", Some("left")));
    // The load's centre reaches x = -1.6 + 1.6 m at about 9.5 s on coop-three-line's schedule.
    let struck = fault.struck_s.unwrap();
    assert!((9.0..10.0).contains(&struck), "struck at {struck} s");
    assert_eq!(fault.noticed_s, Some(struck));
    let team = told.team.as_ref().unwrap();
    let left = team.vehicles.iter().find(|v| v.name == "left").unwrap();
    assert!(left.slack_s > 10.0, "the snapped cable pulls no more: {} s without tension", left.slack_s);
    let excursion = fault.load_max_excursion_m.unwrap();
    assert!(excursion < 0.3, "{excursion} m");
    let untold = snap(false);
    assert_eq!(untold.outcome, Outcome::Delivered, "{:?}", untold.reason);
    let noticed = &untold.faults.as_ref().unwrap()[0];
    let delay = noticed.noticed_s.unwrap() - noticed.struck_s.unwrap();
    assert!((0.1..0.3).contains(&delay), "noticed {delay} s after the snap");
    assert_eq!(noticed.noticed_as.as_deref(), Some("cable_snap"));
    let strayed = noticed.load_max_excursion_m.unwrap();
    assert!(strayed > excursion + 0.05, "the load strays {strayed} m before the notice, {excursion} m told");
}

/// fault-vehicle-loss: four vehicles, `left`'s rotors stop at mid-line. Told, the law lets go of
/// its cable and the three left deliver, 0.5 m and more apart, the stopped vehicle falling to
/// the ground (its fall no contact of the run: the fault's, in its summary). Not told, the law
/// notices it falling a few ticks later and does the same. Holding on to it instead, the team
/// would be jerked together when its cable straightened below the load (measured: vehicles
/// touching 0.64 s after the stop).
#[test]
fn a_team_that_loses_a_vehicle_lets_its_cable_go_and_delivers_on_three() {
    let told = fly(&Scenario::from_path(scenario_path("fault-vehicle-loss")).unwrap());
    assert_eq!(told.outcome, Outcome::Delivered, "{:?}", told.reason);
    let closest = told.team.as_ref().unwrap().min_vehicle_distance_m.unwrap();
    assert!(closest >= 0.5, "vehicles {closest} m apart");
    let fault = &told.faults.as_ref().unwrap()[0];
    assert_eq!((fault.kind.as_str(), fault.vehicle.as_deref()), ("vehicle_stop", Some("left")));
    let struck = fault.struck_s.unwrap();
    let down = fault.vehicle_down_s.unwrap() - struck;
    // Free fall from 2.06 m, the vehicle's sphere 0.26 m: √(2 · 1.8 / g) = 0.61 s.
    assert!((0.55..0.7).contains(&down), "`left` reaches the ground {down} s after the stop");
    let text =
        std::fs::read_to_string(scenario_path("fault-vehicle-loss")).unwrap().replace("told = true", "told = false");
    let untold = fly(&scenario(&text));
    assert_eq!(untold.outcome, Outcome::Delivered, "{:?}", untold.reason);
    let noticed = &untold.faults.as_ref().unwrap()[0];
    let delay = noticed.noticed_s.unwrap() - noticed.struck_s.unwrap();
    assert!((0.15..0.35).contains(&delay), "noticed {delay} s after the stop");
    assert_eq!(noticed.noticed_as.as_deref(), Some("vehicle_stop"));
}

/// fault-rotor-team: `left`'s rotor 2 keeps 40% at mid-line. Told, the law gives `left` up (its
/// rotor cannot give 1.2 times a quarter of its hover thrust with its share): its cable is let
/// go, it falls clear to the ground about 0.6 s later, and the two left deliver. Not told,
/// nothing notices a weak rotor: the sagging vehicle's rigid cable would push, and the run
/// ends diverged.
#[test]
fn a_team_gives_up_a_vehicle_whose_rotor_cannot_carry_its_share() {
    let told = fly(&Scenario::from_path(scenario_path("fault-rotor-team")).unwrap());
    assert_eq!(told.outcome, Outcome::Delivered, "{:?}", told.reason);
    let fault = &told.faults.as_ref().unwrap()[0];
    let down = fault.vehicle_down_s.unwrap() - fault.struck_s.unwrap();
    assert!((0.5..0.8).contains(&down), "`left` reaches the ground {down} s after the fault");
    let text =
        std::fs::read_to_string(scenario_path("fault-rotor-team")).unwrap().replace("told = true", "told = false");
    let untold = fly(&scenario(&text));
    assert_eq!(untold.outcome, Outcome::Diverged, "{:?}", untold.reason);
    assert_eq!(untold.faults.as_ref().unwrap()[0].noticed_s, None);
}

/// paper-exp3's vehicle, rotor 2 left with 40% of its limit at 6 s. Told, its mixer gives up
/// yaw (the forces moved along (1, −1, 1, −1) only): every command keeps the weak rotor within
/// its limit, and the vehicle holds its height to 1 cm for two seconds while it starts to spin.
/// Not told, its commands clipped at the weak rotor cost thrust and it sinks a metre.
#[test]
fn a_vehicle_told_of_a_weak_rotor_gives_up_yaw_and_holds_its_height() {
    let lowest_after = |told: bool| {
        let text = with_tables(
            "paper-exp3",
            &format!("[[faults]]\nkind = \"rotor\"\nrotor = 2\nforce_factor = 0.4\nat_s = 6.0\ntold = {told}\n"),
        );
        let faulty = scenario(&text);
        let limit = 0.4 * faulty.params().vehicle.rotor_force_max;
        let (mut lowest, mut most_asked, mut spin) = (f64::INFINITY, 0.0_f64, 0.0_f64);
        let mut watch = Watch(|r: &StepRecord<'_>| {
            if (6.0..=8.0).contains(&r.time) {
                lowest = lowest.min(r.vehicles[0].position.z);
                most_asked = most_asked.max(r.controls[0].rotor_forces.0[2]);
                spin = spin.max(r.vehicles[0].angular_velocity_body.z.abs());
            }
            ControlFlow::Continue(())
        });
        faulty.simulation().observer(&mut watch).run().unwrap();
        (lowest, most_asked / limit, spin)
    };
    let (told_lowest, told_asked, told_spin) = lowest_after(true);
    assert!(told_lowest > 1.49, "told, the vehicle holds 1.5 m: down to {told_lowest} m");
    assert!(told_asked <= 1.0 + 1e-12, "the weak rotor asked {told_asked} times its limit");
    assert!(told_spin > 1.0, "yaw given up, it spins: {told_spin} rad/s");
    let (untold_lowest, untold_asked, _) = lowest_after(false);
    assert!(untold_lowest < 0.6, "not told, it sinks to {untold_lowest} m");
    assert!(untold_asked > 1.2, "not told, its commands ask {untold_asked} times the weak rotor's limit");
}

/// A rotor at 40% of its limit from 6 s: its applied force never passes 0.4 f_max from then
/// on and is held there (the hover needs more), the other rotors untouched by the limit;
/// the fault and its notice are events of the log at 6 s.
#[test]
fn a_failed_rotor_gives_no_more_than_what_is_left_of_its_limit() {
    let text = with_tables("paper-exp3", "[[faults]]\nkind = \"rotor\"\nrotor = 2\nforce_factor = 0.4\nat_s = 6.0\n");
    let faulty = scenario(&text);
    let limit = 0.4 * faulty.params().vehicle.rotor_force_max;
    let (mut over, mut at_limit, mut before) = (0.0_f64, 0usize, 0.0_f64);
    let mut watch = Watch(|r: &StepRecord<'_>| {
        let f = r.applied_rotor_forces[0].0;
        if r.time >= 6.0 {
            over = over.max(f[2] - limit);
            at_limit += usize::from((f[2] - limit).abs() < 1e-12);
        } else {
            before = before.max(f[2]);
        }
        ControlFlow::Continue(())
    });
    let summary = faulty.simulation().observer(&mut watch).run().unwrap();
    assert!(before > limit, "the limit bites: {before} N before the fault, {limit} N after");
    assert!(over <= 0.0, "rotor 2 gave {over} N more than its limit");
    assert!(at_limit > 100, "held at its limit for {at_limit} steps");
    let fault = &summary.faults.as_ref().unwrap()[0];
    assert_eq!((fault.kind.as_str(), fault.rotor, fault.struck_s), ("rotor", Some(2), Some(6.0)));
    assert!(fault.vehicle_peak_tilt_deg.unwrap() > 10.0, "no response yet: it tilts {:?}", fault.vehicle_peak_tilt_deg);
    let (_, log) = run_logged(&faulty);
    let events: Vec<serde_json::Value> = crate::common::messages_on(&log, "/slung/events");
    let names: Vec<(&str, f64)> =
        events.iter().map(|e| (e["event"].as_str().unwrap(), e["t"].as_f64().unwrap())).collect();
    assert!(names.contains(&("rotor_failure", 6.0)) && names.contains(&("fault_noticed", 6.0)), "{names:?}");
}

/// A 6 m/s side gust for 2 s at x = 12 m of forest.toml's line, on a vehicle with drag: it
/// blows the vehicle off the line while it lasts, and stops (the vehicle comes back and
/// delivers); with no drag anywhere it is refused.
#[test]
fn a_gust_blows_while_it_lasts_and_needs_drag() {
    let gust = "[[faults]]\nkind = \"gust\"\nspeed = 6.0\ndirection_deg = 90.0\nduration_s = 2.0\nat_x = 12.0\n";
    let text = with_tables("forest", &format!("[vehicle]\ndrag_area = 0.05\n{gust}"));
    let calm = fly(&scenario(&text.replace("speed = 6.0", "speed = 0.0")));
    let gusty = fly(&scenario(&text));
    assert_eq!(gusty.outcome, Outcome::Delivered, "{:?}", gusty.reason);
    let (blown, still) = (gusty.mission.max_deviation_left.unwrap(), calm.mission.max_deviation_left.unwrap());
    assert!(blown > still + 1.0, "blown {blown} m left, {still} m in calm air");
    assert!(blown < 5.0, "the gust ended: {blown} m");
    let error = Scenario::from_toml_named(&with_tables("forest", gust), "gust.toml").unwrap_err().to_string();
    assert!(error.contains("faults[0].kind") && error.contains("drag"), "{error}");
}

/// Each bad fault is a located error at its key, saying why.
#[test]
fn a_bad_fault_is_a_located_error_at_its_key() {
    let cases = [
        ("paper-exp3", "kind = \"wing\"\nat_s = 1.0", "faults[0].kind", "unknown fault"),
        ("paper-exp3", "kind = \"rotor\"\nrotor = 4\nforce_factor = 0.5\nat_s = 1.0", "faults[0].rotor", "0-3"),
        (
            "paper-exp3",
            "kind = \"rotor\"\nrotor = 1\nforce_factor = 1.5\nat_s = 1.0",
            "faults[0].force_factor",
            "[0, 1]",
        ),
        ("paper-exp3", "kind = \"vehicle_stop\"\nvehicle = \"a\"\nat_s = 1.0", "faults[0].vehicle", "names no vehicle"),
        ("paper-exp3", "kind = \"cable_snap\"\nat_s = 1.0\nat_x = 1.0", "faults[0].at_x", "not both"),
        ("paper-exp3", "kind = \"cable_snap\"", "faults[0].at_s", "a time (at_s) or a place"),
        ("paper-exp3", "kind = \"cable_snap\"\nat_x = 99.0", "faults[0].at_x", "along the mission's line"),
        ("paper-exp3", "kind = \"cable_snap\"\nrotor = 1\nat_s = 1.0", "faults[0].rotor", "only a rotor fault"),
        ("coop-three-line", "kind = \"cable_snap\"\nat_s = 1.0", "faults[0].vehicle", "names its vehicle"),
        (
            "coop-three-line",
            "kind = \"cable_snap\"\nvehicle = \"middle\"\nat_s = 1.0",
            "faults[0].vehicle",
            "ahead, left, right",
        ),
    ];
    for (base, table, key, why) in cases {
        let text = with_tables(base, &format!("[[faults]]\n{table}\n"));
        let error = Scenario::from_toml_named(&text, "bad.toml").map(|_| ()).unwrap_err().to_string();
        assert!(error.starts_with("bad.toml:") && error.contains(key) && error.contains(why), "{table}: {error}");
    }
}

/// A batch draws a fault's vehicle and place per run, as any other key: fault-snap's snapping
/// cable and where along the line it snaps.
#[test]
fn a_batch_draws_each_runs_fault() {
    use slung::control::{FaultKind, FaultTrigger};
    let dir = crate::common::temp_dir();
    let spec = dir.path().join("faults.toml");
    let base = scenario_path("fault-snap");
    std::fs::write(
        &spec,
        format!(
            "base = {base:?}\nseed = 3\nruns_per_point = 8\n[random]\n\"faults[0].vehicle\" = {{ choice = [\"ahead\", \"left\", \"right\"] }}\n\"faults[0].at_x\" = {{ uniform = [0.5, 2.5] }}\n"
        ),
    )
    .unwrap();
    let batch = slung::sim::Batch::load(&spec).unwrap_or_else(|e| panic!("{e}"));
    let mut vehicles = std::collections::BTreeSet::new();
    for index in 0..batch.len() {
        let scenario = batch.scenario(index).2.unwrap_or_else(|e| panic!("run {index}: {e}"));
        let fault = scenario.faults()[0];
        let FaultKind::CableSnap { vehicle } = fault.kind else { panic!("{fault:?}") };
        let FaultTrigger::Along { distance, .. } = fault.trigger else { panic!("{fault:?}") };
        assert!((0.5..=2.5).contains(&distance), "{distance} m");
        vehicles.insert(vehicle);
    }
    assert!(vehicles.len() >= 2, "every run drew the same vehicle: {vehicles:?}");
}

/// The random-faults study (studies/faults-random.toml and faults-random-rotor.toml: 50
/// vehicle stops and 50 rotors left with 0–60%, on a drawn vehicle at a drawn place, four
/// vehicles through seeded 400/ha forests): told, 98 of the 100 are delivered (the one each
/// that is not waits at a gap its formation does not pass, before the fault's place); not
/// told, the stops are noticed and 49 of 50 delivered, the rotors are not and 2 of 50 are.
/// CI re-flies the first two runs of each study's told point and compares the committed rows.
#[test]
fn the_random_faults_study_delivers_98_of_100_told() {
    let root = crate::common::root();
    let mut delivered = std::collections::BTreeMap::<String, usize>::new();
    for study in ["faults-random", "faults-random-rotor"] {
        let batch = slung::sim::Batch::load(&root.join(format!("studies/{study}.toml"))).unwrap();
        let text = std::fs::read_to_string(root.join(format!("studies/results/{study}/runs.csv"))).unwrap();
        let rows: Vec<&str> = text.lines().skip(1).collect();
        assert_eq!(rows.len(), batch.len());
        for index in [0, 1] {
            let row = batch.run_one(index, None);
            assert_eq!(slung_cli::batch::csv_line(&row), rows[index], "{study} run {index}");
        }
        for line in &rows {
            let told = if line.contains("told=true") { "told" } else { "untold" };
            *delivered.entry(told.into()).or_default() += usize::from(line.contains(",delivered,"));
        }
    }
    assert_eq!(delivered["told"], 98, "{delivered:?}");
    assert_eq!(delivered["untold"], 51, "{delivered:?}");
}
