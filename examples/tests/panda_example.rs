//! `panda_fci` (a Panda over FCI with the r-PBC law, paced by the robot) against
//! `coop emulate panda`: it runs its loop at the robot's rate, with no reflex, and stops the robot.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `coop emulate panda` on a free port; killed on drop.
struct Emulator(Child);

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_panda_example_runs_against_the_emulator() {
    // `scripts/test.sh` builds the whole workspace first, `coop` included.
    let exe = std::env::current_exe().unwrap();
    let coop = exe.parent().unwrap().parent().unwrap().join("coop");
    assert!(
        coop.exists(),
        "{} missing: build the workspace first",
        coop.display()
    );
    let mut child = Command::new(&coop)
        .args(["emulate", "panda", "--port", "0", "--version", "5"])
        .stderr(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let emulator = Emulator(child);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    // "... listening on 127.0.0.1:PORT, version 5": `--port 0` picked a free port.
    let end = Instant::now() + Duration::from_secs(20);
    let address = loop {
        let line = rx
            .recv_timeout(end.saturating_duration_since(Instant::now()))
            .expect("the emulator did not say it is listening");
        if let Some(rest) = line.split("listening on ").nth(1) {
            break rest.split(',').next().unwrap().to_string();
        }
    };
    let out = Command::new(env!("CARGO_BIN_EXE_panda_fci"))
        .args([address, "1".into()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("robot stopped"), "{stdout}");
    let steps: u64 = stdout
        .lines()
        .find_map(|l| l.strip_suffix(" steps at the robot's rate; robot stopped"))
        .and_then(|n| n.parse().ok())
        .expect("a step count");
    assert!(steps >= 1000, "{stdout}");
    drop(emulator);
}
