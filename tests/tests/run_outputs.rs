//! `coop run`'s outputs are never lost silently: the repro (a recording onto a full
//! disk, the summary onto a healthy one) exits non-zero naming the recording and why, writes
//! the summary anyway, keeps no half file in place of the recording and never says "recorded";
//! an output location that cannot be written fails before anything runs.
//!
//! The full disk is a 200 kB tmpfs mounted by the test (root); without root the test says so and
//! skips, except in CI (`CI` set), where it fails.

#[path = "support/run.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use support::*;

fn is_root() -> bool {
    // SAFETY: geteuid cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// A tmpfs of `size` mounted at `dir`, unmounted (and the directory removed) on drop.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: PathBuf, size: &str) -> Self {
        std::fs::create_dir_all(&dir).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir)
            .status()
            .unwrap()
            .success();
        assert!(ok, "mount tmpfs at {}", dir.display());
        Self(dir)
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_recording_onto_a_full_disk_fails_naming_it_and_the_summary_is_still_written() {
    if !is_root() {
        assert!(std::env::var_os("CI").is_none(), "needs root (mount) in CI");
        eprintln!("SKIP: needs root to mount a small tmpfs");
        return;
    }
    let d = Scratch::new("full");
    let full = Tmpfs::mount(d.join("full"), "200k");
    let record = full.0.join("r.mcap");
    let summary = d.join("s.json");
    let out = Command::new(coop())
        .arg("run")
        .arg(scenario("paper-s2-rpbc-two-arms.toml"))
        .args(["--duration", "4", "--record"])
        .arg(&record)
        .arg("--summary")
        .arg(&summary)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "exit 0 on a full disk:\n{stdout}\n{stderr}"
    );
    assert!(
        stderr.contains(&record.display().to_string())
            && stderr.contains("No space left on device"),
        "the error names the file and why:\n{stderr}"
    );
    assert!(
        !stdout.contains("recorded "),
        "says recorded although it was not:\n{stdout}"
    );
    assert!(!record.exists(), "a half recording was put in place");
    let s = json(&summary);
    assert!(
        (s["duration_s"].as_f64().unwrap() - 4.0).abs() < 0.1,
        "the summary covers the run: {s}"
    );
    drop(full);
}

#[test]
fn an_unwritable_output_fails_before_anything_runs() {
    let d = Scratch::new("unwritable");
    let summary = d.join("no/such/dir/s.json");
    let started = Instant::now();
    let out = Command::new(coop())
        .arg("run")
        .arg(scenario("paper-s2-rpbc-two-arms.toml"))
        .args(["--duration", "30", "--lockstep", "--record"])
        .arg(d.join("r.mcap"))
        .arg("--summary")
        .arg(&summary)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("nothing was run") && stderr.contains("no/such/dir/s.json"),
        "{stderr}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "the 30 s run was started"
    );
    assert!(names(&d).is_empty(), "left behind: {:?}", names(&d));
}
