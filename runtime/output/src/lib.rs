//! Output files that appear whole or not at all.
//!
//! [`AtomicFile::create`] makes a new temporary file beside the target (same directory, so the
//! same file system), named `<stem>.<tag>.partial.<ext>` so tools still recognise its type.
//! Everything is written there; [`AtomicFile::commit`] syncs it to disk, renames it over the
//! target and syncs the directory. Until the rename the target is untouched, after it the target
//! is the new file: an old result is either kept whole or replaced whole, whatever fails (a full
//! disk, a read-only directory, a killed process).
//!
//! Creating the temporary file up front is also the check that the target can be written:
//! `coop sim` creates every output's file before the run starts, so a bad output path fails in
//! the first millisecond instead of after a long simulation.
//!
//! ```
//! use std::io::Write;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let dir = tempfile::tempdir()?;
//! # let path = dir.path().join("summary.json");
//! let mut out = coop_output::AtomicFile::create(&path)?;
//! out.write_all(b"{}\n")?;
//! out.commit()?;
//! assert_eq!(std::fs::read(&path)?, b"{}\n");
//! # Ok(()) }
//! ```
//!
//! A target that is a symbolic link is replaced by the new file (the link's target is not
//! written): a link planted in a shared directory cannot redirect an output. A target that is a
//! device, pipe or socket (`/dev/null`, a FIFO) is written in place, never replaced, and so is
//! one reached through a link that is trusted as Linux's `fs.protected_symlinks` would (owned by
//! this user or by its directory's owner: `/dev/stdout`).

use std::collections::hash_map::RandomState;
use std::fs::{File, OpenOptions};
use std::hash::{BuildHasher, Hasher};
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What becomes of the temporary file when an [`AtomicFile`] is dropped without `commit`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leftover {
    /// Removed: nothing of a failed write stays behind (the default).
    Remove,
    /// Kept: what was written so far stays in the temporary file (a partial recording that
    /// `coop recover` can still read).
    Keep,
}

/// Why an output could not be written; each names the target file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: it is a directory")]
    IsDirectory { path: PathBuf },
    #[error("cannot write {path}: it has no file name")]
    NoFileName { path: PathBuf },
    #[error("cannot write {path}: cannot create a file in {dir}: {source}")]
    Create {
        path: PathBuf,
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source} (an existing {path} is left as it was)")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "cannot write {path}: syncing to disk: {source} (an existing {path} is left as it was)"
    )]
    Sync {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: renaming {temp} into place: {source}")]
    Rename {
        path: PathBuf,
        temp: PathBuf,
        source: std::io::Error,
    },
    #[error("wrote {path}, but syncing its directory to disk failed: {source}")]
    SyncDir {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl OutputError {
    /// The target file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            OutputError::IsDirectory { path }
            | OutputError::NoFileName { path }
            | OutputError::Create { path, .. }
            | OutputError::Write { path, .. }
            | OutputError::Sync { path, .. }
            | OutputError::Rename { path, .. }
            | OutputError::SyncDir { path, .. } => path,
        }
    }
}

/// A file written beside its target and renamed into place by [`AtomicFile::commit`].
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    temp: PathBuf,
    file: File,
    leftover: Leftover,
    committed: bool,
    in_place: bool,
}

/// Tries at names before giving up (a name is taken only by a leftover or a hostile file).
const NAME_ATTEMPTS: usize = 16;

impl AtomicFile {
    /// Creates the temporary file for target `path` (which need not exist). Fails when the
    /// directory does not exist, is not writable, is full, or `path` is a directory.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, OutputError> {
        let path = path.as_ref().to_path_buf();
        let name = path
            .file_name()
            .ok_or_else(|| OutputError::NoFileName { path: path.clone() })?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        // The old file's permissions carry over to the new one (a 0600 summary stays 0600).
        let old = match std::fs::symlink_metadata(&path) {
            Ok(m) if m.is_dir() => return Err(OutputError::IsDirectory { path }),
            Ok(m) if m.is_file() => Some(m.permissions()),
            Ok(m) if m.file_type().is_symlink() => {
                // `/dev/stdout` and the like: a trusted link to a device or pipe is written
                // through; any other link is replaced.
                let special = std::fs::metadata(&path).is_ok_and(|t| is_special(&t));
                if special && link_trusted(&path, &m) {
                    return Self::in_place(path);
                }
                None
            }
            Ok(m) if is_special(&m) => return Self::in_place(path),
            _ => None,
        };
        let mut last_err = None;
        for _ in 0..NAME_ATTEMPTS {
            let temp = dir.join(temp_name(Path::new(name)));
            // create_new: O_CREAT | O_EXCL, which never follows a symbolic link at `temp`.
            match OpenOptions::new()
                .read(true)
                .write(true)
                .create_new(true)
                .open(&temp)
            {
                Ok(file) => {
                    let out = Self {
                        path,
                        temp,
                        file,
                        leftover: Leftover::Remove,
                        committed: false,
                        in_place: false,
                    };
                    if let Some(perms) = old {
                        // Best effort: a file we cannot chmod is still a correct output.
                        let _ = out.file.set_permissions(perms);
                    }
                    return Ok(out);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last_err = Some(e),
                Err(source) => return Err(OutputError::Create { path, dir, source }),
            }
        }
        Err(OutputError::Create {
            path,
            dir,
            source: last_err.unwrap_or_else(|| std::io::Error::other("no free name")),
        })
    }

    /// A device, pipe or socket (`/dev/null`, `/dev/stdout`) is written where it is: it
    /// cannot be replaced by a rename (and must not be, least of all by root).
    fn in_place(path: PathBuf) -> Result<Self, OutputError> {
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let file = OpenOptions::new()
            .write(true)
            .open(&path)
            .map_err(|source| OutputError::Create {
                path: path.clone(),
                dir,
                source,
            })?;
        Ok(Self {
            temp: path.clone(),
            path,
            file,
            leftover: Leftover::Keep,
            committed: false,
            in_place: true,
        })
    }

    /// Whether the target is written where it is (a device or pipe), not through a temporary
    /// file: then [`temp_path`](Self::temp_path) is the target itself.
    pub fn is_in_place(&self) -> bool {
        self.in_place
    }

    /// The target file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file everything is written to until `commit`. A writer that can only
    /// write to a path (an image encoder) writes here, then the caller commits.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// What happens to the temporary file if this is dropped without `commit`.
    pub fn set_leftover(&mut self, leftover: Leftover) {
        self.leftover = leftover;
    }

    /// Writes all of `bytes`, naming the target in the error.
    pub fn write_bytes(&mut self, bytes: &[u8]) -> Result<(), OutputError> {
        self.file
            .write_all(bytes)
            .map_err(|source| OutputError::Write {
                path: self.path.clone(),
                source,
            })
    }

    /// Syncs the temporary file, renames it over the target and syncs the directory. On an
    /// error before the rename the target is untouched and the temporary file is handled as
    /// [`set_leftover`](Self::set_leftover) says.
    pub fn commit(mut self) -> Result<(), OutputError> {
        if self.in_place {
            self.committed = true;
            // A device or pipe that cannot be synced (EINVAL) has nothing to sync.
            return match self.file.flush().and_then(|()| self.file.sync_all()) {
                Err(e) if e.raw_os_error() != Some(libc_einval()) => Err(OutputError::Sync {
                    path: self.path.clone(),
                    source: e,
                }),
                _ => Ok(()),
            };
        }
        if let Err(source) = self.file.flush().and_then(|()| self.file.sync_all()) {
            return Err(OutputError::Sync {
                path: self.path.clone(),
                source,
            });
        }
        if let Err(source) = std::fs::rename(&self.temp, &self.path) {
            return Err(OutputError::Rename {
                path: self.path.clone(),
                temp: self.temp.clone(),
                source,
            });
        }
        self.committed = true;
        sync_dir(&self.path).map_err(|source| OutputError::SyncDir {
            path: self.path.clone(),
            source,
        })
    }

    /// Removes the temporary file; the target is untouched.
    pub fn discard(mut self) {
        self.leftover = Leftover::Remove;
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed && !self.in_place && self.leftover == Leftover::Remove {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `bytes` to `path` through an [`AtomicFile`].
pub fn write_atomically(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), OutputError> {
    let mut out = AtomicFile::create(path)?;
    out.write_bytes(bytes)?;
    out.commit()
}

/// A device, pipe or socket: neither a regular file nor a directory.
fn is_special(m: &std::fs::Metadata) -> bool {
    !m.is_file() && !m.is_dir()
}

/// Whether a symbolic link may be followed: the rule of Linux's `fs.protected_symlinks`, for
/// every directory: the link is ours, or its directory's owner's (a link another user planted
/// in a shared directory such as `/tmp` is not).
fn link_trusted(link: &Path, m: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    let dir = match link.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Ok(d) = std::fs::metadata(dir) else {
        return false;
    };
    m.uid() == d.uid() || m.uid() == effective_uid()
}

/// This process's effective uid, from `/proc/self` (keeps libc out).
fn effective_uid() -> u32 {
    use std::os::unix::fs::MetadataExt;
    // A file this process creates is owned by its effective uid; /proc/self is owned by it too.
    std::fs::metadata("/proc/self").map_or(u32::MAX, |m| m.uid())
}

/// Makes a rename in `path`'s directory durable. File systems that cannot sync a directory
/// (EINVAL) have nothing to sync.
fn sync_dir(path: &Path) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match File::open(dir).and_then(|d| d.sync_all()) {
        Err(e) if e.raw_os_error() == Some(libc_einval()) => Ok(()),
        other => other,
    }
}

/// EINVAL on Linux (the only platform coop runs on); spelled out to keep libc out.
const fn libc_einval() -> i32 {
    22
}

/// `<stem>.<tag>.partial.<ext>` (or `<name>.<tag>.partial` without an extension), the tag
/// unpredictable: std's `RandomState` keys come from the OS's random source.
fn temp_name(name: &Path) -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    h.write_u32(std::process::id());
    let mut bits = h.finish();
    let tag: String = (0..8)
        .map(|_| {
            let c = b"abcdefghijklmnopqrstuvwxyz0123456789"[(bits % 36) as usize];
            bits /= 36;
            c as char
        })
        .collect();
    let stem = name
        .file_stem()
        .unwrap_or(name.as_os_str())
        .to_string_lossy();
    match name.extension() {
        Some(ext) => format!("{stem}.{tag}.partial.{}", ext.to_string_lossy()),
        None => format!("{stem}.{tag}.partial"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_committed_file_replaces_the_old_one_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.json");
        std::fs::write(&path, "old").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        let mut out = AtomicFile::create(&path).unwrap();
        assert!(out.temp_path().to_string_lossy().ends_with(".partial.json"));
        out.write_bytes(b"new").unwrap();
        assert_eq!(
            std::fs::read(&path).unwrap(),
            b"old",
            "untouched until commit"
        );
        out.commit().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "the old file's permissions carry over");
        assert_eq!(entries(dir.path()), ["s.json"]);
    }

    #[test]
    fn a_dropped_file_leaves_the_old_one_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        std::fs::write(&path, "old").unwrap();
        let mut out = AtomicFile::create(&path).unwrap();
        out.write_bytes(b"half of a new").unwrap();
        drop(out);
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(dir.path()), ["r.mcap"]);
    }

    #[test]
    fn a_kept_leftover_stays_for_recovery() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        let mut out = AtomicFile::create(&path).unwrap();
        out.set_leftover(Leftover::Keep);
        out.write_bytes(b"partial").unwrap();
        let temp = out.temp_path().to_path_buf();
        drop(out);
        assert!(!path.exists());
        assert_eq!(std::fs::read(&temp).unwrap(), b"partial");
        let name = temp.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with("r.") && name.ends_with(".partial.mcap"),
            "{name}"
        );
    }

    #[test]
    fn a_directory_or_a_missing_directory_is_refused_up_front() {
        let dir = tempfile::tempdir().unwrap();
        let e = AtomicFile::create(dir.path()).unwrap_err();
        assert!(matches!(e, OutputError::IsDirectory { .. }), "{e}");
        let missing = dir.path().join("no/such/s.json");
        let e = AtomicFile::create(&missing).unwrap_err();
        assert!(e.to_string().contains("no/such/s.json"), "{e}");
        assert_eq!(e.path(), missing);
    }

    #[test]
    fn a_symbolic_link_is_replaced_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "precious").unwrap();
        let link = dir.path().join("s.json");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        write_atomically(&link, b"summary").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert!(!std::fs::symlink_metadata(&link).unwrap().is_symlink());
        assert_eq!(std::fs::read(&link).unwrap(), b"summary");
    }

    #[test]
    fn devices_and_trusted_links_to_them_are_written_in_place() {
        // /dev/null must stay the device (root could otherwise rename a file over it).
        for target in ["/dev/null", "/dev/stdout"] {
            let mut out = AtomicFile::create(target).unwrap();
            assert!(out.is_in_place(), "{target}");
            out.write_bytes(b"").unwrap();
            out.commit().unwrap();
        }
        let m = std::fs::metadata("/dev/null").unwrap();
        assert!(!m.is_file(), "/dev/null was replaced");
        // A link to a device in a directory of ours is ours: written through.
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("out.json");
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        let out = AtomicFile::create(&link).unwrap();
        assert!(out.is_in_place());
        out.commit().unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
    }

    #[test]
    fn temporary_names_keep_the_extension_and_differ() {
        let a = temp_name(Path::new("paths.png"));
        let b = temp_name(Path::new("paths.png"));
        assert!(
            a.starts_with("paths.") && a.ends_with(".partial.png"),
            "{a}"
        );
        assert_ne!(a, b);
        assert!(temp_name(Path::new("noext")).ends_with(".partial"));
    }
}
