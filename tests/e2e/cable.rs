//! The slack-capable cable and the ground through the whole stack: lift-off at take-off,
//! set-down at delivery, the logged events, and no change at all while the cable stays taut.

use slung::Scenario;
use slung::control::Reference;
use slung::sim::log::recorder::EVENT_TOPIC;
use slung::sim::run::events::{EventKind, EventMessage};
use slung::sim::scenario::ReferenceSpec;
use slung::{Outcome, Summary};

use crate::common::{fly, load, load_edited, messages_on, replace, run_logged, trajectory};

const GROUND: &str = "ground-take-off-set-down";

/// Runs with a log; returns the summary, the logged events and the number of event channels.
fn fly_logged(scenario: &Scenario) -> (Summary, Vec<EventMessage>, usize) {
    let (summary, bytes) = run_logged(scenario);
    let summary_of_file = mcap::Summary::read(&bytes).unwrap().unwrap();
    let event_channels = summary_of_file.channels.values().filter(|c| c.topic == EVENT_TOPIC).count();
    (summary, messages_on(&bytes, EVENT_TOPIC), event_channels)
}

#[test]
fn the_load_lifts_off_when_the_cable_straightens_and_is_set_down_at_the_target() {
    let scenario = load(GROUND);
    let (summary, events, _) = fly_logged(&scenario);
    assert_eq!(summary.outcome, Outcome::Delivered, "{:?}", summary.reason);
    let cable = summary.cable.expect("a cable summary");
    assert_eq!(cable.jerks, 1, "one jerk at take-off");
    // The load rests r_l high, 0.31 m beside the vehicle: the cable straightens when the
    // vehicle is √(l² − 0.31²) above it. The vehicle tracks the reference's climb closely, so
    // lift-off comes when the reference passes that height.
    let ReferenceSpec::Mission(mission) = scenario.reference() else { panic!("a mission") };
    let l = scenario.params().load.cable_length;
    let offset = scenario.bodies().vehicle_radius + scenario.bodies().load_radius;
    let taut_height = scenario.bodies().load_radius + (l * l - offset * offset).sqrt();
    let reference_crossing =
        (0..100_000).map(|k| k as f64 * 1e-4).find(|t| mission.sample(*t).position.z >= taut_height).unwrap();
    let lift_off = cable.lift_off_s.expect("lift-off");
    assert!((lift_off - reference_crossing).abs() < 0.05, "lift-off {lift_off} s, reference {reference_crossing} s");
    let set_down = cable.set_down_s.expect("set-down");
    assert!(set_down > mission.arrival_time(), "set down at {set_down} s, before arriving");
    assert!(cable.set_down_distance_to_target.unwrap() < 0.05);
    // Events: the vehicle takes off, the jerk lifts the load, the load flies until it
    // touches down, then the cable goes slack; in time order.
    let kinds: Vec<EventKind> = events.iter().map(|e| e.event).collect();
    let expected = [
        EventKind::VehicleLiftOff,
        EventKind::Jerk,
        EventKind::LoadLiftOff,
        EventKind::LoadTouchDown,
        EventKind::Slack,
    ];
    assert_eq!(kinds, expected, "{events:?}");
    assert!(events.windows(2).all(|w| w[0].t <= w[1].t));
    // The jerk and the slack onset at their located instants, the ground contacts
    // interpolated: none falls on the 1 ms step grid.
    let on_grid = |t: f64| (t * 1e3 - (t * 1e3).round()).abs() < 1e-6;
    assert!(events[1..].iter().all(|e| !on_grid(e.t)), "{events:?}");
    assert!((events[1].impulse - cable.peak_jerk_impulse).abs() < 1e-15 && events[1].impulse > 0.0);
}

#[test]
fn an_elastic_cable_lifts_the_load_without_a_jerk() {
    let scenario = load_edited(GROUND, |t| {
        replace(t, "model = \"hybrid\"", "model = \"elastic\"\nstiffness = 2000.0\ndamping = 0.5")
    });
    let hybrid = fly(&load(GROUND)).cable.unwrap();
    let summary = fly(&scenario);
    assert_eq!(summary.outcome, Outcome::Delivered, "{:?}", summary.reason);
    let cable = summary.cable.unwrap();
    assert_eq!(cable.jerks, 0);
    // It must stretch by m_c g / k = 0.25 mm before the load leaves: a little later.
    let delay = cable.lift_off_s.unwrap() - hybrid.lift_off_s.unwrap();
    assert!((0.0..0.1).contains(&delay), "elastic lift-off {delay} s after the hybrid one");
    // The spring takes the impact the jerk gave as an impulse: a peak tension above the weight.
    assert!(cable.peak_tension > scenario.params().load.mass * scenario.params().gravity);
}

#[test]
fn a_hybrid_cable_that_stays_taut_changes_nothing_and_logs_no_events() {
    let rigid = load("paper-exp3");
    let hybrid = load_edited("paper-exp3", |t| format!("{t}\n[cable]\nmodel = \"hybrid\"\n"));
    assert_eq!(trajectory(&rigid), trajectory(&hybrid));
    let (summary, events, channels) = fly_logged(&hybrid);
    assert_eq!(summary.cable.unwrap().slack_events, 0);
    assert!(events.is_empty());
    assert_eq!(channels, 0, "a log without events has no event channel");
}

#[test]
fn a_vehicle_that_falls_onto_a_modelled_ground_has_crashed_not_landed() {
    // Experiment 3 with slow motors: the attitude loop goes unstable (docs/reproduction.md),
    // the hybrid cable goes slack, and the vehicle comes down hard.
    let scenario = load_edited("paper-exp3", |t| {
        format!(
            "{}\n[cable]\nmodel = \"hybrid\"\n\n[ground]\n",
            replace(t, "[load]", "[vehicle]\nmotor_time_constant_s = 0.08\n\n[load]")
        )
    });
    let summary = fly(&scenario);
    assert_eq!(summary.outcome, Outcome::Collided, "{:?}", summary.reason);
    let reason = summary.reason.unwrap();
    assert!(reason.starts_with("vehicle hit the ground at"), "{reason}");
    assert!(summary.cable.unwrap().slack_events >= 1);
}

#[test]
fn hovering_low_over_a_ground_the_load_rests_below_and_lifts_off_on_the_climb() {
    // Starting 0.5 m up with a 0.873 m cable, the load rests on the ground, slack. The hover
    // point 1.5 m up makes the vehicle climb: the cable jerks taut and lifts the load.
    let text = "name = \"low-hover\"\nduration_s = 8.0\n[cable]\nmodel = \"hybrid\"\n[ground]\n\
                [initial]\nposition = [0.0, 0.0, 0.5]\n[hover]\nposition = [0.0, 0.0, 1.5]\n";
    let scenario = Scenario::from_toml_named(text, "low-hover.toml").unwrap_or_else(|e| panic!("{e}"));
    assert!(scenario.initial().cable_slack());
    let load = scenario.initial().load_position(scenario.params().load.cable_length);
    assert!((load - nalgebra::Vector3::new(0.0, 0.0, scenario.bodies().load_radius)).norm() < 1e-12);
    let summary = fly(&scenario);
    assert_eq!(summary.outcome, Outcome::Completed, "{:?}", summary.reason);
    let cable = summary.cable.unwrap();
    assert_eq!(cable.jerks, 1);
    assert!(cable.lift_off_s.is_some() && cable.set_down_s.is_none());
}
