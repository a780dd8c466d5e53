//! `coop bench netem` and `coop bench loop` on real processes, briefly: the JSON reports keep
//! their field names and their statistics add up (counts, not timings: no timing asserts).

use coop_bench::netem::{NetemReport, NETEM_SCHEMA};
use coop_bench::run_loop::{LoopReport, LOOP_SCHEMA};
use std::path::PathBuf;
use std::process::Command;

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("coop-bench-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn keys(v: &serde_json::Value) -> Vec<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

#[test]
fn netem_bench_counts_every_packet_and_compares_two_hops() {
    let dir = out_dir("netem");
    let json = dir.join("netem.json");
    let out = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(["bench", "netem", "--links", "4", "--rate", "500"])
        .args(["--duration", "0.4", "--delay-ms", "1"])
        .args(["--round-trips", "300", "--warmup", "30", "--priority", "0"])
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("release error"), "{stdout}");
    assert!(stdout.contains("coop/raw"), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["schema"], NETEM_SCHEMA);
    assert_eq!(
        keys(&v),
        [
            "across_hosts",
            "cpu",
            "load",
            "machine",
            "peer_cpu",
            "priority",
            "rt_driver",
            "schema",
            "two_hop"
        ]
    );
    assert_eq!(
        keys(&v["two_hop"]),
        [
            "coop",
            "coop_from_netem",
            "coop_in_netem",
            "coop_to_netem",
            "iceoryx2_raw",
            "ratio_p50",
            "ratio_p99",
            "round_trips",
            "warmup"
        ]
    );
    let r: NetemReport = serde_json::from_value(v).unwrap();
    let two = r.two_hop.as_ref().unwrap();
    for s in [
        &two.coop,
        &two.iceoryx2_raw,
        &two.coop_to_netem,
        &two.coop_in_netem,
        &two.coop_from_netem,
    ] {
        assert_eq!(s.count, 300);
        assert!(s.min_ns <= s.p50_ns && s.p50_ns <= s.p99_ns && s.p99_ns <= s.max_ns);
    }
    // Each leg is part of the round trip.
    assert!(two.coop_to_netem.min_ns + two.coop_from_netem.min_ns <= two.coop.max_ns);
    assert!(two.ratio_p50 > 0.0 && two.ratio_p50.is_finite());
    let l = &r.load;
    // 200 grid points of 4 links; a late sender skips grid points, it never sends twice.
    assert!(
        l.sent > 0 && l.sent <= 4 * 200 && l.sent.is_multiple_of(4),
        "{l:?}"
    );
    assert_eq!(l.received, l.sent, "the lossless links lost packets");
    assert_eq!(l.disordered, 0);
    for s in [
        &l.release_error,
        &l.sender_to_netem,
        &l.grid_to_netem,
        &l.netem_to_receiver,
    ] {
        assert_eq!(s.count, l.received);
    }
    assert!(r.across_hosts.is_none());
    assert_eq!(l.sender_wake.count, l.sent / 4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn loop_bench_breaks_every_step_and_packet_down() {
    let dir = out_dir("loop");
    let json = dir.join("loop.json");
    let scenario = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper-s2-rpbc-two-arms.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(["bench", "loop"])
        .arg(&scenario)
        .args(["--duration", "0.5", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("control compute"), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["schema"], LOOP_SCHEMA);
    assert_eq!(
        keys(&v),
        [
            "agents",
            "duration_s",
            "machine",
            "netem",
            "period_ns",
            "run_failure",
            "scenario",
            "schema"
        ]
    );
    assert_eq!(
        keys(&v["agents"][0]["stages"]),
        [
            "command",
            "control",
            "output",
            "plant",
            "publish",
            "receive",
            "state_read",
            "step",
            "wake"
        ]
    );
    assert_eq!(
        keys(&v["agents"][0]["packets"]),
        [
            "agent_to_netem",
            "end_to_end",
            "netem_hold",
            "netem_to_agent",
            "release_error"
        ]
    );
    let r: LoopReport = serde_json::from_value(v).unwrap();
    assert_eq!(r.period_ns, 1_000_000);
    assert_eq!(r.run_failure, None);
    assert_eq!(r.agents.len(), 2);
    let mut read = 0;
    for a in &r.agents {
        assert!(a.cycles > 0, "{a:?}");
        for (name, s) in a.stages.rows() {
            assert_eq!(s.count, a.cycles, "stage {name} of {}", a.name);
        }
        let reads = a.reads_on_time + a.reads_early + a.reads_late;
        assert!(reads > 0, "{a:?}");
        for (name, s) in a.packets.rows() {
            assert_eq!(s.count, reads, "leg {name} of {}", a.name);
        }
        read += reads;
    }
    let netem = r.netem.expect("the emulator's report");
    assert_eq!(netem.lead_ns, 500_000);
    // The emulator released at least what the agents read (the last packets may be unread).
    assert!(netem.release_error.count >= read);
    let _ = std::fs::remove_dir_all(&dir);
}
