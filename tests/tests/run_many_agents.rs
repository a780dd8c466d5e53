//! `coop run --lockstep` with more agent processes than iceoryx2's default of 20 nodes per
//! service (the shared tick and ack services see every process): a 24-agent r-PBC ring with a
//! link delay gives `coop sim`'s summary to the bit. Real processes, real shared memory.

#[path = "support/run.rs"]
mod support;

use std::process::Command;
use std::time::Duration;
use support::*;

#[test]
fn lockstep_ring_of_24_processes_equals_sim() {
    let dir = Scratch::new("many");
    let sc = dir.join("ring-24.toml");
    let st = Command::new(coop())
        .args([
            "generate",
            "ring",
            "--agents",
            "24",
            "--method",
            "r-pbc",
            "--leaders",
            "1",
        ])
        .args(["--formation", "circle", "--delay", "0.003", "--out"])
        .arg(&sc)
        .status()
        .unwrap();
    assert!(st.success());
    let (sim_json, run_json) = (dir.join("sim.json"), dir.join("run.json"));
    let st = Command::new(coop())
        .args(["sim", "-q", "--duration", "0.05", "--summary"])
        .arg(&sim_json)
        .arg(&sc)
        .status()
        .unwrap();
    assert!(st.success());
    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "--lockstep",
        "-q",
        "--duration",
        "0.05",
        "--summary",
        run_json.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(120));
    assert!(status.success(), "coop run failed: {err}");
    let strip = |mut v: serde_json::Value| {
        let o = v.as_object_mut().unwrap();
        // Wall time differs; the run report is `coop run`'s own; the per-link ledger is not
        // gathered by `coop run` yet (see run_lockstep.rs).
        for key in ["wall_time_s", "run", "links"] {
            o.remove(key);
        }
        v
    };
    let (a, b) = (json(&sim_json), json(&run_json));
    assert_eq!(b["run"]["agents"].as_array().unwrap().len(), 24);
    assert_eq!(strip(a), strip(b), "summaries differ");
}
