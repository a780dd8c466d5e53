//! A run's private folder: a fresh directory below the temporary folder that only this user can
//! enter (mode 0700, whatever the umask), with a random name, removed when the guard drops.
//!
//! The processes of a run exchange their reports, statistics and the scenario copy there, so no
//! other local user may read, replace or pre-create any of it. `tempfile`'s own default is
//! 0777 less the umask (0755 under the usual 022), which lets every user read the folder.

use std::fs::Permissions;
use std::os::unix::fs::PermissionsExt;

/// Creates `<temp>/<prefix><random>` with mode 0700.
pub fn private_folder(prefix: &str) -> std::io::Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(prefix)
        .permissions(Permissions::from_mode(0o700))
        .tempdir()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_owner_may_enter_whatever_the_umask() {
        // SAFETY: umask(2) cannot fail; this test's process changes only its own mask.
        let old = unsafe { libc::umask(0o022) };
        let dir = private_folder("coop-private-test-");
        unsafe { libc::umask(old) };
        let dir = dir.unwrap();
        let mode = std::fs::metadata(dir.path()).unwrap().permissions().mode() & 0o7777;
        assert_eq!(mode, 0o700, "{:o}", mode);
        let path = dir.path().to_path_buf();
        drop(dir);
        assert!(!path.exists(), "removed with the guard");
    }
}
