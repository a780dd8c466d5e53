//! `coop recover`: recordings that were never finished (cut at many offsets; a run whose
//! recorder or launcher was killed with SIGKILL) are refused by the standard reader, Python
//! `mcap`'s `make_reader`, and are read by it after `coop recover`, with every recovered message
//! a prefix of what the finished recording holds. A run whose agent or network emulator is
//! killed leaves a recording the standard reader reads (finished by the recorder, or recovered).

#[path = "support/run.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use support::*;

/// Reads a file with the standard reader; prints JSON: ok, summary, messages per topic as
/// [log_time, sequence, crc32 of data], the chunk end offsets, or the reader's error.
const READ_PY: &str = r#"
import json, sys, zlib
from mcap.reader import make_reader
try:
    with open(sys.argv[1], "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        topics = {}
        for _schema, channel, message in r.iter_messages(log_time_order=False):
            topics.setdefault(channel.topic, []).append(
                [message.log_time, message.sequence, zlib.crc32(message.data)])
        ends = [] if summary is None else sorted(
            c.chunk_start_offset + c.chunk_length for c in summary.chunk_indexes)
    print(json.dumps({"ok": True, "summary": summary is not None, "topics": topics,
                      "messages": sum(len(v) for v in topics.values()), "chunk_ends": ends}))
except Exception as e:
    print(json.dumps({"ok": False, "error": type(e).__name__ + ": " + str(e)}))
"#;

fn read_py(path: &Path) -> serde_json::Value {
    let out = Command::new(coop_tests::python())
        .args(["-c", READ_PY])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `coop recover IN -o OUT`; returns the number of messages its report gives, and the report.
fn recover(input: &Path, output: &Path) -> (u64, String) {
    let out = Command::new(coop())
        .arg("recover")
        .arg(input)
        .arg("-o")
        .arg(output)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "coop recover {}: {}{}",
        input.display(),
        text,
        String::from_utf8_lossy(&out.stderr)
    );
    let n = text
        .split("recovered ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {text:?}"));
    (n, text)
}

/// Every topic of `part` is a prefix of that topic in `full`.
fn assert_prefix(part: &serde_json::Value, full: &serde_json::Value, what: &str) {
    let full = full["topics"].as_object().unwrap();
    for (topic, msgs) in part["topics"].as_object().unwrap() {
        let msgs = msgs.as_array().unwrap();
        let all = full[topic].as_array().unwrap();
        assert!(msgs.len() <= all.len(), "{what}: {topic}");
        assert_eq!(
            msgs[..],
            all[..msgs.len()],
            "{what}: {topic} is not a prefix"
        );
    }
}

/// Recovers `cut` and checks the result with the standard reader against `full`.
fn check_recovered(cut: &Path, full: &serde_json::Value, what: &str) -> u64 {
    let refused = read_py(cut);
    assert_eq!(
        refused["ok"], false,
        "{what}: the reader took an unfinished file"
    );
    let out = cut.with_extension("recovered.mcap");
    let (n, report) = recover(cut, &out);
    let read = read_py(&out);
    assert_eq!(read["ok"], true, "{what}: {read}\n{report}");
    assert_eq!(read["summary"], true, "{what}: no summary section");
    assert_eq!(read["messages"].as_u64().unwrap(), n, "{what}: {report}");
    assert_prefix(&read, full, what);
    n
}

#[test]
fn recordings_cut_anywhere_are_recovered_for_the_standard_reader() {
    let d = Scratch::new("cut");
    let full_path = d.join("full.mcap");
    let st = Command::new(coop())
        .args(["sim", "-q", "--duration", "2"])
        .arg(scenario("paper-s2-rpbc-two-arms.toml"))
        .arg("--record")
        .arg(&full_path)
        .status()
        .unwrap();
    assert!(st.success());
    let full = read_py(&full_path);
    assert_eq!(full["ok"], true, "{full}");
    let total = full["messages"].as_u64().unwrap();
    let bytes = std::fs::read(&full_path).unwrap();
    let len = bytes.len();
    let ends: Vec<usize> = full["chunk_ends"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_u64().unwrap() as usize)
        .collect();
    assert!(ends.len() >= 3, "{ends:?}");
    // Inside the magic, the header, the first chunk, exactly at a chunk's end, one byte after
    // it, the middle of the file, inside the last chunk, inside the summary, the last byte.
    let cuts = [
        4,
        20,
        ends[0] / 2,
        ends[1],
        ends[1] + 1,
        len / 2,
        ends[ends.len() - 1] - 100,
        ends[ends.len() - 1] + 40,
        len - 1,
    ];
    let mut last = 0;
    for cut in cuts {
        let path = d.join(format!("cut-{cut}.mcap"));
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let n = check_recovered(&path, &full, &format!("cut at {cut} of {len}"));
        assert!(n >= last, "a longer prefix never recovers less");
        last = n;
    }
    assert!(last > 0 && last <= total);
}

/// Starts a lock-step run recording into `d/r.mcap` and waits until its partial recording
/// holds some chunks.
fn start_recording_run(d: &Path) -> Launch {
    let run = Launch::start(&[
        scenario("paper-s2-rpbc-two-arms.toml").to_str().unwrap(),
        "--lockstep",
        "-q",
        "--duration",
        "30",
        "--record",
        d.join("r.mcap").to_str().unwrap(),
    ]);
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let big = partials(d)
            .iter()
            .any(|p| std::fs::metadata(p).is_ok_and(|m| m.len() > 200_000));
        if big {
            return run;
        }
        assert!(Instant::now() < end, "no recording grew in {}", d.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The run's partial recordings in `d` (`r.<tag>.partial.mcap`).
fn partials(d: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("r.") && n.ends_with(".partial.mcap")
        })
        .collect()
}

/// Children of `pid` (pids).
fn children(pid: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_string_lossy().parse::<u32>().ok())
        .filter(|p| {
            std::fs::read_to_string(format!("/proc/{p}/stat")).is_ok_and(|s| {
                let after = &s[s.rfind(')').unwrap() + 2..];
                after.split(' ').nth(1) == Some(&pid.to_string())
            })
        })
        .collect()
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .is_ok_and(|s| !s[s.rfind(')').unwrap() + 2..].starts_with('Z'))
}

/// What the standard reader gets out of a killed run in `d`: the finished `r.mcap` if the
/// survivors finished it, else the recovered partial file. Either way it must be readable and
/// hold at least the `min` messages seen flushed.
fn check_killed_run(d: &Path, what: &str) {
    let finished = d.join("r.mcap");
    let read = if finished.exists() {
        read_py(&finished)
    } else {
        let p = partials(d);
        assert_eq!(p.len(), 1, "{what}: partial files {p:?}");
        assert_eq!(
            read_py(&p[0])["ok"],
            false,
            "{what}: the reader took an unfinished file"
        );
        // `coop recover r.mcap`: the target's one partial recording becomes r.mcap.
        let out = Command::new(coop())
            .arg("recover")
            .arg(&finished)
            .output()
            .unwrap();
        let report = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "{what}: coop recover: {report}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("{what}: {report}");
        assert!(
            !report.contains(&u64::MAX.to_string()),
            "{what}: a placeholder reported as a size: {report}"
        );
        let n: u64 = report
            .split("recovered ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no count in {report:?}"));
        assert!(n > 1000, "{what}: only {n} messages recovered");
        assert!(p[0].exists(), "{what}: the input is kept");
        let r = read_py(&finished);
        assert_eq!(r["messages"].as_u64().unwrap(), n);
        r
    };
    assert_eq!(read["ok"], true, "{what}: {read}");
    assert_eq!(read["summary"], true);
    let topics = read["topics"].as_object().unwrap();
    assert!(topics.contains_key("/run/meta"), "{what}: {topics:?}");
    for (topic, msgs) in topics {
        let times: Vec<u64> = msgs
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m[0].as_u64().unwrap())
            .collect();
        assert!(
            times.windows(2).all(|w| w[0] <= w[1]),
            "{what}: {topic} out of order"
        );
    }
}

#[test]
fn a_run_whose_recorder_is_killed_is_recovered() {
    let d = Scratch::new("kill-recorder");
    let run = start_recording_run(&d);
    let recorder = run.child_pid(&["record"]);
    kill(recorder, "KILL");
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(
        !status.success(),
        "a run that lost its recorder must fail: {err}"
    );
    check_killed_run(&d, "recorder killed");
}

#[test]
fn a_run_whose_launcher_is_killed_is_recovered() {
    let d = Scratch::new("kill-launcher");
    let mut run = start_recording_run(&d);
    let launcher = run.child.id();
    let kids = children(launcher);
    assert!(!kids.is_empty());
    kill(launcher, "KILL");
    let _ = run.child.wait();
    remove_private_folder_of_killed_launcher(launcher);
    // The orphans get a bounded time to notice and finish the file; then they are killed too
    // (a killed process group, or a machine that lost power).
    let end = Instant::now() + Duration::from_secs(5);
    while kids.iter().any(|&k| alive(k)) && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(50));
    }
    for &k in &kids {
        if alive(k) {
            let _ = Command::new("kill")
                .args(["-KILL", &k.to_string()])
                .status();
        }
    }
    check_killed_run(&d, "launcher killed");
}

#[test]
fn a_run_whose_agent_is_killed_leaves_a_readable_recording() {
    let d = Scratch::new("kill-agent");
    let run = start_recording_run(&d);
    let agent = run.child_pid(&["agent"]);
    kill(agent, "KILL");
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(
        !status.success(),
        "a run that lost an agent must fail: {err}"
    );
    check_killed_run(&d, "agent killed");
}

#[test]
fn a_run_whose_network_emulator_is_killed_leaves_a_readable_recording() {
    let d = Scratch::new("kill-netem");
    let run = start_recording_run(&d);
    let netem = run.child_pid(&["netem"]);
    kill(netem, "KILL");
    let (status, err) = run.finish(Duration::from_secs(60));
    assert!(
        !status.success(),
        "a run that lost its emulator must fail: {err}"
    );
    check_killed_run(&d, "netem killed");
}
