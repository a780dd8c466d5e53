//! McapRecorder + Summary on a synthetic run: layout, counts and bit-exact round trip.

mod record_support;

use coop_engine::observe::{AgentSample, RunObserver};
use coop_record::{McapRecorder, RecordError, RecordOptions, RecordedMeta, RecordedRun};
use record_support as synth;

const STEPS: u64 = 1500;

fn record(path: &std::path::Path, options: RecordOptions) {
    let mut rec = McapRecorder::create_with(path, options).unwrap();
    synth::run(&mut rec, STEPS).unwrap();
    assert_eq!(rec.messages_written(), 1 + 5 * STEPS);
}

#[test]
fn every_sample_round_trips_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    record(&path, RecordOptions::default());
    // COOP_MCAP_KEEP=FILE keeps a copy, to open in Foxglove or check with another reader.
    if let Some(keep) = std::env::var_os("COOP_MCAP_KEEP") {
        std::fs::copy(&path, keep).unwrap();
    }

    let s = RecordedRun::open(&path).unwrap();
    assert!(s.complete, "finish() must leave a complete file");
    assert_eq!(s.stopped_early, None);
    assert_eq!(
        s.meta.as_ref().unwrap(),
        &RecordedMeta::from_run(&synth::meta()).unwrap()
    );
    let names: Vec<&str> = s.agents.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["arm1", "arm2", "elisa"]);
    assert_eq!(s.agents[0].topic, "/agent/arm1");
    assert_eq!(s.edges[1].topic, "/edge/arm2-elisa");
    assert_eq!(
        (s.edges[1].a.as_str(), s.edges[1].b.as_str()),
        ("arm2", "elisa")
    );
    assert_eq!(s.sample_count() as u64, 5 * STEPS);

    for (i, track) in s.agents.iter().enumerate() {
        assert_eq!(track.samples.len() as u64, STEPS);
        for (step, got) in track.samples.iter().enumerate() {
            let want = synth::agent_state(i, step as u64);
            assert_eq!(got.log_time_ns, (want.t_s * 1e9).round() as u64);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(got.t_s.to_bits(), want.t_s.to_bits());
            for (g, w, field) in [
                (&got.q, &want.q, "q"),
                (&got.q_dot, &want.q_dot, "q_dot"),
                (&got.z, &want.z, "z"),
                (&got.z_dot, &want.z_dot, "z_dot"),
                (&got.r, &want.r, "r"),
                (&got.tau, &want.tau, "tau"),
                (&got.tau_c, &want.tau_c, "tau_c"),
            ] {
                assert_eq!(bits(g), bits(w), "agent {i} step {step} field {field}");
            }
            assert_eq!(got.energy_j.to_bits(), want.energy_j.to_bits());
            assert_eq!(got.storage_j.to_bits(), want.storage_j.to_bits());
            assert_eq!(got.singular, want.singular);
        }
    }
    for (k, track) in s.edges.iter().enumerate() {
        assert_eq!(track.samples.len() as u64, STEPS);
        for (step, got) in track.samples.iter().enumerate() {
            let want = synth::edge_state(k, step as u64);
            assert_eq!(got.wave_a, want.wave_a);
            assert_eq!(got.wave_b, want.wave_b);
            assert_eq!(got.power_a_w.to_bits(), want.power_a_w.to_bits());
            assert_eq!(got.power_b_w.to_bits(), want.power_b_w.to_bits());
            assert_eq!(got.ledger_j.to_bits(), want.ledger_j.to_bits());
            assert_eq!(got.error_m.to_bits(), want.error_m.to_bits());
        }
    }
}

#[test]
fn file_has_the_documented_channels_schemas_and_counts() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    record(&path, RecordOptions::default());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");

    let mut topics: Vec<(String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().expect("every channel has a schema");
            assert_eq!(schema.encoding, "jsonschema");
            let parsed: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
            assert_eq!(parsed["type"], "object", "{}", schema.name);
            (
                c.topic.clone(),
                c.message_encoding.clone(),
                schema.name.clone(),
            )
        })
        .collect();
    topics.sort();
    let want = [
        ("/agent/arm1", "coop.AgentSample"),
        ("/agent/arm2", "coop.AgentSample"),
        ("/agent/elisa", "coop.AgentSample"),
        ("/edge/arm1-arm2", "coop.EdgeSample"),
        ("/edge/arm2-elisa", "coop.EdgeSample"),
        ("/run/meta", "coop.RunMeta"),
    ];
    assert_eq!(topics.len(), want.len());
    for ((topic, encoding, schema), (want_topic, want_schema)) in topics.iter().zip(want) {
        assert_eq!(
            (topic.as_str(), encoding.as_str(), schema.as_str()),
            (want_topic, "json", want_schema)
        );
    }
    let stats = summary.stats.expect("statistics record");
    assert_eq!(stats.message_count, 1 + 5 * STEPS);
    assert_eq!(stats.channel_count, 6);
    assert_eq!(stats.schema_count, 3);
    assert_eq!(stats.message_start_time, 0);
    assert_eq!(
        stats.message_end_time,
        ((STEPS - 1) as f64 * synth::PERIOD_S * 1e9).round() as u64
    );

    // Every message is a JSON object with the schema's required fields.
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        let schema = message.channel.schema.as_ref().unwrap();
        let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        for field in schema["required"].as_array().unwrap() {
            assert!(
                value.get(field.as_str().unwrap()).is_some(),
                "{} lacks {field}",
                message.channel.topic
            );
        }
    }
}

#[test]
fn chunks_stay_within_the_configured_bound() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let options = RecordOptions {
        chunk_bytes: 16 * 1024,
        ..RecordOptions::default()
    };
    record(&path, options);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    // 1500 steps x 5 messages x ~300 bytes: dozens of chunks, none much over the bound.
    assert!(
        summary.chunk_indexes.len() > 10,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    for c in &summary.chunk_indexes {
        assert!(
            c.uncompressed_size <= 16 * 1024 + 1024,
            "chunk of {} bytes",
            c.uncompressed_size
        );
    }
    // The time bound: with 0.5 s spans, a 1.5 s run at the default size closes at least 3 chunks.
    let path2 = dir.path().join("run2.mcap");
    record(&path2, RecordOptions::default());
    let bytes = std::fs::read(&path2).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary.chunk_indexes.len() >= 3,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    for c in &summary.chunk_indexes {
        assert!(c.message_end_time - c.message_start_time <= 500_000_000);
    }
}

#[test]
fn non_finite_values_are_null_in_json_and_nan_when_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.mcap");
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.start(&synth::meta()).unwrap();
    let mut state = synth::agent_state(0, 0);
    state.energy_j = f64::NAN;
    state.tau[1] = f64::INFINITY;
    rec.agent(0, &state.sample());
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let raw = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/agent/arm1")
        .unwrap();
    let text = std::str::from_utf8(&raw.data).unwrap();
    assert!(text.contains("\"energy_j\":null"), "{text}");
    let s = RecordedRun::open(&path).unwrap();
    let got = &s.agents[0].samples[0];
    assert!(got.energy_j.is_nan() && got.tau[1].is_nan());
    assert_eq!(got.tau[0], state.tau[0]);
}

fn sample_of(state: &synth::AgentState) -> AgentSample<'_> {
    state.sample()
}

#[test]
fn bad_input_is_reported_by_finish_with_the_file_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let state = synth::agent_state(0, 0);

    let path = dir.path().join("early.mcap");
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.agent(0, &sample_of(&state));
    let err = rec.finish_file().unwrap_err();
    assert!(matches!(err, RecordError::NotStarted { .. }), "{err}");
    assert!(err.to_string().contains("early.mcap"), "{err}");

    let path = dir.path().join("index.mcap");
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.start(&synth::meta()).unwrap();
    rec.agent(7, &sample_of(&state));
    let err = rec.finish_file().unwrap_err().to_string();
    assert!(
        err.contains("agent index 7") && err.contains("has 3"),
        "{err}"
    );

    let path = dir.path().join("time.mcap");
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.start(&synth::meta()).unwrap();
    let mut bad = state.clone();
    bad.t_s = -0.5;
    rec.agent(1, &bad.sample());
    let err = rec.finish_file().unwrap_err().to_string();
    assert!(err.contains("/agent/arm2") && err.contains("-0.5"), "{err}");
    // The file is still closed properly and readable.
    assert!(RecordedRun::open(&path).unwrap().complete);

    let mut meta = synth::meta();
    meta.agents[2].name = "arm1".into();
    let mut rec = McapRecorder::create(dir.path().join("dup.mcap")).unwrap();
    let err = rec.start_run(&meta).unwrap_err().to_string();
    assert!(err.contains("\"arm1\" appears twice"), "{err}");

    let mut meta = synth::meta();
    meta.edges[0].b = 9;
    let mut rec = McapRecorder::create(dir.path().join("edge.mcap")).unwrap();
    let err = rec.start_run(&meta).unwrap_err().to_string();
    assert!(err.contains("agent index 9"), "{err}");

    let missing = dir.path().join("no/such/dir/run.mcap");
    let err = McapRecorder::create(&missing).err().unwrap().to_string();
    assert!(err.contains("no/such/dir/run.mcap"), "{err}");

    let err = RecordedRun::open(dir.path().join("absent.mcap"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("absent.mcap"), "{err}");
}

#[test]
fn a_file_that_is_not_mcap_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("junk.mcap");
    std::fs::write(&path, b"this is not an mcap file at all").unwrap();
    // Not complete, so it reads as an empty, truncated recording with the reason given.
    let s = RecordedRun::open(&path).unwrap();
    assert!(!s.complete);
    assert_eq!(s.sample_count(), 0);
    assert!(s.stopped_early.is_some());
}

#[test]
fn extra_json_channels_carry_process_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("extra.mcap");
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.start(&synth::meta()).unwrap();
    let schema = r#"{"type": "object", "properties": {"p99_us": {"type": "number"}}}"#;
    let timing = rec
        .add_json_channel("/timing/arm1", "coop.Timing", schema)
        .unwrap();
    synth::drive(&mut rec, 0, 10);
    rec.write_json(timing, 0.01, br#"{"p99_us": 12.5}"#);
    rec.finish().unwrap();

    let bytes = std::fs::read(&path).unwrap();
    let timing: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/timing/arm1")
        .collect();
    assert_eq!(timing.len(), 1);
    assert_eq!(timing[0].log_time, 10_000_000);
    assert_eq!(&timing[0].data[..], br#"{"p99_us": 12.5}"#);
    // Summary ignores channels it does not know.
    let s = RecordedRun::open(&path).unwrap();
    assert_eq!(s.sample_count(), 5 * 10);
}

#[test]
fn dropping_the_recorder_without_finish_still_completes_the_file() {
    // Unwinding (a panic in the run loop) drops the recorder; mcap's writer then writes the
    // footer itself, into the partial file: a failed run does not replace the target.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    let partial;
    {
        let mut rec = McapRecorder::create(&path).unwrap();
        partial = rec.partial_path().to_path_buf();
        rec.start(&synth::meta()).unwrap();
        synth::drive(&mut rec, 0, 50);
    }
    assert!(!path.exists());
    let s = RecordedRun::open(&partial).unwrap();
    assert!(s.complete);
    assert_eq!(s.sample_count(), 5 * 50);
}

#[test]
fn uncompressed_recordings_read_back_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("z.mcap"), dir.path().join("plain.mcap"));
    record(&a, RecordOptions::default());
    record(
        &b,
        RecordOptions {
            compress: false,
            ..RecordOptions::default()
        },
    );
    let (sa, sb) = (
        RecordedRun::open(&a).unwrap(),
        RecordedRun::open(&b).unwrap(),
    );
    assert_eq!(sa.agents, sb.agents);
    assert_eq!(sa.edges, sb.edges);
    let (za, zb) = (
        std::fs::metadata(&a).unwrap().len(),
        std::fs::metadata(&b).unwrap().len(),
    );
    eprintln!("zstd {za} bytes, plain {zb} bytes");
    assert!(za < zb);
}
