//! Another local user can neither stop nor hijack a run through iceoryx2's files: with a second
//! unprivileged user (created by the test, removed after it) planting what the issue lists
//! (`/tmp/iceoryx2` as a symbolic link into a directory of root's, as a world-writable directory,
//! as a file; iceoryx2's default global management segment in `/dev/shm`, mode 0666 and full of
//! garbage; `/tmp/coop-0`; an `iceoryx2.toml` in the working directory; the run's `--summary`
//! path in a shared directory as a link to a file of root's) every `coop run` succeeds, nothing
//! is written through a link, and while a run is going the other user can
//! open none of its files in `/dev/shm` for writing, cannot look into its directory, and cannot
//! signal its processes.
//!
//! Needs root (useradd, a private mount namespace with fresh `/tmp`, `/dev/shm` and `/run`, so
//! that the planted files never reach other runs of this machine); without root it says so and
//! skips, except in CI (`CI` set), where it fails. A checkout below `/tmp` (or `/dev/shm`,
//! `/run`) is bound back into the fresh mounts, so the test runs from any clone.

#[path = "support/run.rs"]
mod support;

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;
use support::*;

const ATTACKER_ENV: &str = "COOP_TEST_ATTACKER";

fn is_root() -> bool {
    // SAFETY: geteuid cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// A system user with its own group and no home, removed on drop.
struct TestUser {
    name: String,
}

impl TestUser {
    fn create() -> Self {
        let name = format!("coopatk{}", std::process::id() % 1_000_000);
        let _ = Command::new("userdel").arg(&name).output(); // a leftover of a killed test
        let out = Command::new("useradd")
            .args(["--system", "--no-create-home", "--user-group"])
            .args(["--shell", "/usr/sbin/nologin", "--home-dir", "/nonexistent"])
            .arg(&name)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "useradd {name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Self { name }
    }
}

impl Drop for TestUser {
    fn drop(&mut self) {
        let _ = Command::new("pkill")
            .args(["-KILL", "-u", &self.name])
            .status();
        let out = Command::new("userdel").arg(&self.name).output();
        if !out.as_ref().is_ok_and(|o| o.status.success()) {
            eprintln!("userdel {} failed: {out:?}", self.name);
        }
    }
}

#[test]
fn another_user_can_neither_stop_nor_hijack_a_run() {
    if !is_root() {
        assert!(std::env::var_os("CI").is_none(), "needs root in CI");
        eprintln!("SKIP: needs root (useradd, mount namespaces)");
        return;
    }
    let user = TestUser::create();
    let out = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "--"])
        .arg(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "attacked_runs",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(ATTACKER_ENV, &user.name)
        .output()
        .unwrap();
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "attacked runs failed:\n{text}");
    assert!(text.contains("ATTACKS DONE"), "{text}");
    drop(user);
}

/// A shell script run as the attacker (no groups, cwd `/`).
fn as_attacker(user: &str, script: &str) -> Output {
    Command::new("setpriv")
        .args([
            &format!("--reuid={user}"),
            &format!("--regid={user}"),
            "--clear-groups",
            "--",
            "sh",
            "-c",
            script,
        ])
        .current_dir("/")
        .env("HOME", "/nonexistent")
        .output()
        .unwrap()
}

fn mount_tmpfs(at: &str, mode: &str) {
    let ok = Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("mode={mode}"), "tmpfs", at])
        .status()
        .unwrap()
        .success();
    assert!(ok, "mount tmpfs at {at}");
}

/// [`mount_tmpfs`] at `at`; a checkout below `at` (the coop binary, the scenarios) stays in view:
/// it is held open before the mount and bound back at its path on the fresh tmpfs.
fn mount_tmpfs_keeping_checkout(at: &str, mode: &str) {
    let root = repo();
    if !root.starts_with(at) {
        return mount_tmpfs(at, mode);
    }
    // A directory opened before the mount still names the old one after it.
    let held = std::fs::File::open(&root).unwrap();
    mount_tmpfs(at, mode);
    std::fs::create_dir_all(&root).unwrap();
    use std::os::fd::AsRawFd;
    use std::os::unix::ffi::OsStrExt;
    // mount(2) itself: mount(8) would resolve the descriptor's link to its path, which now
    // names the fresh, empty directory.
    let source = std::ffi::CString::new(format!("/proc/self/fd/{}", held.as_raw_fd())).unwrap();
    let target = std::ffi::CString::new(root.as_os_str().as_bytes()).unwrap();
    // SAFETY: both strings are NUL-terminated and outlive the call; no file system type or data.
    let rc = unsafe {
        libc::mount(
            source.as_ptr(),
            target.as_ptr(),
            std::ptr::null(),
            libc::MS_BIND,
            std::ptr::null(),
        )
    };
    assert!(
        rc == 0,
        "binding the checkout {} back over the fresh {at}: {}",
        root.display(),
        std::io::Error::last_os_error()
    );
}

/// `coop run --lockstep` of the two-arm scenario from `cwd`; asserts success and a summary.
fn victim_run(cwd: &Path, what: &str) {
    let summary = cwd.join(format!("{what}.json"));
    let out = Command::new(coop())
        .arg("run")
        .arg(scenario("paper-s2-rpbc-two-arms.toml"))
        .args(["--lockstep", "-q", "--duration", "1", "--summary"])
        .arg(&summary)
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{what}: the run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(json(&summary)["agents"].is_array(), "{what}: no summary");
    println!("{what}: the run succeeded");
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
#[ignore = "role of another_user_can_neither_stop_nor_hijack_a_run, in its mount namespace"]
fn attacked_runs() {
    let user = std::env::var(ATTACKER_ENV).expect("started by the test");
    // Fresh shared places, seen only by this namespace.
    for (at, mode) in [("/tmp", "1777"), ("/dev/shm", "1777"), ("/run", "755")] {
        mount_tmpfs_keeping_checkout(at, mode);
    }
    let secret = Path::new("/tmp/root-secret");
    std::fs::create_dir(secret).unwrap();
    std::fs::write(secret.join("precious"), "precious").unwrap();
    let shared = Path::new("/tmp/shared");
    std::fs::create_dir(shared).unwrap();
    Command::new("chmod")
        .args(["1777", "/tmp/shared"])
        .status()
        .unwrap();

    // Attack 1: /tmp/iceoryx2 and /tmp/coop-0 as symbolic links into root's directory; the
    // default global management segment planted 0666 with garbage; an iceoryx2.toml in the
    // victim's working directory pointing iceoryx2 at a directory of the attacker's.
    let default_mgmt =
        "/dev/shm/iox2_9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt";
    ok(
        &as_attacker(
            &user,
            &format!(
                "set -e
                 ln -s /tmp/root-secret/precious /tmp/shared/links.json
                 ln -s /tmp/root-secret /tmp/iceoryx2
                 ln -s /tmp/root-secret /tmp/coop-0
                 head -c 4096 /dev/urandom > {default_mgmt}; chmod 666 {default_mgmt}
                 mkdir -p /tmp/attacker /tmp/shared/config
                 printf '[global]\\nroot-path = \"/tmp/attacker/\"\\nprefix = \"iox2_\"\\n' \
                   > /tmp/shared/config/iceoryx2.toml"
            ),
        ),
        "planting links",
    );
    victim_run(shared, "links");
    let names: Vec<_> = std::fs::read_dir(secret)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(
        names,
        ["precious"],
        "something was written through a planted link"
    );
    assert_eq!(std::fs::read(secret.join("precious")).unwrap(), b"precious");
    assert!(
        std::fs::symlink_metadata(shared.join("links.json"))
            .unwrap()
            .is_file(),
        "the summary replaced the planted link"
    );
    assert!(
        std::fs::read_dir("/tmp/attacker").unwrap().next().is_none(),
        "the planted iceoryx2.toml was read"
    );

    // Attack 2: /tmp/iceoryx2 a world-writable directory with files in it, /tmp/coop-0 a file.
    ok(
        &as_attacker(
            &user,
            "set -e
             rm /tmp/iceoryx2 /tmp/coop-0
             mkdir -m 777 /tmp/iceoryx2 /tmp/iceoryx2/nodes /tmp/iceoryx2/services
             echo junk > /tmp/iceoryx2/nodes/junk; echo junk > /tmp/coop-0",
        ),
        "planting a directory",
    );
    victim_run(shared, "open-dir");

    // Attack 3: /tmp/iceoryx2 a file.
    ok(
        &as_attacker(
            &user,
            "set -e; rm -r /tmp/iceoryx2; echo junk > /tmp/iceoryx2",
        ),
        "planting a file",
    );
    victim_run(shared, "file");

    // Attack 4, during a real-time run: write or truncate every file of root's in /dev/shm,
    // plant files under its prefix, look into its directory, signal its processes.
    let summary = shared.join("live.json");
    let run = Launch::start(&[
        scenario("paper-s2-rpbc-two-arms.toml").to_str().unwrap(),
        "-q",
        "--duration",
        "3",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let launcher = run.child.id();
    std::thread::sleep(Duration::from_millis(800));
    let victims: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| {
            use std::os::unix::fs::MetadataExt;
            e.metadata().is_ok_and(|m| m.uid() == 0)
        })
        .map(|e| e.path().display().to_string())
        .collect();
    assert!(victims.len() >= 3, "the run's files: {victims:?}");
    let prefix: String = Path::new(&victims[0])
        .file_name()
        .unwrap()
        .to_string_lossy()
        .chars()
        .take(10)
        .collect();
    let attack = as_attacker(
        &user,
        &format!(
            "for f in {files}; do
               (: > \"$f\") 2>/dev/null && echo \"TRUNCATED $f\"
               (echo x >> \"$f\") 2>/dev/null && echo \"WROTE $f\"
               (cat \"$f\" > /dev/null) 2>/dev/null && echo \"READ $f\"
             done
             for n in 1 2 3; do head -c 64 /dev/urandom > /dev/shm/{prefix}planted$n; done
             ls /run/coop-0 2>/dev/null && echo LISTED
             kill -TERM {launcher} 2>/dev/null && echo SIGNALLED
             kids=$(pgrep -P {launcher})
             echo \"children $(echo $kids | wc -w)\"
             for p in $kids; do
               kill -STOP $p 2>/dev/null && echo STOPPED $p
             done
             true",
            files = victims.join(" "),
        ),
    );
    let said = String::from_utf8_lossy(&attack.stdout).into_owned();
    println!("attacker said: {said:?}");
    assert!(
        said.contains("children 4"),
        "the attacker saw the run's 4 processes (2 agents, netem, recorder): {said}"
    );
    for word in [
        "TRUNCATED",
        "WROTE",
        "READ",
        "LISTED",
        "SIGNALLED",
        "STOPPED",
    ] {
        assert!(!said.contains(word), "the attacker succeeded: {said}");
    }
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(status.success(), "the attacked run failed: {err}");
    assert!(json(&summary)["agents"].is_array());
    println!("live: the run succeeded");
    let _ = std::fs::remove_file(default_mgmt);
    println!("ATTACKS DONE");
}
