//! Runs across hosts (docs/architecture.md 4.6): each host a network namespace of its own with
//! a private `/dev/shm` and `/tmp`, so the agents of different hosts can meet only over Zenoh
//! on the namespaces' network; and every host's part on this one machine (loopback).
//!
//! Lock-step across hosts gives `coop sim`'s results to the bit, as on one host: the links
//! between hosts carry the same packets in the same steps (end-of-step markers), the recorders
//! see every agent, and `coop join` puts the hosts' link ledgers together.

#[path = "support/hosts.rs"]
mod hosts;
#[path = "support/run.rs"]
mod support;

use coop_record::RecordedRun;
use hosts::Hosts;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use support::*;

/// A folder for a test's files that every namespace sees (not under `/tmp`, which each host
/// has privately).
fn shared_dir(tag: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("hosts-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `n` hosts on this machine's loopback: host j listens on `<scheme>/127.0.0.1:<base + pid % spread + j>`
/// (the pid keeps concurrent test processes apart).
fn loopback_endpoints(scheme: &str, base: u16, spread: u32, n: u16) -> Vec<String> {
    let port = base + (std::process::id() % spread) as u16;
    (0..n)
        .map(|j| format!("{scheme}/127.0.0.1:{}", port + j))
        .collect()
}

/// `base` (a scenario of scenarios/) with its agents spread over hosts: agent i on host
/// `place[i]`, host j listening on `listen[j]` and connecting to the hosts before it.
fn across_hosts(base: &str, place: &[usize], listen: &[String], dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scenario(base)).unwrap();
    let file = Path::new(base).file_name().unwrap().to_str().unwrap();
    across_hosts_text(file, &text, place, listen, dir)
}

/// [`across_hosts`] of scenario `text`, written to `dir/file`.
fn across_hosts_text(
    file: &str,
    text: &str,
    place: &[usize],
    listen: &[String],
    dir: &Path,
) -> PathBuf {
    let mut out = String::new();
    let mut agent = 0;
    let mut in_agents = false;
    for line in text.lines() {
        out.push_str(line);
        out.push('\n');
        if line.trim() == "[[agents]]" {
            in_agents = true;
        } else if line.starts_with('[') {
            in_agents = false;
        }
        if in_agents && line.trim_start().starts_with("name =") {
            out.push_str(&format!("host = \"h{}\"\n", place[agent]));
            agent += 1;
        }
    }
    assert_eq!(agent, place.len(), "{file} has {agent} agents");
    for (j, l) in listen.iter().enumerate() {
        out.push_str(&format!(
            "\n[[hosts]]\nname = \"h{j}\"\nlisten = [\"{l}\"]\n"
        ));
        let before: Vec<String> = listen[..j].iter().map(|e| format!("\"{e}\"")).collect();
        if !before.is_empty() {
            out.push_str(&format!("connect = [{}]\n", before.join(", ")));
        }
    }
    let path = dir.join(file);
    std::fs::write(&path, out).unwrap();
    path
}

fn strip(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_time_s");
    o.remove("run");
    v
}

fn sim(sc: &Path, dir: &Path, duration: &str) -> (PathBuf, PathBuf) {
    let (json, mcap) = (dir.join("sim.json"), dir.join("sim.mcap"));
    let st = Command::new(coop())
        .args(["sim", "-q", "--duration", duration])
        .arg(sc)
        .arg("--summary")
        .arg(&json)
        .arg("--record")
        .arg(&mcap)
        .status()
        .unwrap();
    assert!(st.success());
    (json, mcap)
}

/// `coop join` of the summaries `dir/h0.json` .. `dir/h<n-1>.json` of `n` hosts into
/// `dir/joined.json`, which it returns.
fn join_hosts(dir: &Path, n: usize) -> PathBuf {
    let joined = dir.join("joined.json");
    let out = Command::new(coop())
        .arg("join")
        .args((0..n).map(|i| dir.join(format!("h{i}.json"))))
        .arg("--summary")
        .arg(&joined)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    joined
}

/// Waits for a host's `coop run` and returns its stderr.
fn finish(mut child: std::process::Child, name: &str, limit: Duration) -> (bool, String) {
    let since = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (st.success(), err);
        }
        if since.elapsed() > limit {
            let _ = child.kill();
            panic!("host {name} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn assert_same_tracks(sim_mcap: &Path, run_mcap: &Path, samples: usize) {
    let (ra, rb) = (
        RecordedRun::open(sim_mcap).unwrap(),
        RecordedRun::open(run_mcap).unwrap(),
    );
    assert!(rb.complete);
    assert_eq!(ra.agents.len(), rb.agents.len());
    // The first agent runs at the scenario's fastest rate (others may be slower).
    assert_eq!(ra.agents[0].samples.len(), samples);
    for (x, y) in ra.agents.iter().zip(&rb.agents) {
        assert_eq!(x, y, "agent {} track differs", x.name);
    }
    for (x, y) in ra.edges.iter().zip(&rb.edges) {
        assert_eq!(x, y, "edge {}-{} track differs", x.a, x.b);
    }
}

/// Two hosts (namespaces), delay and loss on the link between them: lock-step gives the
/// simulator's summary and trajectories to the bit, and neither host's shared memory holds the
/// other's services.
#[test]
fn two_hosts_lockstep_equal_sim_to_the_bit() {
    let Some(hosts) = Hosts::create_or_skip("ls", 2) else {
        return;
    };
    let dir = shared_dir("lockstep");
    let listen = hosts.tcp_endpoints(7447);
    let sc = across_hosts("paper-s3-delay-loss-rpbc.toml", &[0, 1], &listen, &dir);
    let (sim_json, sim_mcap) = sim(&sc, &dir, "1.5");
    let mut children = Vec::new();
    for i in 0..2 {
        let (json, mcap) = (
            dir.join(format!("h{i}.json")),
            dir.join(format!("h{i}.mcap")),
        );
        let child = hosts.spawn(
            i,
            &coop(),
            &[
                "run",
                sc.to_str().unwrap(),
                "--host",
                &format!("h{i}"),
                "--lockstep",
                "-q",
                "--duration",
                "1.5",
                "--summary",
                json.to_str().unwrap(),
                "--record",
                mcap.to_str().unwrap(),
            ],
        );
        children.push(child);
    }
    for (i, c) in children.into_iter().enumerate() {
        let (ok, err) = finish(c, &format!("h{i}"), Duration::from_secs(120));
        assert!(ok, "host h{i} failed: {err}");
    }
    // Each host's summary has the link into its own agent only; the join has both.
    for i in 0..2 {
        let s = json(&dir.join(format!("h{i}.json")));
        assert_eq!(s["run"]["host"], format!("h{i}"));
        assert_eq!(
            s["links"].as_array().unwrap().len(),
            1,
            "host h{i}: {}",
            s["links"]
        );
    }
    let joined = dir.join("joined.json");
    let joined_mcap = dir.join("joined.mcap");
    let out = Command::new(coop())
        .arg("join")
        .arg(dir.join("h0.json"))
        .arg(dir.join("h1.json"))
        .arg("--summary")
        .arg(&joined)
        .arg("--recordings")
        .arg(dir.join("h0.mcap"))
        .arg(dir.join("h1.mcap"))
        .arg("--record-out")
        .arg(&joined_mcap)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("link arm_a -> arm_b: sender sent"), "{text}");
    let j = json(&joined);
    assert_eq!(j["run"]["joined_hosts"], serde_json::json!(["h0", "h1"]));
    assert_eq!(strip(json(&sim_json)), strip(j), "summaries differ");
    assert_same_tracks(&sim_mcap, &joined_mcap, 1501);
    // Each host's own recording holds every agent too.
    assert_same_tracks(&sim_mcap, &dir.join("h1.mcap"), 1501);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every host's part on this machine (`coop run` without `--host`, loopback endpoints): three
/// hosts sharing a ring of 20 agents give the simulator's results, one summary and one
/// recording.
#[test]
fn every_host_here_lockstep_equals_sim_to_the_bit() {
    let dir = shared_dir("here");
    let listen = loopback_endpoints("tcp", 17_000, 20_000, 3);
    let place: Vec<usize> = (0..20).map(|i| i % 3).collect();
    let sc = across_hosts("generated/ring-20-ida-circle.toml", &place, &listen, &dir);
    let (sim_json, sim_mcap) = sim(&sc, &dir, "0.3");
    let (run_json, run_mcap) = (dir.join("run.json"), dir.join("run.mcap"));
    let run = Launch::start(&[
        sc.to_str().unwrap(),
        "--lockstep",
        "-q",
        "--duration",
        "0.3",
        "--summary",
        run_json.to_str().unwrap(),
        "--record",
        run_mcap.to_str().unwrap(),
    ]);
    let (status, err) = run.finish(Duration::from_secs(180));
    assert!(status.success(), "coop run failed: {err}");
    let j = json(&run_json);
    assert_eq!(
        j["run"]["joined_hosts"],
        serde_json::json!(["h0", "h1", "h2"])
    );
    let steps = json(&sim_json)["steps"].as_u64().unwrap() as usize;
    assert_eq!(strip(json(&sim_json)), strip(j), "summaries differ");
    assert_same_tracks(&sim_mcap, &run_mcap, steps + 1);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Real time across two hosts: both finish, each link's ledger is complete and balanced from
/// its two ends (what the sender sent is what the receiving emulator counted, none created).
#[test]
fn two_hosts_real_time_ledger_from_both_ends() {
    let Some(hosts) = Hosts::create_or_skip("rt", 2) else {
        return;
    };
    let dir = shared_dir("realtime");
    let listen = hosts.tcp_endpoints(7447);
    let sc = across_hosts("paper-s2-rpbc-two-arms.toml", &[0, 1], &listen, &dir);
    let mut children: Vec<std::process::Child> = Vec::new();
    for i in 0..2 {
        let json = dir.join(format!("h{i}.json"));
        children.push(hosts.spawn(
            i,
            &coop(),
            &[
                "run",
                sc.to_str().unwrap(),
                "--host",
                &format!("h{i}"),
                "-q",
                "--duration",
                "4",
                "--summary",
                json.to_str().unwrap(),
            ],
        ));
    }
    // While it runs: each host's shared memory holds its own services only (the two hosts'
    // /dev/shm have nothing in common, and neither is this machine's).
    std::thread::sleep(Duration::from_millis(1500));
    let shm: Vec<Vec<String>> = children.iter().map(|c| Hosts::shm_of(c.id())).collect();
    let mine: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for (i, files) in shm.iter().enumerate() {
        assert!(
            !files.is_empty(),
            "host h{i} has no shared memory: is it running?"
        );
        // iceoryx2's per-installation management file has one fixed name; each host has its
        // own (a file of its private /dev/shm). Every service file is per host and run.
        for f in files.iter().filter(|f| !f.ends_with("global_mgmt")) {
            assert!(!shm[1 - i].contains(f), "h{i} and h{} share {f}", 1 - i);
            assert!(
                !mine.contains(f),
                "h{i}'s {f} is in this machine's /dev/shm"
            );
        }
    }
    for (i, c) in children.into_iter().enumerate() {
        let (ok, err) = finish(c, &format!("h{i}"), Duration::from_secs(120));
        assert!(ok, "host h{i} failed: {err}");
    }
    let joined = join_hosts(&dir, 2);
    let j = json(&joined);
    // Converging like the simulator: the formation error after 4 s within 20 % (and 1 cm) of
    // `coop sim`'s at the same time.
    let (sim_json, _) = sim(&sc, &dir, "4");
    let want = json(&sim_json)["edges"][0]["error_final_m"]
        .as_f64()
        .unwrap();
    for e in j["edges"].as_array().unwrap() {
        let err = e["error_final_m"].as_f64().unwrap();
        assert!(
            (err - want).abs() <= 0.2 * want + 0.01,
            "edge {e}: error {err} m after 4 s, coop sim {want} m"
        );
    }
    let links = j["links"].as_array().unwrap();
    assert_eq!(links.len(), 2);
    for l in links {
        let (e_in, e_out) = (
            l["energy_in_j"].as_f64().unwrap(),
            l["energy_out_j"].as_f64().unwrap(),
        );
        assert!(e_out <= e_in + 1e-12, "link created energy: {l}");
        assert!(l["packets_sent"].as_u64().unwrap() > 1500, "{l}");
    }
    for a in j["run"]["agents"].as_array().unwrap() {
        // Every one of the 4000 periods is a cycle run or a grid point skipped (a loaded machine
        // skips some, and counts each); most were run.
        let (cycles, skipped) = (
            a["cycles"].as_u64().unwrap(),
            a["skipped"].as_u64().unwrap(),
        );
        assert!(cycles + skipped >= 3999 && cycles >= 2000, "{a}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A host that never comes: the other host's launcher gives up at its meeting timeout and
/// names the host it waited for.
#[test]
fn a_missing_host_is_named() {
    let dir = shared_dir("missing");
    let listen = loopback_endpoints("tcp", 37_000, 20_000, 2);
    let sc = across_hosts("paper-s2-rpbc-two-arms.toml", &[0, 1], &listen, &dir);
    let out = Command::new(coop())
        .args([
            "run",
            sc.to_str().unwrap(),
            "--host",
            "h0",
            "-q",
            "--meet-timeout",
            "2",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("h1"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A certificate authority and a certificate of it for 127.0.0.1, made with `openssl`.
fn certificates(dir: &Path, tag: &str) {
    let sh = |cmd: String| {
        let out = Command::new("sh")
            .arg("-c")
            .arg(&cmd)
            .current_dir(dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{cmd}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    sh(format!(
        "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes \
         -keyout {tag}-ca.key -out {tag}-ca.pem -days 2 -subj /CN=coop-test-{tag}-ca"
    ));
    std::fs::write(
        dir.join(format!("{tag}.ext")),
        "basicConstraints=CA:FALSE\nkeyUsage=digitalSignature\n\
         extendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=IP:127.0.0.1,DNS:localhost\n",
    )
    .unwrap();
    sh(format!(
        "openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout {tag}.key \
         -out {tag}.csr -subj /CN=coop-host && openssl x509 -req -in {tag}.csr -CA {tag}-ca.pem \
         -CAkey {tag}-ca.key -CAcreateserial -out {tag}.pem -days 2 -extfile {tag}.ext"
    ));
}

/// Mutual TLS: a host whose certificate is of another authority than the scenario's cannot
/// join (the other host names it missing).
#[test]
fn a_tls_stranger_is_refused() {
    let dir = shared_dir("tls");
    certificates(&dir, "lab");
    certificates(&dir, "stranger");
    let write = |file: &str, h1_cert: &str| {
        let listen = loopback_endpoints("tls", 27_000, 10_000, 2);
        let base = across_hosts("paper-s2-rpbc-two-arms.toml", &[0, 1], &listen, &dir);
        let mut text = std::fs::read_to_string(&base).unwrap();
        for (h, cert) in [("h0", "lab"), ("h1", h1_cert)] {
            text = text.replace(
                &format!("name = \"{h}\"\n"),
                &format!(
                    "name = \"{h}\"\ntls = {{ root_ca = \"lab-ca.pem\", certificate = \"{cert}.pem\", private_key = \"{cert}.key\" }}\n"
                ),
            );
        }
        let path = dir.join(file);
        std::fs::write(&path, text).unwrap();
        path
    };
    let bad = write("stranger.toml", "stranger");
    let h0 = Command::new(coop())
        .args([
            "run",
            bad.to_str().unwrap(),
            "--host",
            "h0",
            "-q",
            "--lockstep",
        ])
        .args(["--duration", "0.2", "--meet-timeout", "4"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let h1 = Command::new(coop())
        .args([
            "run",
            bad.to_str().unwrap(),
            "--host",
            "h1",
            "-q",
            "--lockstep",
        ])
        .args(["--duration", "0.2", "--meet-timeout", "4"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (ok0, err0) = finish(h0, "h0", Duration::from_secs(60));
    let (ok1, _) = finish(h1, "h1", Duration::from_secs(60));
    assert!(!ok0 && !ok1, "a host with a stranger's certificate joined");
    assert!(err0.contains("h1"), "{err0}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Starts host i's real-time part of `sc` for `duration` s, its summary in `dir/h<i>.json`.
fn start_real_time(
    hosts: &Hosts,
    i: usize,
    sc: &Path,
    dir: &Path,
    duration: &str,
) -> std::process::Child {
    let json = dir.join(format!("h{i}.json"));
    hosts.spawn(
        i,
        &coop(),
        &[
            "run",
            sc.to_str().unwrap(),
            "--host",
            &format!("h{i}"),
            "-q",
            "--duration",
            duration,
            "--summary",
            json.to_str().unwrap(),
        ],
    )
}

/// SIGKILL of a whole host in the middle of a real-time run: the other host says which host
/// left, stops in order and still writes its summary; the run fails.
#[test]
fn a_killed_host_is_named_and_the_other_finishes() {
    let Some(hosts) = Hosts::create_or_skip("kh", 2) else {
        return;
    };
    let dir = shared_dir("killed");
    let listen = hosts.tcp_endpoints(7447);
    let sc = across_hosts("paper-s2-rpbc-two-arms.toml", &[0, 1], &listen, &dir);
    let mut h0 = start_real_time(&hosts, 0, &sc, &dir, "6");
    let mut h1 = start_real_time(&hosts, 1, &sc, &dir, "6");
    // h0's stderr line by line, with the instant each line arrived.
    let (tx, rx) = std::sync::mpsc::channel::<(Instant, String)>();
    let stderr = h0.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send((Instant::now(), line));
        }
    });
    std::thread::sleep(Duration::from_secs(3));
    let killed = Instant::now();
    hosts.kill_all(1);
    let _ = h1.wait();
    let since = Instant::now();
    let mut lines = Vec::new();
    let status = loop {
        while let Ok(l) = rx.try_recv() {
            lines.push(l);
        }
        if let Some(st) = h0.try_wait().unwrap() {
            break st;
        }
        assert!(
            since.elapsed() < Duration::from_secs(60),
            "h0 did not finish"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    reader.join().unwrap();
    lines.extend(rx.try_iter());
    let text: Vec<&str> = lines.iter().map(|(_, l)| l.as_str()).collect();
    assert!(!status.success(), "the run succeeded without host h1");
    let noticed = lines
        .iter()
        .find(|(_, l)| l.contains("h1") && l.contains("left"))
        .unwrap_or_else(|| panic!("h0 never said h1 left: {text:#?}"));
    // Printed for the record (timing is measured, not asserted).
    eprintln!(
        "host h0 noticed h1 gone {:.1} ms after the SIGKILL",
        noticed.0.duration_since(killed).as_secs_f64() * 1e3
    );
    let s = json(&dir.join("h0.json"));
    let failure = s["run"]["failure"].as_str().unwrap_or_default().to_string();
    assert!(failure.contains("h1"), "{failure}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A network partition shorter than the link lease (1 s): the run carries on and finishes,
/// no link creates energy, and the sender's count covers what the receiver counted.
#[test]
fn a_short_partition_is_survived() {
    let Some(hosts) = Hosts::create_or_skip("pt", 2) else {
        return;
    };
    let dir = shared_dir("partition");
    let listen = hosts.tcp_endpoints(7447);
    let sc = across_hosts("paper-s2-rpbc-two-arms.toml", &[0, 1], &listen, &dir);
    let h0 = start_real_time(&hosts, 0, &sc, &dir, "5");
    let h1 = start_real_time(&hosts, 1, &sc, &dir, "5");
    std::thread::sleep(Duration::from_millis(1500));
    hosts.set_link(1, false).unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    hosts.set_link(1, true).unwrap();
    for (i, c) in [h0, h1].into_iter().enumerate() {
        let (ok, err) = finish(c, &format!("h{i}"), Duration::from_secs(60));
        assert!(ok, "host h{i} failed: {err}");
    }
    let joined = join_hosts(&dir, 2);
    for l in json(&joined)["links"].as_array().unwrap() {
        let (e_in, e_out) = (
            l["energy_in_j"].as_f64().unwrap(),
            l["energy_out_j"].as_f64().unwrap(),
        );
        assert!(e_out <= e_in + 1e-12, "link created energy: {l}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two hosts with certificates of the scenario's authority run a lock-step run over TLS: traffic
/// in both directions at once on every link, which closed Zenoh's TLS links until their reader
/// and writer took turns (coop_transport::zenoh::tls_tasks).
#[test]
fn tls_hosts_run_together() {
    let dir = shared_dir("tls-ok");
    certificates(&dir, "lab");
    let listen = loopback_endpoints("tls", 47_000, 10_000, 2);
    let base = across_hosts("paper-s2-rpbc-two-arms.toml", &[0, 1], &listen, &dir);
    let mut text = std::fs::read_to_string(&base).unwrap();
    for h in ["h0", "h1"] {
        text = text.replace(
            &format!("name = \"{h}\"\n"),
            &format!("name = \"{h}\"\ntls = {{ root_ca = \"lab-ca.pem\", certificate = \"lab.pem\", private_key = \"lab.key\" }}\n"),
        );
    }
    let good = dir.join("tls.toml");
    std::fs::write(&good, text).unwrap();
    let out = Command::new(coop())
        .args([
            "run",
            good.to_str().unwrap(),
            "--lockstep",
            "-q",
            "--duration",
            "0.2",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// E3 across three hosts in real time: the Panda on host h0 over FCI to `coop emulate panda`,
/// the Elisa-3 on host h1 over the radio base station `coop emulate elisa3`, and a point mass on
/// host h2 coupled to the Elisa-3, each emulator in its robot's host (the Panda's FCI is that
/// namespace's loopback). The run finishes on every host, every link is passive from its two
/// ends, and both edges close in like `coop sim`'s run of the same file.
#[test]
fn three_hosts_run_e3_on_the_robot_emulators() {
    let Some(hosts) = Hosts::create_or_skip("e3", 3) else {
        return;
    };
    let dir = shared_dir("e3");
    // The emulator's default plant, with the joints' drives; the agent's model has them too
    // (`drives = "panda"`, see `with_emulated_robots`).
    let mut panda = hosts.spawn(
        0,
        &coop(),
        &["emulate", "panda", "--port", "1337", "--version", "5"],
    );
    let mut panda_out = StderrLines::of(&mut panda);
    panda_out.wait_line("listening on", Duration::from_secs(20));
    // Not in `dir`: a Unix socket's path has at most 107 bytes, and a checkout's target folder
    // may be deep. /run is shared by the hosts' mount namespaces (only /tmp and /dev/shm are
    // private).
    let socket = PathBuf::from(format!("/run/coop-e3-{}.sock", std::process::id()));
    let mut args = vec!["emulate".to_string()];
    args.extend(elisa3_emulator_args(&socket));
    let mut elisa = hosts.spawn(
        1,
        &coop(),
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let mut elisa_out = StderrLines::of(&mut elisa);
    elisa_out.wait_line("base station with robots", Duration::from_secs(20));

    let text = with_emulated_robots(
        &std::fs::read_to_string(scenario("paper-e3-delay-loss.toml")).unwrap(),
        "127.0.0.1:1337",
        &socket,
    ) + "\n[[agents]]\nname = \"pm\"\nmodel = \"point-mass\"\nq0 = [0.1, -0.6]\n\
           ida_pbc = { kv = [2.0, 2.0] }\nr_pbc = { lambda = 1.0, gamma = 3.0, mz = [0.05, 0.05] }\n\
           \n[[edges]]\na = \"elisa3\"\nb = \"pm\"\ngain = [2.5, 2.5]\n";
    let listen = hosts.tcp_endpoints(7447);
    let sc = across_hosts_text("e3-three-hosts.toml", &text, &[0, 1, 2], &listen, &dir);
    let runs: Vec<_> = (0..3)
        .map(|i| start_real_time(&hosts, i, &sc, &dir, "5"))
        .collect();
    for (i, c) in runs.into_iter().enumerate() {
        let (ok, err) = finish(c, &format!("h{i}"), Duration::from_secs(120));
        assert!(ok, "host h{i} failed: {err}");
    }
    let j = json(&join_hosts(&dir, 3));
    assert_eq!(
        j["run"]["joined_hosts"],
        serde_json::json!(["h0", "h1", "h2"])
    );
    let links = j["links"].as_array().unwrap();
    assert_eq!(links.len(), 4, "{links:?}");
    for l in links {
        let (e_in, e_out) = (
            l["energy_in_j"].as_f64().unwrap(),
            l["energy_out_j"].as_f64().unwrap(),
        );
        assert!(e_out <= e_in + 1e-12, "link created energy: {l}");
        assert_eq!(l["packets_unaccounted"].as_u64(), Some(0), "{l}");
    }
    assert!(j["energy"]["channel_min_j"].as_f64().unwrap() >= -1e-9);
    let (sim_json, _) = sim(&sc, &dir, "5");
    let s = json(&sim_json);
    // Start: panda-elisa3 0.30 m, elisa3-pm 0.46 m; coop sim after 5 s: 0.074 m and 0.087 m.
    // The emulated Elisa-3 drives quantised wheel speeds over a 100 Hz radio and the Panda's
    // loop keeps real time on a shared machine: each edge closes in to within 0.1 m of the
    // simulator's error and to less than half its start.
    for (e, start) in j["edges"].as_array().unwrap().iter().zip([0.30, 0.46]) {
        let err = e["error_final_m"].as_f64().unwrap();
        let want = s["edges"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["a"] == e["a"] && x["b"] == e["b"])
            .unwrap()["error_final_m"]
            .as_f64()
            .unwrap();
        println!(
            "edge {}-{}: {err:.4} m after 5 s across three hosts, coop sim {want:.4} m",
            e["a"], e["b"]
        );
        assert!(
            err < 0.5 * start && (err - want).abs() < 0.1,
            "edge {e}: {err} m, coop sim {want} m"
        );
    }
    drop((panda_out, elisa_out));
    let _ = panda.kill();
    let _ = elisa.kill();
    let _ = panda.wait();
    let _ = elisa.wait();
    hosts.kill_all(0);
    hosts.kill_all(1);
    let _ = std::fs::remove_file(&socket);
    let _ = std::fs::remove_dir_all(&dir);
}
