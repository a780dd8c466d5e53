//! The live view (`--live`) with a real Foxglove WebSocket client, against the real `coop`
//! binary: during a `coop sim --pace realtime` and during a `coop run`, the client gets the
//! advertisement, subscribes to every channel, and receives messages on every one in the
//! encoding it advertised (JSON that parses, protobuf that decodes as Foxglove's well-known
//! message of its schema), at a rate near the live view's 30 Hz. Rates are bounded loosely: the
//! machine is shared and noisy. And a client that subscribes and then never reads does not hold
//! a paced `coop sim` back.

#[path = "support/foxglove_ws.rs"]
mod foxglove_ws;
#[path = "support/run.rs"]
mod support;

use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::time::Duration;
use support::*;

/// The address in a `... live view on ws://ADDR ...` line.
fn live_addr(line: &str) -> SocketAddr {
    let at = line.find("ws://").expect("a ws:// address") + 5;
    let addr: String = line[at..]
        .chars()
        .take_while(|c| !c.is_whitespace())
        .collect();
    addr.parse()
        .unwrap_or_else(|e| panic!("{addr:?} in {line:?}: {e}"))
}

/// `coop sim SC --duration D --pace realtime --live 0`, its stderr, and its "live view on" line.
fn live_sim(sc: &std::path::Path, duration: &str) -> (std::process::Child, StderrLines, String) {
    let mut child = Command::new(coop())
        .args([
            "sim",
            "-q",
            "--duration",
            duration,
            "--pace",
            "realtime",
            "--live",
            "0",
        ])
        .arg(sc)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = StderrLines::of(&mut child);
    let line = err.wait_line("live view on", Duration::from_secs(30));
    (child, err, line)
}

/// The topics a two-agent, one-edge scenario has.
fn two_arm_topics(timing: bool) -> Vec<String> {
    let mut t: Vec<String> = [
        "/agent/arm_a",
        "/agent/arm_b",
        "/edge/arm_a-arm_b",
        "/link/arm_a-arm_b",
        "/link/arm_b-arm_a",
        "/scene",
        "/tf",
        "/log",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if timing {
        t.push("/timing/arm_a".into());
        t.push("/timing/arm_b".into());
    }
    t.sort();
    t
}

fn check(seen: &foxglove_ws::Seen, timing: bool) {
    assert_eq!(
        seen.subprotocol.as_deref(),
        Some("foxglove.sdk.v1"),
        "the server speaks the Foxglove protocol"
    );
    let mut topics: Vec<String> = seen.topics().iter().map(|s| s.to_string()).collect();
    topics.sort();
    assert_eq!(topics, two_arm_topics(timing));
    assert_eq!(seen.channel("/scene").schema_name, "foxglove.SceneUpdate");
    assert_eq!(seen.channel("/tf").schema_name, "foxglove.FrameTransforms");
    assert_eq!(seen.channel("/log").schema_name, "foxglove.Log");
    seen.assert_every_channel_decodes();
    // 30 Hz nominal; loose bounds for a noisy machine.
    let secs = seen.listened.as_secs_f64().max(0.5);
    for topic in ["/scene", "/agent/arm_a", "/edge/arm_a-arm_b"] {
        let rate = seen.on(topic).count as f64 / secs;
        assert!(
            (3.0..=120.0).contains(&rate),
            "{topic}: {rate:.1} Hz over {secs:.2} s ({:?})",
            seen.counts()
        );
    }
    // The scene has both arms as line strips.
    use foxglove::Decode;
    let scene = foxglove::messages::SceneUpdate::decode(&seen.on("/scene").first[..]).unwrap();
    for arm in ["agent/arm_a", "agent/arm_b"] {
        let e = scene
            .entities
            .iter()
            .find(|e| e.id == arm)
            .unwrap_or_else(|| panic!("{arm} not in the scene"));
        assert_eq!(e.frame_id, "world");
        assert!(e.lines[0].points.len() >= 3, "{arm}: an arm's outline");
    }
    assert!(scene.entities.iter().any(|e| e.id == "consensus"));
}

#[test]
fn sim_live_view_serves_every_channel() {
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let (mut child, err, line) = live_sim(&sc, "3");
    let addr = live_addr(&line);
    assert!(
        addr.ip().is_loopback(),
        "a bare port serves this machine only: {line}"
    );
    // Until the run's end (3 s) and the server's close.
    let seen = foxglove_ws::watch(addr, Duration::from_secs(10), Duration::from_secs(8));
    let status = child.wait().unwrap();
    assert!(status.success(), "coop sim failed: {:?}", err.seen);
    check(&seen, false);
    // The run's end is logged.
    use foxglove::Decode;
    let log = seen.on("/log");
    let first = foxglove::messages::Log::decode(&log.first[..]).unwrap();
    assert!(!first.message.is_empty());
}

/// A Panda in the live view (E1's): `/tf` chains its URDF link frames from `world` through
/// `panda/base` to `panda/panda_link8`, and `/scene` draws each link in its own frame.
#[test]
fn sim_live_view_draws_the_panda_in_its_link_frames() {
    use foxglove::Decode;
    let sc = scenario("paper-e1-leader.toml");
    let (mut child, err, line) = live_sim(&sc, "2");
    let seen = foxglove_ws::watch(
        live_addr(&line),
        Duration::from_secs(10),
        Duration::from_secs(6),
    );
    let status = child.wait().unwrap();
    assert!(status.success(), "coop sim failed: {:?}", err.seen);
    let tf = foxglove::messages::FrameTransforms::decode(&seen.on("/tf").first[..]).unwrap();
    let parent = |child: &str| {
        tf.transforms
            .iter()
            .find(|t| t.child_frame_id == child)
            .map(|t| t.parent_frame_id.clone())
            .unwrap_or_else(|| panic!("{child} not on /tf"))
    };
    assert_eq!(parent("panda/base"), "world");
    assert_eq!(parent("panda/panda_link0"), "panda/base");
    for i in 1..=8 {
        assert_eq!(
            parent(&format!("panda/panda_link{i}")),
            format!("panda/panda_link{}", i - 1)
        );
    }
    let scene = foxglove::messages::SceneUpdate::decode(&seen.on("/scene").first[..]).unwrap();
    for i in 0..=8 {
        let id = format!("agent/panda/panda_link{i}");
        let e = scene
            .entities
            .iter()
            .find(|e| e.id == id)
            .unwrap_or_else(|| panic!("{id} not in the scene"));
        assert_eq!(e.frame_id, format!("panda/panda_link{i}"));
    }
}

#[test]
fn run_live_view_serves_every_channel() {
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let mut run = Launch::start(&[sc.to_str().unwrap(), "-q", "--duration", "3", "--live", "0"]);
    let line = run.wait_line("live view on", Duration::from_secs(30));
    let addr = live_addr(&line);
    assert!(addr.ip().is_loopback(), "{line}");
    let seen = foxglove_ws::watch(addr, Duration::from_secs(10), Duration::from_secs(8));
    let (status, err) = run.finish(Duration::from_secs(30));
    assert!(status.success(), "coop run failed: {err}");
    check(&seen, true);
    // The timing channels carry the agents' loop figures.
    let t: serde_json::Value = serde_json::from_slice(&seen.on("/timing/arm_a").first).unwrap();
    assert!(t["cycles"].as_u64().unwrap() >= 1, "{t}");
}

/// The `/log` messages of the recording at `path`: (name, message) of each `foxglove.Log`.
fn mcap_logs(path: &std::path::Path) -> Vec<(String, String)> {
    use foxglove::Decode;
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/log")
        .map(|m| {
            let l = foxglove::messages::Log::decode(&m.data[..]).unwrap();
            (l.name, l.message)
        })
        .collect()
}

/// A scratch folder of this test process, removed by the caller.
fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("coop-live-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What happens inside agent processes reaches the recording's `/log` (the live view's is the
/// same stream): an agent whose law asks beyond its bound stops, and the recorder logs its
/// fault under its name (the adversarial unstable loop: agent b at step 6); the Panda of E1,
/// whose backend limits its joint-2 torque in its first 10 ms, is logged as saturated.
/// Lock-step, so that both happen on every machine.
#[test]
fn run_logs_the_agent_processes_events() {
    let d = scratch("events");
    let fault = repo().join("runtime/scenario/tests/adversarial/stops/unstable-gains.toml");
    let rec = d.join("fault.mcap");
    let out = Command::new(coop())
        .args(["run", "-q", "--lockstep"])
        .arg(&fault)
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run must fail: {stderr}");
    let logs = mcap_logs(&rec);
    assert!(
        logs.iter()
            .any(|(name, what)| name == "agent b" && what.contains("beyond its bound")),
        "{logs:?}"
    );
    let rec = d.join("saturated.mcap");
    let out = Command::new(coop())
        .args(["run", "-q", "--lockstep", "--duration", "0.05"])
        .arg(scenario("paper-e1-leader.toml"))
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let logs = mcap_logs(&rec);
    assert!(
        logs.iter()
            .any(|(name, what)| name == "agent panda" && what.contains("saturated")),
        "{logs:?}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// The JSON messages of topics starting with `prefix` in the recording at `path`, by topic,
/// with each channel's schema name.
fn mcap_json(
    path: &std::path::Path,
    prefix: &str,
) -> std::collections::BTreeMap<String, (String, Vec<serde_json::Value>)> {
    let bytes = std::fs::read(path).unwrap();
    let mut by_topic =
        std::collections::BTreeMap::<String, (String, Vec<serde_json::Value>)>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if !m.channel.topic.starts_with(prefix) {
            continue;
        }
        let schema = m.channel.schema.as_ref().unwrap().name.clone();
        let e = by_topic
            .entry(m.channel.topic.clone())
            .or_insert((schema, Vec::new()));
        e.1.push(serde_json::from_slice(&m.data).unwrap());
    }
    by_topic
}

/// A link ledger message: every field of `coop.LiveLink` present, counts integers, energies
/// and time finite numbers; `lost` says whether the link's own counters are there too.
fn check_ledger(topic: &str, v: &serde_json::Value, lost: bool) {
    for f in [
        "packets_sent",
        "packets_received",
        "packets_used",
        "packets_late",
        "packets_rejected",
    ] {
        assert!(v[f].is_u64(), "{topic}: {f} in {v}");
    }
    for f in ["t", "energy_sent_j", "energy_drawn_j"] {
        assert!(
            v[f].as_f64().is_some_and(f64::is_finite),
            "{topic}: {f} in {v}"
        );
    }
    for f in ["packets_lost", "packets_in_flight"] {
        assert_eq!(v[f].is_u64(), lost, "{topic}: {f} in {v}");
        assert!(v.get(f).is_some(), "{topic}: {f} in {v}");
    }
}

/// `coop run --record` carries the live view's `/link/<from>-<to>` (each directed link's
/// ledger, at the scene's 30 Hz of sample time) and `/timing/<agent>` (every cycle, the last
/// with the quantiles) with the live view's JSON and schema names; `coop sim --record` the same
/// `/link`, with the links' own lost and in-flight counts.
#[test]
fn recordings_carry_the_link_ledgers_and_the_timing() {
    let d = scratch("ledger");
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let rec = d.join("run.mcap");
    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "-q",
        "--duration",
        "1",
        "--record",
        rec.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(status.success(), "coop run failed: {err}");
    let links = mcap_json(&rec, "/link/");
    assert_eq!(
        links.keys().collect::<Vec<_>>(),
        ["/link/arm_a-arm_b", "/link/arm_b-arm_a"]
    );
    for (topic, (schema, msgs)) in &links {
        assert_eq!(schema, "coop.LiveLink");
        // 1 s at 30 Hz of sample time; loosely, a ledger needs both ends' samples.
        assert!(msgs.len() >= 20, "{topic}: {} messages", msgs.len());
        msgs.iter().for_each(|v| check_ledger(topic, v, false));
        let last = msgs.last().unwrap();
        assert!(
            last["packets_sent"].as_u64().unwrap() > 0,
            "{topic}: {last}"
        );
    }
    let timing = mcap_json(&rec, "/timing/");
    assert_eq!(
        timing.keys().collect::<Vec<_>>(),
        ["/timing/arm_a", "/timing/arm_b"]
    );
    for (topic, (schema, msgs)) in &timing {
        assert_eq!(schema, "coop.LiveTiming");
        assert!(msgs.len() >= 500, "{topic}: {} messages", msgs.len());
        for v in msgs {
            assert!(v["t"].as_f64().is_some_and(f64::is_finite), "{topic}: {v}");
            for f in [
                "k",
                "cycles",
                "deadline_misses",
                "skipped",
                "wake_latency_ns",
                "compute_ns",
            ] {
                assert!(v[f].is_u64(), "{topic}: {f} in {v}");
            }
        }
        assert!(msgs.last().unwrap()["wake_q_ns"].is_array(), "{topic}");
    }
    let rec = d.join("sim.mcap");
    let out = Command::new(coop())
        .args(["sim", "-q", "--duration", "0.5", "--record"])
        .arg(&rec)
        .arg(&sc)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let links = mcap_json(&rec, "/link/");
    assert_eq!(links.len(), 2, "{:?}", links.keys());
    for (topic, (schema, msgs)) in &links {
        assert_eq!(schema, "coop.LiveLink");
        assert!(msgs.len() >= 10, "{topic}: {} messages", msgs.len());
        msgs.iter().for_each(|v| check_ledger(topic, v, true));
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_client_that_never_reads_does_not_hold_the_run_back() {
    // A run paced to the wall clock (4 s) with a client that subscribes to everything and then
    // never reads: its socket buffers and the server's per-client backlog fill and drop, the
    // run's own queue never waits, and the run ends (a generous bound, not a timing assertion).
    let sc = scenario("paper-s2-rpbc-two-arms.toml");
    let (mut child, mut err, line) = live_sim(&sc, "4");
    let addr = live_addr(&line);
    let _stalled = foxglove_ws::subscribe_and_stall(addr, Duration::from_secs(10));
    let end = std::time::Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > end {
            let _ = child.kill();
            panic!("coop sim did not end with a stalled client: {:?}", err.seen);
        }
        err.next(Duration::from_millis(50));
    };
    assert!(status.success(), "coop sim failed: {:?}", err.seen);
}
