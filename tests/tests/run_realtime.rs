//! `coop run` in real time: every agent on its own periodic clock, the emulator between them.
//! The two-arm r-PBC scenario reaches consensus like `coop sim` does: after 4 s the formation
//! error is below 1 cm (the simulator: see the test), and the channels stay passive.

#[path = "support/run.rs"]
mod support;

use std::time::Duration;
use support::*;

#[test]
fn realtime_run_reaches_consensus() {
    let dir = std::env::temp_dir().join(format!("coop-test-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let summary = dir.join("rt.json");
    let mcap = dir.join("rt.mcap");
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "-q",
        "--duration",
        "4",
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
    // Tolerance: 1 cm. Real time drops or delays a few packets against lock-step (the emulator
    // releases on a grid, a late wake-up skips a step), which the energy budget absorbs.
    assert!(e < 0.01, "formation error {e} m after 4 s");
    let ch = s["energy"]["channel_min_j"].as_f64().unwrap();
    assert!(ch >= -1e-9, "a channel created energy: {ch} J");
    for a in s["run"]["agents"].as_array().unwrap() {
        assert!(a["cycles"].as_u64().unwrap() >= 3900, "{a}");
        assert!(a["wake_latency_ns"].is_array(), "{a}");
    }
    let rec = coop_runtime::record::Summary::open(&mcap).unwrap();
    assert!(rec.complete);
    assert!(rec.agents.iter().all(|t| t.samples.len() > 3000));
}
