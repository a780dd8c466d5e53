//! `coop sim`'s outputs are never lost silently: an unwritable location fails before the run,
//! a full disk fails the one output it hits (exit code 1, naming the file and why) while every
//! other output is still written, and an existing file of the same name is kept whole.
//!
//! Full disks are small tmpfs mounts and read-only directories read-only mounts: both need root
//! (root ignores directory permissions). Without root the tests say so and skip, except in CI
//! (`CI` set), where they fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SCENARIO: &str = r#"
method = "r-pbc"
duration_s = 1.0

[[agents]]
name = "a"
model = "point-mass"
q0 = [0.0, 0.0]
r_pbc = { lambda = 1.0, gamma = 3.0 }

[[agents]]
name = "b"
model = "point-mass"
q0 = [1.0, 0.0]
r_pbc = { lambda = 1.0, gamma = 3.0 }

[[edges]]
a = "a"
b = "b"
gain = [6.0, 6.0]
"#;

fn is_root() -> bool {
    // SAFETY: geteuid cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// Whether the test may run; outside CI a missing privilege is a skip with a message.
fn need_root(test: &str) -> bool {
    if is_root() {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{test} needs root (mount) in CI"
    );
    eprintln!("SKIP {test}: needs root to mount a small tmpfs or a read-only directory");
    false
}

/// A tmpfs mounted at a fresh directory, unmounted on drop.
struct Mount {
    dir: PathBuf,
}

impl Mount {
    fn tmpfs(parent: &Path, name: &str, options: &str) -> Self {
        let dir = parent.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let st = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(&dir)
            .status()
            .unwrap();
        assert!(
            st.success(),
            "mount -t tmpfs -o {options} {}",
            dir.display()
        );
        Self { dir }
    }

    /// Remounts read-only (after files were put in place).
    fn read_only(&self) {
        let st = Command::new("mount")
            .args(["-o", "remount,ro"])
            .arg(&self.dir)
            .status()
            .unwrap();
        assert!(st.success());
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).status();
    }
}

struct Case {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    scenario: PathBuf,
}

impl Case {
    fn new() -> Self {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().to_path_buf();
        let scenario = root.join("two.toml");
        std::fs::write(&scenario, SCENARIO).unwrap();
        Self {
            _tmp: tmp,
            root,
            scenario,
        }
    }

    fn sim(&self, args: &[&Path], flags: &[&str]) -> Output {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_coop"));
        cmd.arg("sim").arg(&self.scenario).arg("-q");
        for f in flags {
            cmd.arg(f);
        }
        for a in args {
            cmd.arg(a);
        }
        cmd.output().unwrap()
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Runs `coop sim` with `--summary`, `--record` and `--plot` at the given places.
fn sim_all(c: &Case, summary: &Path, record: &Path, plot: &Path, duration: &str) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_coop"));
    cmd.arg("sim")
        .arg(&c.scenario)
        .args(["-q", "--duration", duration, "--summary"])
        .arg(summary)
        .arg("--record")
        .arg(record)
        .arg("--plot")
        .arg(plot);
    cmd.output().unwrap()
}

#[test]
fn a_read_only_plot_directory_fails_before_the_run_and_touches_nothing() {
    if !need_root("a_read_only_plot_directory_fails_before_the_run_and_touches_nothing") {
        return;
    }
    let c = Case::new();
    let ro = Mount::tmpfs(&c.root, "ro", "size=64k");
    std::fs::write(ro.dir.join("paths.png"), b"old figure").unwrap();
    ro.read_only();
    let ok = c.root.join("ok");
    std::fs::create_dir(&ok).unwrap();
    let summary = ok.join("s.json");
    std::fs::write(&summary, "old summary").unwrap();
    let record = ok.join("r.mcap");

    let out = sim_all(&c, &summary, &record, &ro.dir, "30");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("nothing was run"), "{err}");
    assert!(
        err.contains(&ro.dir.join("paths.png").display().to_string())
            && err.contains("Read-only file system"),
        "{err}"
    );
    assert_eq!(std::fs::read(&summary).unwrap(), b"old summary");
    assert_eq!(
        std::fs::read(ro.dir.join("paths.png")).unwrap(),
        b"old figure"
    );
    assert_eq!(entries(&ok), ["s.json"], "no partial files left behind");
}

#[test]
fn a_full_disk_for_the_recording_keeps_the_old_one_and_writes_the_rest() {
    if !need_root("a_full_disk_for_the_recording_keeps_the_old_one_and_writes_the_rest") {
        return;
    }
    let c = Case::new();
    let full = Mount::tmpfs(&c.root, "full", "size=200k");
    let record = full.dir.join("r.mcap");
    // An earlier, shorter recording of the same name (about 80 kB).
    let old = c.sim(&[Path::new("--record"), &record], &["--duration", "0.25"]);
    assert!(old.status.success(), "{}", stderr(&old));
    let old_bytes = std::fs::read(&record).unwrap();
    assert!(old_bytes.len() > 20_000 && old_bytes.len() < 150_000);

    let ok = c.root.join("ok");
    std::fs::create_dir(&ok).unwrap();
    let summary = ok.join("s.json");
    let plots = ok.join("plots");
    let out = sim_all(&c, &summary, &record, &plots, "8");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&record.display().to_string()) && err.contains("No space left on device"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&record).unwrap(),
        old_bytes,
        "old MCAP kept whole"
    );
    assert_eq!(
        entries(&full.dir),
        ["r.mcap"],
        "the failed partial file is removed"
    );
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&summary).unwrap()).expect("summary written");
    assert!(
        (s["duration_s"].as_f64().unwrap() - 8.0).abs() < 1e-6,
        "{s}"
    );
    assert_eq!(entries(&plots).len(), 5, "{:?}", entries(&plots));
    assert!(entries(&plots).iter().all(|n| !n.contains("partial")));
}

#[test]
fn a_full_disk_for_the_summary_keeps_the_old_one_and_writes_the_rest() {
    if !need_root("a_full_disk_for_the_summary_keeps_the_old_one_and_writes_the_rest") {
        return;
    }
    let c = Case::new();
    // Two pages: one for the old summary, one filled, none left for the new summary.
    let full = Mount::tmpfs(&c.root, "full", "size=8k");
    let summary = full.dir.join("s.json");
    std::fs::write(&summary, "old summary").unwrap();
    std::fs::write(full.dir.join("filler"), vec![0u8; 4096]).unwrap();
    let ok = c.root.join("ok");
    std::fs::create_dir(&ok).unwrap();
    let record = ok.join("r.mcap");
    let plots = ok.join("plots");
    let out = sim_all(&c, &summary, &record, &plots, "0.5");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&summary.display().to_string()) && err.contains("No space left on device"),
        "{err}"
    );
    assert_eq!(std::fs::read(&summary).unwrap(), b"old summary");
    assert_eq!(entries(&full.dir), ["filler", "s.json"]);
    let rec = coop_record::RecordedRun::open(&record).expect("recording written");
    assert!(rec.complete);
    assert_eq!(entries(&plots).len(), 5);
}

#[test]
fn outputs_replace_old_files_whole_and_leave_no_partial_files() {
    let c = Case::new();
    let summary = c.root.join("s.json");
    let record = c.root.join("r.mcap");
    let plots = c.root.join("plots");
    std::fs::write(&summary, "old").unwrap();
    std::fs::write(&record, "old").unwrap();
    let out = sim_all(&c, &summary, &record, &plots, "0.3");
    assert!(out.status.success(), "{}", stderr(&out));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
    assert!(s["agents"].is_array());
    assert!(coop_record::RecordedRun::open(&record).unwrap().complete);
    assert_eq!(entries(&c.root), ["plots", "r.mcap", "s.json", "two.toml"]);
    assert_eq!(
        entries(&plots),
        [
            "consensus_error.png",
            "coordinates.png",
            "energy.png",
            "joints.png",
            "paths.png"
        ]
    );
}

#[test]
fn a_missing_output_directory_fails_before_the_run() {
    let c = Case::new();
    let summary = c.root.join("no/such/dir/s.json");
    let out = c.sim(&[Path::new("--summary"), &summary], &["--duration", "30"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("nothing was run") && err.contains("no/such/dir/s.json"),
        "{err}"
    );
}
