//! `coop bench` outputs: the cyclictest parser and the JSON schemas (stable field names).

use coop_bench::cyclictest::{parse_histogram, CyclictestSettings, HIST_MAX_US};
use coop_bench::ipc::{IpcLinkResult, IpcReport, Link, Wake, IPC_SCHEMA};
use coop_bench::jitter::{
    CyclictestSide, JitterRatios, JitterReport, JitterSettings, JITTER_SCHEMA,
};
use coop_rt::{LatencySnapshot, LatencyStats, MachineFacts, RtReport};

const CYCLICTEST_OUTPUT: &str = "\
# /dev/cpu_dma_latency set to 0us
# Histogram
000000 000000
000001 000000
000002 000003
000003 000004
000004 000002
# Total: 000000009
# Min Latencies: 00002
# Avg Latencies: 00021
# Max Latencies: 00150
# Histogram Overflows: 00001
# Histogram Overflow at cycle number:
# Thread 0: 00007
";

#[test]
fn cyclictest_histogram_is_read_with_overflows_at_the_max() {
    let run = parse_histogram(CYCLICTEST_OUTPUT, 1_000_000).unwrap();
    assert_eq!(run.overflows, 1);
    assert_eq!(
        (
            run.reported_min_us,
            run.reported_avg_us,
            run.reported_max_us
        ),
        (2, 21, 150)
    );
    let s = run.snapshot.summary();
    assert_eq!(s.count, 10);
    assert_eq!(s.min_ns, 2_500, "bucket 2 us counted at its midpoint");
    assert_eq!(s.max_ns, 150_000);
    // Reported as the top of its bucket: within 1/128 above 3.5 us.
    assert!((3_500..=3_528).contains(&s.p50_ns), "{}", s.p50_ns);
    assert_eq!(run.snapshot.quantile(0.95), 150_000);
}

#[test]
fn cyclictest_garbage_is_an_error_naming_the_line() {
    let err = parse_histogram("000001 abc\n# Max Latencies: 00001\n", 1000)
        .unwrap_err()
        .to_string();
    assert!(err.contains("000001 abc"), "{err}");
    let err = parse_histogram("# Histogram\n", 1000)
        .unwrap_err()
        .to_string();
    assert!(err.contains("Max Latencies"), "{err}");
}

#[test]
fn cyclictest_gets_the_same_settings() {
    let s = CyclictestSettings {
        period_us: 1000,
        loops: 5000,
        cpu: 1,
        priority: Some(80),
        pm_qos_zero: false,
    };
    assert_eq!(
        s.args().join(" "),
        format!("-m -p80 -i1000 -l5000 -t1 -a1 -q -h{HIST_MAX_US} --laptop")
    );
}

fn summary() -> coop_rt::LatencySummary {
    let stats = LatencyStats::new(1_000_000);
    for v in [20_000, 21_000, 1_500_000] {
        stats.record(v);
    }
    stats.snapshot().summary()
}

#[test]
fn jitter_report_round_trips_with_stable_fields() {
    let report = JitterReport {
        schema: JITTER_SCHEMA.into(),
        settings: JitterSettings {
            period_us: 1000,
            duration_s: 10,
            cpu: 1,
            priority: 80,
            pm_qos_zero: true,
            rounds: 2,
            loops_per_round: 5000,
        },
        machine: MachineFacts::read(),
        rt: RtReport::default(),
        coop: summary(),
        cyclictest: Some(CyclictestSide {
            commands: vec!["cyclictest -m".into()],
            latency: summary(),
            histogram_overflows: 0,
            reported_max_us: 1500,
        }),
        ratio_coop_over_cyclictest: Some(JitterRatios {
            p50: 1.0,
            p90: 1.0,
            p99: 1.0,
            p99_9: 1.0,
            p99_99: 1.0,
            max: 1.0,
        }),
    };
    let json = serde_json::to_value(&report).unwrap();
    let top: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    assert_eq!(
        top,
        [
            "coop",
            "cyclictest",
            "machine",
            "ratio_coop_over_cyclictest",
            "rt",
            "schema",
            "settings"
        ]
    );
    assert_eq!(json["schema"], "coop.bench.jitter/1");
    assert_eq!(json["coop"]["over_period"], 1);
    assert_eq!(json["settings"]["period_us"], 1000);
    let back: JitterReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, report);
}

#[test]
fn ipc_report_round_trips_with_stable_fields() {
    let link = |l| IpcLinkResult {
        link: l,
        round_trip: summary(),
        one_way_ping: summary(),
        one_way_pong: summary(),
    };
    let report = IpcReport {
        schema: IPC_SCHEMA.into(),
        payload_bytes: 128,
        count: 3,
        warmup: 0,
        wake: Wake::Event,
        machine: MachineFacts::default(),
        rt_driver: RtReport::default(),
        links: vec![
            link(Link::Coop),
            link(Link::Iceoryx2),
            link(Link::Uds),
            link(Link::Udp),
        ],
        across_veth: false,
        round_trip_ratio_vs_iceoryx2: vec![(Link::Coop, 1.0, 1.0)],
    };
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["wake"], "event");
    assert_eq!(json["links"][0]["link"], "coop");
    assert_eq!(json["links"][3]["link"], "udp");
    assert!(json["links"][1]["one_way_ping"]["p99_99_ns"].is_u64());
    let back: IpcReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, report);
}

#[test]
fn hdr_log_and_plot_files_are_written() {
    use coop_bench::output::{write_hdr_log, write_plot, LogEntry, PlotSeries};
    let dir = std::env::temp_dir().join(format!("coop-bench-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut snap = LatencySnapshot::empty(1_000_000);
    let trace: Vec<u32> = (0..2000u32).map(|i| 20_000 + (i * 7919) % 30_000).collect();
    for &v in &trace {
        snap.record_n(v as u64, 1);
    }
    let log = dir.join("x.hlog");
    write_hdr_log(
        &log,
        &[LogEntry {
            tag: "coop",
            start: std::time::Duration::ZERO,
            length: std::time::Duration::from_secs(2),
            snapshot: &snap,
        }],
    )
    .unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("Tag=coop,"))
        .expect("a tagged entry");
    // Re-read with hdrhistogram's own parser: same count.
    let encoded = line.rsplit(',').next().unwrap();
    let bytes = base64_decode(encoded);
    let h: hdrhistogram::Histogram<u64> = hdrhistogram::serialization::Deserializer::new()
        .deserialize(&mut bytes.as_slice())
        .unwrap();
    assert_eq!(h.len(), 2000);

    let png = dir.join("x.png");
    write_plot(
        &png,
        "test",
        &[PlotSeries {
            name: "coop",
            snapshot: &snap,
        }],
        &trace,
        std::time::Duration::from_millis(1),
    )
    .unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Standard base64 (the HDR log's encoding), decoded here to avoid a dependency for one test.
fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    } as u32;
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::new();
    for chunk in bytes.chunks(4) {
        let mut acc = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            acc |= val(c) << (18 - 6 * i);
        }
        let n = chunk.len() * 6 / 8;
        for i in 0..n {
            out.push((acc >> (16 - 8 * i)) as u8);
        }
    }
    out
}

#[test]
fn netem_and_loop_reports_round_trip() {
    use coop_bench::netem::{Load, NetemReport, TwoHop, NETEM_SCHEMA};
    use coop_bench::run_loop::{LoopReport, LOOP_SCHEMA};
    use coop_deploy::timing::AgentStages;
    let report = NetemReport {
        schema: NETEM_SCHEMA.into(),
        priority: 80,
        cpu: 0,
        peer_cpu: 1,
        machine: MachineFacts::default(),
        rt_driver: RtReport::default(),
        two_hop: Some(TwoHop {
            round_trips: 3,
            warmup: 0,
            iceoryx2_raw: summary(),
            coop: summary(),
            coop_to_netem: summary(),
            coop_in_netem: summary(),
            coop_from_netem: summary(),
            ratio_p50: 1.0,
            ratio_p99: 1.0,
        }),
        load: Load {
            links: 100,
            rate_hz: 1000.0,
            duration_s: 10.0,
            delay_ms: 2.0,
            sent: 3,
            received: 3,
            disordered: 0,
            release_error: summary(),
            sender_to_netem: summary(),
            grid_to_netem: summary(),
            netem_to_receiver: summary(),
            sender_wake: summary(),
        },
        across_hosts: None,
    };
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["load"]["release_error"]["p99_ns"], summary().p99_ns);
    let back: NetemReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, report);

    // An agent's stages, fed by hand: every stage once, one packet read a step late.
    let stages = AgentStages::new(1_000_000);
    stages.step.record(40_000);
    let mut stages = stages;
    let mut w = coop_deploy::wire::WireWave::sent(
        coop_network::WavePacket::new(coop_network::PayloadKind::Wave, 0, 0, 1, 0.0, &[0.0], 0.0),
        1_000,
    );
    w.netem_in_ns = 3_000;
    w.netem_out_ns = 10_000;
    w.due_ns = 9_000;
    w.due_k = 4;
    stages.record_packet(&w, 15_000, 5);
    let agent = stages.report("a", 1_000_000, 0, 0);
    assert_eq!((agent.reads_on_time, agent.reads_late), (0, 1));
    assert_eq!(agent.packets.agent_to_netem.max_ns, 2_000);
    assert_eq!(agent.packets.netem_hold.max_ns, 7_000);
    assert_eq!(agent.packets.release_error.max_ns, 1_000);
    assert_eq!(agent.packets.netem_to_agent.max_ns, 5_000);
    assert_eq!(agent.packets.end_to_end.max_ns, 14_000);
    let report = LoopReport {
        schema: LOOP_SCHEMA.into(),
        scenario: "x.toml".into(),
        duration_s: 1.0,
        period_ns: 1_000_000,
        machine: MachineFacts::default(),
        agents: vec![agent],
        netem: None,
        run_failure: None,
    };
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["agents"][0]["stages"]["step"]["count"], 1);
    assert_eq!(json["agents"][0]["reads_late"], 1);
    let back: LoopReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, report);
}
