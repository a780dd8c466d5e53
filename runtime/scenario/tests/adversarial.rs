//! Scenario files written to hurt (issue 12, "validated means safe to run"): every file in
//! `tests/adversarial/` is refused by the loader with its field and the stated bound (each
//! file's `# expect:` lines), every file in `tests/adversarial/run/` loads for `coop sim` but
//! carries `coop run`'s refusal, and the delay-trace reader takes only a bounded regular file
//! and never quotes it. `runtime/cli/tests/adversarial_cli.rs` runs `coop check`, `coop sim`
//! and `coop run` on the same files.

use coop_scenario::limits::{self, Limits, MAX_SCENARIO_BYTES, MAX_TRACE_BYTES};
use coop_scenario::{load, load_with, parse, parse_with};
use std::path::{Path, PathBuf};
use std::time::Duration;

fn folder(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/adversarial")
        .join(sub)
}

/// The `.toml` files of a folder, each with its `# expect:` lines.
fn cases(sub: &str) -> Vec<(PathBuf, Vec<String>)> {
    let mut out: Vec<_> = std::fs::read_dir(folder(sub))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let expect: Vec<String> = text
                .lines()
                .filter_map(|l| l.strip_prefix("# expect: "))
                .map(str::to_string)
                .collect();
            assert!(!expect.is_empty(), "{} has no # expect: line", p.display());
            (p, expect)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn every_adversarial_file_is_refused_naming_its_field() {
    let all = cases("");
    assert!(all.len() >= 25, "{} files", all.len());
    for (path, expect) in all {
        let msg = match load(&path) {
            Ok(_) => panic!("{} was accepted", path.display()),
            Err(e) => e.to_string(),
        };
        assert!(msg.starts_with(&path.display().to_string()), "{msg}");
        for needle in &expect {
            assert!(
                msg.contains(needle.as_str()),
                "{}: error {msg:?} should contain {needle:?}",
                path.display()
            );
        }
        // Nothing of a file a trace names is quoted (the shadow file's first line was).
        assert!(!msg.contains("root:"), "{msg}");
    }
}

#[test]
fn every_run_only_file_loads_but_carries_the_run_refusal() {
    let all = cases("run");
    assert!(all.len() >= 7);
    for (path, expect) in all {
        let s = load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let msg = s
            .check_runnable()
            .expect_err("coop run must refuse it")
            .to_string();
        assert!(msg.starts_with(&path.display().to_string()), "{msg}");
        for needle in &expect {
            assert!(
                msg.contains(needle.as_str()),
                "{}: {msg:?} should contain {needle:?}",
                path.display()
            );
        }
    }
    // The shipped scenarios that coop run drives have no refusal.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    for f in ["paper-e1-leader.toml", "paper-s2-rpbc-two-arms.toml"] {
        load(&shipped.join(f)).unwrap().check_runnable().unwrap();
    }
}

const GOOD: &str = r#"
method = "r-pbc"
duration_s = 1.0

[[agents]]
name = "a"
model = "point-mass"
q0 = [0.0, 0.0]
r_pbc = { lambda = 1.0, gamma = 3.0 }

[[agents]]
name = "b"
model = "point-mass"
q0 = [1.0, 0.0]
r_pbc = { lambda = 1.0, gamma = 3.0 }

[[edges]]
a = "a"
b = "b"
gain = [6.0, 6.0]
"#;

fn with_trace(path: &Path) -> String {
    format!(
        "{GOOD}\n[network.link]\ndelay = {{ kind = \"trace\", path = {:?} }}\n",
        path.display().to_string()
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("coop-adversarial-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The loader's answer within `limit`, or a failure instead of a hang.
fn error_within(text: String, limit: Duration) -> String {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(parse("t.toml", &text, "t").map(|_| ()));
    });
    match rx.recv_timeout(limit) {
        Ok(Ok(())) => panic!("accepted"),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("the loader did not answer within {limit:?}"),
    }
}

#[test]
fn a_trace_is_only_a_bounded_regular_file_and_never_quoted() {
    let dir = scratch("trace");
    // A secret: the error says where and what was expected, not what is there.
    let secret = dir.join("secret");
    std::fs::write(&secret, "s3cr3t-password:x:1\n").unwrap();
    let e = error_within(with_trace(&secret), Duration::from_secs(20));
    assert!(
        e.contains("network.link.delay.path") && e.contains("line 1, column 1"),
        "{e}"
    );
    assert!(!e.contains("s3cr3t"), "{e}");
    // A FIFO with no writer: refused at once (reading it blocked forever).
    let fifo = dir.join("fifo.csv");
    let st = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(st.success());
    let e = error_within(with_trace(&fifo), Duration::from_secs(20));
    assert!(e.contains("a FIFO"), "{e}");
    // A symbolic link as the last component.
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&secret, &link).unwrap();
    let e = error_within(with_trace(&link), Duration::from_secs(20));
    assert!(
        e.contains("a symbolic link") && !e.contains("s3cr3t"),
        "{e}"
    );
    // Larger than the bound (sparse: nothing is written).
    let big = dir.join("big.csv");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(MAX_TRACE_BYTES + 1)
        .unwrap();
    let e = error_within(with_trace(&big), Duration::from_secs(20));
    assert!(e.contains("MAX_TRACE_BYTES"), "{e}");
    // Not UTF-8: the line and column of the first bad byte.
    let bin = dir.join("bin.csv");
    std::fs::write(&bin, b"0,0.1\n1,\xff\xfe\n").unwrap();
    let e = error_within(with_trace(&bin), Duration::from_secs(20));
    assert!(e.contains("line 2, column 3") && e.contains("UTF-8"), "{e}");
    // A good trace is read once, at load, and kept for every link.
    let good = dir.join("good.csv");
    std::fs::write(&good, "time_s,delay_s\n0,0.2\n1,0.4\n").unwrap();
    let s = parse("t.toml", &with_trace(&good), "t").unwrap();
    std::fs::remove_file(&good).unwrap();
    for l in s.network.links.iter().flatten() {
        let mut link = l.build(s.period_s, Path::new("/nonexistent")).unwrap();
        assert!((link.current_delay_s() - 0.2).abs() < 1e-12);
        let p = coop_network::WavePacket::new(
            coop_network::PayloadKind::Wave,
            0,
            0,
            0,
            1.0,
            &[1.0],
            0.0,
        );
        link.send(&p, 1.0);
        assert!((link.current_delay_s() - 0.4).abs() < 1e-12);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn relative_traces_are_taken_from_the_scenario_folder() {
    let dir = scratch("relative");
    std::fs::write(dir.join("d.csv"), "0,0.25\n").unwrap();
    let file = dir.join("s.toml");
    std::fs::write(
        &file,
        format!("{GOOD}\n[network.link]\ndelay = {{ kind = \"trace\", path = \"d.csv\" }}\n"),
    )
    .unwrap();
    let s = load(&file).unwrap();
    assert_eq!(s.base_dir, dir);
    let link = s.network.links[0][0]
        .build(s.period_s, Path::new(""))
        .unwrap();
    assert_eq!(link.current_delay_s(), 0.25);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_scenario_file_itself_is_bounded() {
    let e = load(Path::new("/dev/zero")).unwrap_err().to_string();
    assert!(e.contains("is a device"), "{e}");
    let e = load(Path::new("/")).unwrap_err().to_string();
    assert!(e.contains("is a directory"), "{e}");
    let dir = scratch("big");
    let big = dir.join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(MAX_SCENARIO_BYTES + 1)
        .unwrap();
    let e = load(&big).unwrap_err().to_string();
    assert!(e.contains("MAX_SCENARIO_BYTES"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn steps_beyond_the_bound_need_the_explicit_override() {
    // 2e7 steps at 1 kHz: above MAX_STEPS, accepted when the command line allows 3e7.
    let text = GOOD.replacen("duration_s = 1.0", "duration_s = 20000.0", 1);
    let e = parse("t.toml", &text, "t").unwrap_err().to_string();
    assert!(
        e.contains("duration_s = 20000") && e.contains("2.000e7 control steps"),
        "{e}"
    );
    let more = Limits {
        max_steps: 30_000_000,
    };
    let s = parse_with("t.toml", &text, "t", Path::new(""), &more).unwrap();
    assert_eq!(s.steps(None), 20_000_000);
    assert_eq!(s.steps(Some(0.5)), 500);
    assert!(limits::steps_problem(1e9, 1e-3, &Limits::default()).is_some());
    assert!(limits::steps_problem(10.0, 1e-3, &Limits::default()).is_none());
    // A shipped scenario is far inside the bound.
    let shipped =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-s4-uav-arm.toml");
    assert_eq!(load(&shipped).unwrap().steps(None), 30_000);
    let _ = load_with(&shipped, &more).unwrap();
}

#[test]
fn every_agent_has_a_torque_bound_and_a_file_may_only_lower_a_documented_one() {
    let panda = std::fs::read_to_string(folder("").join("torque-above-panda.toml")).unwrap();
    let ok = panda.replacen(
        "torque_limit = [100.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]",
        "torque_limit = [40.0, 40.0, 40.0, 40.0, 6.0, 6.0, 6.0]",
        1,
    );
    let s = parse("p.toml", &ok, "p").unwrap();
    let lowered = vec![40.0, 40.0, 40.0, 40.0, 6.0, 6.0, 6.0];
    assert_eq!(s.agents[0].torque_limit.as_ref(), Some(&lowered));
    assert_eq!(
        s.agents[0].torque_bound(),
        (lowered, "the agent's torque_limit")
    );
    assert!(s.agents[0].bound_net_of_gravity());
    // Without the setting: twice the Panda's documented limits (its backend saturates at them).
    let (b, source) = s.agents[1].torque_bound();
    assert_eq!(b, vec![174.0, 174.0, 174.0, 174.0, 24.0, 24.0, 24.0]);
    assert!(source.contains("documented"), "{source}");
    // A simulated point mass: the stated bound of a model without documented limits, which a
    // file may raise.
    let g = parse("g.toml", GOOD, "g").unwrap();
    assert_eq!(
        g.agents[0].torque_bound().0,
        vec![limits::DEFAULT_INPUT_BOUND; 2]
    );
    assert!(!g.agents[0].bound_net_of_gravity());
    let bounded = GOOD.replacen(
        "q0 = [0.0, 0.0]\n",
        "q0 = [0.0, 0.0]\ntorque_limit = [5.0, 1e6]\n",
        1,
    );
    let b = parse("b.toml", &bounded, "b").unwrap();
    assert_eq!(b.agents[0].torque_bound().0, vec![5.0, 1e6]);
}

#[test]
fn generate_writes_only_what_loads() {
    use coop_scenario::generate::{generate, Formation, GenerateError, GenerateSpec, Topology};
    use coop_scenario::Method;
    let spec = |agents: usize, delay_s: Option<f64>| GenerateSpec {
        topology: Topology::Ring,
        agents,
        method: Method::RPbc,
        seed: 0,
        radius_m: None,
        leaders: 0,
        formation: Formation::None,
        duration_s: 1.0,
        delay_s,
    };
    assert_eq!(
        generate(&spec(4, Some(1e6))),
        Err(GenerateError::Delay(1e6))
    );
    // 10 000 agents with a 60 s delay: 20 000 links of 60 020 packets, 144 GB of buffers.
    let e = generate(&spec(10_000, Some(60.0))).unwrap_err().to_string();
    assert!(
        e.contains("MAX_NETWORK_BYTES") && e.contains("network.link"),
        "{e}"
    );
    generate(&spec(10_000, Some(0.01))).unwrap();
}
