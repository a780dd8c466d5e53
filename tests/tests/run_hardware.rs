//! Section 7 through `coop run` on the robots' real protocols: the Panda agent drives the FCI
//! emulator (`coop emulate panda`, a simulated Panda behind the FCI v5 wire protocol, 1 kHz UDP)
//! with coop's FCI client, and the Elisa-3 agent drives the emulated radio base station
//! (`coop emulate elisa3`, the 64-byte USB packets over a socket) with coop's station code:
//! the same adapter code that drives the real robots.
//!
//! E2 (leaderless pair, r-PBC; the Elisa-3 at 100 Hz as in the paper) for 3 s: the formation error (0.30 m at the start) falls below
//! half of it (the simulator reaches 0.077 m at 3 s; the emulated Elisa-3 drives quantised wheel
//! speeds from noisy odometry over 4 ms radio exchanges, so the bound is loose), the Panda's
//! torques stay finite, every cycle of both agents ran, and no channel created energy.
//!
//! The radio watchdog is set to 250 ms here, not the default 50 ms: this shared VM stalls every
//! process for 40-60 ms now and then (seen as simultaneous 60 ms gaps in both agents' MCAP
//! timing), and at 100 Hz that trips a 50 ms watchdog, correctly but not what this test is about
//! (`hal/tests/elisa3_station.rs` tests the watchdog itself).

#[path = "support/run.rs"]
mod support;

use std::process::{Child, Command, Stdio};
use std::time::Duration;
use support::*;

/// An emulator process whose stderr lines arrive on a channel.
struct Emulator {
    child: Child,
    lines: StderrLines,
}

impl Emulator {
    fn start(args: &[&str]) -> Self {
        let mut child = Command::new(coop())
            .arg("emulate")
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting coop emulate");
        let lines = StderrLines::of(&mut child);
        Emulator { child, lines }
    }

    /// Waits (bounded) for a stderr line containing `text`.
    fn wait_line(&mut self, text: &str) -> String {
        self.lines.wait_line(text, Duration::from_secs(20))
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn e2_runs_on_the_fci_and_radio_emulators() {
    let dir = Scratch::new("hw");
    let socket = dir.join("elisa3.sock");

    // The emulator's default plant: the links plus each joint's drive (motor inertia and
    // friction). The agent's model includes the drives' inertia (`drives = "panda"`, added by
    // `with_emulated_robots`); with the rigid-body model alone the E2 agent asks for 174 N m on
    // joint 2 at t = 0.16 s, beyond its input bound, and stops.
    let mut panda = Emulator::start(&["panda", "--port", "0", "--version", "5"]);
    let line = panda.wait_line("listening on");
    let addr = line
        .split("listening on ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .unwrap()
        .to_string();
    let args = elisa3_emulator_args(&socket);
    let mut elisa = Emulator::start(&args.iter().map(String::as_str).collect::<Vec<_>>());
    elisa.wait_line("base station with robots");

    // The canonical E2 file with each agent's robot named.
    let text = with_emulated_robots(
        &std::fs::read_to_string(scenario("paper-e2-leaderless.toml")).unwrap(),
        &addr,
        &socket,
    );
    let sc = dir.join("e2-hw.toml");
    std::fs::write(&sc, text).unwrap();
    let summary = dir.join("hw.json");

    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "-q",
        "--duration",
        "3",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(status.success(), "coop run failed: {err}");
    let s = json(&summary);
    assert_eq!(s["run"]["mode"], "real-time");
    let e = s["edges"][0]["error_final_m"].as_f64().unwrap();
    assert!(
        e < 0.15,
        "formation error {e} m after 3 s (0.30 m at the start)"
    );
    for a in s["agents"].as_array().unwrap() {
        let tau = a["max_abs_tau"].as_array().unwrap();
        assert!(
            tau.iter().all(|t| t.as_f64().is_some_and(f64::is_finite)),
            "{a}"
        );
    }
    // 3 s: the Panda's loop at 1 kHz (paced by its FCI stream), the Elisa-3's at 100 Hz.
    for (a, least) in s["run"]["agents"]
        .as_array()
        .unwrap()
        .iter()
        .zip([2000, 200])
    {
        assert!(a["cycles"].as_u64().unwrap() >= least, "{a}");
    }
    let ch = s["energy"]["channel_min_j"].as_f64().unwrap();
    assert!(ch >= -1e-9, "a channel created energy: {ch} J");
    drop(panda);
    drop(elisa);
}
