//! What the log draws for Foxglove's 3D panel: the static scene (trunks, boxes, the desired
//! line) once, and at each scene sample the vehicle, load, cable, reference and repulsive
//! force (`foxglove.SceneUpdate`) and the `world` → `body` transform; for a team, every
//! vehicle and cable and a `world` → `NAME` transform per vehicle.

use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, Point3,
    Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3 as FoxVector3,
};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use slung_avoidance::{BodyGeometry, Forest, Obstacle};

/// At most this many obstacles are drawn in the scene (the nearest to the mission line).
pub const MAX_DRAWN_OBSTACLES: usize = 20_000;

/// Time in ns for MCAP records and Foxglove timestamps; simulation time starts at 0.
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn timestamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn point(v: &Vector3<f64>) -> Point3 {
    Point3 { x: v.x, y: v.y, z: v.z }
}

fn pose(position: &Vector3<f64>, rotation: &UnitQuaternion<f64>) -> Pose {
    let q = rotation.quaternion();
    Pose {
        position: Some(FoxVector3 { x: position.x, y: position.y, z: position.z }),
        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
    }
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// What the scene shows at one instant.
pub(crate) struct SceneSample {
    /// Simulation time, s.
    pub time: f64,
    /// Vehicle position (world), m.
    pub vehicle: Vector3<f64>,
    /// Vehicle attitude, world from body.
    pub attitude: UnitQuaternion<f64>,
    /// Load position (world), m.
    pub load: Vector3<f64>,
    /// Whether a cable joins them (not once the load is let go).
    pub cable: bool,
    /// Reference position (world), m.
    pub reference: Vector3<f64>,
    /// Repulsive force, N (world x–y).
    pub repulsive: Vector2<f64>,
}

/// What the scene shows of a team at one instant.
pub(crate) struct TeamSceneSample {
    /// Simulation time, s.
    pub time: f64,
    /// Each vehicle's position (world, m) and attitude (world from body), in the team's order.
    pub vehicles: Vec<(Vector3<f64>, UnitQuaternion<f64>)>,
    /// Load position (world), m.
    pub load: Vector3<f64>,
    /// Whether cables join the vehicles to the load (not once it is let go).
    pub cables: bool,
    /// The load's reference position (world), m.
    pub reference: Vector3<f64>,
    /// The team's repulsive push, N (world x–y), drawn at the load.
    pub repulsive: Vector2<f64>,
}

/// The moving bodies: each vehicle (a flat box), the load, the reference, a cable from each
/// vehicle to the load when `cables`, and the repulsive force (0.2 m per newton) at `push_at`;
/// one entity `id`.
struct Moving<'a> {
    time: f64,
    id: &'static str,
    vehicles: &'a [(Vector3<f64>, UnitQuaternion<f64>)],
    load: Vector3<f64>,
    cables: bool,
    reference: Vector3<f64>,
    push_at: Vector3<f64>,
    repulsive: Vector2<f64>,
}

impl Moving<'_> {
    fn update(&self, bodies: &BodyGeometry) -> SceneUpdate {
        let ts = Some(timestamp(self.time));
        let force_len = self.repulsive.norm();
        let mut arrows = Vec::new();
        if force_len > 1e-6 {
            let direction = Vector3::new(self.repulsive.x, self.repulsive.y, 0.0) / force_len;
            let rotation = slung_math::rotation::rotation_between(&Vector3::x(), &direction)
                .unwrap_or_else(UnitQuaternion::identity);
            // Drawn at 0.2 m per newton.
            arrows.push(ArrowPrimitive {
                pose: Some(pose(&self.push_at, &rotation)),
                shaft_length: 0.2 * force_len,
                shaft_diameter: 0.02,
                head_length: 0.08,
                head_diameter: 0.05,
                color: color(0.9, 0.1, 0.1, 1.0),
            });
        }
        let cubes = self
            .vehicles
            .iter()
            .map(|(position, attitude)| CubePrimitive {
                pose: Some(pose(position, attitude)),
                size: Some(FoxVector3 { x: 2.0 * bodies.vehicle_radius, y: 2.0 * bodies.vehicle_radius, z: 0.08 }),
                color: color(0.1, 0.3, 0.9, 0.9),
            })
            .collect();
        let lines = if self.cables {
            self.vehicles
                .iter()
                .map(|(position, _)| LinePrimitive {
                    r#type: 0,
                    thickness: 0.01,
                    points: vec![point(position), point(&self.load)],
                    color: color(0.2, 0.2, 0.2, 1.0),
                    ..LinePrimitive::default()
                })
                .collect()
        } else {
            Vec::new()
        };
        let moving = SceneEntity {
            timestamp: ts,
            frame_id: "world".into(),
            id: self.id.into(),
            cubes,
            spheres: vec![
                SpherePrimitive {
                    pose: Some(pose(&self.load, &UnitQuaternion::identity())),
                    size: Some(FoxVector3 {
                        x: 2.0 * bodies.load_radius,
                        y: 2.0 * bodies.load_radius,
                        z: 2.0 * bodies.load_radius,
                    }),
                    color: color(0.9, 0.2, 0.1, 1.0),
                },
                SpherePrimitive {
                    pose: Some(pose(&self.reference, &UnitQuaternion::identity())),
                    size: Some(FoxVector3 { x: 0.05, y: 0.05, z: 0.05 }),
                    color: color(0.1, 0.8, 0.2, 0.8),
                },
            ],
            lines,
            arrows,
            ..SceneEntity::default()
        };
        SceneUpdate { deletions: vec![], entities: vec![moving] }
    }
}

/// The `world` → `frame` transforms at `time`, one per vehicle.
fn transforms<'a>(
    time: f64,
    frames: impl Iterator<Item = (&'a str, &'a (Vector3<f64>, UnitQuaternion<f64>))>,
) -> FrameTransforms {
    FrameTransforms {
        transforms: frames
            .map(|(frame, (position, attitude))| {
                let q = attitude.quaternion();
                FrameTransform {
                    timestamp: Some(timestamp(time)),
                    parent_frame_id: "world".into(),
                    child_frame_id: frame.into(),
                    translation: Some(FoxVector3 { x: position.x, y: position.y, z: position.z }),
                    rotation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
                }
            })
            .collect(),
    }
}

impl SceneSample {
    /// The moving bodies at this instant, drawn with the sizes of `bodies`.
    pub(crate) fn update(&self, bodies: &BodyGeometry) -> SceneUpdate {
        Moving {
            time: self.time,
            id: "vehicle",
            vehicles: &[(self.vehicle, self.attitude)],
            load: self.load,
            cables: self.cable,
            reference: self.reference,
            push_at: self.vehicle,
            repulsive: self.repulsive,
        }
        .update(bodies)
    }

    /// The `world` → `body` transform at this instant.
    pub(crate) fn transforms(&self) -> FrameTransforms {
        transforms(self.time, std::iter::once(("body", &(self.vehicle, self.attitude))))
    }
}

impl TeamSceneSample {
    /// The team at this instant (entity `team`), drawn with the sizes of `bodies`.
    pub(crate) fn update(&self, bodies: &BodyGeometry) -> SceneUpdate {
        Moving {
            time: self.time,
            id: "team",
            vehicles: &self.vehicles,
            load: self.load,
            cables: self.cables,
            reference: self.reference,
            push_at: self.load,
            repulsive: self.repulsive,
        }
        .update(bodies)
    }

    /// The `world` → `NAME` transform of each vehicle, named by `names`.
    pub(crate) fn transforms(&self, names: &[String]) -> FrameTransforms {
        transforms(self.time, names.iter().map(String::as_str).zip(&self.vehicles))
    }
}

/// Trunks, boxes and the desired line, drawn once with no expiry.
pub(crate) fn static_scene(
    forest: &Forest,
    line: Option<(Vector2<f64>, Vector2<f64>, f64)>,
    start: Vector3<f64>,
) -> SceneUpdate {
    let mut obstacles: Vec<&Obstacle> = forest.obstacles().iter().collect();
    if obstacles.len() > MAX_DRAWN_OBSTACLES {
        let anchor = line.map_or(start.xy(), |(a, _, _)| a);
        let distance = |o: &Obstacle| match line {
            Some((a, b, _)) => {
                let ab = b - a;
                let s = ((o.centre() - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                (o.centre() - (a + ab * s)).norm()
            }
            None => (o.centre() - anchor).norm(),
        };
        obstacles.sort_by(|x, y| distance(x).total_cmp(&distance(y)));
        obstacles.truncate(MAX_DRAWN_OBSTACLES);
    }
    let trunk_color = color(0.45, 0.3, 0.15, 1.0);
    let mut cylinders = Vec::new();
    let mut cubes = Vec::new();
    for o in obstacles {
        match o {
            Obstacle::Trunk(t) => cylinders.push(CylinderPrimitive {
                pose: Some(pose(&Vector3::new(t.centre.x, t.centre.y, 0.5 * t.height), &UnitQuaternion::identity())),
                size: Some(FoxVector3 { x: 2.0 * t.radius, y: 2.0 * t.radius, z: t.height }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: trunk_color,
            }),
            Obstacle::Box(b) => cubes.push(CubePrimitive {
                pose: Some(pose(
                    &Vector3::new(b.centre.x, b.centre.y, 0.5 * b.height),
                    &slung_math::rotation::from_euler_angles(0.0, 0.0, b.yaw),
                )),
                size: Some(FoxVector3 { x: 2.0 * b.half_size.x, y: 2.0 * b.half_size.y, z: b.height }),
                color: trunk_color,
            }),
        }
    }
    let mut entities = vec![SceneEntity {
        timestamp: Some(timestamp(0.0)),
        frame_id: "world".into(),
        id: "obstacles".into(),
        cylinders,
        cubes,
        ..SceneEntity::default()
    }];
    if let Some((a, b, z)) = line {
        entities.push(SceneEntity {
            timestamp: Some(timestamp(0.0)),
            frame_id: "world".into(),
            id: "desired_line".into(),
            lines: vec![LinePrimitive {
                r#type: 0,
                thickness: 0.01,
                points: vec![point(&Vector3::new(a.x, a.y, z)), point(&Vector3::new(b.x, b.y, z))],
                color: color(0.1, 0.3, 0.9, 0.6),
                ..LinePrimitive::default()
            }],
            ..SceneEntity::default()
        });
    }
    SceneUpdate { deletions: vec![], entities }
}
