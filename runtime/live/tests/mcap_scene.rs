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
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::collections::HashMap;
use std::path::Path;

fn scenario() -> coop_scenario::Scenario {
    load("paper-s2-rpbc-two-arms.toml")
}

fn load(file: &str) -> coop_scenario::Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(file);
    coop_scenario::load(&path).unwrap()
}

/// Runs `sc` for `duration_s` into a recording with its scene; returns the file's bytes.
fn record(sc: &coop_scenario::Scenario, duration_s: f64) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.mcap");
    let mut rec = RecordingWithScene {
        recorder: McapRecorder::create(&path).unwrap(),
        scene: SceneRecorder::new(Layout::of(sc)),
    };
    let options = coop_engine::SimOptions {
        duration_s: Some(duration_s),
        ..Default::default()
    };
    {
        let mut observers: Vec<&mut dyn RunObserver> = vec![&mut rec];
        coop_engine::run(sc, &options, &mut observers).unwrap();
    }
    std::fs::read(&path).unwrap()
}

fn iso(t: &foxglove::messages::FrameTransform) -> Isometry3<f64> {
    let (p, r) = (t.translation.unwrap(), t.rotation.unwrap());
    Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

/// E1's Panda in the recording: at every scene step `/tf` chains `world` -> `panda/base` ->
/// `panda/panda_link0` .. `panda/panda_link8`, and the chain ends at the flange pose of the
/// model at the recorded q (placed at the scenario's base), to 1e-9; its x, y are the recorded
/// z. Every entity of `/scene` hangs in a frame `/tf` publishes at the same time.
#[test]
fn recording_draws_the_panda_from_its_urdf_link_frames() {
    let sc = load("paper-e1-leader.toml");
    let bytes = record(&sc, 0.3);
    let model = coop_engine::build::panda_model(coop_engine::build::PandaVariant {
        gaz: false,
        reflected_inertia: false,
    });
    let mut q_at = HashMap::new();
    let mut tfs = Vec::new();
    let mut scenes = HashMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/agent/panda" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                let q: Vec<f64> = v["q"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                let z: Vec<f64> = v["z"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                q_at.insert(m.log_time, (q, z));
            }
            "/tf" => tfs.push((m.log_time, FrameTransforms::decode(&m.data[..]).unwrap())),
            "/scene" => {
                scenes.insert(m.log_time, SceneUpdate::decode(&m.data[..]).unwrap());
            }
            _ => {}
        }
    }
    assert!(tfs.len() >= 9, "{} /tf messages", tfs.len());
    for (t, tf) in &tfs {
        let by_child: HashMap<&str, &foxglove::messages::FrameTransform> = tf
            .transforms
            .iter()
            .map(|x| (x.child_frame_id.as_str(), x))
            .collect();
        let mut frame = "panda/panda_link8";
        let mut chain = vec![frame];
        let mut pose = Isometry3::identity();
        while frame != "world" {
            let x = by_child
                .get(frame)
                .unwrap_or_else(|| panic!("no transform to {frame} at {t} ns"));
            pose = iso(x) * pose;
            frame = x.parent_frame_id.as_str();
            chain.push(frame);
        }
        chain.reverse();
        let mut want_chain = vec!["world", "panda/base"];
        let links: Vec<String> = (0..=8).map(|i| format!("panda/panda_link{i}")).collect();
        want_chain.extend(links.iter().map(String::as_str));
        assert_eq!(chain, want_chain);
        let (q, z) = &q_at[t];
        let base = match sc.agents[0].model {
            coop_scenario::ModelSpec::Panda { base, .. } => base,
            _ => unreachable!("E1's first agent is the Panda"),
        };
        let want = Isometry3::translation(base[0], base[1], 0.0)
            * model.flange_pose(&coop_agents::Vector::<7>::from_column_slice(q));
        let dp = (pose.translation.vector - want.translation.vector).norm();
        let dr = pose.rotation.angle_to(&want.rotation);
        assert!(dp < 1e-9 && dr < 1e-9, "at {t} ns: {dp} m, {dr} rad");
        assert!((pose.translation.vector.x - z[0]).abs() < 1e-9);
        assert!((pose.translation.vector.y - z[1]).abs() < 1e-9);
        // The scene of the same step draws every link in a frame published here.
        let scene = &scenes[t];
        let frames: Vec<&str> = scene
            .entities
            .iter()
            .filter(|e| e.id.starts_with("agent/panda/"))
            .map(|e| e.frame_id.as_str())
            .collect();
        assert_eq!(frames.len(), 9, "one entity per link");
        for f in scene.entities.iter().map(|e| e.frame_id.as_str()) {
            assert!(
                f == "world" || by_child.contains_key(f),
                "{f} is not on /tf"
            );
        }
    }
}

#[test]
fn recording_carries_the_well_known_scene_messages() {
    let sc = scenario();
    let bytes = record(&sc, 1.0);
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
