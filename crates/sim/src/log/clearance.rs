//! The logged clearances (`/slung/clearance`, protobuf `slung.Clearance`, with the scene at
//! `log.scene_rate_hz`):
//! the exact distance from vehicle, load and cable to the nearest obstacle and from vehicle
//! and load to the ground, m, for plots. Obstacles farther than [`MONITOR_RANGE`](crate::run::contact::MONITOR_RANGE) are
//! not measured: a clearance with none in range is +∞ (protobuf carries it; a plot leaves it
//! out).

use crate::log::wire::{decode_doubles, encode_doubles, flat_schema};

/// Clearance topic.
pub const CLEARANCE_TOPIC: &str = "/slung/clearance";

/// Fully qualified name of the protobuf message, the MCAP schema name.
pub const CLEARANCE_SCHEMA_NAME: &str = "slung.Clearance";

/// Field names of [`ClearanceMessage`], in order; their protobuf field numbers are 1 to 6.
pub const CLEARANCE_FIELDS: [&str; 6] = ["t", "vehicle", "load", "cable", "vehicle_ground", "load_ground"];

const NUMBERS: [u32; 6] = [1, 2, 3, 4, 5, 6];

/// Clearances at one instant, m (∞ where no obstacle is in range).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearanceMessage {
    /// Simulation time, s.
    pub t: f64,
    /// Vehicle sphere to the nearest obstacle.
    pub vehicle: f64,
    /// Load sphere to the nearest obstacle.
    pub load: f64,
    /// Cable segment to the nearest obstacle.
    pub cable: f64,
    /// Vehicle sphere to the ground.
    pub vehicle_ground: f64,
    /// Load sphere to the ground.
    pub load_ground: f64,
}

impl ClearanceMessage {
    /// The values in [`CLEARANCE_FIELDS`] order.
    pub fn values(&self) -> [f64; 6] {
        [self.t, self.vehicle, self.load, self.cable, self.vehicle_ground, self.load_ground]
    }

    /// Appends the protobuf encoding of the message to `out`.
    pub fn encode_protobuf(&self, out: &mut Vec<u8>) {
        encode_doubles(&NUMBERS, &self.values(), out);
    }

    /// Decodes a protobuf `slung.Clearance` (absent fields are 0).
    pub fn decode_protobuf(bytes: &[u8]) -> Result<Self, String> {
        let mut v = [0.0; 6];
        decode_doubles(bytes, &NUMBERS, &mut v)?;
        let [t, vehicle, load, cable, vehicle_ground, load_ground] = v;
        Ok(Self { t, vehicle, load, cable, vehicle_ground, load_ground })
    }

    /// The protobuf schema: a serialised `FileDescriptorSet` holding `slung/clearance.proto`.
    pub fn protobuf_schema() -> Vec<u8> {
        flat_schema("clearance.proto", "Clearance", &CLEARANCE_FIELDS, &NUMBERS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_infinity_and_every_bit() {
        let message = ClearanceMessage {
            t: 1.25,
            vehicle: 0.3,
            load: f64::INFINITY,
            cable: 1e-300,
            vehicle_ground: -0.0,
            load_ground: 2.0,
        };
        let mut bytes = Vec::new();
        message.encode_protobuf(&mut bytes);
        let back = ClearanceMessage::decode_protobuf(&bytes).unwrap();
        assert_eq!(back.values().map(f64::to_bits), message.values().map(f64::to_bits));
    }
}
