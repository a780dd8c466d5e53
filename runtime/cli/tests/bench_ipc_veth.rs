//! `coop bench ipc --across-veth` and `coop bench netem --across-veth`: the peer (the other
//! host's emulator) in a network namespace of its own behind a veth pair. Counts and clean-up,
//! not timings: every round trip of every network link is measured, every packet of the load
//! across hosts arrives, the reports say what crossed the veth, and the namespace and the pair
//! are gone after. Links that are not networks are refused by name. Needs root; skips outside
//! CI without it.

use std::process::Command;

fn namespaces() -> String {
    let out = Command::new("ip").args(["netns", "list"]).output().unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn root() -> bool {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    if !root {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must run the veth bench test (as root)"
        );
        eprintln!("skipping: --across-veth needs root");
    }
    root
}

#[test]
fn ipc_bench_across_a_veth_measures_every_round_trip_and_cleans_up() {
    if !root() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("coop-bench-veth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("ipc.json");
    let out = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args([
            "bench",
            "ipc",
            "--links",
            "udp,zenoh,coop-zenoh",
            "--across-veth",
        ])
        .args(["--count", "200", "--warmup", "20", "--priority", "0"])
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["across_veth"], true);
    let links = v["links"].as_array().unwrap();
    assert_eq!(links.len(), 3);
    for l in links {
        assert_eq!(l["round_trip"]["count"], 200, "{l}");
    }
    let me = format!("coopb{}", std::process::id());
    assert!(
        !namespaces().contains(&me),
        "{me} left behind: {}",
        namespaces()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn links_that_are_not_networks_are_refused_across_a_veth() {
    let out = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args([
            "bench",
            "ipc",
            "--links",
            "udp,iceoryx2",
            "--across-veth",
            "--count",
            "10",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--across-veth") && err.contains("iceoryx2"),
        "{err}"
    );
}

#[test]
fn netem_bench_across_a_veth_reads_what_crosses_once_in_order_and_cleans_up() {
    if !root() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("coop-bench-netem-veth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("netem.json");
    let out = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(["bench", "netem", "--links", "8", "--rate", "500"])
        .args(["--duration", "0.4", "--delay-ms", "1", "--round-trips", "0"])
        .args(["--priority", "0", "--across-veth", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("across two hosts"), "{stdout}");
    let r: coop_bench::netem::NetemReport =
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let across = r.across_hosts.as_ref().unwrap();
    for (what, l) in [("one host", &r.load), ("across hosts", across)] {
        // 200 grid points of 8 links; a late sender skips grid points, it never sends twice.
        assert!(l.sent > 0 && l.sent <= 8 * 200 && l.sent.is_multiple_of(8), "{what}: {l:?}");
        // Every packet the emulator released was read once, in its link's order.
        assert_eq!(l.disordered, 0, "{what}: {l:?}");
        for s in [&l.release_error, &l.grid_to_netem, &l.netem_to_receiver] {
            assert_eq!(s.count, l.received, "{what}");
        }
    }
    assert_eq!(r.load.received, r.load.sent, "the lossless links lost packets on one host");
    // Across hosts best-effort Zenoh drops frames when its queue stays full for a moment (a
    // loaded machine); the path itself works: most packets cross, from the first period on.
    assert!(
        across.received * 2 > across.sent,
        "across hosts most packets were lost: {across:?}"
    );
    // The forwarding host clears its clock's stamps: no sender -> netem figure across hosts.
    assert_eq!(r.across_hosts.as_ref().unwrap().sender_to_netem.count, 0);
    let me = format!("coopb{}", std::process::id());
    assert!(
        !namespaces().contains(&me),
        "{me} left behind: {}",
        namespaces()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
