//! Reading a session log back for replay: cycle records, events, config snapshots and
//! flight-recorder dumps, in file order (which is log-time order, as the writer writes it).
//!
//! Reading is linear and ignores the summary, so it works on a file cut short by a crash, a
//! full disk or a copy in progress: everything up to the last complete record is returned, and
//! [`LogReader::report`] says how much of the file that was and why reading stopped.

use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::error::TelemetryError;
use crate::messages::{self, FlightRecorderDump};
use crate::record::{CycleRecord, Event};
use crate::schemas;

/// Largest read handed to the MCAP reader at once, bytes.
const READ_BLOCK: usize = 1 << 20;
/// MCAP magic length, bytes.
const MAGIC_LEN: u64 = 8;
/// Opcode and length prefix of every record, bytes.
const RECORD_PREFIX: u64 = 9;
/// Largest uncompressed size a chunk may claim per compressed byte. The writer's chunks
/// compress about 5:1; the bound keeps a corrupt size field from allocating more than this
/// multiple of the file (the decompressor reserves the claimed size up front).
const MAX_CHUNK_RATIO: u64 = 256;
/// Largest uncompressed chunk, bytes: the writer's largest `chunk_bytes` (1 GiB) and room for
/// the message that crosses it.
const MAX_CHUNK_BYTES: u64 = 2 << 30;

/// Why reading a file stopped before its end.
#[derive(Debug)]
enum Stop {
    /// The MCAP reader's error.
    Mcap(mcap::McapError),
    /// A length inside a record (a string, a map) that runs past the record.
    Length { opcode: u8, len: usize },
    /// A chunk header whose sizes cannot be those of a chunk in this file.
    ChunkSize {
        compression: String,
        compressed: u64,
        uncompressed: u64,
        available: usize,
    },
}

impl From<mcap::McapError> for Stop {
    fn from(e: mcap::McapError) -> Self {
        Self::Mcap(e)
    }
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Mcap(e) => write!(f, "{e}"),
            Self::Length { opcode, len } => write!(
                f,
                "corrupt record (opcode {opcode:#04x}, {len} bytes): a length inside it runs past its end"
            ),
            Self::ChunkSize {
                compression,
                compressed,
                uncompressed,
                available,
            } => write!(
                f,
                "corrupt chunk header: {compressed} compressed bytes ({available} in the record) \
                 claiming {uncompressed} bytes uncompressed (compression {compression:?})"
            ),
        }
    }
}

/// Refuses chunk sizes that no chunk of this file can have, before anything is allocated
/// from them.
fn check_chunk(header: &mcap::records::ChunkHeader, available: usize) -> Result<(), Stop> {
    let compressed = header.compressed_size;
    let uncompressed = header.uncompressed_size;
    let plausible = if header.compression.is_empty() {
        uncompressed == compressed
    } else {
        uncompressed <= compressed.saturating_mul(MAX_CHUNK_RATIO).max(4096)
    };
    if compressed == available as u64 && uncompressed <= MAX_CHUNK_BYTES && plausible {
        return Ok(());
    }
    Err(Stop::ChunkSize {
        compression: header.compression.clone(),
        compressed,
        uncompressed,
        available,
    })
}

/// A config as logged on `/lwr/config`: at session start, at each reload, and at the start of
/// each rotated file (the same text again, so each file stands alone).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigSnapshot {
    /// Log time, epoch ns.
    pub log_time_ns: u64,
    /// Full TOML text.
    pub toml: String,
}

/// One item of a session log.
#[derive(Clone, Debug, PartialEq)]
// Cycles are the bulk of a log; boxing each would cost an allocation per cycle for nothing.
#[allow(clippy::large_enum_variant)]
pub enum LogItem {
    /// One control cycle, bit-exact.
    Cycle(CycleRecord),
    /// An event.
    Event(Event),
    /// A config snapshot.
    Config(ConfigSnapshot),
    /// The cycles before a fault.
    FlightRecorder(FlightRecorderDump),
    /// A metadata record (`config`, and [`crate::SESSION_METADATA`]).
    Metadata(MetadataRecord),
}

/// An MCAP metadata record.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MetadataRecord {
    /// Record name.
    pub name: String,
    /// Its key-value pairs.
    pub entries: std::collections::BTreeMap<String, String>,
}

/// How much of a file could be read.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RecoveryReport {
    /// Size of the file, bytes.
    pub file_bytes: u64,
    /// Bytes up to the end of the last complete record (equal to `file_bytes` when complete).
    pub readable_bytes: u64,
    /// True when the file ended with its footer and end magic.
    pub complete: bool,
    /// Complete chunks read.
    pub chunks: u64,
    /// Messages read, all channels.
    pub messages: u64,
    /// Cycle records decoded.
    pub cycles: u64,
    /// First and last cycle index decoded.
    pub cycle_range: Option<(u64, u64)>,
    /// Why reading stopped early (the MCAP reader's message), if it did.
    pub stopped_by: Option<String>,
}

impl RecoveryReport {
    /// Bytes after the last complete record (lost to truncation or corruption).
    pub fn lost_bytes(&self) -> u64 {
        self.file_bytes.saturating_sub(self.readable_bytes)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Topic {
    ControllerState,
    Events,
    MotionInput,
    Config,
    FlightRecorder,
    Other,
}

/// Opcodes of the records the reader uses; the others (header, footer, indexes, statistics,
/// attachments, summary offsets) are skipped unparsed.
const USED: [u8; 5] = [
    mcap::records::op::SCHEMA,
    mcap::records::op::CHANNEL,
    mcap::records::op::MESSAGE,
    mcap::records::op::CHUNK,
    mcap::records::op::METADATA,
];

/// A cursor over a record's fields that checks every length prefix against what is left.
struct Fields<'a> {
    rest: &'a [u8],
}

impl Fields<'_> {
    fn skip(&mut self, n: u64) -> Result<(), ()> {
        let n = usize::try_from(n).map_err(|_| ())?;
        self.rest = self.rest.get(n..).ok_or(())?;
        Ok(())
    }

    fn u32(&mut self) -> Result<u32, ()> {
        let b = self.rest.get(..4).ok_or(())?;
        let v = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        self.rest = &self.rest[4..];
        Ok(v)
    }

    /// A `u32`-prefixed string or byte array.
    fn bytes(&mut self) -> Result<(), ()> {
        let n = self.u32()?;
        self.skip(u64::from(n))
    }

    /// A map of strings: a `u32` byte length, then that many bytes of string pairs.
    fn string_map(&mut self) -> Result<(), ()> {
        let n = usize::try_from(self.u32()?).map_err(|_| ())?;
        let body = self.rest.get(..n).ok_or(())?;
        self.rest = &self.rest[n..];
        let mut inner = Fields { rest: body };
        while !inner.rest.is_empty() {
            inner.bytes()?;
            inner.bytes()?;
        }
        Ok(())
    }
}

/// Parses a record the reader uses (`None`: one it skips), after checking that every length
/// prefix in it fits in the record: the parser reserves a string's claimed length before
/// reading it, so an unchecked corrupt length would allocate up to 4 GiB.
fn parse(opcode: u8, data: &[u8]) -> Result<Option<Record<'_>>, Stop> {
    if !USED.contains(&opcode) {
        return Ok(None);
    }
    let mut f = Fields { rest: data };
    let fits = match opcode {
        mcap::records::op::SCHEMA => f
            .skip(2)
            .and_then(|()| f.bytes())
            .and_then(|()| f.bytes())
            .and_then(|()| f.bytes()),
        mcap::records::op::CHANNEL => f
            .skip(4)
            .and_then(|()| f.bytes())
            .and_then(|()| f.bytes())
            .and_then(|()| f.string_map()),
        mcap::records::op::CHUNK => f.skip(28).and_then(|()| f.bytes()),
        mcap::records::op::METADATA => f.bytes().and_then(|()| f.string_map()),
        _ => Ok(()),
    };
    if fits.is_err() {
        return Err(Stop::Length {
            opcode,
            len: data.len(),
        });
    }
    Ok(Some(mcap::parse_record(opcode, data)?))
}

/// The records of one chunk, all decoded (and its CRC checked) before any is used.
///
/// The chunk's own record bytes are handed to a second byte reader whose record length
/// limit is the chunk's (checked) uncompressed size, so neither the decompressed buffer nor
/// any record length claimed inside the chunk can allocate beyond that.
fn chunk_records(
    header: &mcap::records::ChunkHeader,
    compressed: usize,
    raw: &[u8],
) -> Result<Vec<Record<'static>>, Stop> {
    check_chunk(header, compressed)?;
    let limit = usize::try_from(header.uncompressed_size)
        .unwrap_or(usize::MAX)
        .max(raw.len());
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_emit_chunks(false)
        .with_validate_chunk_crcs(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(limit);
    let mut reader = LinearReader::new_with_options(options);
    let mut prefix = [0u8; RECORD_PREFIX as usize];
    prefix[0] = mcap::records::op::CHUNK;
    prefix[1..].copy_from_slice(&(raw.len() as u64).to_le_bytes());
    let mut sources: [&[u8]; 2] = [&prefix, raw];
    let mut records = Vec::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let source = sources.iter_mut().find(|s| !s.is_empty());
                let n = match source {
                    Some(source) => {
                        let n = need.min(source.len());
                        reader.insert(n).copy_from_slice(&source[..n]);
                        *source = &source[n..];
                        n
                    }
                    None => 0,
                };
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                if let Some(record) = parse(opcode, data)? {
                    records.push(record.into_owned());
                }
            }
        }
    }
    Ok(records)
}

/// Decoding state separate from the byte reader, so records borrowed from the reader can be
/// handled while this is mutated.
#[derive(Debug, Default)]
struct Decoder {
    /// Schema name and definition text by id.
    schemas: HashMap<u16, (String, Vec<u8>)>,
    channels: HashMap<u16, Topic>,
    pending: VecDeque<Result<LogItem, TelemetryError>>,
    report: RecoveryReport,
}

impl Decoder {
    fn channel(&mut self, ch: &mcap::records::Channel) {
        let expected = match ch.topic.as_str() {
            schemas::TOPIC_CONTROLLER_STATE => Some((
                Topic::ControllerState,
                schemas::CONTROLLER_STATE,
                schemas::controller_state_definition(),
            )),
            schemas::TOPIC_EVENTS => {
                Some((Topic::Events, schemas::EVENT, schemas::event_definition()))
            }
            schemas::TOPIC_CONFIG => {
                Some((Topic::Config, schemas::STRING, schemas::string_definition()))
            }
            schemas::TOPIC_MOTION_INPUT => Some((
                Topic::MotionInput,
                schemas::MOTION_INPUT,
                schemas::motion_input_definition(),
            )),
            schemas::TOPIC_FLIGHT_RECORDER => Some((
                Topic::FlightRecorder,
                schemas::FLIGHT_RECORDER,
                schemas::flight_recorder_definition(),
            )),
            _ => None,
        };
        let topic = match expected {
            Some((topic, name, definition)) => {
                let (found, text) = self.schemas.get(&ch.schema_id).cloned().unwrap_or_default();
                let known = text == definition.as_bytes()
                    || (topic == Topic::Events
                        && schemas::event_definitions_compatible()
                            .iter()
                            .any(|d| text == d.as_bytes()));
                if found == name && ch.message_encoding == "cdr" && !known {
                    self.pending.push_back(Err(TelemetryError::SchemaVersion {
                        topic: ch.topic.clone(),
                        name,
                    }));
                    Topic::Other
                } else if found == name && ch.message_encoding == "cdr" {
                    topic
                } else {
                    self.pending.push_back(Err(TelemetryError::SchemaMismatch {
                        topic: ch.topic.clone(),
                        found,
                        expected: name,
                    }));
                    Topic::Other
                }
            }
            None => Topic::Other,
        };
        self.channels.insert(ch.id, topic);
    }

    fn message(&mut self, header: &mcap::records::MessageHeader, data: &[u8]) {
        self.report.messages += 1;
        let topic = self
            .channels
            .get(&header.channel_id)
            .copied()
            .unwrap_or(Topic::Other);
        let item = match topic {
            Topic::ControllerState => messages::decode_controller_state(data).map(|rec| {
                self.report.cycles += 1;
                self.report.cycle_range = Some(match self.report.cycle_range {
                    None => (rec.cycle, rec.cycle),
                    Some((a, b)) => (a.min(rec.cycle), b.max(rec.cycle)),
                });
                LogItem::Cycle(rec)
            }),
            Topic::Events => messages::decode_event(data).map(LogItem::Event),
            Topic::MotionInput => messages::decode_motion_input(data).map(LogItem::Event),
            Topic::Config => messages::decode_string(data).map(|toml| {
                LogItem::Config(ConfigSnapshot {
                    log_time_ns: header.log_time,
                    toml,
                })
            }),
            Topic::FlightRecorder => {
                messages::decode_flight_recorder(data).map(LogItem::FlightRecorder)
            }
            Topic::Other => return,
        };
        self.pending.push_back(item.map_err(TelemetryError::from));
    }

    /// Handles one record (`raw`: its bytes after the length prefix); `Err` stops reading
    /// (reported, not returned).
    fn record(&mut self, record: Record<'_>, raw: &[u8]) -> Result<(), Stop> {
        match record {
            Record::Schema { header, data } => {
                self.schemas
                    .insert(header.id, (header.name, data.into_owned()));
            }
            Record::Channel(ch) => self.channel(&ch),
            Record::Message { header, data } => self.message(&header, &data),
            Record::Metadata(m) => self.pending.push_back(Ok(LogItem::Metadata(MetadataRecord {
                name: m.name,
                entries: m.metadata,
            }))),
            Record::Chunk { header, data } => {
                // Decode the whole chunk before taking any of it, so a corrupt chunk is
                // dropped whole and `readable_bytes` stays a clean record boundary.
                for rec in chunk_records(&header, data.len(), raw)? {
                    self.record(rec, &[])?;
                }
                self.report.chunks += 1;
            }
            // The footer alone does not make a file complete: the end magic must follow,
            // which the byte reader checks before it reports the end.
            _ => {}
        }
        Ok(())
    }
}

/// Streams a session log file; see the module documentation.
#[derive(Debug)]
pub struct LogReader {
    path: PathBuf,
    file: File,
    reader: LinearReaderHandle,
    decoder: Decoder,
    done: bool,
}

/// `LinearReader` has no `Debug`; this wrapper gives the reader one.
struct LinearReaderHandle(LinearReader);

impl std::fmt::Debug for LinearReaderHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LinearReader")
    }
}

impl LogReader {
    /// Opens a log file (complete or not).
    pub fn open(path: &Path) -> Result<Self, TelemetryError> {
        let file = File::open(path).map_err(|e| TelemetryError::from_io(path, e))?;
        let file_bytes = file
            .metadata()
            .map_err(|e| TelemetryError::from_io(path, e))?
            .len();
        // No record can be longer than the file: this also turns the placeholder length of a
        // chunk that was still open at a crash (all ones) into a clean stop.
        let limit = usize::try_from(file_bytes).unwrap_or(usize::MAX);
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(limit);
        Ok(Self {
            path: path.to_path_buf(),
            file,
            reader: LinearReaderHandle(LinearReader::new_with_options(options)),
            decoder: Decoder {
                report: RecoveryReport {
                    file_bytes,
                    ..RecoveryReport::default()
                },
                ..Decoder::default()
            },
            done: false,
        })
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How much was read so far; final once the iterator has returned `None`.
    pub fn report(&self) -> &RecoveryReport {
        &self.decoder.report
    }

    /// What the byte reader's error means for this file: at a cut, whether it fell between
    /// two records (a writer stopped before the footer) or inside one.
    fn why_stopped(&self, e: &mcap::McapError) -> String {
        let r = &self.decoder.report;
        match e {
            mcap::McapError::UnexpectedEof if r.readable_bytes.max(MAGIC_LEN) >= r.file_bytes => {
                "the file ends after its last complete record, without summary and footer \
                 (the writer stopped before finishing it)"
                    .to_owned()
            }
            mcap::McapError::UnexpectedEof => format!(
                "the file ends in the middle of a record ({} bytes after the last complete one)",
                r.file_bytes.saturating_sub(r.readable_bytes.max(MAGIC_LEN))
            ),
            other => other.to_string(),
        }
    }

    fn stop(&mut self, why: Option<String>) {
        self.done = true;
        self.decoder.report.stopped_by = why;
    }

    /// Advances the byte reader until at least one item is pending or the file ends.
    fn fill(&mut self) {
        while self.decoder.pending.is_empty() && !self.done {
            let event = match self.reader.0.next_event() {
                None => {
                    // The byte reader ends cleanly only after the footer and the end magic.
                    self.decoder.report.complete = true;
                    self.decoder.report.readable_bytes += MAGIC_LEN;
                    self.stop(None);
                    return;
                }
                Some(Err(e)) => {
                    let why = self.why_stopped(&e);
                    self.stop(Some(why));
                    return;
                }
                Some(Ok(event)) => event,
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = self.reader.0.insert(need.clamp(1, READ_BLOCK));
                    match self.file.read(buf) {
                        Ok(n) => self.reader.0.notify_read(n),
                        Err(e) => {
                            let msg = format!("read error: {e}");
                            self.reader.0.notify_read(0);
                            self.stop(Some(msg));
                            return;
                        }
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    let len = RECORD_PREFIX + data.len() as u64;
                    let outcome = parse(opcode, data).and_then(|r| match r {
                        Some(r) => self.decoder.record(r, data),
                        None => Ok(()),
                    });
                    match outcome {
                        Ok(()) => {
                            let report = &mut self.decoder.report;
                            if report.readable_bytes == 0 {
                                report.readable_bytes = MAGIC_LEN;
                            }
                            report.readable_bytes += len;
                        }
                        Err(e) => {
                            self.stop(Some(e.to_string()));
                            return;
                        }
                    }
                }
            }
        }
    }
}

impl Iterator for LogReader {
    type Item = Result<LogItem, TelemetryError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.fill();
        self.decoder.pending.pop_front()
    }
}

/// Reads a whole file, stopping at the first decode error; truncation is not an error (see
/// the report).
pub fn read_all(path: &Path) -> Result<(Vec<LogItem>, RecoveryReport), TelemetryError> {
    let mut reader = LogReader::open(path)?;
    let mut items = Vec::new();
    for item in reader.by_ref() {
        items.push(item?);
    }
    Ok((items, reader.report().clone()))
}
