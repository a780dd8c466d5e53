//! `coop run` in real time: every agent on its own periodic clock, the emulator between them.
//! The two-arm r-PBC scenario converges like `coop sim` does: after 3 s the formation error (0.906
//! m at the start) is within 50 % of the simulator's at 3 s (0.142 m, on its way to 1.6 mm at
//! 10 s), and the
//! channels stay passive. The tolerance covers what real time changes: packets released at their
//! due instants but read a step late now and then, and grid points skipped after late wake-ups (the plant then moves on under the
//! held input); on this 2-core VM shared by several builds, 0.13 to 0.19 m was seen.

#[path = "support/run.rs"]
mod support;

use std::time::Duration;
use support::*;

#[test]
fn realtime_run_reaches_consensus() {
    let dir = Scratch::new("rt");
    let summary = dir.join("rt.json");
    let mcap = dir.join("rt.mcap");
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "-q",
        "--duration",
        "3",
        "--summary",
        summary.to_str().unwrap(),
        "--record",
        mcap.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(30));
    assert!(status.success(), "coop run failed: {err}");
    let s = json(&summary);
    assert_eq!(s["run"]["mode"], "real-time");
    let e = s["edges"][0]["error_final_m"].as_f64().unwrap();
    let sim_json = dir.join("sim.json");
    let st = std::process::Command::new(coop())
        .args(["sim", "-q", "--duration", "3"])
        .arg(&sc)
        .arg("--summary")
        .arg(&sim_json)
        .status()
        .unwrap();
    assert!(st.success());
    let e_sim = json(&sim_json)["edges"][0]["error_final_m"]
        .as_f64()
        .unwrap();
    assert!(
        (e - e_sim).abs() <= 0.5 * e_sim,
        "formation error {e} m after 3 s in real time, {e_sim} m in coop sim"
    );
    let ch = s["energy"]["channel_min_j"].as_f64().unwrap();
    assert!(ch >= -1e-9, "a channel created energy: {ch} J");
    for a in s["run"]["agents"].as_array().unwrap() {
        assert!(a["cycles"].as_u64().unwrap() >= 1500, "{a}");
        assert!(a["wake_latency_ns"].is_array(), "{a}");
    }
    let rec = coop_record::RecordedRun::open(&mcap).unwrap();
    assert!(rec.complete);
    assert!(rec.agents.iter().all(|t| t.samples.len() >= 1500));
    // Every cycle's timing is in the MCAP too, one channel per agent; the last message of each
    // carries the quantiles the summary reports.
    let bytes = std::fs::read(&mcap).unwrap();
    let mut per_agent = std::collections::BTreeMap::<String, (u64, serde_json::Value)>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if let Some(agent) = m.channel.topic.strip_prefix("/timing/") {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let e = per_agent.entry(agent.to_string()).or_default();
            e.0 += 1;
            e.1 = v;
        }
    }
    for a in s["run"]["agents"].as_array().unwrap() {
        let name = a["name"].as_str().unwrap();
        let (count, last) = &per_agent[name];
        assert!(*count >= 1500, "{name}: {count} timing messages");
        assert_eq!(last["cycles"], a["cycles"], "{name}: {last}");
        assert_eq!(last["wake_q_ns"], a["wake_latency_ns"], "{name}: {last}");
    }
}
