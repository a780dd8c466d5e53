//! `coop run --lockstep` against `coop sim`: the same scenario gives the same summary and the
//! same recorded trajectories, to the bit. Real processes, real shared memory.

#[path = "support/run.rs"]
mod support;

use coop_record::RecordedRun;
use std::process::Command;
use std::time::Duration;
use support::*;

/// The issue names the delay-and-loss scenario; until it is in scenarios/ the two-arm r-PBC one.
fn scenario_under_test() -> std::path::PathBuf {
    let s3 = scenario("paper-s3-delay-loss-rpbc.toml");
    if s3.exists() {
        s3
    } else {
        scenario("paper-s2-rpbc-two-arms.toml")
    }
}

fn strip(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("run");
    // Everything else, the per-link ledger included (the emulator's link counters merged with
    // the receiving agents'), is compared exactly.
    v
}

#[test]
fn lockstep_run_equals_sim_to_the_bit() {
    same_as_sim(&scenario_under_test(), "rpbc");
}

/// IDA-PBC too: the recorder rebuilds H_d from the agents' parts in the simulator's order.
#[test]
fn lockstep_ida_run_equals_sim_to_the_bit() {
    same_as_sim(&scenario("paper-s1-ida-two-arms.toml"), "ida");
}

fn same_as_sim(sc: &std::path::Path, tag: &str) {
    let dir = Scratch::new(&format!("lockstep-{tag}"));
    let (sim_json, sim_mcap) = (dir.join("sim.json"), dir.join("sim.mcap"));
    let (run_json, run_mcap) = (dir.join("run.json"), dir.join("run.mcap"));
    let st = Command::new(coop())
        .args(["sim", "-q", "--duration", "1.5"])
        .arg(sc)
        .arg("--summary")
        .arg(&sim_json)
        .arg("--record")
        .arg(&sim_mcap)
        .status()
        .unwrap();
    assert!(st.success());
    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "--lockstep",
        "-q",
        "--duration",
        "1.5",
        "--summary",
        run_json.to_str().unwrap(),
        "--record",
        run_mcap.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(40));
    assert!(status.success(), "coop run failed: {err}");
    let (a, b) = (json(&sim_json), json(&run_json));
    assert_eq!(b["run"]["mode"], "lock-step");
    assert_eq!(strip(a), strip(b), "summaries differ");
    let (ra, rb) = (
        RecordedRun::open(&sim_mcap).unwrap(),
        RecordedRun::open(&run_mcap).unwrap(),
    );
    assert!(rb.complete);
    assert_eq!(ra.meta, rb.meta);
    assert_eq!(ra.agents.len(), rb.agents.len());
    for (x, y) in ra.agents.iter().zip(&rb.agents) {
        assert_eq!(x.samples.len(), 1501);
        assert_eq!(x, y, "agent {} track differs", x.name);
    }
    for (x, y) in ra.edges.iter().zip(&rb.edges) {
        assert_eq!(x, y, "edge {}-{} track differs", x.a, x.b);
    }
}

/// Two rates on one edge: the Panda at 1 kHz, the Elisa-3 at 100 Hz (`period_s = 0.01`), the
/// r-PBC network at the slower rate through the energy-preserving rate transition, with the
/// paper's delay and loss. The processes give the simulator's results to the bit.
#[test]
fn lockstep_multirate_run_equals_sim_to_the_bit() {
    same_as_sim(&scenario("paper-e3-delay-loss.toml"), "multirate");
}
