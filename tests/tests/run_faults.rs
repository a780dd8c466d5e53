//! Faults of `coop run` (real time): SIGKILL of an agent, SIGKILL of the emulator, Ctrl-C of
//! the launcher. Peers notice within 100 ms, stay passive, the launcher says what happened,
//! and the MCAP file stays readable.

#[path = "support/run.rs"]
mod support;

use coop_record::RecordedRun;
use std::time::Duration;
use support::*;

/// A 1.5 s real-time run of `sc` (default the two-arm r-PBC scenario), at its fault point.
fn start(tag: &str) -> (Launch, std::path::PathBuf, std::path::PathBuf, Scratch) {
    start_with(tag, &scenario("paper-s2-rpbc-two-arms.toml"))
}

fn start_with(
    tag: &str,
    sc: &std::path::Path,
) -> (Launch, std::path::PathBuf, std::path::PathBuf, Scratch) {
    start_to_fault_point(tag, sc, "1.5")
}

fn agent<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["run"]["agents"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == name)
        .unwrap()
}

#[test]
fn sigkill_of_an_agent_silences_its_links() {
    let (run, summary, mcap, _scratch) = start("kill-agent");
    let pid = run.child_pid(&["agent", "1"]);
    kill(pid, "KILL");
    let (status, err) = run.finish(Duration::from_secs(20));
    assert!(!status.success(), "the run must fail: {err}");
    assert!(
        err.contains("agent arm_b") && err.contains("SIGKILL"),
        "{err}"
    );
    let s = json(&summary);
    let dead = agent(&s, "arm_b")["last_sample_s"].as_f64().unwrap();
    let noticed = agent(&s, "arm_a")["silent_since_s"].as_f64().unwrap();
    assert!(
        noticed >= dead && noticed - dead < 0.1,
        "noticed at {noticed}, died at {dead}"
    );
    assert!(s["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9);
    let rec = RecordedRun::open(&mcap).unwrap();
    assert!(rec.complete);
    assert!(rec.agent("arm_a").unwrap().samples.len() > rec.agent("arm_b").unwrap().samples.len());
}

/// With `restart = "on-failure"` the killed agent's process is started again and rejoins at
/// the run's current step: its samples go on to the end, its peer noticed the silence and then
/// hears it again, and the run succeeds.
#[test]
fn a_killed_agent_with_restart_on_failure_rejoins() {
    let d = Scratch::new("restart-agent");
    let text = std::fs::read_to_string(scenario("paper-s2-rpbc-two-arms.toml")).unwrap();
    let text = text.replacen(
        "name = \"arm_b\"\n",
        "name = \"arm_b\"\nrestart = \"on-failure\"\n",
        1,
    );
    assert!(text.contains("on-failure"));
    let sc = d.join("restart.toml");
    std::fs::write(&sc, text).unwrap();
    let (run, summary, mcap, _scratch) = start_with("restart-agent", &sc);
    let pid = run.child_pid(&["agent", "1"]);
    kill(pid, "KILL");
    let (status, err) = run.finish(Duration::from_secs(30));
    assert!(status.success(), "the run recovers: {err}");
    assert!(
        err.contains("agent arm_b") && err.contains("restarted"),
        "{err}"
    );
    let s = json(&summary);
    // The gap may be shorter than the 50 ms silence limit (then arm_a never calls the link
    // silent); either way both directions carry packets again after the restart.
    let a = agent(&s, "arm_a");
    assert_eq!(a["ends_silent_at_end"], 0, "arm_b did not rejoin: {a}");
    let b = agent(&s, "arm_b");
    assert!(b["last_sample_s"].as_f64().unwrap() >= 1.45, "{b}");
    let heard = |x: &serde_json::Value| x["ends"][0]["received"].as_u64().unwrap();
    // The new arm_b process (its counters start at its restart, 0.5 s in) hears arm_a ...
    assert!(
        heard(b) >= 500,
        "restarted arm_b heard {} packets: {b}",
        heard(b)
    );
    // ... and arm_a hears what both arm_b processes sent: all of the new one's (but the one or
    // two still in flight at the end) and the first one's before the kill. Not a count of
    // periods: on a loaded machine either process may skip periods, each counted as skipped.
    let sent = |x: &serde_json::Value| x["ends"][0]["sent"].as_u64().unwrap();
    assert!(
        heard(a) + 2 > sent(b) + 100,
        "arm_a heard {} packets, the restarted arm_b sent {}: {a}",
        heard(a),
        sent(b)
    );
    assert!(s["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9);
    assert!(RecordedRun::open(&mcap).unwrap().complete);
}

#[test]
fn sigkill_of_the_emulator_leaves_agents_passive() {
    let (run, summary, mcap, _scratch) = start("kill-netem");
    let pid = run.child_pid(&["netem"]);
    kill(pid, "KILL");
    let (status, err) = run.finish(Duration::from_secs(20));
    assert!(!status.success());
    assert!(err.contains("netem") && err.contains("SIGKILL"), "{err}");
    let s = json(&summary);
    for name in ["arm_a", "arm_b"] {
        assert!(
            agent(&s, name)["silent_since_s"].is_f64(),
            "{name} never saw silence"
        );
        assert!(agent(&s, name)["cycles"].as_u64().unwrap() > 1000);
    }
    assert!(s["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9);
    assert!(RecordedRun::open(&mcap).unwrap().complete);
}

#[test]
fn ctrl_c_of_the_launcher_closes_the_recording() {
    let (run, _summary, mcap, _scratch) = start("ctrl-c");
    kill(run.child.id(), "INT");
    let (status, err) = run.finish(Duration::from_secs(20));
    assert!(!status.success());
    assert!(err.contains("stopped by"), "{err}");
    let rec = RecordedRun::open(&mcap).unwrap();
    assert!(rec.complete, "MCAP not finished: {:?}", rec.stopped_early);
}
