//! `coop check`, `coop sim` and `coop run` on the adversarial scenario files of
//! `runtime/scenario/tests/adversarial/` (issue 12): each exits with code 2 and the file, field
//! and bound, within a bounded address space and time: no abort, no panic, no hang, no
//! allocation the size of a setting. Before the bounds these aborted ("memory allocation of
//! 120000000000000 bytes failed"), grew until memory ran out or ran until killed.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Address space each `coop` gets (bytes): a setting that allocates by its size fails here.
const ADDRESS_SPACE: u64 = 4 << 30;
/// Time each `coop` gets; a check answers in milliseconds.
const TIME: Duration = Duration::from_secs(60);

fn adversarial(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenario/tests/adversarial")
        .join(sub)
}

fn files(sub: &str) -> Vec<(PathBuf, Vec<String>)> {
    let mut out: Vec<_> = std::fs::read_dir(adversarial(sub))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let expect = std::fs::read_to_string(&p)
                .unwrap()
                .lines()
                .filter_map(|l| l.strip_prefix("# expect: "))
                .map(str::to_string)
                .collect();
            (p, expect)
        })
        .collect();
    out.sort();
    out
}

/// `coop ARGS` with [`ADDRESS_SPACE`] and [`TIME`]; a run past the time is killed and fails.
fn coop(args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_coop"));
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: ADDRESS_SPACE,
                rlim_max: ADDRESS_SPACE,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > TIME {
            child.kill().ok();
            let out = child.wait_with_output().unwrap();
            panic!(
                "coop {args:?} did not finish within {TIME:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn refused(args: &[&str], expect: &[String]) {
    let out = coop(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "coop {args:?}: {:?} {stderr}",
        out.status
    );
    for needle in expect {
        assert!(
            stderr.contains(needle.as_str()),
            "coop {args:?}: {stderr:?} should contain {needle:?}"
        );
    }
    assert!(
        !stderr.contains("panicked") && !stderr.contains("memory allocation"),
        "coop {args:?}: {stderr}"
    );
}

#[test]
fn check_and_sim_refuse_every_adversarial_file_with_code_2() {
    let all = files("");
    assert!(all.len() >= 25);
    for (path, expect) in &all {
        let p = path.to_str().unwrap();
        refused(&["check", p], expect);
        refused(&["sim", "-q", p], expect);
    }
}

#[test]
fn run_only_rules_are_reported_by_check_and_refused_by_run_before_any_process() {
    for (path, expect) in files("run") {
        let p = path.to_str().unwrap();
        // coop check loads it (coop sim runs it) and says why coop run would not.
        let out = coop(&["check", p]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{p}: {out:?}");
        assert!(stdout.contains("coop run: refuses it"), "{p}: {stdout}");
        assert!(stdout.contains(&expect[0]), "{p}: {stdout}");
        // The rule of the run's mode: a robot backend cannot run in lock-step.
        if p.ends_with("shared-panda.toml") {
            assert!(
                stdout.contains("coop run --lockstep: refuses it: agents[0] (left) drives a real robot (panda-fci)"),
                "{stdout}"
            );
        }
        refused(&["check", "--run", p], &expect);
        refused(&["run", "-q", "--lockstep", p], &expect);
    }
}

#[test]
fn check_states_the_step_count_and_the_override_raises_the_bound() {
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let f = scenarios.join("paper-s4-uav-arm.toml");
    let out = coop(&["check", f.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(
        stdout.contains("steps: 30000 control steps of 0.001 s")
            && stdout.contains("coop run: ok (2 agent processes)"),
        "{stdout}"
    );
    // --duration is bounded like duration_s, and --max-steps raises the bound.
    refused(
        &["sim", "-q", "--duration", "1e5", f.to_str().unwrap()],
        &["--duration 100000".into(), "--max-steps".into()],
    );
    let dir = std::env::temp_dir().join(format!("coop-adv-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let long = dir.join("long.toml");
    let text = std::fs::read_to_string(&f).unwrap().replacen(
        "duration_s = 30.0",
        "duration_s = 20000.0",
        1,
    );
    assert!(text.contains("duration_s = 20000.0"));
    std::fs::write(&long, text).unwrap();
    let l = long.to_str().unwrap();
    refused(&["check", l], &["duration_s = 20000".into()]);
    let out = coop(&["check", "--max-steps", "30000000", l]);
    assert!(out.status.success(), "{out:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn agent_names_coop_run_accepts_are_exactly_those_its_transport_can_name() {
    use coop_scenario::runnable::{agent_process, name_problem, MAX_AGENT_NAME_LEN};
    use coop_transport::{RunId, ServiceNames};
    let names = ServiceNames::for_run(&RunId::new("r12345678-abcdef01").unwrap());
    let longest = "n".repeat(MAX_AGENT_NAME_LEN);
    let too_long = "n".repeat(MAX_AGENT_NAME_LEN + 1);
    for name in [
        "a",
        "panda",
        "elisa3_7",
        "left-arm",
        longest.as_str(),
        too_long.as_str(),
        "",
        "a.b",
        "ä",
        "a b",
        "a/b",
    ] {
        let transport_ok = names.agent_out(name).is_ok()
            && names.link_tx(name, "peer").is_ok()
            && names.link_rx("peer", name).is_ok()
            && names.wake(&agent_process(name)).is_ok();
        assert_eq!(
            name_problem(name).is_none(),
            transport_ok,
            "{name:?}: the scenario's rule and the transport's names disagree"
        );
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("coop-adv-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The summary JSON at `path`.
fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The largest |tau_j| / bound_j any agent of `summary` held.
fn max_tau(summary: &serde_json::Value) -> f64 {
    summary["agents"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|a| a["max_abs_tau"].as_array().unwrap().clone())
        .map(|x| x.as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn an_unstable_loop_stops_at_its_bound_and_sim_still_writes_the_summary_and_recording() {
    let file = adversarial("stops/unstable-gains.toml");
    let f = file.to_str().unwrap();
    // It passes the check: nothing in the file is out of bounds.
    let out = coop(&["check", f]);
    assert!(out.status.success(), "{out:?}");
    let dir = scratch("unstable");
    let (s, r) = (dir.join("s.json"), dir.join("r.mcap"));
    let out = coop(&[
        "sim",
        "-q",
        f,
        "--summary",
        s.to_str().unwrap(),
        "--record",
        r.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // A run stopped early is not a success; the error says where and why.
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("stopped the run at step 6")
            && stderr.contains("DEFAULT_INPUT_BOUND")
            && stderr.contains("summary in"),
        "{stderr}"
    );
    let j = summary(&s);
    let stop = &j["stopped"];
    assert_eq!(stop["agent"], "b", "{j}");
    assert_eq!(stop["step"], 6, "{j}");
    assert!(stop["reason"]
        .as_str()
        .unwrap()
        .contains("beyond its bound 10000"));
    assert_eq!(j["steps"], 6);
    // Nothing beyond the bound was applied (before: the inputs grew to 1e200 and beyond).
    assert!(max_tau(&j) <= 1e4, "{j}");
    // The recording was finished (its footer written): the standard reader opens it.
    let bytes = std::fs::read(&r).unwrap();
    assert!(
        bytes.len() > 100 && bytes.ends_with(b"\x89MCAP0\r\n"),
        "MCAP without its footer"
    );
    // coop run: the agent process stops at the same step before publishing the input.
    let rs = dir.join("rs.json");
    let out = coop(&[
        "run",
        "-q",
        "--lockstep",
        f,
        "--summary",
        rs.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("beyond its bound 10000"), "{stderr}");
    if rs.exists() {
        assert!(max_tau(&summary(&rs)) <= 1e4);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_scenario_torque_limit_stops_the_panda_before_its_command_is_sent() {
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    let text = std::fs::read_to_string(scenarios.join("paper-e1-leader.toml")).unwrap();
    // E1 asks 1.16 x the Panda's 87 N m on joint 2 for its first 10 ms (its backend saturates
    // that); a file bound of 60 N m stops it at once.
    let limited = text.replacen(
        "base = [-0.55, 0.0]\n",
        "base = [-0.55, 0.0]\ntorque_limit = [87.0, 60.0, 87.0, 87.0, 12.0, 12.0, 12.0]\n",
        1,
    );
    assert_ne!(limited, text);
    let dir = scratch("panda-limit");
    let (file, s) = (dir.join("e1-limited.toml"), dir.join("s.json"));
    std::fs::write(&file, limited).unwrap();
    let out = coop(&[
        "sim",
        "-q",
        file.to_str().unwrap(),
        "--summary",
        s.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("agent panda stopped the run at step 0")
            && stderr.contains("input 1")
            && stderr.contains("torque_limit"),
        "{stderr}"
    );
    assert_eq!(summary(&s)["stopped"]["step"], 0);
    // As shipped it runs (its default bound is twice the documented limits).
    let out = coop(&[
        "sim",
        "-q",
        "--duration",
        "0.2",
        scenarios.join("paper-e1-leader.toml").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{out:?}");
    std::fs::remove_dir_all(&dir).ok();
}
