//! Shared helpers of the `run_*` tests: the `coop` binary, scenario paths, a launcher child whose
//! stderr is read line by line, and bounded waits.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The `coop` binary of this workspace, built once if missing (an integration test of another
/// package cannot ask Cargo for it).
pub fn coop() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let bin = profile_dir.join("coop");
    // `scripts/test.sh` builds the workspace (binaries included) before testing. Build here only
    // when the binary is missing: a `cargo build -p coop-cli` with other feature unification
    // than the workspace build would rebuild (and replace) it in the middle of a test run.
    static BUILD: std::sync::Once = std::sync::Once::new();
    BUILD.call_once(|| {
        if bin.exists() {
            return;
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--workspace", "--all-targets"])
            .current_dir(repo())
            .status()
            .expect("running cargo build");
        assert!(status.success(), "cargo build of coop failed");
    });
    assert!(bin.exists(), "{} missing", bin.display());
    bin
}

/// A test's scratch folder, `<temp>/coop-test-<tag>-<random>`: removed when the test passes,
/// kept when it fails (its path is printed) for the post-mortem. It derefs to its path.
pub struct Scratch(Option<tempfile::TempDir>);

impl Scratch {
    pub fn new(tag: &str) -> Self {
        let dir = tempfile::Builder::new()
            .prefix(&format!("coop-test-{tag}-"))
            .tempdir()
            .expect("a scratch folder below the temporary folder");
        Scratch(Some(dir))
    }

    pub fn path(&self) -> &Path {
        self.0.as_ref().expect("held until drop").path()
    }
}

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.path()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if let Some(dir) = self.0.take() {
            if std::thread::panicking() {
                eprintln!(
                    "test failed: its files are kept in {}",
                    dir.keep().display()
                );
            }
        }
    }
}

/// Removes the private folder of the run whose launcher (`pid`) was killed with SIGKILL and so
/// could not remove it: `<temp>/coop-r<pid>-<hex>-<random>` (`RunId::fresh`, `launch.rs`).
pub fn remove_private_folder_of_killed_launcher(pid: u32) {
    let prefix = format!("coop-r{pid}-");
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for e in entries.flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// A real-time `coop run` of `scenario` for `duration_s` with its summary and recording in a
/// scratch folder, returned at the fault point: 0.5 s after the loops' shared start (a point in
/// time on CLOCK_MONOTONIC, not a guess at how long something takes).
/// Returns the run, the summary's and the recording's paths, and the folder.
pub fn start_to_fault_point(
    tag: &str,
    scenario: &Path,
    duration_s: &str,
) -> (Launch, PathBuf, PathBuf, Scratch) {
    let d = Scratch::new(tag);
    let (summary, mcap) = (d.join("s.json"), d.join("r.mcap"));
    let mut run = Launch::start(&[
        scenario.to_str().unwrap(),
        "-q",
        "--duration",
        duration_s,
        "--summary",
        summary.to_str().unwrap(),
        "--record",
        mcap.to_str().unwrap(),
    ]);
    let line = run.wait_line("loops start at", Duration::from_secs(20));
    let start: u64 = line
        .split("loops start at ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no start time in {line:?}"));
    let at = start + 500_000_000;
    while coop_rt::MonotonicClock::read() < at {
        std::thread::sleep(Duration::from_millis(5));
    }
    (run, summary, mcap, d)
}

pub fn scenario(name: &str) -> PathBuf {
    repo().join("scenarios").join(name)
}

/// A child's stderr line by line, read on a thread of its own (the child never blocks on a full
/// pipe), every line kept.
pub struct StderrLines {
    lines: mpsc::Receiver<String>,
    pub seen: Vec<String>,
}

impl StderrLines {
    /// Takes over `child`'s piped stderr.
    pub fn of(child: &mut Child) -> Self {
        let err = child.stderr.take().expect("the child's stderr is piped");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            lines: rx,
            seen: Vec::new(),
        }
    }

    /// Waits (bounded) for a line containing `text`.
    pub fn wait_line(&mut self, text: &str, timeout: Duration) -> String {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.next(left) {
                Some(l) if l.contains(text) => return l,
                Some(_) => {}
                None => panic!(
                    "no line with {text:?} within {timeout:?}; got {:?}",
                    self.seen
                ),
            }
        }
    }

    /// The next line within `timeout` (kept), or None.
    pub fn next(&mut self, timeout: Duration) -> Option<String> {
        let l = self.lines.recv_timeout(timeout).ok()?;
        self.seen.push(l.clone());
        Some(l)
    }
}

/// A `coop run` whose stderr lines arrive on a channel.
pub struct Launch {
    pub child: Child,
    out: StderrLines,
}

impl Launch {
    pub fn start(args: &[&str]) -> Self {
        let mut child = Command::new(coop())
            .arg("run")
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting coop run");
        let out = StderrLines::of(&mut child);
        Self { child, out }
    }

    /// Waits (bounded) for a stderr line containing `text`.
    pub fn wait_line(&mut self, text: &str, timeout: Duration) -> String {
        self.out.wait_line(text, timeout)
    }

    /// Waits (bounded) for the launcher to exit; returns its status and all its stderr.
    pub fn finish(mut self, timeout: Duration) -> (ExitStatus, String) {
        let end = Instant::now() + timeout;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                panic!(
                    "coop run did not exit within {timeout:?}: {:?}",
                    self.out.seen
                );
            }
            // Bounded wait on the reader channel, not a sleep: lines or a 20 ms timeout.
            self.out.next(Duration::from_millis(20));
        };
        while self.out.next(Duration::from_millis(200)).is_some() {}
        (status, self.out.seen.join("\n"))
    }

    /// The pid of the launcher's child whose command line contains every one of `words`.
    pub fn child_pid(&self, words: &[&str]) -> u32 {
        let me = self.child.id();
        for entry in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
                continue;
            };
            let after = &stat[stat.rfind(')').unwrap() + 2..];
            let ppid: u32 = after.split(' ').nth(1).unwrap().parse().unwrap();
            if ppid != me {
                continue;
            }
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let args: Vec<String> = cmd
                .split(|b| *b == 0)
                .map(|s| String::from_utf8_lossy(s).into_owned())
                .collect();
            if words.iter().all(|w| args.iter().any(|a| a == w)) {
                return pid;
            }
        }
        panic!("no child of {me} with {words:?}");
    }
}

pub fn kill(pid: u32, signal: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{signal}"), &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{signal} {pid}");
}

pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(
        &std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap()
}

/// Where the E2/E3 files' Elisa-3 starts on the emulated floor: its point (`q0`) with the axle
/// 3 cm behind, heading +x.
pub const ELISA3_AXLE: (f64, f64) = (-0.243 - 0.03, -0.3);

/// The arguments of `coop emulate elisa3` for the E2/E3 Elisa-3 (address 3533) on `socket`.
pub fn elisa3_emulator_args(socket: &Path) -> Vec<String> {
    let (x0, y0) = ELISA3_AXLE;
    [
        "elisa3",
        "--socket",
        &socket.display().to_string(),
        "--robots",
        "3533",
        "--start",
        &format!("{x0},{y0},0"),
    ]
    .map(String::from)
    .to_vec()
}

/// An E2/E3 scenario `text` with its agents `panda` and `elisa3` on their robots: the Panda
/// over FCI v5 at `fci` (`host:port`), its model with the drives' inertia of `coop emulate
/// panda`'s default plant (`drives = "panda"`); the Elisa-3 on the base station at `socket`.
pub fn with_emulated_robots(text: &str, fci: &str, socket: &Path) -> String {
    let (x0, y0) = ELISA3_AXLE;
    let text = text
        .replacen(
            "name = \"panda\"\n",
            &format!(
                "name = \"panda\"\nbackend = {{ kind = \"panda-fci\", robot = \"{fci}\", protocol = \"v5\" }}\ndrives = \"panda\"\n"
            ),
            1,
        )
        .replacen(
            "name = \"elisa3\"\n",
            &format!(
                "name = \"elisa3\"\nbackend = {{ kind = \"elisa3\", station = \"{}\", address = 3533, origin = [{x0}, {y0}, 0.0], watchdog_ms = 250.0 }}\n",
                socket.display()
            ),
            1,
        );
    assert!(text.contains("panda-fci") && text.contains("kind = \"elisa3\""));
    text
}
