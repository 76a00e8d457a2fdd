//! Reading a log back, trusting nothing: [`LogFile::open`] checks the magic, the data
//! section's and the summary's CRCs and every chunk's, and names what is wrong ("chunk 3: CRC
//! mismatch") before any message is decoded. A log that passes has the bytes it was written
//! with; one that does not is refused whole rather than half read.

use std::path::{Path, PathBuf};

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::log::clearance::{CLEARANCE_TOPIC, ClearanceMessage};
use crate::log::recorder::{EVENT_TOPIC, STATE_TOPIC, TEAM_METADATA, TEAM_TOPIC};
use crate::log::state::StateMessage;
use crate::log::wire::{decode_team_row, team_field_numbers};
use crate::run::events::EventMessage;

/// A log that cannot be used, and why.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Unreadable {
        /// The log.
        path: PathBuf,
        /// What the file system said.
        source: std::io::Error,
    },
    /// The bytes are not a complete MCAP log, or some of them changed since it was written.
    #[error("{path}: {problem}")]
    Corrupt {
        /// The log.
        path: PathBuf,
        /// What is wrong, and where.
        problem: String,
    },
}

/// A team's logged state: one row per sample, a number per column (the trace's).
pub use crate::log::trace::TeamTrace as TeamRows;

/// A log whose every CRC checked out.
#[derive(Debug)]
pub struct LogFile {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: mcap::Summary,
}

fn describe(error: &mcap::McapError) -> String {
    match error {
        mcap::McapError::BadMagic => "not an MCAP file (bad magic bytes)".into(),
        mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc => {
            "truncated: the file ends before its last record (a run that was killed?)".into()
        }
        mcap::McapError::BadChunkCrc { .. } => "CRC mismatch".into(),
        mcap::McapError::BadDataCrc { .. } => "data section: CRC mismatch".into(),
        mcap::McapError::BadSummaryCrc { .. } => "summary section: CRC mismatch".into(),
        other => other.to_string(),
    }
}

/// How a [`scan`] ended early.
enum ScanError<E> {
    /// The reader failed: a bad CRC, a truncated record, bad magic.
    Read(mcap::McapError),
    /// The visitor failed.
    Visit(E),
}

/// Feeds `bytes` to mcap's sans-I/O reader with `options`, handing each record in the file
/// (chunks whole, unparsed: its opcode and body) to `visit` with the number of bytes read so
/// far. No record is longer than
/// the file: a killed writer leaves its open chunk with a placeholder length of all ones,
/// which this bound turns into an ordinary read error instead of an overflow.
fn scan<E>(
    bytes: &[u8],
    options: LinearReaderOptions,
    mut visit: impl FnMut(u8, &[u8], usize) -> Result<(), E>,
) -> Result<(), ScanError<E>> {
    let mut reader =
        LinearReader::new_with_options(options.with_emit_chunks(true).with_record_length_limit(bytes.len()));
    let (mut rest, mut consumed) = (bytes, 0usize);
    while let Some(event) = reader.next_event() {
        match event.map_err(ScanError::Read)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
                consumed += n;
            }
            LinearReadEvent::Record { opcode, data } => visit(opcode, data, consumed).map_err(ScanError::Visit)?,
        }
    }
    Ok(())
}

/// The records of a chunk, decompressed; fails if the chunk's CRC does not match them.
fn chunk_records<'a>(header: mcap::records::ChunkHeader, data: &'a [u8]) -> mcap::McapResult<Vec<Record<'a>>> {
    mcap::read::ChunkReader::new(header, data)?.collect()
}

/// Checks every CRC of `bytes`: the data section's and the summary's as the file is scanned,
/// each chunk's as it is decompressed (numbered from 1 in file order).
fn verify(bytes: &[u8]) -> Result<(), String> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err("not an MCAP file (it does not start with the MCAP magic bytes)".into());
    }
    if bytes.len() < 2 * mcap::MAGIC.len() || !bytes.ends_with(mcap::MAGIC) {
        return Err("truncated: the file ends before its last record (a run that was killed?)".into());
    }
    let options =
        LinearReaderOptions::default().with_validate_data_section_crc(true).with_validate_summary_section_crc(true);
    let mut chunks = 0usize;
    scan(bytes, options, |opcode, data, _| {
        // Only chunks are decoded here: the other records are covered by the section CRCs.
        if opcode == mcap::records::op::CHUNK {
            chunks += 1;
            let in_chunk = |e: mcap::McapError| format!("chunk {chunks}: {}", describe(&e));
            if let Record::Chunk { header, data } = mcap::parse_record(opcode, data).map_err(in_chunk)? {
                chunk_records(header, &data).map_err(in_chunk)?;
            }
        }
        Ok(())
    })
    .map_err(|end| match end {
        ScanError::Read(e) => describe(&e),
        ScanError::Visit(message) => message,
    })
}

impl LogFile {
    /// Reads the log at `path` and checks it whole.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        let bytes = std::fs::read(&path).map_err(|source| LogError::Unreadable { path: path.clone(), source })?;
        let corrupt = |problem: String| LogError::Corrupt { path: path.clone(), problem };
        verify(&bytes).map_err(corrupt)?;
        let summary = mcap::Summary::read(&bytes)
            .map_err(|e| corrupt(describe(&e)))?
            .ok_or_else(|| corrupt("no summary section (not written by a completed run)".into()))?;
        Ok(Self { path, bytes, summary })
    }

    /// The file's bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The summary section (channels, statistics, metadata and attachment indexes).
    pub fn summary(&self) -> &mcap::Summary {
        &self.summary
    }

    /// The metadata record `name` (`scenario`, `summary`), if the log has it.
    pub fn metadata(&self, name: &str) -> Result<Option<std::collections::BTreeMap<String, String>>, LogError> {
        for index in &self.summary.metadata_indexes {
            if index.name == name {
                let record = mcap::read::metadata(&self.bytes, index).map_err(|e| self.corrupt(&e))?;
                return Ok(Some(record.metadata));
            }
        }
        Ok(None)
    }

    /// The scenario's TOML text embedded in the log.
    pub fn scenario_toml(&self) -> Result<Option<String>, LogError> {
        Ok(self.metadata("scenario")?.and_then(|m| m.get("toml").cloned()))
    }

    /// The messages on `topic`, decoded by `decode` from their channel's message encoding
    /// and data, in log order.
    fn decoded<T>(&self, topic: &str, decode: impl Fn(&str, &[u8]) -> Result<T, String>) -> Result<Vec<T>, LogError> {
        let mut out = Vec::new();
        for message in mcap::MessageStream::new(&self.bytes).map_err(|e| self.corrupt(&e))? {
            let message = message.map_err(|e| self.corrupt(&e))?;
            if message.channel.topic == topic {
                let value =
                    decode(&message.channel.message_encoding, &message.data).map_err(|e| LogError::Corrupt {
                        path: self.path.clone(),
                        problem: format!("message {} on {topic}: {e}", message.sequence),
                    })?;
                out.push(value);
            }
        }
        Ok(out)
    }

    /// The state samples (`/slung/state`), protobuf or JSON.
    pub fn states(&self) -> Result<Vec<StateMessage>, LogError> {
        self.decoded(STATE_TOPIC, StateMessage::decode)
    }

    /// The logged clearances (`/slung/clearance`; none in logs written before it existed).
    pub fn clearances(&self) -> Result<Vec<ClearanceMessage>, LogError> {
        self.decoded(CLEARANCE_TOPIC, |_, data| ClearanceMessage::decode_protobuf(data))
    }

    /// The cable and ground events (`/slung/events`; none in logs without them).
    pub fn events(&self) -> Result<Vec<EventMessage>, LogError> {
        self.decoded(EVENT_TOPIC, |_, data| serde_json::from_slice(data).map_err(|e| e.to_string()))
    }

    /// A team's log: its columns (metadata `team`) and its rows (`/slung/team`), each row a
    /// number per column; `None` for a single vehicle's log. A row that lacks a column, or has
    /// one that is not a number, is a corrupt log.
    pub fn team_rows(&self) -> Result<Option<TeamRows>, LogError> {
        let Some(metadata) = self.metadata(TEAM_METADATA)? else {
            return Ok(None);
        };
        let corrupt = |problem: String| LogError::Corrupt { path: self.path.clone(), problem };
        let columns: Vec<String> = metadata
            .get("columns")
            .ok_or_else(|| corrupt(format!("metadata `{TEAM_METADATA}` has no `columns`")))?
            .split(',')
            .map(String::from)
            .collect();
        let numbers = team_field_numbers(columns.len());
        let rows = self.decoded(TEAM_TOPIC, |encoding, data| match encoding {
            "protobuf" => decode_team_row(data, &numbers),
            "json" => {
                let object: serde_json::Map<String, serde_json::Value> =
                    serde_json::from_slice(data).map_err(|e| e.to_string())?;
                columns
                    .iter()
                    .map(|c| {
                        object.get(c).and_then(serde_json::Value::as_f64).ok_or_else(|| format!("no number `{c}`"))
                    })
                    .collect::<Result<Vec<f64>, String>>()
            }
            other => Err(format!("unknown message encoding {other:?}")),
        })?;
        Ok(Some(TeamRows { columns, rows }))
    }

    fn corrupt(&self, error: &mcap::McapError) -> LogError {
        LogError::Corrupt { path: self.path.clone(), problem: describe(error) }
    }
}

/// What [`recover`] kept of an unfinished log.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// Complete chunks kept.
    pub chunks: usize,
    /// Messages kept.
    pub messages: usize,
    /// Log time of the last message kept, s.
    pub last_time_s: f64,
    /// Bytes after the last complete chunk, lost (an incomplete chunk, or a damaged one and
    /// everything after it).
    pub bytes_lost: usize,
}

/// Writes to `out` every complete, intact chunk of the unfinished log `path` (the temporary
/// file a killed run leaves), with the schemas, channels, metadata and attachments before
/// them, as a complete log; says what was kept and how much was lost. Stops at the first chunk
/// that is incomplete or fails its CRC.
pub fn recover(path: impl AsRef<Path>, out: impl AsRef<Path>) -> Result<Recovered, LogError> {
    let (path, out) = (path.as_ref(), out.as_ref());
    let bytes = std::fs::read(path).map_err(|source| LogError::Unreadable { path: path.to_path_buf(), source })?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(LogError::Corrupt {
            path: path.to_path_buf(),
            problem: "not an MCAP file (it does not start with the MCAP magic bytes)".into(),
        });
    }
    let temp = crate::log::recorder::temporary_path(out);
    let write_error = |e: &dyn std::fmt::Display| LogError::Corrupt {
        path: out.to_path_buf(),
        problem: format!("cannot write: {e}"),
    };
    let file = std::fs::File::create(&temp).map_err(|e| write_error(&e))?;
    let result = copy_complete(&bytes, std::io::BufWriter::new(file));
    let recovered = match result {
        Ok(recovered) => recovered,
        Err(e) => {
            let _ = std::fs::remove_file(&temp);
            return Err(write_error(&e));
        }
    };
    std::fs::rename(&temp, out).map_err(|e| write_error(&e))?;
    Ok(recovered)
}

fn copy_complete(bytes: &[u8], sink: std::io::BufWriter<std::fs::File>) -> Result<Recovered, mcap::McapError> {
    let mut writer = mcap::WriteOptions::new().profile("").library("slung recover").create(sink)?;
    let (mut chunks, mut messages, mut last_time, mut kept_until) = (0usize, 0usize, 0u64, 0usize);
    let mut write = |writer: &mut mcap::Writer<_>, record: Record<'_>| -> Result<(), mcap::McapError> {
        match record {
            Record::Schema { header, data } => {
                writer.add_schema_with_id(header.id, &header.name, &header.encoding, &data)?;
            }
            Record::Channel(c) => {
                writer.add_channel_with_id(c.id, c.schema_id, &c.topic, &c.message_encoding, &c.metadata)?;
            }
            Record::Message { header, data } => {
                writer.write_to_known_channel(&header, &data)?;
                messages += 1;
                last_time = last_time.max(header.log_time);
            }
            Record::Metadata(m) => writer.write_metadata(&m)?,
            Record::Attachment { header, data, .. } => writer.attach(&mcap::Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: header.name,
                media_type: header.media_type,
                data,
            })?,
            _ => {}
        }
        Ok(())
    };
    /// Why the copy stopped before the end of the file.
    enum Stop {
        /// An incomplete or damaged chunk: everything from it on is lost.
        Damaged,
        /// The new log could not be written.
        Write(mcap::McapError),
    }
    let options = LinearReaderOptions::default().with_skip_end_magic(true);
    let scanned = scan(bytes, options, |opcode, data, consumed| {
        match mcap::parse_record(opcode, data).map_err(|_| Stop::Damaged)? {
            Record::Chunk { header, data } => {
                // A chunk is kept whole or not at all: check it before writing any of it.
                let records = chunk_records(header, &data).map_err(|_| Stop::Damaged)?;
                for record in records {
                    write(&mut writer, record).map_err(Stop::Write)?;
                }
                chunks += 1;
                kept_until = consumed;
            }
            Record::DataEnd(_) | Record::Footer(_) => {}
            other => write(&mut writer, other).map_err(Stop::Write)?,
        }
        Ok(())
    });
    if let Err(ScanError::Visit(Stop::Write(e))) = scanned {
        return Err(e);
    }
    writer.finish()?;
    Ok(Recovered {
        chunks,
        messages,
        last_time_s: last_time as f64 * 1e-9,
        bytes_lost: bytes.len().saturating_sub(kept_until),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn logged(dir: &Path) -> (PathBuf, Vec<u8>) {
        let scenario = Scenario::from_toml(
            "name = \"hover\"\nduration_s = 3.0\n[hover]\nposition = [0.0, 0.0, 1.5]\n[log]\ncompression = \"none\"\n",
        )
        .unwrap();
        let path = dir.join("run.mcap");
        scenario.simulation().log(&path).run().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        (path, bytes)
    }

    fn problem_with(dir: &Path, bytes: &[u8]) -> String {
        let path = dir.join("bad.mcap");
        std::fs::write(&path, bytes).unwrap();
        match LogFile::open(&path) {
            Err(LogError::Corrupt { problem, .. }) => problem,
            other => panic!("accepted a corrupt log: {other:?}"),
        }
    }

    #[test]
    fn an_intact_log_reads_back_and_any_flipped_byte_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let (path, bytes) = logged(dir.path());
        let log = LogFile::open(&path).unwrap();
        assert_eq!(log.states().unwrap().len(), 301);
        // A byte inside the first chunk's records: its CRC catches it (uncompressed chunks hold
        // the JSON state as text, which would otherwise decode to wrong numbers or fail late).
        let first = log.summary().chunk_indexes[0].chunk_start_offset as usize;
        let mut flipped = bytes.clone();
        flipped[first + 200] ^= 0x10;
        assert_eq!(problem_with(dir.path(), &flipped), "chunk 1: CRC mismatch");
        // Every single-bit flip anywhere past the magic is refused (sampled every 97 bytes).
        let mut refused = 0;
        for at in (8..bytes.len() - 8).step_by(97) {
            let mut one = bytes.clone();
            one[at] ^= 0x01;
            let path = dir.path().join("flip.mcap");
            std::fs::write(&path, &one).unwrap();
            if LogFile::open(&path).is_err() {
                refused += 1;
            }
        }
        assert_eq!(refused, (8..bytes.len() - 8).step_by(97).count());
        assert!(problem_with(dir.path(), &bytes[..bytes.len() / 2]).starts_with("truncated"));
        assert!(problem_with(dir.path(), b"not a log at all").starts_with("not an MCAP file"));
    }
}
