//! The protobuf encoding of flat messages of doubles, and of [`StateMessage`], the default of
//! `/slung/state`, in particular: message
//! `slung.State` of `slung/state.proto` (proto3), one `double` per column, field numbers from
//! [`STATE_FIELD_NUMBERS`]. The schema travels in the log as a `FileDescriptorSet`, so
//! Foxglove and the `mcap` protobuf readers decode it with nothing else. Every field is
//! written, zeros included (so −0.0 survives), fields 1–15 in 9 bytes and the rest in 10:
//! 315 bytes a sample against about 800 in JSON, and no float formatting.

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

use crate::log::state::{STATE_COLUMN_COUNT, STATE_COLUMNS, STATE_FIELD_NUMBERS, StateMessage};

/// Fully qualified name of the protobuf message, the MCAP schema name.
pub const STATE_SCHEMA_NAME: &str = "slung.State";

/// Wire type of a 64-bit field (`double`).
const FIXED64: u64 = 1;

fn put_varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

fn varint(bytes: &mut &[u8]) -> Result<u64, String> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let (&byte, rest) = bytes.split_first().ok_or("truncated varint")?;
        *bytes = rest;
        value |= u64::from(byte & 0x7f) << shift;
        if byte < 0x80 {
            return Ok(value);
        }
    }
    Err("varint longer than 10 bytes".into())
}

fn take<'a>(bytes: &mut &'a [u8], n: u64) -> Result<&'a [u8], String> {
    let n = usize::try_from(n).ok().filter(|&n| n <= bytes.len()).ok_or("field runs past the message")?;
    let (head, rest) = bytes.split_at(n);
    *bytes = rest;
    Ok(head)
}

/// Appends a flat message of doubles: every field, `values[i]` under field `numbers[i]`.
pub(crate) fn encode_doubles(numbers: &[u32], values: &[f64], out: &mut Vec<u8>) {
    for (&number, value) in numbers.iter().zip(values) {
        put_varint(out, u64::from(number) << 3 | FIXED64);
        out.extend_from_slice(&value.to_le_bytes());
    }
}

/// Decodes a flat message of doubles as any proto3 reader would: field `numbers[i]` goes to
/// `values[i]` (absent fields keep theirs), unknown fields are skipped, and a known field of
/// the wrong wire type or a message cut short is an error.
pub(crate) fn decode_doubles(mut bytes: &[u8], numbers: &[u32], values: &mut [f64]) -> Result<(), String> {
    while !bytes.is_empty() {
        let key = varint(&mut bytes)?;
        let (tag, wire_type) = (key >> 3, key & 7);
        let index = numbers.iter().position(|&n| u64::from(n) == tag);
        match (wire_type, index) {
            (FIXED64, Some(i)) => {
                let data = take(&mut bytes, 8)?;
                values[i] = f64::from_le_bytes(data.try_into().map_err(|_| "short double")?);
            }
            (_, Some(_)) => return Err(format!("field {tag} has wire type {wire_type}, not double")),
            (0, None) => drop(varint(&mut bytes)?),
            (FIXED64, None) => drop(take(&mut bytes, 8)?),
            (2, None) => {
                let length = varint(&mut bytes)?;
                take(&mut bytes, length)?;
            }
            (5, None) => drop(take(&mut bytes, 4)?),
            _ => return Err(format!("field {tag} has wire type {wire_type}, which protobuf does not have")),
        }
    }
    Ok(())
}

/// The schema of a flat message of doubles: a serialised `FileDescriptorSet` holding one
/// proto3 file `slung/{file}` with message `slung.{message}`.
pub(crate) fn flat_schema(file: &str, message: &str, names: &[&str], numbers: &[u32]) -> Vec<u8> {
    let field = names
        .iter()
        .zip(numbers)
        .map(|(name, &number)| FieldDescriptorProto {
            name: Some((*name).to_string()),
            json_name: Some((*name).to_string()),
            number: Some(number as i32),
            label: Some(Label::Optional as i32),
            r#type: Some(Type::Double as i32),
            ..FieldDescriptorProto::default()
        })
        .collect();
    let file = FileDescriptorProto {
        name: Some(format!("slung/{file}")),
        package: Some("slung".into()),
        message_type: vec![DescriptorProto { name: Some(message.into()), field, ..DescriptorProto::default() }],
        syntax: Some("proto3".into()),
        ..FileDescriptorProto::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

/// Fully qualified name of a team's protobuf state message, the MCAP schema name.
pub const TEAM_SCHEMA_NAME: &str = "slung.TeamState";

/// A team's state schema: message `slung.TeamState` of `slung/team_state.proto`, one `double`
/// per column of `columns` numbered from 1 in their order. A column's field is named after it,
/// made a protobuf identifier (`-` as `_`, a leading digit prefixed with `v`, a repeat given
/// its number): the log's metadata `team` keeps the columns' own names.
pub(crate) fn team_schema(columns: &[String]) -> Vec<u8> {
    let mut names: Vec<String> = Vec::with_capacity(columns.len());
    for (i, column) in columns.iter().enumerate() {
        let mut name: String = column.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
        if name.starts_with(|c: char| c.is_ascii_digit()) {
            name.insert(0, 'v');
        }
        if names.contains(&name) {
            name = format!("{name}_{}", i + 1);
        }
        names.push(name);
    }
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    flat_schema("team_state.proto", "TeamState", &names, &team_field_numbers(columns.len()))
}

/// The protobuf field numbers of a team's `columns` columns: field i + 1 is column i.
pub(crate) fn team_field_numbers(columns: usize) -> Vec<u32> {
    (1..=columns as u32).collect()
}

/// One team row from its protobuf encoding, a number per field of `numbers`
/// ([`team_field_numbers`]).
pub(crate) fn decode_team_row(bytes: &[u8], numbers: &[u32]) -> Result<Vec<f64>, String> {
    let mut values = vec![0.0; numbers.len()];
    decode_doubles(bytes, numbers, &mut values)?;
    Ok(values)
}

impl StateMessage {
    /// Appends the protobuf encoding of the message to `out`.
    pub fn encode_protobuf(&self, out: &mut Vec<u8>) {
        encode_doubles(&STATE_FIELD_NUMBERS, &self.values(), out);
    }

    /// Decodes a protobuf `slung.State`, as any proto3 reader would: absent fields are 0,
    /// unknown fields are skipped, and a known field of the wrong wire type or a message cut
    /// short is an error.
    pub fn decode_protobuf(bytes: &[u8]) -> Result<Self, String> {
        let mut values = [0.0; STATE_COLUMN_COUNT];
        decode_doubles(bytes, &STATE_FIELD_NUMBERS, &mut values)?;
        Ok(Self::from_values(values))
    }

    /// Decodes one logged message in the channel's `message_encoding` (`protobuf` or `json`).
    pub fn decode(message_encoding: &str, data: &[u8]) -> Result<Self, String> {
        match message_encoding {
            "protobuf" => Self::decode_protobuf(data),
            "json" => serde_json::from_slice(data).map_err(|e| e.to_string()),
            other => Err(format!("unknown message encoding {other:?}")),
        }
    }

    /// The protobuf schema: a serialised `FileDescriptorSet` holding `slung/state.proto`.
    pub fn protobuf_schema() -> Vec<u8> {
        flat_schema("state.proto", "State", &STATE_COLUMNS, &STATE_FIELD_NUMBERS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> StateMessage {
        // Awkward values: negative zero, subnormal, huge, and non-round fractions.
        StateMessage::from_values(std::array::from_fn(|i| match i % 4 {
            0 => -0.0,
            1 => f64::MIN_POSITIVE / 3.0,
            2 => -1.234_567_890_123_456_7e300,
            _ => 0.1 * i as f64,
        }))
    }

    #[test]
    fn round_trip_is_bit_exact_and_the_size_is_fixed() {
        let message = sample();
        let mut bytes = Vec::new();
        message.encode_protobuf(&mut bytes);
        assert_eq!(bytes.len(), 15 * 9 + (STATE_COLUMN_COUNT - 15) * 10);
        let back = StateMessage::decode_protobuf(&bytes).unwrap();
        let bits = |m: &StateMessage| m.values().map(f64::to_bits);
        assert_eq!(bits(&back), bits(&message));
    }

    #[test]
    fn decoding_follows_proto3() {
        let message = sample();
        let mut bytes = Vec::new();
        message.encode_protobuf(&mut bytes);
        // Unknown fields of every wire type are skipped; a repeated field keeps its last value.
        let mut extended = bytes.clone();
        put_varint(&mut extended, 40 << 3);
        put_varint(&mut extended, 150);
        put_varint(&mut extended, 41 << 3 | 2);
        extended.extend([3, b'a', b'b', b'c']);
        put_varint(&mut extended, 42 << 3 | 5);
        extended.extend([1, 2, 3, 4]);
        put_varint(&mut extended, 1 << 3 | FIXED64);
        extended.extend(7.5f64.to_le_bytes());
        let back = StateMessage::decode_protobuf(&extended).unwrap();
        assert_eq!(back.t, 7.5);
        assert_eq!(back.x.to_bits(), message.x.to_bits());
        // Absent fields are zero.
        assert_eq!(StateMessage::decode_protobuf(&[]).unwrap(), StateMessage::default());
        // Cut short, or a double sent as a varint: refused.
        assert!(StateMessage::decode_protobuf(&bytes[..bytes.len() - 3]).unwrap_err().contains("past the message"));
        assert!(StateMessage::decode_protobuf(&[1 << 3, 5]).unwrap_err().contains("wire type 0"));
        assert!(StateMessage::decode_protobuf(&[0x80]).unwrap_err().contains("truncated"));
    }

    #[test]
    fn the_schema_describes_every_column_as_a_double() {
        let set = FileDescriptorSet::decode(StateMessage::protobuf_schema().as_slice()).unwrap();
        let file = &set.file[0];
        assert_eq!((file.package(), file.syntax()), ("slung", "proto3"));
        let message = &file.message_type[0];
        assert_eq!(format!("{}.{}", file.package(), message.name()), STATE_SCHEMA_NAME);
        let fields: Vec<(&str, i32)> = message.field.iter().map(|f| (f.name(), f.number())).collect();
        let expected: Vec<(&str, i32)> =
            STATE_COLUMNS.iter().copied().zip(STATE_FIELD_NUMBERS.map(|n| n as i32)).collect();
        assert_eq!(fields, expected);
        assert!(message.field.iter().all(|f| f.r#type() == Type::Double));
        // Field numbers are unique and positive.
        let mut numbers = STATE_FIELD_NUMBERS.to_vec();
        numbers.sort_unstable();
        numbers.dedup();
        assert_eq!(numbers.len(), STATE_COLUMN_COUNT);
    }
}
