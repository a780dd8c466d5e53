//! The output files of `coop run`: checked before the run, written whole after it, and every
//! one that fails named with its reason while the others are still written.
//!
//! `--summary` is created as a partial file beside its target before the run starts (a location
//! that cannot be written fails at once, and nothing runs) and renamed into place when whole
//! ([`coop_output::AtomicFile`]). `--record` is probed the same way before the run (the recorder
//! process then writes it through its own partial file); after the run it counts as recorded
//! only if a new file is in place.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use coop_deploy::launch::RunSummary;
use coop_output::AtomicFile;

/// The outputs of one run, between the check before it and the writes after it.
pub struct RunOutputs {
    summary: Option<AtomicFile>,
    /// The recording's target and the identity (device, inode) of the file there before the
    /// run, if any: a successful recording is a new file renamed over it.
    record: Option<(PathBuf, Option<(u64, u64)>)>,
    failed: Vec<String>,
}

impl RunOutputs {
    /// Checks that every output can be written; an error lists every one that cannot.
    pub fn check(summary: Option<&Path>, record: Option<&Path>) -> Result<Self, String> {
        let mut unwritable = Vec::new();
        let summary = summary.and_then(|p| {
            AtomicFile::create(p)
                .map_err(|e| unwritable.push(e.to_string()))
                .ok()
        });
        if let Some(p) = record {
            // Dropped at once: the probe's partial file is removed.
            if let Err(e) = AtomicFile::create(p) {
                unwritable.push(e.to_string());
            }
        }
        if !unwritable.is_empty() {
            return Err(format!(
                "nothing was run, {} output(s) cannot be written:\n  {}",
                unwritable.len(),
                unwritable.join("\n  ")
            ));
        }
        Ok(Self {
            summary,
            record: record.map(|p| (p.to_path_buf(), identity(p))),
            failed: Vec::new(),
        })
    }

    /// Writes the summary (`None`: the run produced none, which is a failure of its own).
    pub fn write_summary(&mut self, summary: Option<&RunSummary>) {
        let Some(mut out) = self.summary.take() else {
            return;
        };
        let Some(summary) = summary else {
            self.failed.push(format!(
                "{} not written: the run ended without a summary",
                out.path().display()
            ));
            return;
        };
        let result = match serde_json::to_string_pretty(summary) {
            Ok(json) => out
                .write_bytes(format!("{json}\n").as_bytes())
                .and_then(|()| out.commit())
                .map_err(|e| e.to_string()),
            Err(e) => Err(format!(
                "{} not written: serialising the summary: {e}",
                out.path().display()
            )),
        };
        if let Err(e) = result {
            self.failed.push(e);
        }
    }

    /// The recording, if a new one is in place (else its absence is a failure, named).
    pub fn recorded(&mut self) -> Option<&Path> {
        let (path, before) = self.record.as_ref()?;
        let now = identity(path);
        if now.is_some() && now != *before {
            return Some(path);
        }
        self.failed.push(format!(
            "{} not written: the recording was not finished{}",
            path.display(),
            if before.is_some() {
                " (the file of that name from before is left as it was)"
            } else {
                ""
            }
        ));
        None
    }

    /// What failed, one line each, or `None` when every output was written.
    pub fn failures(&self) -> Option<String> {
        (!self.failed.is_empty()).then(|| {
            format!(
                "{} output(s) not written:\n  {}",
                self.failed.len(),
                self.failed.join("\n  ")
            )
        })
    }
}

/// Device and inode of the regular file at `path` (a symbolic link is not followed).
fn identity(path: &Path) -> Option<(u64, u64)> {
    std::fs::symlink_metadata(path)
        .ok()
        .filter(|m| m.is_file())
        .map(|m| (m.dev(), m.ino()))
}
