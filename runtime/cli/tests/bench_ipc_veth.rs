//! `coop bench ipc --across-veth`: the peer in a network namespace of its own behind a veth
//! pair. Counts and clean-up, not timings: every round trip of every network link is measured,
//! the report says the links crossed the veth, and the namespace and the pair are gone after.
//! Links that are not networks are refused by name. Needs root; skips outside CI without it.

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
