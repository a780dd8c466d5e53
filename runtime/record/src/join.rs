//! Joining the recordings of a run's hosts into one MCAP file (`coop join --record-out`).
//!
//! Every host's recorder records every agent (their samples cross hosts), so the hosts' files
//! hold the same agent and edge channels; what only one host has (its own channels) is kept
//! too. Each topic is taken whole from the first file that has it, in the order given, and
//! the same topic in a later file is counted as a duplicate and left out: a topic never mixes
//! two hosts' messages.

use mcap::{Compression, WriteOptions};
use std::collections::BTreeMap;
use std::io::{BufWriter, Cursor};
use std::path::{Path, PathBuf};

/// What the join wrote.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct JoinReport {
    pub messages: u64,
    pub channels: usize,
    /// Messages left out because an earlier file has their topic.
    pub duplicates: u64,
    /// Inputs that had no footer (a host's recorder did not finish): read up to the damage.
    pub incomplete: Vec<PathBuf>,
}

/// Why recordings cannot be joined; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum JoinRecordingError {
    #[error("nothing to join")]
    Empty,
    #[error("cannot read MCAP file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("MCAP file {path}: {source}")]
    Damaged {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("{path}: is also an input")]
    OutputIsInput { path: PathBuf },
    #[error("cannot create MCAP file {path}: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing MCAP file {path}: {source}")]
    Flush {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing MCAP file {path}: {source}")]
    Write {
        path: PathBuf,
        source: mcap::McapError,
    },
}

/// Joins `inputs` into `out` (see the module documentation).
pub fn join_recordings(inputs: &[PathBuf], out: &Path) -> Result<JoinReport, JoinRecordingError> {
    if inputs.is_empty() {
        return Err(JoinRecordingError::Empty);
    }
    if inputs.iter().any(|i| i == out) {
        return Err(JoinRecordingError::OutputIsInput {
            path: out.to_path_buf(),
        });
    }
    let write_err = |source| JoinRecordingError::Write {
        path: out.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(out).map_err(|source| JoinRecordingError::Create {
        path: out.to_path_buf(),
        source,
    })?;
    let mut writer = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .profile("coop")
        .create(BufWriter::new(file))
        .map_err(write_err)?;
    let mut report = JoinReport::default();
    // topic -> the input it is taken from
    let mut owner: BTreeMap<String, usize> = BTreeMap::new();
    for (index, path) in inputs.iter().enumerate() {
        let bytes = std::fs::read(path).map_err(|source| JoinRecordingError::Read {
            path: path.clone(),
            source,
        })?;
        let complete = bytes.ends_with(mcap::MAGIC) && mcap::read::footer(&bytes).is_ok();
        if !complete {
            report.incomplete.push(path.clone());
        }
        let options = mcap::sans_io::LinearReaderOptions::default().with_skip_end_magic(true);
        for message in mcap::io::MessageReader::new_with_options(Cursor::new(&bytes), options) {
            let message = match message {
                Ok(m) => m,
                Err(source) if complete => {
                    return Err(JoinRecordingError::Damaged {
                        path: path.clone(),
                        source,
                    })
                }
                // An unfinished file: keep what precedes the damage (reported above).
                Err(_) => break,
            };
            let from = *owner.entry(message.channel.topic.clone()).or_insert(index);
            if from != index {
                report.duplicates += 1;
                continue;
            }
            writer.write(&message).map_err(write_err)?;
            report.messages += 1;
        }
    }
    writer.finish().map_err(write_err)?;
    // The last buffered bytes reach the file here; a full disk is an error, not a short file.
    std::io::Write::flush(&mut writer.into_inner()).map_err(|source| {
        JoinRecordingError::Flush {
            path: out.to_path_buf(),
            source,
        }
    })?;
    report.channels = owner.len();
    Ok(report)
}
