//! The logged state: one flat sample per `log.rate_hz`, world frame (z up), SI units, angles
//! in rad. One table below defines each column once (name, meaning, where its value comes
//! from); the message struct, the CSV column list, the values in column order and the JSON
//! Schema are all generated from it, so they cannot drift apart.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};
use slung_control::StepRecord;
use slung_dynamics::{LoadAngles, RotorForces, State};

/// What a column's value is computed from at one step.
struct Source<'a> {
    sample: &'a StateSample,
    euler: Vector3<f64>,
    angles: LoadAngles,
}

macro_rules! state_columns {
    (|$source:ident| { $( $name:ident = $tag:literal : $doc:literal => $value:expr, )* }) => {
        /// One flat state sample: world frame (z up), SI units, angles in rad. The field order
        /// is the column order of `slung export --csv`.
        #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
        pub struct StateMessage {
            $( #[doc = $doc] pub $name: f64, )*
        }

        /// Column names of [`StateMessage`], in order.
        pub const STATE_COLUMNS: [&str; STATE_COLUMN_COUNT] = [ $( stringify!($name), )* ];

        /// Meaning and unit of each column, in order.
        pub const STATE_COLUMN_DOCS: [&str; STATE_COLUMN_COUNT] = [ $( $doc, )* ];

        /// Protobuf field number of each column, in order (never reused: see `slung.State`).
        pub const STATE_FIELD_NUMBERS: [u32; STATE_COLUMN_COUNT] = [ $( $tag, )* ];

        impl StateMessage {
            /// The values in column order.
            pub fn values(&self) -> [f64; STATE_COLUMN_COUNT] {
                [ $( self.$name, )* ]
            }

            fn from_source($source: &Source<'_>) -> Self {
                Self { $( $name: $value, )* }
            }

            /// The message of these values, in column order.
            pub fn from_values(values: [f64; STATE_COLUMN_COUNT]) -> Self {
                let [ $( $name, )* ] = values;
                Self { $( $name, )* }
            }
        }
    };
}

/// Physics steps between two samples at `rate_hz` (Hz) with physics step `physics_dt` (s):
/// samples fall on whole steps, at least one step apart.
pub fn steps_between(rate_hz: f64, physics_dt: f64) -> u64 {
    ((1.0 / (rate_hz * physics_dt)).round() as u64).max(1)
}

/// Number of columns of the logged state.
pub const STATE_COLUMN_COUNT: usize = 33;

state_columns!(|c| {
    t = 1: "Simulation time, s." => c.sample.time,
    x = 2: "Vehicle position x, m." => c.sample.state.position.x,
    y = 3: "Vehicle position y, m." => c.sample.state.position.y,
    z = 4: "Vehicle position z (height), m." => c.sample.state.position.z,
    vx = 5: "Vehicle velocity x, m/s." => c.sample.state.velocity.x,
    vy = 6: "Vehicle velocity y, m/s." => c.sample.state.velocity.y,
    vz = 7: "Vehicle velocity z, m/s." => c.sample.state.velocity.z,
    roll = 8: "Roll φ (ZYX Euler angles), rad." => c.euler.x,
    pitch = 9: "Pitch θ (ZYX Euler angles), rad." => c.euler.y,
    yaw = 10: "Yaw ψ (ZYX Euler angles), rad." => c.euler.z,
    p = 11: "Body rate about body x, rad/s." => c.sample.state.angular_velocity_body.x,
    q = 12: "Body rate about body y, rad/s." => c.sample.state.angular_velocity_body.y,
    r = 13: "Body rate about body z, rad/s." => c.sample.state.angular_velocity_body.z,
    load_x = 14: "Load position x, m." => c.sample.load.x,
    load_y = 15: "Load position y, m." => c.sample.load.y,
    load_z = 16: "Load position z, m." => c.sample.load.z,
    load_theta = 17: "The paper's load angle θ_c, rad." => c.angles.theta,
    load_phi = 18: "The paper's load angle φ_c, rad." => c.angles.phi,
    swing = 19: "Angle of the cable from the downward vertical, rad." => c.sample.state.swing_angle(),
    tension = 20: "Cable tension, N." => c.sample.cable_tension,
    f1 = 21: "Applied rotor force 1 (front-left), N." => c.sample.rotor_forces.0.x,
    f2 = 22: "Applied rotor force 2 (rear-left), N." => c.sample.rotor_forces.0.y,
    f3 = 23: "Applied rotor force 3 (rear-right), N." => c.sample.rotor_forces.0.z,
    f4 = 24: "Applied rotor force 4 (front-right), N." => c.sample.rotor_forces.0.w,
    ref_x = 25: "Reference position x, m." => c.sample.reference_position.x,
    ref_y = 26: "Reference position y, m." => c.sample.reference_position.y,
    ref_z = 27: "Reference position z, m." => c.sample.reference_position.z,
    ref_vx = 28: "Reference velocity x, m/s." => c.sample.reference_velocity.x,
    ref_vy = 29: "Reference velocity y, m/s." => c.sample.reference_velocity.y,
    ref_vz = 30: "Reference velocity z, m/s." => c.sample.reference_velocity.z,
    ref_yaw = 31: "Reference yaw, rad." => c.sample.reference_yaw,
    repulsive_fx = 32: "Repulsive force x (world), N." => c.sample.field_force.x,
    repulsive_fy = 33: "Repulsive force y (world), N." => c.sample.field_force.y,
});

/// What the log copies out of one step to make its [`StateMessage`]: the angles (Euler, the
/// paper's load angles, the swing) are derived from it later, on the log's writing thread,
/// so that the run pays only for the copy.
#[derive(Debug, Clone, Copy)]
pub struct StateSample {
    /// Simulation time, s.
    pub time: f64,
    /// The true state.
    pub state: State,
    /// Where the load hangs (world, m).
    pub load: Vector3<f64>,
    /// Cable tension, N.
    pub cable_tension: f64,
    /// Rotor forces applied during the step, N.
    pub rotor_forces: RotorForces,
    /// Reference position, m.
    pub reference_position: Vector3<f64>,
    /// Reference velocity, m/s.
    pub reference_velocity: Vector3<f64>,
    /// Reference yaw, rad.
    pub reference_yaw: f64,
    /// Repulsive force (world x–y), N.
    pub field_force: Vector2<f64>,
}

impl StateSample {
    /// The sample of step `record` of one vehicle (a team's first).
    pub fn from_step(record: &StepRecord<'_>) -> Self {
        Self {
            time: record.time,
            state: record.vehicles[0],
            load: record.load_position,
            cable_tension: record.tensions[0],
            rotor_forces: record.applied_rotor_forces[0],
            reference_position: record.reference.position,
            reference_velocity: record.reference.velocity,
            reference_yaw: record.reference.yaw,
            field_force: *record.field_force,
        }
    }

    /// The logged message, with the angles derived from the state.
    pub fn message(&self) -> StateMessage {
        let state = &self.state;
        StateMessage::from_source(&Source { sample: self, euler: state.euler_angles(), angles: state.load_angles() })
    }
}

impl StateMessage {
    /// The sample of step `record` of one vehicle (a team's first).
    pub fn from_step(record: &StepRecord<'_>) -> Self {
        StateSample::from_step(record).message()
    }

    /// JSON Schema of the message (for Foxglove and other readers), with each column's
    /// meaning and unit.
    pub fn json_schema() -> String {
        let properties: Vec<String> = STATE_COLUMNS
            .iter()
            .zip(STATE_COLUMN_DOCS)
            .map(|(name, doc)| format!("\"{name}\":{{\"type\":\"number\",\"description\":\"{doc}\"}}"))
            .collect();
        format!(
            "{{\"title\":\"slung.State\",\"description\":\"Flat state of the slung simulator: SI units, world frame z up, angles in rad\",\"type\":\"object\",\"properties\":{{{}}}}}",
            properties.join(",")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_struct_values_and_schema_agree() {
        // Give every field its own value through serde, by column name.
        let object: serde_json::Map<String, serde_json::Value> = STATE_COLUMNS
            .iter()
            .enumerate()
            .map(|(i, name)| ((*name).to_string(), serde_json::json!(i as f64)))
            .collect();
        let message: StateMessage = serde_json::from_value(serde_json::Value::Object(object)).unwrap();
        let expected: Vec<f64> = (0..STATE_COLUMN_COUNT).map(|i| i as f64).collect();
        assert_eq!(message.values().to_vec(), expected, "values() follows the column order");
        let json = serde_json::to_string(&message).unwrap();
        let positions: Vec<usize> = STATE_COLUMNS.iter().map(|k| json.find(&format!("\"{k}\":")).unwrap()).collect();
        assert!(positions.windows(2).all(|w| w[0] < w[1]), "JSON field order is the column order");
        let schema: serde_json::Value = serde_json::from_str(&StateMessage::json_schema()).unwrap();
        let properties = schema["properties"].as_object().unwrap();
        assert_eq!(properties.len(), STATE_COLUMN_COUNT);
        assert_eq!(properties["tension"]["description"], "Cable tension, N.");
    }
}
