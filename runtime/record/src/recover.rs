//! [`recover`]: a complete, indexed MCAP file rebuilt from what survives of one that was never
//! finished (the recorder or the launcher killed, the disk full, power lost).
//!
//! Such a file has no summary section or footer, and its last record may be cut anywhere; the
//! standard readers (Python `mcap`'s `make_reader`, the `mcap` CLI) refuse it. This walks the
//! file record by record from the start: every record that is there whole is kept (schemas,
//! channels, metadata, attachments, and every chunk whose records decode and whose CRC matches),
//! in file order and with the original schema and channel ids; a chunk that is damaged is
//! skipped as a whole and the walk goes on with the next record. The walk stops at the first
//! record that is cut off or cannot be framed. The result is written as a new file with its own
//! chunks, message indexes, summary and footer, through [`coop_output::AtomicFile`] (it appears
//! whole or not at all), and [`Recovery`] says what was kept and what was lost.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read};
use std::path::{Path, PathBuf};

use coop_output::AtomicFile;
use mcap::read::ChunkReader;
use mcap::records::{op, MessageHeader, Record};
use mcap::{WriteOptions, Writer};

use super::RecordError;

/// Largest record read into memory (a chunk of coop's recorder is about 0.2 MB): a damaged
/// length field cannot make recovery allocate the whole disk.
pub const MAX_RECORD_BYTES: u64 = 1 << 30;

/// Bytes of a record's opcode and length.
const RECORD_PREFIX: usize = 9;

/// What was recovered from one channel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelRecovery {
    pub id: u16,
    pub topic: String,
    pub messages: u64,
    /// Log times of its first and last recovered message (ns).
    pub first_log_time: Option<u64>,
    pub last_log_time: Option<u64>,
}

/// A chunk that was there whole but could not be used.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DamagedChunk {
    /// Byte offset of the chunk record in the input.
    pub offset: u64,
    /// Log times its header claims it held (ns).
    pub message_start_time: u64,
    pub message_end_time: u64,
    pub reason: String,
}

/// Why the walk stopped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ending {
    /// The data section ended with its Data End record: the input was finished (its summary
    /// and footer are rebuilt, not copied).
    Finished,
    /// The input ends exactly after a record: nothing is cut, only the summary and footer
    /// are missing.
    AtRecordBoundary,
    /// The input ends inside its 8-byte magic or the record that starts at `offset`.
    Cut {
        offset: u64,
        /// The record's opcode and length, if its 9-byte prefix is there.
        opcode: Option<u8>,
        length: Option<u64>,
        /// For a cut chunk whose header survives: the log times and uncompressed bytes it held.
        chunk: Option<CutChunk>,
    },
    /// At `offset` the bytes are not a record (zeros of a tail never written, a length
    /// beyond [`MAX_RECORD_BYTES`], a record that does not parse).
    Unreadable { offset: u64, reason: String },
}

/// What the header of a cut chunk says was in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CutChunk {
    pub message_start_time: u64,
    pub message_end_time: u64,
    pub uncompressed_size: u64,
}

/// What [`recover`] kept and lost.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Recovery {
    pub input: PathBuf,
    pub output: PathBuf,
    /// Size of the input (bytes).
    pub input_bytes: u64,
    /// Bytes from the start of the input up to the end of the last record read whole; the
    /// rest (`input_bytes - intact_bytes`) is lost.
    pub intact_bytes: u64,
    pub profile: String,
    pub library: String,
    pub schemas: usize,
    /// Channels in order of their ids.
    pub channels: Vec<ChannelRecovery>,
    pub chunks: usize,
    pub damaged_chunks: Vec<DamagedChunk>,
    pub attachments: usize,
    pub metadata: usize,
    /// Messages on a channel the file never defined (dropped: a reader could not decode them).
    pub orphan_messages: u64,
    pub ending: Ending,
}

impl Recovery {
    /// Messages written to the output.
    pub fn messages(&self) -> u64 {
        self.channels.iter().map(|c| c.messages).sum()
    }

    /// Bytes of the input after the last record read whole.
    pub fn lost_bytes(&self) -> u64 {
        self.input_bytes - self.intact_bytes
    }

    /// Whether anything of the input was not carried over.
    pub fn lost_anything(&self) -> bool {
        !self.damaged_chunks.is_empty()
            || self.orphan_messages > 0
            || !matches!(self.ending, Ending::Finished | Ending::AtRecordBoundary)
    }
}

/// Rebuilds `input` into `output` (replaced whole if it exists; it must not be `input`).
pub fn recover(input: &Path, output: &Path) -> Result<Recovery, RecordError> {
    let read_err = |source| RecordError::Read {
        path: input.to_path_buf(),
        source,
    };
    if same_file(input, output) {
        return Err(RecordError::BadOptions(format!(
            "the recovered file must not replace its input {}",
            input.display()
        )));
    }
    let file = File::open(input).map_err(read_err)?;
    let input_bytes = file.metadata().map_err(read_err)?.len();
    let mut reader = BufReader::with_capacity(1 << 20, file);

    let out = AtomicFile::create(output)?;
    let write_options = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0);
    let mut walk = Walk {
        input,
        output,
        input_bytes,
        pos: 0,
        header: None,
        writer: None,
        write_options,
        out: Some(out),
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        chunks: 0,
        damaged: Vec::new(),
        attachments: 0,
        metadata: 0,
        orphans: 0,
        body: Vec::new(),
    };
    let ending = walk.run(&mut reader)?;
    walk.finish(ending)
}

/// The walk's state: where it is, what it kept, and the output writer (created once the
/// header is known, so the output keeps the input's profile).
struct Walk<'p> {
    input: &'p Path,
    output: &'p Path,
    input_bytes: u64,
    pos: u64,
    header: Option<mcap::records::Header>,
    writer: Option<Writer<BufWriter<AtomicFile>>>,
    write_options: WriteOptions,
    out: Option<AtomicFile>,
    schemas: BTreeMap<u16, SchemaKey>,
    channels: BTreeMap<u16, ChannelRecovery>,
    chunks: usize,
    damaged: Vec<DamagedChunk>,
    attachments: usize,
    metadata: usize,
    orphans: u64,
    body: Vec<u8>,
}

/// A schema's identity, to tell a repeated definition from a conflicting one.
#[derive(Clone, Debug, PartialEq, Eq)]
struct SchemaKey {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// One record of a chunk, staged until the whole chunk proved intact.
enum Staged {
    Schema(u16, SchemaKey),
    Channel(mcap::records::Channel),
    Message(MessageHeader, Vec<u8>),
}

impl Walk<'_> {
    fn run(&mut self, reader: &mut impl Read) -> Result<Ending, RecordError> {
        let mut magic = [0u8; 8];
        let got = read_up_to(reader, &mut magic).map_err(|e| self.read_err(e))?;
        if magic[..got] != mcap::MAGIC[..got] {
            return Err(RecordError::BadOptions(format!(
                "{} is not an MCAP file (it does not start with the MCAP magic)",
                self.input.display()
            )));
        }
        if got < magic.len() {
            return Ok(Ending::Cut {
                offset: 0,
                opcode: None,
                length: None,
                chunk: None,
            });
        }
        self.pos = 8;
        loop {
            let offset = self.pos;
            if offset == self.input_bytes {
                return Ok(Ending::AtRecordBoundary);
            }
            let mut prefix = [0u8; RECORD_PREFIX];
            let got = read_up_to(reader, &mut prefix).map_err(|e| self.read_err(e))?;
            if got < RECORD_PREFIX {
                let opcode = (got >= 1).then_some(prefix[0]);
                return Ok(Ending::Cut {
                    offset,
                    opcode,
                    length: None,
                    chunk: None,
                });
            }
            let opcode = prefix[0];
            let length = u64::from_le_bytes(prefix[1..].try_into().expect("8 bytes"));
            if opcode == 0 {
                return Ok(Ending::Unreadable {
                    offset,
                    reason: "opcode 0 (zero bytes: a tail that was never written)".into(),
                });
            }
            let remaining = self.input_bytes - offset - RECORD_PREFIX as u64;
            if length > MAX_RECORD_BYTES && length <= remaining {
                return Ok(Ending::Unreadable {
                    offset,
                    reason: format!(
                        "a record of {length} bytes, more than the {MAX_RECORD_BYTES} read"
                    ),
                });
            }
            // The prefix says how long the record is; only the bytes that are there are read.
            let present = length.min(remaining).min(MAX_RECORD_BYTES) as usize;
            self.body.clear();
            self.body.resize(present, 0);
            let got = read_up_to(reader, &mut self.body).map_err(|e| self.read_err(e))?;
            if (got as u64) < length {
                let chunk = (opcode == op::CHUNK)
                    .then(|| cut_chunk(&self.body[..got]))
                    .flatten();
                return Ok(Ending::Cut {
                    offset,
                    opcode: Some(opcode),
                    length: Some(length),
                    chunk,
                });
            }
            let body = std::mem::take(&mut self.body);
            let step = self.record(offset, opcode, &body);
            self.body = body;
            match step? {
                Step::Next => self.pos = offset + RECORD_PREFIX as u64 + length,
                Step::Stop(ending) => {
                    if ending == Ending::Finished {
                        self.pos = offset + RECORD_PREFIX as u64 + length;
                    }
                    return Ok(ending);
                }
            }
        }
    }

    /// Handles one whole top-level record.
    fn record(&mut self, offset: u64, opcode: u8, body: &[u8]) -> Result<Step, RecordError> {
        let record = match mcap::parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) if opcode == op::CHUNK => {
                // A chunk that frames but does not parse: skip it, later chunks may be fine.
                self.damaged.push(DamagedChunk {
                    offset,
                    message_start_time: 0,
                    message_end_time: 0,
                    reason: e.to_string(),
                });
                return Ok(Step::Next);
            }
            Err(e) => {
                return Ok(Step::Stop(Ending::Unreadable {
                    offset,
                    reason: format!("record with opcode {opcode:#04x} does not parse: {e}"),
                }))
            }
        };
        match record {
            Record::Header(h) if self.header.is_none() => self.header = Some(h),
            Record::Schema { header, data } => {
                let key = SchemaKey {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                };
                self.add_schema(header.id, key)?;
            }
            Record::Channel(c) => self.add_channel(c)?,
            Record::Message { header, data } => self.add_message(&header, &data)?,
            Record::Chunk { header, data } => {
                let (start, end) = (header.message_start_time, header.message_end_time);
                match stage_chunk(header, &data) {
                    Ok(staged) => {
                        for s in staged {
                            match s {
                                Staged::Schema(id, key) => self.add_schema(id, key)?,
                                Staged::Channel(c) => self.add_channel(c)?,
                                Staged::Message(h, d) => self.add_message(&h, &d)?,
                            }
                        }
                        self.chunks += 1;
                    }
                    Err(reason) => self.damaged.push(DamagedChunk {
                        offset,
                        message_start_time: start,
                        message_end_time: end,
                        reason,
                    }),
                }
            }
            Record::Attachment { header, data, .. } => {
                let attachment = mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                };
                let w = self.writer()?;
                w.attach(&attachment).map_err(|e| self.write_err(e))?;
                self.attachments += 1;
            }
            Record::Metadata(m) => {
                let w = self.writer()?;
                w.write_metadata(&m).map_err(|e| self.write_err(e))?;
                self.metadata += 1;
            }
            Record::DataEnd(_) | Record::Footer(_) => return Ok(Step::Stop(Ending::Finished)),
            // Indexes and statistics are rebuilt; unknown (private) records are skipped.
            _ => {}
        }
        Ok(Step::Next)
    }

    fn add_schema(&mut self, id: u16, key: SchemaKey) -> Result<(), RecordError> {
        if id == 0 || self.schemas.contains_key(&id) {
            // Id 0 is "no schema"; a repeated definition keeps the first.
            return Ok(());
        }
        let w = self.writer()?;
        w.add_schema_with_id(id, &key.name, &key.encoding, &key.data)
            .map_err(|e| self.write_err(e))?;
        self.schemas.insert(id, key);
        Ok(())
    }

    fn add_channel(&mut self, c: mcap::records::Channel) -> Result<(), RecordError> {
        if self.channels.contains_key(&c.id) {
            return Ok(());
        }
        if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
            // A channel whose schema was lost cannot be decoded; its messages become orphans.
            return Ok(());
        }
        let w = self.writer()?;
        w.add_channel_with_id(
            c.id,
            c.schema_id,
            &c.topic,
            &c.message_encoding,
            &c.metadata,
        )
        .map_err(|e| self.write_err(e))?;
        self.channels.insert(
            c.id,
            ChannelRecovery {
                id: c.id,
                topic: c.topic,
                messages: 0,
                first_log_time: None,
                last_log_time: None,
            },
        );
        Ok(())
    }

    fn add_message(&mut self, header: &MessageHeader, data: &[u8]) -> Result<(), RecordError> {
        if !self.channels.contains_key(&header.channel_id) {
            self.orphans += 1;
            return Ok(());
        }
        let w = self.writer()?;
        w.write_to_known_channel(header, data)
            .map_err(|e| self.write_err(e))?;
        let ch = self
            .channels
            .get_mut(&header.channel_id)
            .expect("checked above");
        ch.messages += 1;
        ch.first_log_time.get_or_insert(header.log_time);
        ch.last_log_time = Some(header.log_time);
        Ok(())
    }

    /// The output writer, created on first use with the input's profile.
    fn writer(&mut self) -> Result<&mut Writer<BufWriter<AtomicFile>>, RecordError> {
        if self.writer.is_none() {
            let out = self.out.take().expect("the output is taken once");
            let (profile, library) = match &self.header {
                Some(h) => (h.profile.clone(), h.library.clone()),
                None => (String::new(), String::new()),
            };
            let options = self
                .write_options
                .clone()
                .profile(profile)
                .library(recovered_library(&library));
            let w = Writer::with_options(BufWriter::with_capacity(1 << 16, out), options)
                .map_err(|e| self.write_err(e))?;
            self.writer = Some(w);
        }
        Ok(self.writer.as_mut().expect("created above"))
    }

    /// Writes the summary and footer, puts the output in place, and reports.
    fn finish(mut self, ending: Ending) -> Result<Recovery, RecordError> {
        let intact_bytes = match &ending {
            Ending::Cut { offset, .. } | Ending::Unreadable { offset, .. } => *offset,
            Ending::AtRecordBoundary => self.input_bytes,
            Ending::Finished => self.pos,
        };
        self.writer()?;
        let mut writer = self.writer.take().expect("created above");
        writer.finish().map_err(|e| self.write_err(e))?;
        let out = writer
            .into_inner()
            .into_inner()
            .map_err(|e| RecordError::Io {
                path: self.output.to_path_buf(),
                source: e.into_error(),
            })?;
        out.commit()?;
        let (profile, library) = match self.header.take() {
            Some(h) => (h.profile, h.library),
            None => (String::new(), String::new()),
        };
        Ok(Recovery {
            input: self.input.to_path_buf(),
            output: self.output.to_path_buf(),
            input_bytes: self.input_bytes,
            intact_bytes,
            profile,
            library,
            schemas: self.schemas.len(),
            channels: self.channels.into_values().collect(),
            chunks: self.chunks,
            damaged_chunks: self.damaged,
            attachments: self.attachments,
            metadata: self.metadata,
            orphan_messages: self.orphans,
            ending,
        })
    }

    fn read_err(&self, source: std::io::Error) -> RecordError {
        RecordError::Read {
            path: self.input.to_path_buf(),
            source,
        }
    }

    fn write_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Write {
            path: self.output.to_path_buf(),
            source,
        }
    }
}

enum Step {
    Next,
    Stop(Ending),
}

/// Decodes every record of a chunk; any failure (decompression, framing, CRC) rejects the
/// whole chunk, so a damaged chunk never contributes half its messages.
fn stage_chunk(header: mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<Staged>, String> {
    let reader = ChunkReader::new(header, data).map_err(|e| e.to_string())?;
    let mut staged = Vec::new();
    for record in reader {
        match record.map_err(|e| e.to_string())? {
            Record::Schema { header, data } => staged.push(Staged::Schema(
                header.id,
                SchemaKey {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                },
            )),
            Record::Channel(c) => staged.push(Staged::Channel(c)),
            Record::Message { header, data } => {
                staged.push(Staged::Message(header, data.into_owned()))
            }
            _ => {}
        }
    }
    Ok(staged)
}

/// The header of a cut chunk body, if enough of it is there and it was ever filled in: start,
/// end, uncompressed size (a chunk still being written has placeholders there).
fn cut_chunk(body: &[u8]) -> Option<CutChunk> {
    let u64_at = |at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(body.get(at..at + 8)?.try_into().ok()?))
    };
    let chunk = CutChunk {
        message_start_time: u64_at(0)?,
        message_end_time: u64_at(8)?,
        uncompressed_size: u64_at(16)?,
    };
    (chunk.uncompressed_size != OPEN_CHUNK_LENGTH).then_some(chunk)
}

/// The length field of a chunk the writer was still filling: mcap's writer streams a chunk
/// with this placeholder as its record length and sizes and fills them in when it closes it.
const OPEN_CHUNK_LENGTH: u64 = u64::MAX;

/// The output's library field: who wrote it, and who wrote the original.
fn recovered_library(original: &str) -> String {
    let me = concat!("coop-record ", env!("CARGO_PKG_VERSION"), " recover");
    if original.is_empty() {
        me.to_owned()
    } else {
        format!("{me} (from {original})")
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_up_to(reader: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match reader.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Whether `a` and `b` name one existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

impl std::fmt::Display for Recovery {
    /// What was kept, per channel, and what was lost.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "recovered {} messages on {} channels ({} schemas, {} chunks) from {} into {}",
            self.messages(),
            self.channels.len(),
            self.schemas,
            self.chunks,
            self.input.display(),
            self.output.display()
        )?;
        let width = self
            .channels
            .iter()
            .map(|c| c.topic.len())
            .max()
            .unwrap_or(0);
        for c in &self.channels {
            let span = match (c.first_log_time, c.last_log_time) {
                (Some(a), Some(b)) => format!("  t {} .. {} s", secs(a), secs(b)),
                _ => String::new(),
            };
            let plural = if c.messages == 1 { "" } else { "s" };
            writeln!(
                f,
                "  {:width$}  {:>9} message{plural}{span}",
                c.topic, c.messages
            )?;
        }
        if self.attachments + self.metadata > 0 {
            writeln!(
                f,
                "  {} attachments, {} metadata records",
                self.attachments, self.metadata
            )?;
        }
        for d in &self.damaged_chunks {
            writeln!(
                f,
                "lost: the damaged chunk at byte {} (t {} .. {} s): {}",
                d.offset,
                secs(d.message_start_time),
                secs(d.message_end_time),
                d.reason
            )?;
        }
        if self.orphan_messages > 0 {
            writeln!(
                f,
                "lost: {} messages on channels the file never defined",
                self.orphan_messages
            )?;
        }
        match &self.ending {
            Ending::Finished => writeln!(f, "nothing lost: the input was a finished file"),
            Ending::AtRecordBoundary => writeln!(
                f,
                "nothing lost but the summary and footer (rebuilt): the input ends after a whole record"
            ),
            Ending::Cut {
                offset,
                opcode,
                length,
                chunk,
            } => {
                let what = match (opcode, length) {
                    (None, _) if *offset == 0 => "inside the file's magic".to_owned(),
                    (None, _) => "inside the prefix of a record".to_owned(),
                    (Some(op), None) => format!("inside the prefix of a {} record", name(*op)),
                    (Some(op::CHUNK), Some(OPEN_CHUNK_LENGTH)) => format!(
                        "inside the chunk that was being written when it stopped ({} bytes \
                         of it there; its size and times are written only when it closes)",
                        self.input_bytes - offset - RECORD_PREFIX as u64
                    ),
                    (Some(op), Some(len)) => format!(
                        "inside a {} record of {len} bytes ({} of them there)",
                        name(*op),
                        self.input_bytes - offset - RECORD_PREFIX as u64
                    ),
                };
                write!(
                    f,
                    "lost: the last {} bytes (from byte {offset} of {}): the file ends {what}",
                    self.lost_bytes(),
                    self.input_bytes
                )?;
                if let Some(c) = chunk {
                    write!(
                        f,
                        "; that chunk held {} bytes of messages from t {} to {} s",
                        c.uncompressed_size,
                        secs(c.message_start_time),
                        secs(c.message_end_time)
                    )?;
                }
                writeln!(f)
            }
            Ending::Unreadable { offset, reason } => writeln!(
                f,
                "lost: the last {} bytes (from byte {offset} of {}): {reason}",
                self.lost_bytes(),
                self.input_bytes
            ),
        }
    }
}

/// A log time in ns as seconds with ms.
fn secs(ns: u64) -> String {
    format!("{:.3}", ns as f64 * 1e-9)
}

/// A record type's name for messages.
fn name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}
