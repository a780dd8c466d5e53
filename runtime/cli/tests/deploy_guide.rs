//! `docs/deploy.md`: every command of its `sh` blocks is either one `coop doctor` suggests as a
//! fix (`coop_doctor::fixes`) or exercised by a test named in [`EXERCISED`]; an unknown command,
//! a test that does not exist or a table entry no command uses fails. The guide's files are
//! exercised here: the lab scenarios check, the emulated run of step 8 runs with the guide's
//! own arguments, and the systemd unit of step 9 is verified and its ExecStart run.

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use coop_doctor::fixes::{glob, ALL};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn coop() -> Command {
    Command::new(env!("CARGO_BIN_EXE_coop"))
}

/// A guide command (with `{x}` placeholders for the values that change), the file of the test
/// that runs it, the text that must be in that file (the test function), and how it is run.
struct Exercised {
    command: &'static str,
    file: &'static str,
    evidence: &'static str,
    how: &'static str,
}

const GUIDE_TEST: &str = "runtime/cli/tests/deploy_guide.rs";
const UNIT_TEST: &str = "fn the_service_unit_runs_its_scenario(";
const EMULATED_TEST: &str = "fn the_emulated_run_of_the_guide(";
const SYSTEMD: &str = "systemd is not process 1 on the test machines: the unit is checked with \
                       systemd-analyze verify and its ExecStart is run with the unit's limits";

const EXERCISED: &[Exercised] = &[
    Exercised {
        command: "bash scripts/test.sh",
        file: ".ci/run",
        evidence: "bash scripts/test.sh",
        how: "CI runs it",
    },
    Exercised {
        command: "sudo install -m 0755 target/debug/coop /usr/local/bin/coop",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: "installs the built coop into the unit's test root, which the unit then runs",
    },
    Exercised {
        command: "coop doctor",
        file: "runtime/cli/tests/doctor_cli.rs",
        evidence: "fn doctor_prints_a_table_on_this_machine(",
        how: "runs it and checks the table and the exit code",
    },
    Exercised {
        command: "coop doctor --json",
        file: "runtime/cli/tests/doctor_cli.rs",
        evidence: "fn doctor_json_on_this_machine(",
        how: "parses the coop.doctor/1 report",
    },
    Exercised {
        command: "coop doctor {scenario} --pin {first} --fifo {priority}",
        file: GUIDE_TEST,
        evidence: EMULATED_TEST,
        how: "runs it on the guide's emulated scenario",
    },
    Exercised {
        command: "coop doctor {scenario} --pin {first} --fifo {priority} --fci-motion",
        file: "runtime/cli/tests/doctor_cli.rs",
        evidence: "fn doctor_against_coop_emulate_panda_and_elisa3(",
        how: "runs the zero-torque FCI motion against coop emulate panda",
    },
    Exercised {
        command: "coop sim {scenario} -q --duration {s} --summary {file}",
        file: GUIDE_TEST,
        evidence: EMULATED_TEST,
        how: "the simulator's run the emulated one is compared with",
    },
    Exercised {
        command: "coop emulate panda --port {port} --version {version}",
        file: GUIDE_TEST,
        evidence: EMULATED_TEST,
        how: "with the guide's arguments",
    },
    Exercised {
        command: "coop emulate elisa3 --socket {path} --robots {robots} --start={pose}",
        file: GUIDE_TEST,
        evidence: EMULATED_TEST,
        how: "with the guide's arguments",
    },
    Exercised {
        command:
            "coop run {scenario} --pin {first} --fifo {priority} --duration {s} --summary {file}",
        file: GUIDE_TEST,
        evidence: EMULATED_TEST,
        how: "with the guide's arguments, on the emulators",
    },
    Exercised {
        command:
            "coop run {scenario} --pin {first} --fifo {priority} --record {mcap} --summary {file}",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: "the unit's ExecStart",
    },
    Exercised {
        command: "sudo install -m 0644 docs/deploy/coop-agent@.service /etc/systemd/system/",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: "into the test's root",
    },
    Exercised {
        command: "sudo install -d /etc/coop",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: "into the test's root",
    },
    Exercised {
        command: "sudo install -m 0644 {file} /etc/coop/{name}",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: "into the test's root",
    },
    Exercised {
        command: "sudo systemd-analyze verify {unit}",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: SYSTEMD,
    },
    Exercised {
        command: "sudo systemctl daemon-reload",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: SYSTEMD,
    },
    Exercised {
        command: "sudo systemctl start coop-agent@{name}",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: SYSTEMD,
    },
    Exercised {
        command: "sudo systemctl status coop-agent@{name}",
        file: GUIDE_TEST,
        evidence: UNIT_TEST,
        how: SYSTEMD,
    },
];

/// The commands of the guide's `sh` blocks (comments and blank lines dropped, `\` lines
/// joined), with their line numbers. Every fenced block must name its language.
fn guide_commands(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_block: Option<String> = None;
    let mut pending = String::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        if let Some(rest) = line.trim_start().strip_prefix("```") {
            match &in_block {
                None => {
                    assert!(
                        !rest.trim().is_empty(),
                        "docs/deploy.md:{n}: a code block without a language"
                    );
                    in_block = Some(rest.trim().to_string());
                }
                Some(_) => {
                    assert!(
                        pending.is_empty(),
                        "docs/deploy.md:{n}: a command ends in \\"
                    );
                    in_block = None;
                }
            }
            continue;
        }
        if in_block.as_deref() != Some("sh") {
            continue;
        }
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        if let Some(head) = l.strip_suffix('\\') {
            pending.push_str(head.trim_end());
            pending.push(' ');
            continue;
        }
        pending.push_str(l);
        out.push((n, std::mem::take(&mut pending)));
    }
    assert!(in_block.is_none(), "docs/deploy.md: an unclosed code block");
    out
}

#[test]
fn every_command_of_the_guide_is_tested_or_a_doctor_fix() {
    let text = std::fs::read_to_string(repo().join("docs/deploy.md")).unwrap();
    let commands = guide_commands(&text);
    assert!(commands.len() > 30, "{commands:?}");
    let mut unknown = Vec::new();
    let mut used = vec![false; EXERCISED.len()];
    let mut fixes = 0;
    for (line, c) in &commands {
        // The most specific entry that matches (a placeholder may take several words).
        let entry = EXERCISED
            .iter()
            .enumerate()
            .filter(|(_, e)| glob(e.command, c))
            .max_by_key(|(_, e)| e.command.len())
            .map(|(i, _)| i);
        // A placeholder takes any text, so a doctor fix such as `coop run {scenario} --pin
        // {first}` also covers longer commands: the table is asked first.
        match entry {
            Some(i) => used[i] = true,
            None if ALL.iter().any(|t| t.matches(c)) => fixes += 1,
            None => unknown.push(format!("docs/deploy.md:{line}: {c}")),
        }
    }
    assert!(
        unknown.is_empty(),
        "commands neither tested nor suggested by coop doctor:\n{}",
        unknown.join("\n")
    );
    assert!(fixes > 15, "{fixes} doctor fixes");
    for (e, used) in EXERCISED.iter().zip(used) {
        assert!(
            used,
            "no command of the guide is {:?}: drop it from the table",
            e.command
        );
        let file = std::fs::read_to_string(repo().join(e.file))
            .unwrap_or_else(|err| panic!("{}: {err}", e.file));
        assert!(
            file.contains(e.evidence),
            "{:?} is said to be exercised by {} ({}), which has no {:?}",
            e.command,
            e.file,
            e.how,
            e.evidence
        );
    }
}

/// What the guide's test makes of a command: a table entry, a doctor fix, or nothing.
fn known(c: &str) -> bool {
    EXERCISED.iter().any(|e| glob(e.command, c)) || ALL.iter().any(|t| t.matches(c))
}

#[test]
fn the_extraction_and_an_unknown_command() {
    let text = "x\n```sh\n# a comment\n\nsudo swapoff \\\n  -a\ncoop doctor\n```\n```toml\nname = 1\n```\n";
    let c = guide_commands(text);
    assert_eq!(
        c,
        vec![
            (6, "sudo swapoff -a".to_string()),
            (7, "coop doctor".to_string())
        ]
    );
    assert!(c.iter().all(|(_, c)| known(c)));
    for bad in [
        "curl https://example.invalid/install.sh | sh",
        "sudo apt-get install linux-image-amd64",
        "coop doctor --frobnicate",
        "sudo swapoff -a -v",
    ] {
        assert!(!known(bad), "{bad}");
    }
}

#[test]
fn the_lab_scenarios_check_and_differ_only_in_their_robots() {
    let dir = repo().join("docs/deploy");
    for f in ["lab-e2.toml", "lab-e2-emulated.toml"] {
        let out = coop().arg("check").arg(dir.join(f)).output().unwrap();
        assert!(
            out.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // Outside comments, names and backends, the emulated file is the lab's.
    let body = |f: &str| -> Vec<String> {
        std::fs::read_to_string(dir.join(f))
            .unwrap()
            .lines()
            .filter(|l| {
                !l.starts_with('#')
                    && !l.starts_with("name = \"lab")
                    && !l.starts_with("description")
                    && !l.starts_with("backend")
            })
            .map(str::to_string)
            .collect()
    };
    assert_eq!(body("lab-e2.toml"), body("lab-e2-emulated.toml"));
    let lab = std::fs::read_to_string(dir.join("lab-e2.toml")).unwrap();
    assert!(lab.contains("robot = \"172.16.0.2:1337\"") && lab.contains("station = \"usb\""));
    // The first run's gain is half the authors' (scenarios/paper-e2-leaderless.toml).
    let paper = std::fs::read_to_string(repo().join("scenarios/paper-e2-leaderless.toml")).unwrap();
    assert!(paper.contains("gain = [2.5, 2.5]") && lab.contains("gain = [1.25, 1.25]"));
}

/// A process whose stderr lines arrive on a channel; killed when dropped.
struct Background {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Background {
    fn start(args: &[&str]) -> Self {
        let mut child = coop()
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let err = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Background { child, lines }
    }

    fn wait_line(&self, text: &str) {
        let end = Instant::now() + Duration::from_secs(20);
        loop {
            match self
                .lines
                .recv_timeout(end.saturating_duration_since(Instant::now()))
            {
                Ok(l) if l.contains(text) => return,
                Ok(_) => {}
                Err(_) => panic!("no {text:?} within 20 s"),
            }
        }
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Step 8 with the guide's arguments (the loop shortened to 1 s).
#[test]
fn the_emulated_run_of_the_guide() {
    let out_dir = tempfile::tempdir().unwrap();
    let sc = repo().join("docs/deploy/lab-e2-emulated.toml");
    let sc = sc.to_str().unwrap();
    let sim_json = out_dir.path().join("sim.json");
    let st = coop()
        .args([
            "sim",
            "scenarios/paper-e2-leaderless.toml",
            "-q",
            "--duration",
            "3",
            "--summary",
        ])
        .arg(&sim_json)
        .current_dir(repo())
        .status()
        .unwrap();
    assert!(st.success());

    let panda = Background::start(&["emulate", "panda", "--port", "1337", "--version", "5"]);
    panda.wait_line("listening on");
    let elisa = Background::start(&[
        "emulate",
        "elisa3",
        "--socket",
        "/tmp/coop-elisa3.sock",
        "--robots",
        "3533",
        "--start=-0.273,-0.3,0",
    ]);
    elisa.wait_line("base station with robots");

    let out = coop()
        .args([
            "doctor",
            sc,
            "--pin",
            "2",
            "--fifo",
            "80",
            "--loop-seconds",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    let report: coop_doctor::Report = serde_json::from_slice(&out.stdout).unwrap();
    let status = |id: &str| {
        report
            .checks
            .iter()
            .find(|c| c.id == id)
            .unwrap_or_else(|| panic!("no {id}"))
            .status
    };
    assert_eq!(status("panda.route[127.0.0.1]"), coop_doctor::Status::Pass);
    assert_eq!(status("elisa3.firmware[3533]"), coop_doctor::Status::Pass);
    assert!(report.checks.iter().any(|c| c.id == "panda.fci[127.0.0.1]"));

    let summary = out_dir.path().join("emulated.json");
    let run = coop()
        .args([
            "run",
            sc,
            "--pin",
            "2",
            "--fifo",
            "80",
            "--duration",
            "3",
            "--summary",
        ])
        .arg(&summary)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (s, sim) = (json(&summary), json(&sim_json));
    assert_eq!(s["run"]["mode"], "real-time");
    // The formation error (0.30 m at the start) shrinks on the emulators as in the simulator,
    // loosely: the half gain and the emulated Elisa-3's quantised wheels make it slower.
    let e = s["edges"][0]["error_final_m"].as_f64().unwrap();
    let e_sim = sim["edges"][0]["error_final_m"].as_f64().unwrap();
    assert!(e < 0.25 && e_sim < 0.25, "run {e} m, sim {e_sim} m");
    assert!(
        s["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9,
        "the channel created energy: {}\n{}",
        s["energy"],
        s["run"]
    );
    for (a, least) in s["run"]["agents"]
        .as_array()
        .unwrap()
        .iter()
        .zip([2000, 200])
    {
        assert!(a["cycles"].as_u64().unwrap() >= least, "{a}");
    }
}

/// `key=value` lines of the unit's `[Service]` section.
fn service_keys(unit: &str) -> Vec<(String, String)> {
    let mut in_service = false;
    let mut out = Vec::new();
    for l in unit.lines().map(str::trim) {
        if l.starts_with('[') {
            in_service = l == "[Service]";
        } else if in_service && !l.starts_with('#') {
            if let Some((k, v)) = l.split_once('=') {
                out.push((k.to_string(), v.to_string()));
            }
        }
    }
    out
}

/// Step 9 without systemd as process 1: the guide's installs into a test root, the unit
/// verified by systemd-analyze there, its ExecStart run with its limits on a short scenario.
#[test]
fn the_service_unit_runs_its_scenario() {
    let unit_path = repo().join("docs/deploy/coop-agent@.service");
    let unit = std::fs::read_to_string(&unit_path).unwrap();
    let keys = service_keys(&unit);
    let key = |k: &str| {
        keys.iter()
            .find(|(name, _)| name == k)
            .map(|(_, v)| v.as_str())
            .unwrap_or_else(|| panic!("the unit has no {k}="))
    };
    // The limits coop doctor checks, and the stop coop run handles (SIGINT to the launcher).
    assert_eq!(key("LimitRTPRIO"), "99");
    assert_eq!(key("LimitMEMLOCK"), "infinity");
    assert_eq!(key("KillSignal"), "SIGINT");
    assert_eq!(key("KillMode"), "mixed");
    assert!(key("SupplementaryGroups").contains("plugdev"));
    let exec = key("ExecStart");
    assert!(
        exec.starts_with("/usr/local/bin/coop run /etc/coop/%i.toml "),
        "{exec}"
    );

    let root = tempfile::tempdir().unwrap();
    let at = |p: &str| root.path().join(p.trim_start_matches('/'));
    for d in ["usr/local/bin", "etc/systemd/system", "var/lib/coop"] {
        std::fs::create_dir_all(at(d)).unwrap();
    }
    let install = |args: &[&str]| {
        let st = Command::new("install").args(args).status().unwrap();
        assert!(st.success(), "install {args:?}");
    };
    let coop_bin = at("/usr/local/bin/coop");
    install(&[
        "-m",
        "0755",
        env!("CARGO_BIN_EXE_coop"),
        coop_bin.to_str().unwrap(),
    ]);
    install(&[
        "-m",
        "0644",
        unit_path.to_str().unwrap(),
        at("/etc/systemd/system").to_str().unwrap(),
    ]);
    install(&["-d", at("/etc/coop").to_str().unwrap()]);
    // A short run of the simulated E2 as the instance `unit-test`.
    let scenario = std::fs::read_to_string(repo().join("scenarios/paper-e2-leaderless.toml"))
        .unwrap()
        .replace("duration_s = 10.0", "duration_s = 0.5");
    let staged = root.path().join("unit-test.toml");
    std::fs::write(&staged, scenario).unwrap();
    install(&[
        "-m",
        "0644",
        staged.to_str().unwrap(),
        at("/etc/coop/unit-test.toml").to_str().unwrap(),
    ]);
    // The installed unit with the test root's paths.
    let installed = at("/etc/systemd/system/coop-agent@.service");
    let rooted = std::fs::read_to_string(&installed)
        .unwrap()
        .replace("/usr/local/bin/coop", coop_bin.to_str().unwrap());
    let rooted = rooted
        .replace("/etc/coop", at("/etc/coop").to_str().unwrap())
        .replace("/var/lib/coop", at("/var/lib/coop").to_str().unwrap());
    std::fs::write(&installed, &rooted).unwrap();
    match Command::new("systemd-analyze")
        .arg("verify")
        .arg(installed.with_file_name("coop-agent@unit-test.service"))
        .output()
    {
        Ok(v) => {
            let err = String::from_utf8_lossy(&v.stderr);
            assert!(
                v.status.success() && err.trim().is_empty(),
                "systemd-analyze verify: {err}"
            );
        }
        Err(e) => eprintln!("systemd-analyze not installed ({e}): the unit is not verified"),
    }
    // ExecStart as systemd would run it: %i expanded, the unit's limits applied.
    let exec_line = service_keys(&rooted)
        .into_iter()
        .find(|(k, _)| k == "ExecStart")
        .unwrap()
        .1
        .replace("%i", "unit-test");
    let mut words = exec_line.split_whitespace();
    let mut cmd = Command::new(words.next().unwrap());
    cmd.args(words).current_dir(at("/var/lib/coop"));
    // SAFETY: setrlimit between fork and exec touches no shared state. Raising a hard limit
    // needs CAP_SYS_RESOURCE, which a container's root may lack: the run then goes on with the
    // limits it has (as root it needs none).
    unsafe {
        cmd.pre_exec(|| {
            let rt = libc::rlimit {
                rlim_cur: 99,
                rlim_max: 99,
            };
            let mem = libc::rlimit {
                rlim_cur: libc::RLIM_INFINITY,
                rlim_max: libc::RLIM_INFINITY,
            };
            libc::setrlimit(libc::RLIMIT_RTPRIO, &rt);
            libc::setrlimit(libc::RLIMIT_MEMLOCK, &mem);
            Ok(())
        });
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{exec_line}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = json(&at("/var/lib/coop/unit-test-summary.json"));
    assert_eq!(summary["run"]["mode"], "real-time");
    assert!(
        std::fs::metadata(at("/var/lib/coop/unit-test.mcap"))
            .unwrap()
            .len()
            > 0
    );
}
