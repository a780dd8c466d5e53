//! [`TransportDomain`]: the private place of a run's shared memory, safe against other users of
//! the machine.
//!
//! iceoryx2's defaults put its files where any local user can reach them: node and service
//! files and event sockets under `/tmp/iceoryx2/` (which another user can create first, as a
//! world-writable directory, a file, or a symbolic link that root then writes through), and a
//! global management segment in `/dev/shm` with mode 0666 (which another user can rewrite or
//! truncate, after which every node creation fails with `UnableToGenerateUniqueNodeId` or
//! hangs). A domain replaces all of that:
//!
//! - **A private directory** holds iceoryx2's root (nodes, services, event sockets): mode 0700,
//!   owned by this user, not a symbolic link, checked on every use (never followed, never
//!   repaired: a directory that fails a check is refused with an error naming it). Its parent
//!   must not let others replace it (owned by root or this user; writable by others only with
//!   the sticky bit, like `/tmp`). Where it lives: `$COOP_TRANSPORT_DIR/coop-<uid>` if that is
//!   set, else the first of `$XDG_RUNTIME_DIR/coop-<uid>` (when that is this user's private
//!   runtime directory), `/run/coop-0` (root), `<tmp>/coop-<uid>` and `$HOME/.cache/coop-<uid>`
//!   that is, or can be made, private ([`TransportDomain::for_user`]): a name another user
//!   occupied in `/tmp` first moves this user on to the next place instead of stopping it. A run
//!   gets its own domain inside it, `run-<hash of the run id>` ([`TransportDomain::for_run`]),
//!   which every process of the run derives from the run id alone.
//! - **A random prefix** (`c<8 hex>_`) for every file in the flat, world-listable `/dev/shm`, so
//!   no other user's files (or another run's) share a name with ours, and **a secret salt** (128
//!   random bits) prepended to every service name before iceoryx2 hashes it into file names:
//!   even a user who lists `/dev/shm` and reads our prefix cannot predict the name of a service
//!   file and plant a file of their own under it. Prefix and salt are in the directory's
//!   `domain` file (0600), written once by whichever process of the run comes first.
//! - **The global management segment is created by us, 0600**, before iceoryx2 would create it
//!   world-writable; after node creation every file of our prefix in `/dev/shm` is checked
//!   to be ours and private. iceoryx2's own files (data segments, dynamic configs, sockets) are
//!   created 0600 / 0400 already.
//! - The configuration is built in code: no `iceoryx2.toml` is read (iceoryx2 otherwise looks
//!   for `config/iceoryx2.toml` relative to the current directory, which may be someone else's).
//!
//! Residual: `/dev/shm` is one shared tmpfs, and any user can fill it; that denies every user
//! shared memory and is bounded only by quotas, not by coop.

use std::ffi::OsString;
use std::fs::OpenOptions;
use std::io::{Read, Write};
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use iceoryx2::prelude::{
    ipc, CallbackProgression, Config, FileName, Node, NodeState, Path as IoxPath, SemanticString,
};

use super::error::TransportError;
use super::names::RunId;

/// Environment variable naming the directory in which the per-user directory is made.
pub const BASE_DIR_ENV: &str = "COOP_TRANSPORT_DIR";

/// Where POSIX shared memory objects live on Linux (glibc `shm_open`).
pub const SHM_DIR: &str = "/dev/shm";

/// The file of a domain directory holding its prefix and salt.
const IDENTITY_FILE: &str = "domain";

/// A run domain younger than this is never swept as stale (its processes may still be
/// starting).
const STALE_AFTER: Duration = Duration::from_secs(60);

/// The global management segment of iceoryx2 0.10.0 in a domain with prefix `p`:
/// `p` + sha1 hex of its state type's name + `_node` + version + `.global_mgmt`, 16 bytes: the
/// package version (u64), the node counter (u32) and padding. Pinned with iceoryx2 at 0.10.0
/// in Cargo.lock; the test `the_management_segment_is_ours_and_private` fails if a new version
/// names or lays it out differently.
const GLOBAL_MGMT_NAME: &str = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt";
const GLOBAL_MGMT_VERSION: u64 = 10 << 16;
const GLOBAL_MGMT_BYTES: usize = 16;

/// Longest Unix socket path (`sun_path` holds 108 bytes with the terminating NUL).
const SOCKET_PATH_MAX: usize = 107;
/// What iceoryx2 appends to the root and prefix for an event socket: a u128 id in decimal
/// (up to 39 digits) and `.event`.
const SOCKET_NAME_TAIL: usize = 39 + 6;

/// A private directory and file names for one user's (or one run's) iceoryx2 resources.
/// Every `TransportNode` of a run must use the same domain.
#[derive(Clone, PartialEq, Eq)]
pub struct TransportDomain {
    dir: PathBuf,
    prefix: String,
    salt: String,
}

impl std::fmt::Debug for TransportDomain {
    // The salt is the secret that makes service file names unpredictable: never printed.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TransportDomain")
            .field("dir", &self.dir)
            .field("prefix", &self.prefix)
            .finish_non_exhaustive()
    }
}

impl TransportDomain {
    /// This user's domain (`<base>/coop-<uid>`, see the module doc), created if absent.
    pub fn for_user() -> Result<Self, TransportError> {
        let dir = user_dir()?;
        Self::at(&dir)
    }

    /// The domain of run `run` inside this user's directory, created by whichever process of
    /// the run comes first; every process of the run gets the same one from the same id.
    pub fn for_run(run: &RunId) -> Result<Self, TransportError> {
        let user = user_dir()?;
        ensure_private_dir(&user)?;
        Self::at(&user.join(run_dir_name(run)))
    }

    /// The domain in directory `dir` (created 0700 if absent; its parent must exist and be
    /// safe, see the module doc).
    pub fn at(dir: &Path) -> Result<Self, TransportError> {
        if !dir.is_absolute() {
            return Err(domain_error(dir, "must be an absolute path".into()));
        }
        if let Some(parent) = dir.parent() {
            check_parent(parent)?;
        }
        ensure_private_dir(dir)?;
        let (prefix, salt) = load_or_create_identity(dir)?;
        let domain = Self {
            dir: dir.to_path_buf(),
            prefix,
            salt,
        };
        let socket_path = domain.root_path_text().len() + domain.prefix.len() + SOCKET_NAME_TAIL;
        if socket_path > SOCKET_PATH_MAX {
            return Err(domain_error(
                dir,
                format!(
                    "too long for iceoryx2's socket names ({socket_path} > {SOCKET_PATH_MAX} \
                     bytes); set {BASE_DIR_ENV} to a shorter directory"
                ),
            ));
        }
        Ok(domain)
    }

    /// The private directory (iceoryx2's root path).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The prefix of this domain's files in `/dev/shm` and in its directory.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The name iceoryx2 is given for service `service`: salted, so that its file names cannot
    /// be predicted by someone who knows the service name.
    pub(crate) fn salted(&self, service: &str) -> String {
        format!("{}/{service}", self.salt)
    }

    /// The iceoryx2 configuration of this domain: root path and prefix, defaults otherwise.
    pub fn config(&self) -> Result<Config, TransportError> {
        let mut config = Config::default();
        let root = IoxPath::new(self.root_path_text().as_bytes())
            .map_err(|e| domain_error(&self.dir, format!("not a valid iceoryx2 path: {e:?}")))?;
        config.global.set_root_path(&root);
        config.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| domain_error(&self.dir, format!("bad prefix {:?}: {e:?}", self.prefix)))?;
        Ok(config)
    }

    fn root_path_text(&self) -> String {
        format!("{}/", self.dir.display())
    }

    /// Creates the global management segment 0600 before iceoryx2 would create it 0666, or
    /// checks that the existing one is ours and private.
    pub(crate) fn prepare_shared_memory(&self) -> Result<(), TransportError> {
        let path = self.global_mgmt_path();
        let header = {
            let mut b = [0u8; GLOBAL_MGMT_BYTES];
            b[..8].copy_from_slice(&GLOBAL_MGMT_VERSION.to_ne_bytes());
            b
        };
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
        {
            Ok(mut f) => f
                .write_all(&header)
                .map_err(|e| domain_error(&path, format!("cannot write: {e}"))),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => check_own_file(&path),
            Err(e) => Err(domain_error(&path, format!("cannot create: {e}"))),
        }
    }

    /// After iceoryx2 created its files: the management segment must still be ours and
    /// private, and any file of ours with our prefix that others could open is made private.
    /// Files of other users that merely carry our (visible) prefix are left alone: their names
    /// are not ones iceoryx2 opens, since service file names derive from the secret salt.
    pub(crate) fn check_shared_memory(&self) -> Result<(), TransportError> {
        for path in self.shm_files() {
            let Ok(meta) = std::fs::symlink_metadata(&path) else {
                continue; // removed meanwhile (a port of another process went away)
            };
            if meta.uid() == euid() && meta.is_file() && meta.mode() & 0o077 != 0 {
                std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600))
                    .map_err(|e| domain_error(&path, format!("cannot make it private: {e}")))?;
            }
        }
        check_own_file(&self.global_mgmt_path())
    }

    /// This domain's files in `/dev/shm`.
    pub fn shm_files(&self) -> Vec<PathBuf> {
        let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
            return Vec::new();
        };
        entries
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(&self.prefix))
            .map(|e| e.path())
            .collect()
    }

    fn global_mgmt_path(&self) -> PathBuf {
        Path::new(SHM_DIR).join(format!("{}{GLOBAL_MGMT_NAME}", self.prefix))
    }

    /// Nodes of this domain whose process is alive.
    pub fn alive_nodes(&self) -> Result<usize, TransportError> {
        let config = self.config()?;
        let mut alive = 0;
        Node::<ipc::Service>::list(&config, |state| {
            if matches!(state, NodeState::Alive(_)) {
                alive += 1;
            }
            CallbackProgression::Continue
        })
        .map_err(|e| domain_error(&self.dir, format!("cannot list its nodes: {e:?}")))?;
        Ok(alive)
    }

    /// Removes the domain (its directory and its files in `/dev/shm`) when no process uses it
    /// any more; returns whether it was removed. Call it once every node of the run is gone.
    pub fn remove_if_unused(&self) -> Result<bool, TransportError> {
        if self.alive_nodes()? > 0 {
            return Ok(false);
        }
        for path in self.shm_files() {
            match std::fs::symlink_metadata(&path) {
                Ok(m) if m.uid() == euid() => {
                    let _ = std::fs::remove_file(&path);
                }
                _ => {}
            }
        }
        // remove_dir_all does not follow symbolic links inside the tree.
        std::fs::remove_dir_all(&self.dir)
            .map_err(|e| domain_error(&self.dir, format!("cannot remove: {e}")))?;
        Ok(true)
    }

    /// Removes the run domains of this user that no process uses and that are older than a
    /// minute (left by runs killed with SIGKILL); returns how many were removed.
    pub fn remove_stale_runs() -> Result<usize, TransportError> {
        let user = user_dir()?;
        let Ok(entries) = std::fs::read_dir(&user) else {
            return Ok(0);
        };
        ensure_private_dir(&user)?;
        let mut removed = 0;
        for e in entries.filter_map(|e| e.ok()) {
            let name = e.file_name();
            if !name.to_string_lossy().starts_with("run-") {
                continue;
            }
            let dir = e.path();
            let young = std::fs::symlink_metadata(dir.join(IDENTITY_FILE))
                .and_then(|m| m.modified())
                .map(|t| {
                    SystemTime::now()
                        .duration_since(t)
                        .is_ok_and(|age| age < STALE_AFTER)
                })
                .unwrap_or(false);
            if young {
                continue;
            }
            if let Ok(domain) = Self::at(&dir) {
                if domain.remove_if_unused()? {
                    removed += 1;
                }
            }
        }
        Ok(removed)
    }
}

fn euid() -> u32 {
    // SAFETY: geteuid cannot fail and touches no memory.
    unsafe { libc::geteuid() }
}

fn domain_error(path: &Path, reason: String) -> TransportError {
    TransportError::Domain {
        path: path.to_path_buf(),
        reason,
    }
}

/// `<base>/coop-<uid>`, created if absent: in `$COOP_TRANSPORT_DIR` when that is set (and then
/// nowhere else), else in the first of [`default_bases`] where it is, or can be made, a private
/// directory of this user. Another user who planted something at `<tmp>/coop-<uid>` (a file, a
/// symbolic link, a directory of theirs) therefore only moves this user to the next place.
fn user_dir() -> Result<PathBuf, TransportError> {
    let uid = euid();
    match std::env::var_os(BASE_DIR_ENV) {
        Some(b) => {
            let b = PathBuf::from(b);
            if !b.is_absolute() {
                return Err(domain_error(
                    &b,
                    format!("{BASE_DIR_ENV} must be an absolute path"),
                ));
            }
            let dir = private_dir_in(&b, uid)?;
            Ok(dir)
        }
        None => first_private_dir(&default_bases(uid), uid),
    }
}

/// `base/coop-<uid>` made or found private, or why not. Symbolic links in the base (e.g.
/// /var/run -> /run) are resolved once, here; below it nothing is followed.
fn private_dir_in(base: &Path, uid: u32) -> Result<PathBuf, TransportError> {
    let base = std::fs::canonicalize(base)
        .map_err(|e| domain_error(base, format!("cannot resolve: {e}")))?;
    check_parent(&base)?;
    let dir = base.join(format!("coop-{uid}"));
    ensure_private_dir(&dir)?;
    Ok(dir)
}

/// The first base of `bases` in which `coop-<uid>` is private; the error lists every refusal.
fn first_private_dir(bases: &[PathBuf], uid: u32) -> Result<PathBuf, TransportError> {
    let mut refused = Vec::new();
    for base in bases {
        match private_dir_in(base, uid) {
            Ok(dir) => return Ok(dir),
            Err(e) => refused.push(e.to_string()),
        }
    }
    Err(domain_error(
        bases.first().map_or(Path::new("/"), |b| b.as_path()),
        format!(
            "no private place for the transport ({}); set {BASE_DIR_ENV} to a directory of \
             this user",
            refused.join("; ")
        ),
    ))
}

/// Where `coop-<uid>` may go, best first: this user's private runtime directory
/// (`$XDG_RUNTIME_DIR`), root's `/run`, the temp directory, then `$HOME/.cache` (created 0700 if
/// absent) for when another user occupied the name in the temp directory.
fn default_bases(uid: u32) -> Vec<PathBuf> {
    let mut bases = Vec::new();
    if let Some(xdg) = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        let private = std::fs::symlink_metadata(&xdg)
            .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o077 == 0);
        if xdg.is_absolute() && private {
            bases.push(xdg);
        }
    }
    if uid == 0 {
        bases.push(PathBuf::from("/run"));
    }
    bases.push(std::env::temp_dir());
    if let Some(home) = std::env::var_os("HOME").map(PathBuf::from) {
        let own = std::fs::symlink_metadata(&home)
            .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.mode() & 0o022 == 0);
        if home.is_absolute() && own {
            let cache = home.join(".cache");
            let _ = std::fs::DirBuilder::new().mode(0o700).create(&cache);
            bases.push(cache);
        }
    }
    bases
}

/// `run-<16 hex>`: FNV-1a of the run id, short enough for socket paths whatever the id.
fn run_dir_name(run: &RunId) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in run.as_str().bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("run-{h:016x}")
}

/// The directory a private directory sits in must not let others replace it: owned by root or
/// this user, and writable by group or others only with the sticky bit.
fn check_parent(parent: &Path) -> Result<(), TransportError> {
    let m = std::fs::symlink_metadata(parent)
        .map_err(|e| domain_error(parent, format!("cannot inspect: {e}")))?;
    if !m.is_dir() {
        return Err(domain_error(parent, "is not a directory".into()));
    }
    if m.uid() != 0 && m.uid() != euid() {
        return Err(domain_error(
            parent,
            format!("belongs to uid {}, neither root nor this user", m.uid()),
        ));
    }
    if m.mode() & 0o022 != 0 && m.mode() & 0o1000 == 0 {
        return Err(domain_error(
            parent,
            format!(
                "is writable by others without the sticky bit (mode {:o}): they could replace \
                 what is in it",
                m.mode() & 0o7777
            ),
        ));
    }
    Ok(())
}

/// Creates `dir` 0700 if absent; then requires: a directory, not a symbolic link, owned by this
/// user, no access for group or others. Nothing found wrong is repaired.
fn ensure_private_dir(dir: &Path) -> Result<(), TransportError> {
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(domain_error(dir, format!("cannot create: {e}"))),
    }
    let m = std::fs::symlink_metadata(dir)
        .map_err(|e| domain_error(dir, format!("cannot inspect: {e}")))?;
    if m.file_type().is_symlink() {
        return Err(domain_error(
            dir,
            format!(
                "is a symbolic link (to {:?}, owned by uid {}), not a directory; remove it",
                std::fs::read_link(dir).unwrap_or_default(),
                m.uid()
            ),
        ));
    }
    if !m.is_dir() {
        return Err(domain_error(
            dir,
            format!("is not a directory (owned by uid {}); remove it", m.uid()),
        ));
    }
    if m.uid() != euid() {
        return Err(domain_error(
            dir,
            format!(
                "belongs to uid {}, not to this user (uid {}); remove it",
                m.uid(),
                euid()
            ),
        ));
    }
    if m.mode() & 0o077 != 0 {
        return Err(domain_error(
            dir,
            format!(
                "has mode {:o}; it must be private to this user (700): others may have put \
                 files in it; remove it",
                m.mode() & 0o7777
            ),
        ));
    }
    Ok(())
}

/// A file that must be ours, regular and private.
fn check_own_file(path: &Path) -> Result<(), TransportError> {
    let m = std::fs::symlink_metadata(path)
        .map_err(|e| domain_error(path, format!("cannot inspect: {e}")))?;
    if !m.is_file() {
        return Err(domain_error(path, "is not a regular file".into()));
    }
    if m.uid() != euid() {
        return Err(domain_error(
            path,
            format!(
                "belongs to uid {}, not to this user (uid {})",
                m.uid(),
                euid()
            ),
        ));
    }
    if m.mode() & 0o077 != 0 {
        // Ours but open to others (made by an earlier version): close it now.
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))
            .map_err(|e| domain_error(path, format!("cannot make it private: {e}")))?;
    }
    Ok(())
}

/// Reads the domain's prefix and salt, writing them first if this process is the first.
fn load_or_create_identity(dir: &Path) -> Result<(String, String), TransportError> {
    let path = dir.join(IDENTITY_FILE);
    if std::fs::symlink_metadata(&path).is_err() {
        let prefix = format!("c{}_", hex(&random::<4>()?));
        let salt = hex(&random::<16>()?);
        let mut tmp_name = OsString::from(format!(".{IDENTITY_FILE}."));
        tmp_name.push(hex(&random::<6>()?));
        let tmp = dir.join(tmp_name);
        let mut f = OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&tmp)
            .map_err(|e| domain_error(&tmp, format!("cannot create: {e}")))?;
        f.write_all(format!("{prefix} {salt}\n").as_bytes())
            .and_then(|()| f.sync_all())
            .map_err(|e| domain_error(&tmp, format!("cannot write: {e}")))?;
        // A hard link appears whole and never replaces: of two processes racing, the first
        // one's identity is everybody's.
        let linked = std::fs::hard_link(&tmp, &path);
        let _ = std::fs::remove_file(&tmp);
        match linked {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(domain_error(&path, format!("cannot create: {e}"))),
        }
    }
    let mut f = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&path)
        .map_err(|e| domain_error(&path, format!("cannot open: {e}")))?;
    let m = f
        .metadata()
        .map_err(|e| domain_error(&path, format!("cannot inspect: {e}")))?;
    if !m.is_file() || m.uid() != euid() || m.mode() & 0o077 != 0 || m.len() > 256 {
        return Err(domain_error(
            &path,
            "is not a private regular file of this user".into(),
        ));
    }
    let mut text = String::new();
    f.read_to_string(&mut text)
        .map_err(|e| domain_error(&path, format!("cannot read: {e}")))?;
    let bad = || domain_error(&path, "is damaged; remove its directory".into());
    let (prefix, salt) = text.trim().split_once(' ').ok_or_else(bad)?;
    let hexish = |s: &str| s.bytes().all(|b| b.is_ascii_hexdigit());
    let ok_prefix = prefix.len() == 10
        && prefix.starts_with('c')
        && prefix.ends_with('_')
        && hexish(&prefix[1..9]);
    if !ok_prefix || salt.len() != 32 || !hexish(salt) {
        return Err(bad());
    }
    Ok((prefix.to_string(), salt.to_string()))
}

/// `N` bytes from the kernel's random source.
fn random<const N: usize>() -> Result<[u8; N], TransportError> {
    let mut buf = [0u8; N];
    let mut got = 0;
    while got < N {
        // SAFETY: writes at most N - got bytes into the rest of `buf`.
        let n = unsafe { libc::getrandom(buf[got..].as_mut_ptr().cast(), N - got, 0) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(domain_error(
                Path::new("getrandom"),
                format!("no random bytes: {e}"),
            ));
        }
        got += n as usize;
    }
    Ok(buf)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch() -> tempfile::TempDir {
        tempfile::tempdir().unwrap()
    }

    #[test]
    fn a_domain_is_private_and_keeps_its_identity() {
        let tmp = scratch();
        let dir = tmp.path().join("d");
        let a = TransportDomain::at(&dir).unwrap();
        let b = TransportDomain::at(&dir).unwrap();
        assert_eq!(a, b, "a second process gets the same prefix and salt");
        let m = std::fs::metadata(&dir).unwrap();
        assert_eq!(m.mode() & 0o777, 0o700);
        let id = std::fs::metadata(dir.join(IDENTITY_FILE)).unwrap();
        assert_eq!(id.mode() & 0o777, 0o600);
        assert!(
            !format!("{a:?}").contains(&a.salt),
            "the salt is never printed"
        );
        let other = TransportDomain::at(&tmp.path().join("e")).unwrap();
        assert_ne!(a.prefix, other.prefix);
        assert_ne!(a.salted("x"), other.salted("x"));
    }

    #[test]
    fn unsafe_directories_are_refused_naming_the_path() {
        let tmp = scratch();
        // A symbolic link to a directory of ours: still refused, never followed.
        let target = tmp.path().join("target");
        std::fs::create_dir(&target).unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o700)).unwrap();
        let link = tmp.path().join("link");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = TransportDomain::at(&link).unwrap_err().to_string();
        assert!(e.contains("symbolic link") && e.contains("link"), "{e}");
        assert!(std::fs::read_dir(&target).unwrap().next().is_none());
        // A file.
        let file = tmp.path().join("file");
        std::fs::write(&file, "x").unwrap();
        let e = TransportDomain::at(&file).unwrap_err().to_string();
        assert!(e.contains("not a directory"), "{e}");
        // A world-writable directory.
        let open = tmp.path().join("open");
        std::fs::create_dir(&open).unwrap();
        std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
        let e = TransportDomain::at(&open).unwrap_err().to_string();
        assert!(e.contains("mode 777") && e.contains("open"), "{e}");
        // A parent that others may write without the sticky bit.
        let loose = tmp.path().join("loose");
        std::fs::create_dir(&loose).unwrap();
        std::fs::set_permissions(&loose, std::fs::Permissions::from_mode(0o777)).unwrap();
        let e = TransportDomain::at(&loose.join("d"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("sticky"), "{e}");
        // A relative path.
        assert!(TransportDomain::at(Path::new("rel")).is_err());
    }

    #[test]
    fn a_damaged_or_foreign_identity_is_refused() {
        let tmp = scratch();
        let dir = tmp.path().join("d");
        TransportDomain::at(&dir).unwrap();
        std::fs::write(dir.join(IDENTITY_FILE), "garbage\n").unwrap();
        let e = TransportDomain::at(&dir).unwrap_err().to_string();
        assert!(e.contains("damaged"), "{e}");
        std::fs::remove_file(dir.join(IDENTITY_FILE)).unwrap();
        std::os::unix::fs::symlink("/etc/hostname", dir.join(IDENTITY_FILE)).unwrap();
        let e = TransportDomain::at(&dir).unwrap_err().to_string();
        assert!(e.contains(IDENTITY_FILE), "{e}");
    }

    #[test]
    fn an_occupied_place_moves_on_to_the_next() {
        let tmp = scratch();
        let uid = euid();
        let (a, b, c) = (
            tmp.path().join("a"),
            tmp.path().join("b"),
            tmp.path().join("c"),
        );
        for d in [&a, &b, &c] {
            std::fs::create_dir(d).unwrap();
        }
        // Planted in the first places: a symbolic link to a directory of ours, and a
        // world-writable directory.
        let target = tmp.path().join("target");
        std::fs::create_dir(&target).unwrap();
        std::os::unix::fs::symlink(&target, a.join(format!("coop-{uid}"))).unwrap();
        let open = b.join(format!("coop-{uid}"));
        std::fs::create_dir(&open).unwrap();
        std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
        let got = first_private_dir(&[a.clone(), b.clone(), c.clone()], uid).unwrap();
        assert_eq!(got, c.canonicalize().unwrap().join(format!("coop-{uid}")));
        assert!(std::fs::read_dir(&target).unwrap().next().is_none());
        // Nowhere private: the error names every place and why.
        let e = first_private_dir(&[a, b], uid).unwrap_err().to_string();
        assert!(
            e.contains("symbolic link") && e.contains("mode 777") && e.contains(BASE_DIR_ENV),
            "{e}"
        );
    }

    #[test]
    fn the_management_segment_is_ours_and_private() {
        let tmp = scratch();
        let domain = TransportDomain::at(&tmp.path().join("d")).unwrap();
        let node = crate::TransportNode::named("mgmt-test")
            .domain(&domain)
            .create()
            .unwrap();
        let _rx = node.channel::<u64>("test/mgmt").receiver().unwrap();
        let files = domain.shm_files();
        // iceoryx2 used the segment made here (its name and layout are pinned above), not one
        // of its own.
        let mgmt: Vec<&PathBuf> = files
            .iter()
            .filter(|p| p.to_string_lossy().ends_with(".global_mgmt"))
            .collect();
        assert_eq!(mgmt, [&domain.global_mgmt_path()], "{files:?}");
        assert!(
            files.len() >= 2,
            "the service's files carry the prefix: {files:?}"
        );
        for f in &files {
            let m = std::fs::symlink_metadata(f).unwrap();
            assert_eq!(m.uid(), euid(), "{f:?}");
            assert_eq!(
                m.mode() & 0o077,
                0,
                "{f:?} is open to others: {:o}",
                m.mode()
            );
        }
        // Nothing of iceoryx2 outside the private directory and the prefixed files.
        for e in std::fs::read_dir(domain.dir()).unwrap() {
            let m = e.unwrap().metadata().unwrap();
            assert_eq!(m.mode() & 0o022, 0);
        }
        drop(_rx);
        drop(node);
        assert!(domain.remove_if_unused().unwrap());
        assert!(domain.shm_files().is_empty());
        assert!(!domain.dir().exists());
    }

    #[test]
    fn run_directories_are_short_and_distinct() {
        let a = run_dir_name(&RunId::new("r1-abc").unwrap());
        let b = run_dir_name(&RunId::new("r1-abd").unwrap());
        assert_ne!(a, b);
        assert_eq!(a.len(), 20);
    }
}
