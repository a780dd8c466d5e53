//! [`McapRecorder`]: a [`RunObserver`] that writes every sample of a run to an MCAP file.
//!
//! Durability: messages go into zstd-compressed chunks, and the recorder closes a chunk and
//! flushes it to the OS (`mcap::Writer::flush`) once it holds [`RecordOptions::chunk_bytes`] of
//! JSON or spans [`RecordOptions::chunk_span_s`] of sample time, whichever comes first. Every
//! closed chunk is in the file and readable even if the process dies right after (SIGKILL, a
//! crashed peer, Ctrl-C without a handler): a reader that tolerates a missing footer
//! ([`super::RecordedRun::open`], `mcap recover`) returns every message up to the last closed chunk;
//! only the open chunk is lost. [`McapRecorder::finish_file`] (or the trait's `finish`) writes the
//! summary section and footer, making the file indexed and complete. Power loss is not covered
//! (no fsync per chunk), only process death.
//!
//! Atomicity: the recording is written to a partial file beside the target
//! (`<stem>.<tag>.partial.mcap`, [`McapRecorder::partial_path`]) and renamed over the target only
//! by a successful [`McapRecorder::finish_file`]: an existing file of that name is kept whole
//! until then, and never truncated by a failing run. After a crash or a failed finish the partial
//! file stays (unless [`McapRecorder::keep_partial_on_failure`] said otherwise); `coop recover`
//! turns it into a complete file.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use coop_output::{AtomicFile, Leftover};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};

use super::json::JsonObject;
use super::meta::RecordedMeta;
use super::schema;
use super::RecordError;
use coop_engine::observe::{AgentSample, EdgeSample, RunMeta, RunObserver};

/// When chunks close, and whether they are compressed.
#[derive(Clone, Copy, Debug)]
pub struct RecordOptions {
    /// Close the chunk once its messages reach this many bytes of (uncompressed) JSON.
    pub chunk_bytes: usize,
    /// Close the chunk once sample time has advanced this far since its first message (s). In
    /// real time this bounds what a crash can lose to about this much wall time.
    pub chunk_span_s: f64,
    /// zstd-compress chunks (about 2.7x smaller: round-trip floats carry up to 17 digits).
    pub compress: bool,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            chunk_bytes: 512 * 1024,
            chunk_span_s: 0.5,
            compress: true,
        }
    }
}

/// A channel added with [`McapRecorder::add_json_channel`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExtraChannel(usize);

/// Per-channel state: the MCAP channel id and the next sequence number.
#[derive(Debug)]
struct Channel {
    id: u16,
    sequence: u32,
    topic: String,
}

/// Records a run into an MCAP file: `/run/meta` once, `/agent/<name>` and `/edge/<a>-<b>` at
/// every control step (JSON messages with JSON schemas, log time = sample time in ns).
///
/// Samples are serialised into one reused buffer. The first error (bad sample time, unknown
/// index, I/O) is kept, recording stops, and `finish` reports it after closing the file.
pub struct McapRecorder {
    path: PathBuf,
    partial: PathBuf,
    keep_partial: bool,
    options: RecordOptions,
    writer: Option<Writer<BufWriter<AtomicFile>>>,
    started: bool,
    agents: Vec<Channel>,
    edges: Vec<Channel>,
    extra: Vec<Channel>,
    json: JsonObject,
    /// JSON bytes and first log time of the open chunk.
    chunk_bytes: usize,
    chunk_start_ns: Option<u64>,
    chunk_span_ns: u64,
    messages: u64,
    error: Option<RecordError>,
}

/// Bytes a message record adds to a chunk besides its data (opcode, length, header).
const MESSAGE_RECORD_OVERHEAD: usize = 1 + 8 + 2 + 4 + 8 + 8;

/// Largest sample time that fits a u64 nanosecond log time (about 584 years).
const MAX_T_S: f64 = 1.8e10;

impl McapRecorder {
    /// Starts a recording that becomes `path` when finished, with the default [`RecordOptions`].
    /// Fails at once when `path`'s directory cannot be written.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, RecordError> {
        Self::create_with(path, RecordOptions::default())
    }

    pub fn create_with(
        path: impl AsRef<Path>,
        options: RecordOptions,
    ) -> Result<Self, RecordError> {
        let path = path.as_ref().to_path_buf();
        if !(options.chunk_span_s.is_finite() && options.chunk_span_s > 0.0) {
            return Err(RecordError::BadOptions(format!(
                "chunk_span_s must be a positive number of seconds, got {}",
                options.chunk_span_s
            )));
        }
        let mut file = AtomicFile::create(&path)?;
        if file.is_in_place() {
            // mcap's writer seeks back to fill in each chunk's length; a device or pipe
            // (`/dev/null`) cannot be, and would panic it.
            return Err(RecordError::Create {
                path,
                source: std::io::Error::other(
                    "it is a device or pipe; an MCAP recording needs a regular file",
                ),
            });
        }
        file.set_leftover(Leftover::Keep);
        let partial = file.temp_path().to_path_buf();
        let write_options = WriteOptions::new()
            .library(concat!("coop-record ", env!("CARGO_PKG_VERSION")))
            .compression(options.compress.then_some(Compression::Zstd))
            // We close chunks ourselves (see the module comment), and compress on this thread:
            // no zstd worker threads competing with control loops.
            .chunk_size(None)
            .compression_threads(0);
        let mut writer =
            Writer::with_options(BufWriter::with_capacity(64 * 1024, file), write_options)
                .map_err(|source| RecordError::Write {
                    path: path.clone(),
                    source,
                })?;
        // Put the header on disk now: even a run that dies at once leaves a recognisable file.
        writer.flush().map_err(|source| RecordError::Write {
            path: path.clone(),
            source,
        })?;
        Ok(Self {
            path,
            partial,
            keep_partial: true,
            options,
            writer: Some(writer),
            started: false,
            agents: Vec::new(),
            edges: Vec::new(),
            extra: Vec::new(),
            json: JsonObject::with_capacity(4096),
            chunk_bytes: 0,
            chunk_start_ns: None,
            chunk_span_ns: (options.chunk_span_s * 1e9) as u64,
            messages: 0,
            error: None,
        })
    }

    /// The file the recording becomes when finished.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The partial file the recording is written to until it is finished.
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Whether a failed finish leaves the partial file for `coop recover` (default) or removes
    /// it (`coop sim`, whose run can simply be repeated, frees the space).
    pub fn keep_partial_on_failure(&mut self, keep: bool) {
        self.keep_partial = keep;
    }

    /// Messages written so far (including `/run/meta`).
    pub fn messages_written(&self) -> u64 {
        self.messages
    }

    /// Creates the channels and logs `/run/meta` at t = 0, then closes that first chunk so the
    /// file names its channels even if the run dies in its first step.
    pub fn start_run(&mut self, meta: &RunMeta) -> Result<(), RecordError> {
        if self.started {
            return Err(RecordError::AlreadyStarted {
                path: self.path.clone(),
            });
        }
        let recorded = RecordedMeta::from_run(meta).map_err(|reason| RecordError::BadMeta {
            path: self.path.clone(),
            reason,
        })?;
        let path = self.path.clone();
        let mcap_err = |source| RecordError::Write {
            path: path.clone(),
            source,
        };
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Finished { path: path.clone() })?;

        let meta_schema = writer
            .add_schema(
                schema::META_SCHEMA_NAME,
                "jsonschema",
                schema::META_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;
        let agent_schema = writer
            .add_schema(
                schema::AGENT_SCHEMA_NAME,
                "jsonschema",
                schema::AGENT_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;
        let edge_schema = writer
            .add_schema(
                schema::EDGE_SCHEMA_NAME,
                "jsonschema",
                schema::EDGE_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;

        let meta_channel = writer
            .add_channel(meta_schema, schema::META_TOPIC, "json", &BTreeMap::new())
            .map_err(mcap_err)?;
        self.agents.clear();
        for a in &recorded.agents {
            let metadata = BTreeMap::from([
                ("agent".to_owned(), a.name.clone()),
                ("model".to_owned(), a.model.clone()),
                ("method".to_owned(), a.method.clone()),
            ]);
            let id = writer
                .add_channel(agent_schema, &a.topic, "json", &metadata)
                .map_err(mcap_err)?;
            self.agents.push(Channel {
                id,
                sequence: 0,
                topic: a.topic.clone(),
            });
        }
        self.edges.clear();
        for e in &recorded.edges {
            let metadata =
                BTreeMap::from([("a".to_owned(), e.a.clone()), ("b".to_owned(), e.b.clone())]);
            let id = writer
                .add_channel(edge_schema, &e.topic, "json", &metadata)
                .map_err(mcap_err)?;
            self.edges.push(Channel {
                id,
                sequence: 0,
                topic: e.topic.clone(),
            });
        }

        let data = serde_json::to_vec(&recorded).map_err(|source| RecordError::BadMeta {
            path: path.clone(),
            reason: source.to_string(),
        })?;
        let header = MessageHeader {
            channel_id: meta_channel,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        writer
            .write_to_known_channel(&header, &data)
            .map_err(mcap_err)?;
        writer.flush().map_err(mcap_err)?;
        self.messages += 1;
        self.started = true;
        Ok(())
    }

    /// Adds a channel of JSON messages beyond the run's own, e.g. timing statistics of an agent
    /// process. Call after `start`; `json_schema` is the JSON Schema text of its messages.
    pub fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<ExtraChannel, RecordError> {
        self.add_channel(
            topic,
            schema_name,
            "jsonschema",
            json_schema.as_bytes(),
            "json",
        )
    }

    /// Adds a channel of messages in any encoding, e.g. Foxglove's well-known protobuf messages
    /// (`schema_encoding` `"protobuf"` with the schema's file descriptor set, `message_encoding`
    /// `"protobuf"`). Its messages are written with [`McapRecorder::write_json`], which takes
    /// the encoded bytes whatever their encoding.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema_data: &[u8],
        message_encoding: &str,
    ) -> Result<ExtraChannel, RecordError> {
        let path = self.path.clone();
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Finished { path: path.clone() })?;
        let mcap_err = |source| RecordError::Write {
            path: path.clone(),
            source,
        };
        let schema = writer
            .add_schema(schema_name, schema_encoding, schema_data)
            .map_err(mcap_err)?;
        let id = writer
            .add_channel(schema, topic, message_encoding, &BTreeMap::new())
            .map_err(mcap_err)?;
        self.extra.push(Channel {
            id,
            sequence: 0,
            topic: topic.to_owned(),
        });
        Ok(ExtraChannel(self.extra.len() - 1))
    }

    /// Writes one message (already serialised: JSON, or the channel's encoding) to a channel
    /// from `add_json_channel` or `add_channel`, at sample time `t_s`. Errors are kept and reported by `finish`, like the samples' own.
    pub fn write_json(&mut self, channel: ExtraChannel, t_s: f64, json: &[u8]) {
        if self.error.is_some() || self.writer.is_none() {
            return;
        }
        let Some(ch) = self.extra.get_mut(channel.0) else {
            let count = self.extra.len();
            self.fail(RecordError::UnknownChannel {
                path: self.path.clone(),
                kind: "extra channel",
                index: channel.0,
                count,
            });
            return;
        };
        let Some(log_time) = Self::log_time(t_s) else {
            let topic = ch.topic.clone();
            self.fail(RecordError::BadTime {
                path: self.path.clone(),
                topic,
                t_s,
            });
            return;
        };
        let header = MessageHeader {
            channel_id: ch.id,
            sequence: ch.sequence,
            log_time,
            publish_time: log_time,
        };
        ch.sequence = ch.sequence.wrapping_add(1);
        self.write_message(&header, json);
    }

    /// Closes the open chunk and hands it to the OS. The chunk policy calls this by itself; a
    /// recorder process may also call it on a wall-clock timer.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.chunk_bytes = 0;
        self.chunk_start_ns = None;
        if let Some(writer) = self.writer.as_mut() {
            writer.flush().map_err(|source| RecordError::Write {
                path: self.path.clone(),
                source,
            })?;
        }
        Ok(())
    }

    /// Writes the summary section and footer, flushes and syncs the file. Returns the first
    /// error met while recording, if any (the file is closed either way).
    pub fn finish_file(&mut self) -> Result<(), RecordError> {
        if let Some(writer) = self.writer.take() {
            // A recording cut short by a write error is not put in place of an existing file;
            // one stopped by a bad sample is whole up to it, and is.
            let io_failed = matches!(
                self.error,
                Some(RecordError::Write { .. } | RecordError::Io { .. } | RecordError::Output(_))
            );
            if let Err(e) = close(&self.path, writer, !io_failed) {
                self.error.get_or_insert(e);
            }
            if self.error.is_some() && !self.keep_partial {
                self.remove_partial();
            }
        }
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn fail(&mut self, error: RecordError) {
        self.error.get_or_insert(error);
    }

    /// Removes a failed recording's partial file; a device or pipe written in place
    /// (`/dev/null`) is its own "partial file" and is never removed.
    fn remove_partial(&self) {
        if self.partial != self.path {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

impl Drop for McapRecorder {
    /// A recorder dropped unfinished keeps its partial file (a crash's evidence) unless told
    /// not to by [`McapRecorder::keep_partial_on_failure`].
    fn drop(&mut self) {
        if !self.keep_partial && self.writer.take().is_some() {
            self.remove_partial();
        }
    }
}

impl McapRecorder {
    /// Log time in ns for sample time `t_s`, or `None` if it is not a time.
    fn log_time(t_s: f64) -> Option<u64> {
        (t_s.is_finite() && (0.0..MAX_T_S).contains(&t_s)).then(|| (t_s * 1e9).round() as u64)
    }

    /// Checks that recording is on and `index` names a channel; returns the log time.
    fn admit(&mut self, edge: bool, index: usize, t_s: f64) -> Option<u64> {
        if self.error.is_some() || self.writer.is_none() {
            return None;
        }
        if !self.started {
            self.fail(RecordError::NotStarted {
                path: self.path.clone(),
            });
            return None;
        }
        let (kind, channels) = if edge {
            ("edge", &self.edges)
        } else {
            ("agent", &self.agents)
        };
        let Some(channel) = channels.get(index) else {
            let count = channels.len();
            self.fail(RecordError::UnknownChannel {
                path: self.path.clone(),
                kind,
                index,
                count,
            });
            return None;
        };
        match Self::log_time(t_s) {
            Some(ns) => Some(ns),
            None => {
                let topic = channel.topic.clone();
                self.fail(RecordError::BadTime {
                    path: self.path.clone(),
                    topic,
                    t_s,
                });
                None
            }
        }
    }

    /// Writes the object in `self.json` to channel `index` and applies the chunk policy.
    fn emit(&mut self, edge: bool, index: usize, log_time: u64) {
        let channel = if edge {
            &mut self.edges[index]
        } else {
            &mut self.agents[index]
        };
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time,
            publish_time: log_time,
        };
        channel.sequence = channel.sequence.wrapping_add(1);
        self.json.end();
        // The buffer is taken out and put back (no allocation) so writing can borrow self.
        let json = std::mem::take(&mut self.json);
        self.write_message(&header, json.bytes());
        self.json = json;
    }

    /// Writes one message and applies the chunk policy.
    fn write_message(&mut self, header: &MessageHeader, data: &[u8]) {
        let Some(writer) = self.writer.as_mut() else {
            return;
        };
        if let Err(source) = writer.write_to_known_channel(header, data) {
            let path = self.path.clone();
            self.fail(RecordError::Write { path, source });
            return;
        }
        self.messages += 1;
        self.chunk_bytes += data.len() + MESSAGE_RECORD_OVERHEAD;
        let first = *self.chunk_start_ns.get_or_insert(header.log_time);
        if self.chunk_bytes >= self.options.chunk_bytes
            || header.log_time.saturating_sub(first) >= self.chunk_span_ns
        {
            if let Err(e) = self.flush() {
                self.fail(e);
            }
        }
    }
}

/// Summary section, footer, flush, then (when `commit`) sync and rename into place: the file is
/// complete once this returns Ok.
fn close(
    path: &Path,
    mut writer: Writer<BufWriter<AtomicFile>>,
    commit: bool,
) -> Result<(), RecordError> {
    writer.finish().map_err(|source| RecordError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    let file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| RecordError::Io {
            path: path.to_path_buf(),
            source: e.into_error(),
        })?;
    if commit {
        file.commit()?;
    }
    Ok(())
}

impl RunObserver for McapRecorder {
    fn start(&mut self, meta: &RunMeta) -> Result<(), coop_engine::observe::ObserverError> {
        Ok(self.start_run(meta)?)
    }

    fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        let Some(log_time) = self.admit(false, index, s.t_s) else {
            return;
        };
        let o = &mut self.json;
        o.begin();
        o.number("t", s.t_s);
        o.array("q", s.q);
        o.array("q_dot", s.q_dot);
        o.array("z", s.z);
        o.array("z_dot", s.z_dot);
        o.array("r", s.r);
        o.array("tau", s.tau);
        o.array("tau_c", s.tau_c);
        o.number("energy_j", s.energy_j);
        o.number("storage_j", s.storage_j);
        o.boolean("singular", s.singular);
        self.emit(false, index, log_time);
    }

    fn edge(&mut self, index: usize, s: &EdgeSample<'_>) {
        let Some(log_time) = self.admit(true, index, s.t_s) else {
            return;
        };
        let o = &mut self.json;
        o.begin();
        o.number("t", s.t_s);
        o.array("wave_a", s.wave_a);
        o.array("wave_b", s.wave_b);
        o.number("power_a_w", s.power_a_w);
        o.number("power_b_w", s.power_b_w);
        o.number("ledger_j", s.ledger_j);
        o.number("error_m", s.error_m);
        self.emit(true, index, log_time);
    }

    fn finish(&mut self) -> Result<(), coop_engine::observe::ObserverError> {
        Ok(self.finish_file()?)
    }
}
