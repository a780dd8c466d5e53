//! What survives when the recorder's process dies without finish(): every message of every
//! closed chunk, read back by Summary (and any mcap reader that skips the missing footer).

mod record_support;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

use coop_engine::observe::RunObserver;
use coop_record::{McapRecorder, RecordOptions, RecordedRun};
use record_support as synth;

/// Checks that `s` holds exactly steps `0..steps` of every agent and edge, values intact.
fn assert_prefix(s: &RecordedRun, min_steps: u64) -> u64 {
    let steps = s.agents[0].samples.len() as u64;
    assert!(
        steps >= min_steps,
        "only {steps} steps survived, {min_steps} were flushed"
    );
    for (i, track) in s.agents.iter().enumerate() {
        // A chunk closes after any message, so tracks may differ by the one step being written.
        assert!(track.samples.len() as u64 + 1 >= steps, "agent {i}");
        for (step, got) in track.samples.iter().enumerate() {
            let want = synth::agent_state(i, step as u64);
            assert_eq!(got.t_s, want.t_s);
            assert_eq!(got.q, want.q, "agent {i} step {step}");
            assert_eq!(got.storage_j, want.storage_j);
        }
    }
    for (k, track) in s.edges.iter().enumerate() {
        assert!(track.samples.len() as u64 + 1 >= steps, "edge {k}");
        for (step, got) in track.samples.iter().enumerate() {
            assert_eq!(got.error_m, synth::edge_state(k, step as u64).error_m);
        }
    }
    steps
}

#[test]
fn a_writer_dropped_without_finish_keeps_every_flushed_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("forgotten.mcap");
    // No automatic chunk closing: only the explicit flush decides what is on disk.
    let options = RecordOptions {
        chunk_bytes: usize::MAX,
        chunk_span_s: 1e6,
        compress: true,
    };
    let mut rec = McapRecorder::create_with(&path, options).unwrap();
    let partial = rec.partial_path().to_path_buf();
    rec.start(&synth::meta()).unwrap();
    synth::drive(&mut rec, 0, 400);
    rec.flush().unwrap();
    synth::drive(&mut rec, 400, 450);
    // A crash: no finish, no destructors, the open chunk and the buffered bytes are gone.
    std::mem::forget(rec);
    // The target appears only when finished; what was recorded is in the partial file.
    assert!(!path.exists());
    let path = partial;

    let s = RecordedRun::open(&path).unwrap();
    assert!(!s.complete);
    assert!(s.stopped_early.is_some());
    assert!(s.meta.is_some(), "the meta chunk was flushed by start()");
    assert_eq!(assert_prefix(&s, 400), 400);
    assert_eq!(s.sample_count(), 5 * 400);

    // The plain mcap reader agrees once told not to require the end magic.
    let bytes = std::fs::read(&path).unwrap();
    let options = mcap::sans_io::LinearReaderOptions::default().with_skip_end_magic(true);
    let read = mcap::io::MessageReader::new_with_options(std::io::Cursor::new(&bytes), options)
        .take_while(|m| m.is_ok())
        .count();
    assert_eq!(read, 1 + 5 * 400);
}

#[test]
fn a_run_killed_before_its_first_step_still_names_its_channels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("early.mcap");
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.start(&synth::meta()).unwrap();
    let partial = rec.partial_path().to_path_buf();
    std::mem::forget(rec);
    let s = RecordedRun::open(&partial).unwrap();
    assert_eq!(s.meta.as_ref().unwrap().agents.len(), 3);
    assert_eq!(s.agents.len(), 3);
    assert_eq!(s.sample_count(), 0);
}

const CHILD_ENV: &str = "COOP_RECORD_CRASH_CHILD";
const FLUSHED_STEPS: u64 = 1200;

/// The child half of the SIGKILL test (run by the parent test, not on its own).
#[test]
#[ignore = "child process of a_recorder_killed_with_sigkill_leaves_a_readable_file"]
fn child_records_until_killed() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let mut rec = McapRecorder::create(&path).unwrap();
    rec.start(&synth::meta()).unwrap();
    synth::drive(&mut rec, 0, FLUSHED_STEPS);
    rec.flush().unwrap();
    println!(
        "COOP-FLUSHED {FLUSHED_STEPS} {}",
        rec.partial_path().display()
    );
    // Keep recording (the default chunk policy closes chunks on its own) until killed; the
    // bound only keeps a forgotten child from running forever.
    let mut step = FLUSHED_STEPS;
    while step < 2_000_000 {
        synth::drive(&mut rec, step, step + 100);
        step += 100;
    }
    rec.finish().unwrap();
}

#[test]
fn a_recorder_killed_with_sigkill_leaves_a_readable_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_records_until_killed",
            "--include-ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    // Ends at the marker or, if the child dies first, at EOF: a bounded wait either way.
    let flushed = BufReader::new(stdout)
        .lines()
        .map_while(Result::ok)
        // libtest prints "test NAME ... " before the marker, on the same line.
        .find_map(|line| {
            let (_, rest) = line.split_once("COOP-FLUSHED ")?;
            let (n, partial) = rest.trim().split_once(' ')?;
            Some((n.parse::<u64>().unwrap(), PathBuf::from(partial)))
        });
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    let (flushed, partial) = flushed.expect("child never reported its flush");
    assert_eq!(flushed, FLUSHED_STEPS);

    let s = if status.success() {
        // The child outran the kill and finished: nothing to test about truncation.
        let s = RecordedRun::open(&path).unwrap();
        assert!(s.complete);
        s
    } else {
        assert!(
            !path.exists(),
            "killed before finish, yet {path:?} is in place"
        );
        let s = RecordedRun::open(&partial).unwrap();
        assert!(!s.complete, "killed before finish, yet the footer is there");
        s
    };
    let steps = assert_prefix(&s, FLUSHED_STEPS);
    eprintln!("{steps} steps readable after SIGKILL ({flushed} flushed before the kill)");
}
