//! Every way of stopping or pausing a real-time `coop run` ends or continues it cleanly:
//! - SIGINT, SIGTERM and SIGHUP of the launcher stop the run as Ctrl-C does: the summary is
//!   written, the recording is finished (the standard Python reader opens it), the exit code
//!   is 128 + the signal;
//! - SIGKILL of the launcher: its children get SIGTERM, and the recorder still finishes the
//!   file;
//! - SIGSTOP then SIGCONT of any process (agent, emulator, recorder, launcher) for 0.3 s or
//!   1.5 s: the run carries on to the end and succeeds; a stopped agent is an event in the
//!   summary and in the MCAP; a stopped emulator's lost packets are counted on their links.

#[path = "support/run.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::time::Duration;
use support::*;

/// A 2.5 s real-time run of the two-arm r-PBC scenario, at its fault point.
fn start(tag: &str) -> (Launch, PathBuf, PathBuf, Scratch) {
    start_to_fault_point(tag, &scenario("paper-s2-rpbc-two-arms.toml"), "2.5")
}

/// The standard Python MCAP reader's verdict on `path`: (opened whole, messages per topic).
fn python_reads(path: &Path) -> (bool, serde_json::Value) {
    let script = coop_tests::workspace_root().join("tests/python/read_mcap.py");
    let out = std::process::Command::new(coop_tests::python())
        .arg(&script)
        .arg(path)
        .output()
        .expect("running the Python MCAP reader");
    let line = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(line.trim())
        .unwrap_or_else(|e| panic!("reader printed {line:?} ({e}); stderr {:?}", out.stderr));
    (v["ok"].as_bool().unwrap_or(false), v)
}

fn exit_signal_code(status: std::process::ExitStatus) -> Option<i32> {
    status.code()
}

fn stop_with(signal: &str, number: i32) {
    let (run, summary, mcap, _scratch) = start(&format!("stop-{signal}"));
    kill(run.child.id(), signal);
    let (status, err) = run.finish(Duration::from_secs(20));
    assert_eq!(
        exit_signal_code(status),
        Some(128 + number),
        "exit code of a run stopped by SIG{signal}: {status:?}\n{err}"
    );
    assert!(err.contains("stopped by"), "{err}");
    let s = json(&summary);
    assert!(
        s["run"]["failure"]
            .as_str()
            .unwrap_or("")
            .contains("stopped by"),
        "{}",
        s["run"]
    );
    assert!(s["steps"].as_u64().unwrap() > 0);
    assert!(s["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9);
    let (ok, read) = python_reads(&mcap);
    assert!(ok, "the standard reader refuses the recording: {read}");
    assert!(
        read["counts"]["/agent/arm_a"].as_u64().unwrap() > 100,
        "{read}"
    );
}

#[test]
fn sigint_of_the_launcher_stops_the_run_in_order() {
    stop_with("INT", 2);
}

#[test]
fn sigterm_of_the_launcher_stops_the_run_in_order() {
    stop_with("TERM", 15);
}

#[test]
fn sighup_of_the_launcher_stops_the_run_in_order() {
    stop_with("HUP", 1);
}

#[test]
fn sigkill_of_the_launcher_still_finishes_the_recording() {
    let (run, _summary, mcap, _scratch) = start("kill-launcher");
    let recorder = run.child_pid(&["record"]);
    let launcher = run.child.id();
    kill(launcher, "KILL");
    let _ = run.finish(Duration::from_secs(10));
    remove_private_folder_of_killed_launcher(launcher);
    // The children got SIGTERM from the launcher's death: wait for the recorder to close.
    let gone = std::time::Instant::now() + Duration::from_secs(10);
    while Path::new(&format!("/proc/{recorder}")).exists() && std::time::Instant::now() < gone {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        !Path::new(&format!("/proc/{recorder}")).exists(),
        "the recorder outlived its launcher by 10 s"
    );
    let (ok, read) = python_reads(&mcap);
    assert!(ok, "the standard reader refuses the recording: {read}");
}

/// Stops the child matching `words` (or the launcher) for `pause`, then continues it; the run
/// must end on its own and succeed. Returns the summary.
fn pause(tag: &str, words: Option<&[&str]>, pause: Duration) -> (serde_json::Value, PathBuf) {
    let (run, summary, mcap, _scratch) = start(tag);
    let pid = match words {
        Some(w) => run.child_pid(w),
        None => run.child.id(),
    };
    kill(pid, "STOP");
    std::thread::sleep(pause);
    kill(pid, "CONT");
    let (status, err) = run.finish(Duration::from_secs(30));
    assert!(
        status.success(),
        "{tag}: the run did not carry on after SIGSTOP/SIGCONT: {status:?}\n{err}"
    );
    let s = json(&summary);
    assert!(s["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9);
    let (ok, read) = python_reads(&mcap);
    assert!(
        ok,
        "{tag}: the standard reader refuses the recording: {read}"
    );
    (s, mcap)
}

fn events(s: &serde_json::Value) -> Vec<String> {
    s["run"]["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            format!(
                "{} {}",
                e["process"].as_str().unwrap(),
                e["what"].as_str().unwrap()
            )
        })
        .collect()
}

#[test]
fn a_stopped_and_continued_recorder_carries_on() {
    for (tag, ms) in [("rec-short", 300), ("rec-long", 1500)] {
        pause(tag, Some(&["record"]), Duration::from_millis(ms));
    }
}

#[test]
fn a_stopped_and_continued_launcher_carries_on() {
    for (tag, ms) in [("launcher-short", 300), ("launcher-long", 1500)] {
        pause(tag, None, Duration::from_millis(ms));
    }
}

#[test]
fn a_stopped_and_continued_agent_carries_on_and_is_an_event() {
    // While the process is stopped its simulated arm's watchdog holds it on its brakes (after
    // 50 ms without a command), so the law finds it where it left it; without the watchdog a
    // stop of 0.8 s or more let the held torque throw the arm and the law asked beyond its bound.
    for (tag, ms) in [("agent-short", 300), ("agent-long", 1500)] {
        let (s, _mcap) = pause(tag, Some(&["agent", "1"]), Duration::from_millis(ms));
        let ev = events(&s);
        assert!(
            ev.iter().any(|e| e.starts_with("agent arm_b stalled")),
            "{tag}: no stall event of arm_b in {ev:?}"
        );
        let b = s["run"]["agents"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["name"] == "arm_b")
            .unwrap()
            .clone();
        assert!(b["stalls"].as_u64().unwrap() >= 1, "{b}");
        println!(
            "{tag}: arm_b max |tau| {} N m, final edge error {} m",
            s["agents"][1]["max_abs_tau"], s["edges"][0]["error_final_m"]
        );
        // Its peer heard nothing for longer than the silence limit, and then packets again.
        assert!(
            ev.iter()
                .any(|e| e.contains("agent arm_a no packets from arm_b")),
            "{tag}: {ev:?}"
        );
        assert!(
            ev.iter()
                .any(|e| e.contains("agent arm_a packets from arm_b again")),
            "{tag}: {ev:?}"
        );
    }
}

#[test]
fn a_stopped_and_continued_emulator_loses_no_packet_from_the_ledger() {
    for (tag, ms, at_least) in [("netem-short", 500, 200), ("netem-long", 1500, 1000)] {
        let (s, _mcap) = pause(tag, Some(&["netem"]), Duration::from_millis(ms));
        for l in s["links"].as_array().unwrap() {
            let lost = l["packets_lost"].as_u64().unwrap();
            assert!(
                lost >= at_least,
                "{tag}: {} -> {}: {lost} packets lost while the emulator was stopped {ms} ms: {l}",
                l["from"],
                l["to"]
            );
            assert!(
                l["energy_out_j"].as_f64().unwrap() <= l["energy_in_j"].as_f64().unwrap() + 1e-9,
                "{tag}: {l}"
            );
        }
    }
}
