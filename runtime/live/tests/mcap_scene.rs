//! The well-known messages a recording carries (`/scene`, `/tf`, `/log`): each channel has the
//! schema the `foxglove` crate publishes for its type (name, `protobuf` encoding and the very
//! file descriptor set), and every message decodes against it; the scene moves with the run and
//! its rate is [`SceneRecorder::RATE_HZ`] of sample time. Also: a live server on a free port beside
//! a free-running run, with a one-frame queue, starts, takes frames and finishes.

use coop_engine::observe::RunObserver;
use coop_live::{Layout, LiveOptions, LiveServer, RecordingWithScene, SceneRecorder};
use coop_record::McapRecorder;
use foxglove::messages::{FrameTransforms, Log, SceneUpdate};
use foxglove::{Decode, Encode};
use std::path::Path;

fn scenario() -> coop_scenario::Scenario {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-s2-rpbc-two-arms.toml");
    coop_scenario::load(&path).unwrap()
}

#[test]
fn recording_carries_the_well_known_scene_messages() {
    let sc = scenario();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.mcap");
    let mut rec = RecordingWithScene {
        recorder: McapRecorder::create(&path).unwrap(),
        scene: SceneRecorder::new(Layout::of(&sc)),
    };
    let options = coop_engine::SimOptions {
        duration_s: Some(1.0),
        ..Default::default()
    };
    {
        let mut observers: Vec<&mut dyn RunObserver> = vec![&mut rec];
        coop_engine::run(&sc, &options, &mut observers).unwrap();
    }
    let bytes = std::fs::read(&path).unwrap();
    let want = |schema: Option<foxglove::Schema>| schema.unwrap();
    let mut scenes = Vec::new();
    let (mut tfs, mut logs, mut json) = (0, 0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        let expect = match m.channel.topic.as_str() {
            "/scene" => Some(want(SceneUpdate::get_schema())),
            "/tf" => Some(want(FrameTransforms::get_schema())),
            "/log" => Some(want(Log::get_schema())),
            _ => None,
        };
        let Some(expect) = expect else {
            assert_eq!(m.channel.message_encoding, "json");
            json += 1;
            continue;
        };
        assert_eq!(schema.name, expect.name, "{}", m.channel.topic);
        assert_eq!(schema.encoding, "protobuf");
        assert_eq!(&schema.data[..], &expect.data[..], "{}", m.channel.topic);
        assert_eq!(m.channel.message_encoding, "protobuf");
        match m.channel.topic.as_str() {
            "/scene" => scenes.push((m.log_time, SceneUpdate::decode(&m.data[..]).unwrap())),
            "/tf" => {
                let t = FrameTransforms::decode(&m.data[..]).unwrap();
                assert_eq!(t.transforms.len(), 3, "two arms and the consensus point");
                tfs += 1;
            }
            _ => {
                let l = Log::decode(&m.data[..]).unwrap();
                assert!(!l.message.is_empty());
                logs += 1;
            }
        }
    }
    assert!(json > 2000, "the JSON channels are still there: {json}");
    // 1 s at 30 Hz of sample time, both ends included.
    assert!(
        (30..=32).contains(&scenes.len()),
        "{} scene updates",
        scenes.len()
    );
    assert_eq!(tfs, scenes.len());
    assert!(logs >= 2, "the run's start and end");
    // The arms move: the tip (last outline point) of arm_a differs between first and last.
    let tip = |s: &SceneUpdate| {
        let e = s.entities.iter().find(|e| e.id == "agent/arm_a").unwrap();
        let p = *e.lines[0].points.last().unwrap();
        (p.x, p.y)
    };
    let (a, b) = (tip(&scenes[0].1), tip(&scenes.last().unwrap().1));
    assert!(
        (a.0 - b.0).abs() + (a.1 - b.1).abs() > 1e-3,
        "{a:?} -> {b:?}"
    );
    // Message log times are the sample time.
    assert_eq!(scenes[0].0, 0);
}

#[test]
fn live_server_serves_a_free_port_beside_a_free_running_run() {
    let sc = scenario();
    // A one-frame queue and the fastest rate: a free-running run outpaces the publisher.
    let server = LiveServer::start(
        "127.0.0.1:0".parse().unwrap(),
        Layout::of(&sc),
        false,
        LiveOptions {
            rate_hz: 1000.0,
            queue: 1,
            ..LiveOptions::default()
        },
    )
    .unwrap();
    assert!(server.local_addr().port() != 0);
    let mut obs = server.observer();
    let options = coop_engine::SimOptions {
        duration_s: Some(2.0),
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    {
        let mut observers: Vec<&mut dyn RunObserver> = vec![&mut obs];
        coop_engine::run(&sc, &options, &mut observers).unwrap();
    }
    let wall = t0.elapsed();
    let stats = server.finish();
    assert!(stats.frames_queued >= 1, "{stats:?}");
    // Not a timing assertion (a shared machine): a bound far above the run's own time.
    assert!(wall.as_secs_f64() < 60.0, "{wall:?}");
}
