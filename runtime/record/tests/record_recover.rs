//! `recover`: a finished recording cut at many offsets (inside the magic, the header, a record's
//! prefix, a chunk, the summary) is rebuilt into a complete file that the strict reader accepts,
//! holding exactly the messages of the chunks that were there whole, in order.

mod record_support;

use std::path::Path;

use coop_engine::observe::RunObserver;
use coop_record::recover::Ending;
use coop_record::{recover, McapRecorder, RecordOptions};
use record_support as synth;

/// One message as the strict reader sees it.
#[derive(Debug, PartialEq)]
struct Msg {
    topic: String,
    sequence: u32,
    log_time: u64,
    data: Vec<u8>,
}

fn msg(m: mcap::Message) -> Msg {
    Msg {
        topic: m.channel.topic.clone(),
        sequence: m.sequence,
        log_time: m.log_time,
        data: m.data.into_owned(),
    }
}

/// A finished recording with many small chunks.
fn recording(dir: &Path, steps: u64) -> Vec<u8> {
    let path = dir.join("full.mcap");
    let options = RecordOptions {
        chunk_bytes: 12 * 1024,
        ..RecordOptions::default()
    };
    let mut rec = McapRecorder::create_with(&path, options).unwrap();
    rec.start(&synth::meta()).unwrap();
    synth::drive(&mut rec, 0, steps);
    rec.finish().unwrap();
    std::fs::read(&path).unwrap()
}

/// Each chunk's byte range and its messages, in file order.
fn chunks(full: &[u8]) -> Vec<(u64, u64, Vec<Msg>)> {
    let summary = mcap::Summary::read(full).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let msgs = summary
                .stream_chunk(full, ci)
                .unwrap()
                .map(|m| msg(m.unwrap()))
                .collect();
            (
                ci.chunk_start_offset,
                ci.chunk_start_offset + ci.chunk_length,
                msgs,
            )
        })
        .collect()
}

/// Recovers `bytes` (written to a file) and returns the report and the messages of the output,
/// read with the strict reader, whose summary must count them.
fn recover_bytes(dir: &Path, bytes: &[u8]) -> (coop_record::Recovery, Vec<Msg>) {
    let input = dir.join("cut.mcap");
    let output = dir.join("recovered.mcap");
    std::fs::write(&input, bytes).unwrap();
    let r = recover(&input, &output).unwrap();
    let out = std::fs::read(&output).unwrap();
    let got: Vec<Msg> = mcap::MessageStream::new(&out)
        .unwrap()
        .map(|m| msg(m.unwrap()))
        .collect();
    let summary = mcap::Summary::read(&out)
        .unwrap()
        .expect("the output has a summary section");
    let stats = summary.stats.expect("and statistics");
    assert_eq!(stats.message_count, got.len() as u64);
    (r, got)
}

#[test]
fn a_recording_cut_anywhere_keeps_every_whole_chunk() {
    let tmp = tempfile::tempdir().unwrap();
    let full = recording(tmp.path(), 600);
    let chunks = chunks(&full);
    assert!(chunks.len() >= 8, "only {} chunks", chunks.len());
    let data_end = chunks.last().unwrap().1;

    let mut cuts: Vec<u64> = (0..=120).collect(); // magic, header, first chunk's prefix
    for &(start, end, _) in &chunks {
        for c in [
            start + 1,
            start + 9,
            start + 30,
            (start + end) / 2,
            end - 1,
            end,
            end + 5,
        ] {
            cuts.push(c);
        }
    }
    let len = full.len() as u64;
    cuts.extend([data_end + 3, (data_end + len) / 2, len - 9, len - 1]);
    cuts.retain(|&c| c < len);
    cuts.sort_unstable();
    cuts.dedup();

    for &cut in &cuts {
        let (r, got) = recover_bytes(tmp.path(), &full[..cut as usize]);
        let want: Vec<&Msg> = chunks
            .iter()
            .filter(|(_, end, _)| *end <= cut)
            .flat_map(|(_, _, m)| m)
            .collect();
        assert_eq!(got.len(), want.len(), "cut at {cut}: {r}");
        assert!(
            got.iter().zip(&want).all(|(g, w)| g == *w),
            "cut at {cut}: messages differ"
        );
        assert_eq!(r.messages(), want.len() as u64, "cut at {cut}");
        assert!(r.intact_bytes <= cut, "cut at {cut}");
        assert_eq!(r.lost_bytes(), cut - r.intact_bytes);
        if cut < 8 {
            assert!(matches!(r.ending, Ending::Cut { offset: 0, .. }), "{r}");
        }
        if cut > 8 && cut < data_end {
            assert!(
                r.lost_anything() || r.ending == Ending::AtRecordBoundary,
                "{r}"
            );
            // What remains after the last whole record is exactly what was lost.
            let last_whole = chunks
                .iter()
                .map(|c| c.1)
                .filter(|&e| e <= cut)
                .max()
                .unwrap_or(0);
            assert!(r.intact_bytes >= last_whole, "cut at {cut}: {r}");
        }
        // The per-channel counts add up and are what the strict reader read.
        let per_channel: u64 = r.channels.iter().map(|c| c.messages).sum();
        assert_eq!(per_channel, got.len() as u64);
    }
}

#[test]
fn a_cut_chunk_is_reported_with_the_times_it_held() {
    let tmp = tempfile::tempdir().unwrap();
    let full = recording(tmp.path(), 300);
    let chunks = chunks(&full);
    let (start, end, ref lost) = chunks[3];
    let (r, got) = recover_bytes(tmp.path(), &full[..((start + end) / 2) as usize]);
    let kept: usize = chunks[..3].iter().map(|c| c.2.len()).sum();
    assert_eq!(got.len(), kept);
    match &r.ending {
        Ending::Cut {
            offset,
            opcode,
            chunk: Some(c),
            ..
        } => {
            assert_eq!(*offset, start);
            assert_eq!(*opcode, Some(mcap::records::op::CHUNK));
            assert_eq!(c.message_start_time, lost.first().unwrap().log_time);
            assert_eq!(c.message_end_time, lost.last().unwrap().log_time);
        }
        other => panic!("{other:?}"),
    }
    let text = r.to_string();
    assert!(text.contains("lost: the last"), "{text}");
    assert!(text.contains("inside a chunk record"), "{text}");
    for topic in ["/run/meta", "/agent/arm1", "/edge/arm1-arm2"] {
        assert!(text.contains(topic), "{text}");
    }
}

#[test]
fn a_damaged_chunk_is_skipped_and_the_rest_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let full = recording(tmp.path(), 300);
    let chunks = chunks(&full);
    let (start, end, _) = chunks[4];
    let mut bad = full.clone();
    let mid = ((start + end) / 2) as usize;
    bad[mid] ^= 0x5a;
    let (r, got) = recover_bytes(tmp.path(), &bad);
    let want: Vec<&Msg> = chunks
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != 4)
        .flat_map(|(_, c)| &c.2)
        .collect();
    assert_eq!(got.len(), want.len(), "{r}");
    assert!(got.iter().zip(&want).all(|(g, w)| g == *w));
    assert_eq!(r.damaged_chunks.len(), 1, "{r}");
    assert_eq!(r.damaged_chunks[0].offset, start);
    assert_eq!(r.ending, Ending::Finished);
    assert!(r.lost_anything());
}

#[test]
fn a_finished_file_is_copied_whole_and_zeros_are_not_records() {
    let tmp = tempfile::tempdir().unwrap();
    let full = recording(tmp.path(), 200);
    let all: usize = chunks(&full).iter().map(|c| c.2.len()).sum();
    let (r, got) = recover_bytes(tmp.path(), &full);
    assert_eq!(got.len(), all);
    assert_eq!(r.ending, Ending::Finished);
    assert!(!r.lost_anything(), "{r}");

    // A tail of zeros (space allocated, never written) after the last whole chunk.
    let last_end = chunks(&full).last().unwrap().1 as usize;
    let mut zeros = full[..last_end].to_vec();
    zeros.extend(std::iter::repeat_n(0u8, 4096));
    let (r, got) = recover_bytes(tmp.path(), &zeros);
    assert_eq!(got.len(), all);
    assert!(
        matches!(&r.ending, Ending::Unreadable { offset, reason }
            if *offset == last_end as u64 && reason.contains("zero")),
        "{r}"
    );
}

#[test]
fn not_an_mcap_file_and_its_own_output_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("x.mcap");
    std::fs::write(&input, b"hello, this is text").unwrap();
    let out = tmp.path().join("o.mcap");
    let e = recover(&input, &out).unwrap_err().to_string();
    assert!(
        e.contains("not an MCAP file") && e.contains("x.mcap"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written for a refused input");
    let full = recording(tmp.path(), 10);
    std::fs::write(&input, &full).unwrap();
    let e = recover(&input, &input).unwrap_err().to_string();
    assert!(e.contains("must not replace its input"), "{e}");
    assert_eq!(std::fs::read(&input).unwrap(), full);
}
