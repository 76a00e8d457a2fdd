//! The repulsive fields, the spatial index and the clearance monitor.

use approx::assert_relative_eq;
use nalgebra::{Vector2, Vector3};
use slung_avoidance::{
    Body, BodyGeometry, BoxObstacle, ClearanceMonitor, FieldParams, Forest, Obstacle, PaperDirection, RepulsiveField,
    Side, Touched, Trunk,
};

fn trunk(x: f64, y: f64, radius: f64) -> Obstacle {
    Obstacle::Trunk(Trunk { centre: Vector2::new(x, y), radius, height: 10.0 })
}

/// The velocity of a vehicle cruising at 0.3 m/s along `heading`.
fn cruise(heading: &Vector2<f64>) -> Vector2<f64> {
    heading * 0.3
}

fn forest(obstacles: Vec<Obstacle>) -> Forest {
    Forest::try_new(obstacles, 3.0).unwrap()
}

fn away() -> FieldParams {
    FieldParams { paper_direction: PaperDirection::Away, ..FieldParams::default() }
}

/// The paper field in both readings and the anticipating field.
fn all_fields() -> [RepulsiveField; 3] {
    [
        RepulsiveField::new(FieldParams::default()),
        RepulsiveField::new(away()),
        RepulsiveField::new(FieldParams::anticipating()),
    ]
}

#[test]
fn zero_beyond_influence_distance_and_continuous_at_it() {
    let f = forest(vec![trunk(0.0, 0.0, 0.15)]);
    let heading = Vector2::x();
    for field in [RepulsiveField::new(FieldParams::default()), RepulsiveField::new(away())] {
        // Approaching at 30° off the line of travel.
        let direction = Vector2::new(-(slung_math::cos(30f64.to_radians())), slung_math::sin(30f64.to_radians()));
        let outside = field.sample(&f, &(direction * (1.1 + 1e-9)), &cruise(&heading), &heading);
        assert_eq!(outside.force, Vector2::zeros());
        assert_eq!(outside.active, 0);
        let inside = field.sample(&f, &(direction * (1.1 - 1e-6)), &cruise(&heading), &heading);
        assert!(inside.force.norm() > 0.0 && inside.force.norm() < 5.0 * 1e-5, "jump at Δ_D: {}", inside.force.norm());
        // At Δ_min, dead ahead, the paper's force is f_max tanh(1) (cos β ≈ 1).
        let at_min = field.sample(&f, &Vector2::new(-0.9, 0.0), &cruise(&heading), &heading);
        assert_relative_eq!(at_min.force.norm(), 5.0 * slung_math::tanh(1f64), max_relative = 1e-12);
    }
}

#[test]
fn anticipating_field_starts_at_look_ahead_and_ignores_obstacles_passed_far_enough_aside() {
    let f = forest(vec![trunk(0.0, 0.0, 0.15)]);
    let field = RepulsiveField::new(FieldParams::anticipating());
    let heading = Vector2::x();
    assert_eq!(field.sample(&f, &Vector2::new(-2.5 - 1e-9, 0.05), &cruise(&heading), &heading).force, Vector2::zeros());
    let just_inside = field.sample(&f, &Vector2::new(-2.5 + 1e-4, 0.05), &cruise(&heading), &heading).force;
    assert!(just_inside.y > 0.0 && just_inside.y < 1e-5, "jump at the look-ahead: {just_inside:?}");
    // 1.05 m aside (more than Δ_min + margin = 1.0 m): passed without a push, even abeam.
    for x in [-2.0, -1.0, -0.5, 0.0, 0.5] {
        assert_eq!(field.sample(&f, &Vector2::new(x, 1.05), &cruise(&heading), &heading).force, Vector2::zeros());
    }
    // The paper field pushes at 1.05 m aside while the trunk is ahead and within Δ_D.
    let paper = RepulsiveField::new(FieldParams::default());
    assert!(paper.sample(&f, &Vector2::new(-0.3, 1.05), &cruise(&heading), &heading).force.y > 0.0);
}

#[test]
fn force_points_away_from_the_trunk_and_mirrors() {
    let f = forest(vec![trunk(0.0, 0.0, 0.15)]);
    let heading = Vector2::x();
    for field in all_fields() {
        for k in 0..200 {
            let angle = 0.03 + k as f64 * 0.0314;
            let distance = 0.3 + 0.8 * ((k * 37) % 100) as f64 / 100.0;
            let p = Vector2::new(slung_math::cos(angle), slung_math::sin(angle)) * distance;
            if p.y.abs() < 0.1 {
                continue; // the tie-break band, where the side is fixed
            }
            let a = field.sample(&f, &p, &cruise(&heading), &heading).force;
            assert!(a.dot(&p) >= 0.0, "{:?} pulls towards the trunk at {p:?}", field.params.kind);
            let mirrored = field.sample(&f, &Vector2::new(p.x, -p.y), &cruise(&heading), &heading).force;
            assert_eq!(mirrored, Vector2::new(a.x, -a.y), "mirror image at {p:?}");
        }
    }
}

#[test]
fn forces_add_over_trunks() {
    // 1.8 m apart (not joined), the vehicle within Δ_D of both.
    let a = trunk(0.0, 0.9, 0.1);
    let b = trunk(0.0, -0.9, 0.1);
    let p = Vector2::new(-0.3, 0.05);
    for field in all_fields() {
        let sum = field.sample(&forest(vec![a]), &p, &cruise(&Vector2::x()), &Vector2::x()).force
            + field.sample(&forest(vec![b]), &p, &cruise(&Vector2::x()), &Vector2::x()).force;
        let together = field.sample(&forest(vec![a, b]), &p, &cruise(&Vector2::x()), &Vector2::x());
        assert_eq!(together.active, 2);
        assert_relative_eq!(together.force, sum, epsilon = 1e-15);
    }
}

#[test]
fn dead_ahead_resolves_to_the_tie_break_side() {
    let f = forest(vec![trunk(0.0, 0.0, 0.15)]);
    for params in [FieldParams::default(), away(), FieldParams::anticipating()] {
        for (side, sign) in [(Side::Left, 1.0), (Side::Right, -1.0)] {
            let field = RepulsiveField::new(FieldParams { tie_break: side, ..params });
            let kind = (params.kind, params.paper_direction);
            let force = field.sample(&f, &Vector2::new(-1.0, 0.0), &cruise(&Vector2::x()), &Vector2::x()).force;
            assert!(force.y * sign > 0.0, "{kind:?} {side:?}: {force:?}");
            // Heading +y, the left is −x.
            let force = field.sample(&f, &Vector2::new(0.0, -1.0), &cruise(&Vector2::y()), &Vector2::y()).force;
            assert!(-force.x * sign > 0.0);
        }
    }
}

#[test]
fn a_close_pair_acts_as_one_obstacle() {
    // Two trunks 0.4 m apart (surface gap 0.2 m < passage width 0.8 m), straddling the line.
    let pair = forest(vec![trunk(0.0, 0.3, 0.1), trunk(0.0, -0.3, 0.1)]);
    let p = Vector2::new(-1.0, 0.0);
    let joined = RepulsiveField::new(FieldParams::default()).sample(&pair, &p, &cruise(&Vector2::x()), &Vector2::x());
    assert_eq!(joined.active, 1);
    assert!(joined.force.y > 1.0, "the joined pair must push the vehicle around it: {:?}", joined.force);
    // Kept apart, their lateral pushes cancel and nothing steers the vehicle around them.
    let split = RepulsiveField::new(FieldParams { passage_width: 0.0, ..FieldParams::default() }).sample(
        &pair,
        &p,
        &cruise(&Vector2::x()),
        &Vector2::x(),
    );
    assert_eq!(split.active, 2);
    assert!(split.force.y.abs() < 1e-12);
}

#[test]
fn only_the_away_reading_brakes_the_vehicle() {
    let f = forest(vec![trunk(0.0, 0.0, 0.15)]);
    let [across, away, anticipating] = all_fields();
    for k in 0..100 {
        let p = Vector2::new(-1.05 + k as f64 * 0.02, 0.05 + 0.003 * k as f64);
        assert_eq!(across.sample(&f, &p, &cruise(&Vector2::x()), &Vector2::x()).force.x, 0.0);
        assert_eq!(anticipating.sample(&f, &p, &cruise(&Vector2::x()), &Vector2::x()).force.x, 0.0);
        if p.x < 0.0 && p.norm() < 1.1 {
            assert!(away.sample(&f, &p, &cruise(&Vector2::x()), &Vector2::x()).force.x < 0.0);
        }
    }
}

#[test]
fn sensing_range_limits_what_is_known() {
    let f = forest(vec![trunk(0.0, 0.0, 0.15)]);
    let blind = RepulsiveField::new(FieldParams { sensing_range: 1.1, ..FieldParams::default() });
    assert!(blind.sample(&f, &Vector2::new(-1.0, 0.1), &cruise(&Vector2::x()), &Vector2::x()).force.norm() > 0.0);
    assert_eq!(
        blind.sample(&f, &Vector2::new(-1.5, 0.1), &cruise(&Vector2::x()), &Vector2::x()).nearest_distance,
        f64::INFINITY
    );
}

/// A deterministic pseudo-random stream (SplitMix64) for test data.
fn stream(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn grid_index_finds_exactly_what_brute_force_finds() {
    let mut next = stream(1);
    let obstacles: Vec<Obstacle> =
        (0..20_000).map(|_| trunk(next() * 400.0, next() * 250.0, 0.05 + 0.3 * next())).collect();
    let f = forest(obstacles.clone());
    let mut near = Vec::new();
    for _ in 0..300 {
        let p = Vector2::new(next() * 420.0 - 10.0, next() * 270.0 - 10.0);
        let radius = 0.5 + 4.0 * next();
        f.near(&p, radius, &mut near);
        let mut got: Vec<usize> = near.iter().map(|&i| f.original_index(i)).collect();
        got.sort_unstable();
        let expected: Vec<usize> = obstacles
            .iter()
            .enumerate()
            .filter(|(_, o)| (o.centre() - p).norm() - o.footprint_radius() < radius)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(got, expected);
    }
}

#[test]
fn shuffling_the_trunks_changes_nothing() {
    let mut next = stream(9);
    let obstacles: Vec<Obstacle> = (0..300).map(|_| trunk(next() * 20.0, next() * 20.0, 0.1 + 0.2 * next())).collect();
    let mut shuffled = obstacles.clone();
    for i in (1..shuffled.len()).rev() {
        let j = (next() * (i + 1) as f64) as usize;
        shuffled.swap(i, j);
    }
    let (a, b) = (forest(obstacles), forest(shuffled));
    for field in all_fields() {
        for _ in 0..500 {
            let p = Vector2::new(next() * 20.0, next() * 20.0);
            let heading = Vector2::new(1.0, next() - 0.5).normalize();
            assert_eq!(
                field.sample(&a, &p, &cruise(&heading), &heading),
                field.sample(&b, &p, &cruise(&heading), &heading)
            );
        }
    }
}

#[test]
fn clearances_match_hand_computed_distances() {
    let f = Forest::try_new(vec![Obstacle::Trunk(Trunk { centre: Vector2::zeros(), radius: 0.2, height: 5.0 })], 3.0)
        .unwrap();
    let mut monitor = ClearanceMonitor::new(BodyGeometry { vehicle_radius: 0.26, load_radius: 0.05 }, 2.0);
    let vehicle = Vector3::new(1.0, 0.0, 1.0);
    let load = Vector3::new(0.5, 0.0, 0.2);
    let (c, touching) = monitor.clearances(&f, &vehicle, &load);
    assert!(touching.is_none());
    assert_relative_eq!(c.vehicle, 1.0 - 0.2 - 0.26, epsilon = 1e-9);
    assert_relative_eq!(c.load, 0.5 - 0.2 - 0.05, epsilon = 1e-9);
    // The cable's nearest point to the trunk axis is its load end.
    // Segment–cylinder distance goes through parry's GJK, which converges to ~3e-9 m.
    assert_relative_eq!(c.cable, 0.5 - 0.2, epsilon = 1e-7);
    assert_relative_eq!(c.vehicle_ground, 1.0 - 0.26, epsilon = 1e-12);
    assert_relative_eq!(c.load_ground, 0.2 - 0.05, epsilon = 1e-12);
    // Above the top of the trunk the distance is vertical.
    let (c, _) = monitor.clearances(&f, &Vector3::new(0.0, 0.0, 6.0), &Vector3::new(0.0, 0.0, 5.5));
    assert_relative_eq!(c.vehicle, 6.0 - 5.0 - 0.26, epsilon = 1e-9);
    assert_relative_eq!(c.cable, 0.5, epsilon = 1e-7);
    // A box turned 45°: its corner points at the vehicle.
    let b = Obstacle::Box(BoxObstacle {
        centre: Vector2::zeros(),
        half_size: Vector2::new(0.1, 0.1),
        yaw: std::f64::consts::FRAC_PI_4,
        height: 5.0,
    });
    let fb = Forest::try_new(vec![b], 3.0).unwrap();
    let (c, _) = monitor.clearances(&fb, &vehicle, &load);
    assert_relative_eq!(c.vehicle, 1.0 - 0.1 * 2f64.sqrt() - 0.26, epsilon = 1e-9);
}

#[test]
fn first_contact_names_the_body_and_the_obstacle() {
    let obstacles = vec![trunk(5.0, 5.0, 0.2), trunk(0.0, 0.0, 0.2)];
    let f = forest(obstacles);
    let mut monitor = ClearanceMonitor::new(BodyGeometry::default(), 2.0);
    assert!(monitor.update(&f, 0.0, &Vector3::new(0.0, 1.0, 1.0), &Vector3::new(0.0, 1.0, 0.2)).is_none());
    // The cable sweeps through the trunk while vehicle and load stay clear.
    let contact = monitor.update(&f, 1.5, &Vector3::new(-0.5, 0.0, 1.0), &Vector3::new(0.5, 0.0, 0.5)).unwrap();
    assert_eq!(contact.body, Body::Cable);
    assert_eq!(contact.touched, Touched::Obstacle(1));
    assert_eq!(monitor.first_contact().unwrap().time, 1.5);
    assert_eq!(monitor.minimum().cable, 0.0);
}

#[test]
fn invalid_obstacles_are_rejected_with_their_index() {
    let err = Forest::try_new(vec![trunk(0.0, 0.0, 0.1), trunk(1.0, f64::NAN, 0.1)], 3.0).unwrap_err();
    assert!(err.to_string().contains("obstacle 1"), "{err}");
    let err = Forest::try_new(vec![trunk(0.0, 0.0, -0.1)], 3.0).unwrap_err();
    assert!(err.to_string().contains("radius"), "{err}");
    let overlapping = forest(vec![trunk(0.0, 0.0, 0.3), trunk(9.0, 9.0, 0.1), trunk(0.4, 0.0, 0.2)]);
    assert_eq!(overlapping.first_overlap(), Some((0, 2)));
}

/// Eq. 21 literally: at every sampled point around a close pair of trunks (one dead ahead, one
/// behind), each trunk within Δ_D pushes f_max cos β tanh((Δ_D − d)/(Δ_D − Δ_min)) along the
/// trunk → vehicle direction, and the field is the plain sum: no merging, no tie-break, no
/// obstacle ignored for being behind.
#[test]
fn the_literal_field_is_eq_21_summed_over_every_obstacle() {
    let trunks = [(0.0, 0.0), (0.9, 0.3)];
    let f = forest(trunks.iter().map(|&(x, y)| trunk(x, y, 0.15)).collect());
    let params = FieldParams { kind: slung_avoidance::FieldKind::PaperLiteral, ..FieldParams::default() };
    let field = RepulsiveField::new(params);
    let heading = Vector2::new(1.0, 0.2).normalize();
    let mut pushed = 0;
    for i in 0..400 {
        let position = Vector2::new(-1.2 + 0.006 * f64::from(i), 0.01 * f64::from(i % 7) - 0.03);
        let mut expected = Vector2::zeros();
        for &(x, y) in &trunks {
            let delta = position - Vector2::new(x, y);
            let d = delta.norm();
            if d < params.influence_distance {
                let cos_beta = delta.dot(&heading).abs() / d;
                let profile = slung_math::tanh(
                    (params.influence_distance - d) / (params.influence_distance - params.min_distance),
                );
                expected += delta / d * (params.max_force * cos_beta * profile);
            }
        }
        let sample = field.sample(&f, &position, &cruise(&heading), &heading);
        assert_relative_eq!(sample.force, expected, epsilon = 1e-12);
        pushed += usize::from(sample.active == 2);
    }
    assert!(pushed > 20, "both trunks push at {pushed} points");
    // Dead ahead on the line: straight back, with no sideways component to pick a side.
    let ahead = field.sample(&f, &Vector2::new(-0.5, 0.0), &cruise(&Vector2::x()), &Vector2::x());
    assert!(ahead.force.x < 0.0 && ahead.force.y == 0.0, "{:?}", ahead.force);
}

/// The monitor's run minima and first contact, step by step, against every obstacle measured
/// exactly at every step: its bounds and its quiet stretches (no per-obstacle work while
/// vehicle and load have not moved enough to matter) must skip only what changes nothing.
#[test]
fn the_monitor_skips_only_what_cannot_change_its_minima() {
    let mut next = stream(4);
    let mut obstacles: Vec<Obstacle> =
        (0..150).map(|_| trunk(next() * 40.0, next() * 12.0 - 6.0, 0.1 + 0.3 * next())).collect();
    obstacles.extend((0..30).map(|_| {
        Obstacle::Box(BoxObstacle {
            centre: Vector2::new(next() * 40.0, next() * 12.0 - 6.0),
            half_size: Vector2::new(0.1 + 0.3 * next(), 0.1 + 0.3 * next()),
            yaw: next() * 3.0,
            height: 0.5 + 2.0 * next(),
        })
    }));
    let f = forest(obstacles);
    let geometry = BodyGeometry { vehicle_radius: 0.26, load_radius: 0.05 };
    let range = 2.0;
    let mut monitor = ClearanceMonitor::new(geometry, range);
    // One of a team's vehicles, whose load another monitor measures: the same vehicle and cable.
    let mut without_load = ClearanceMonitor::new(geometry, range).without_load();
    let (mut vehicle_min, mut load_min, mut cable_min) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut contact_without_load = None;
    let mut contact = None;
    // 40 m at 1 m/s sampled at 1 kHz, weaving 4 m across, a 1 m cable swinging up to 60° at
    // 3 rad/s: the load moves faster than the vehicle, sideways to it.
    for step in 0..40_000 {
        let t = f64::from(step) * 1e-3;
        let vehicle = Vector3::new(t, 2.0 * slung_math::sin(0.4 * t), 1.0 + 0.3 * slung_math::cos(0.7 * t));
        let swing = 1.0 * slung_math::sin(3.0 * t);
        let direction = Vector3::new(
            slung_math::sin(swing) * slung_math::cos(0.5 * t),
            slung_math::sin(swing) * slung_math::sin(0.5 * t),
            -slung_math::cos(swing),
        );
        let load = vehicle + direction;
        let reach = (load - vehicle).norm() + 0.26 + range;
        for (i, o) in f.obstacles().iter().enumerate() {
            if (vehicle.xy() - o.centre()).norm() - o.footprint_radius() >= reach {
                continue;
            }
            let v = f.distance_to_sphere(i, &vehicle, geometry.vehicle_radius);
            let l = f.distance_to_sphere(i, &load, geometry.load_radius);
            let c = f.distance_to_segment(i, &vehicle, &load);
            if contact.is_none() && v.min(l).min(c) <= 0.0 {
                contact = Some(t);
            }
            if contact_without_load.is_none() && v.min(c) <= 0.0 {
                contact_without_load = Some(t);
            }
            (vehicle_min, load_min, cable_min) = (vehicle_min.min(v), load_min.min(l), cable_min.min(c));
        }
        let seen = monitor.update(&f, t, &vehicle, &load);
        if seen.is_some() {
            assert_eq!(Some(t), contact, "first contact");
        }
        let m = monitor.minimum();
        assert_eq!((m.vehicle, m.load, m.cable), (vehicle_min, load_min, cable_min), "minima at t = {t}");
        if let Some(c) = without_load.update(&f, t, &vehicle, &load) {
            assert_eq!(
                (Some(t), c.body == Body::Load),
                (contact_without_load, false),
                "first contact without the load"
            );
        }
        let m = without_load.minimum();
        assert_eq!((m.vehicle, m.load, m.cable), (vehicle_min, f64::INFINITY, cable_min), "without the load, t = {t}");
        assert_eq!(m.load_ground, f64::INFINITY);
    }
    assert_eq!(monitor.first_contact().map(|c| c.time), contact);
    assert_eq!(without_load.first_contact().map(|c| c.time), contact_without_load);
    assert!(contact_without_load.is_some(), "the weave touches");
}
