//! Bad scenario files get an error naming the file, line, field and value; `coop` exits with 2
//! and never panics.

use coop_runtime::scenario::parse;
use std::process::Command;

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

fn error_of(text: &str) -> String {
    match parse("bad.toml", text, "bad") {
        Ok(_) => panic!("accepted a bad file:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_good_file_parses() {
    let s = parse("good.toml", GOOD, "good").unwrap();
    assert_eq!(
        (s.agents.len(), s.edges.len(), s.name.as_str()),
        (2, 1, "good")
    );
}

#[test]
fn each_bad_value_is_named_with_its_line() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "gamma = 3.0 }\n\n[[agents]]",
            "gamma = -3.0 }\n\n[[agents]]",
            &["bad.toml:9:", "agents[0].r_pbc.gamma = -3", "positive"],
        ),
        (
            "model = \"point-mass\"\nq0 = [1.0",
            "model = \"teapot\"\nq0 = [1.0",
            &["bad.toml:13:", "agents[1].model = teapot", "unknown model"],
        ),
        (
            "gain = [6.0, 6.0]",
            "gain = [6.0, -1.0]",
            &["bad.toml:20:", "edges[0].gain", "positive definite"],
        ),
        (
            "gain = [6.0, 6.0]",
            "gain = [6.0]",
            &["edges[0].gain", "needs 2 entries"],
        ),
        (
            "q0 = [0.0, 0.0]",
            "q0 = [0.0, nan]",
            &["agents[0].q0", "not a finite number"],
        ),
        (
            "q0 = [0.0, 0.0]",
            "q0 = [0.0, 0.0, 1.0]",
            &["agents[0].q0", "needs 2 entries"],
        ),
        (
            "duration_s = 1.0",
            "duration_s = -1.0",
            &["bad.toml:3:", "duration_s = -1", "positive"],
        ),
        (
            "b = \"b\"",
            "b = \"c\"",
            &["edges[0].b = c", "no agent has this name"],
        ),
        (
            "method = \"r-pbc\"",
            "method = \"magic\"",
            &["bad.toml:2:", "method = magic"],
        ),
        (
            "duration_s = 1.0",
            "duration_s = 1.0\ncolour = \"red\"",
            &["bad.toml:4:", "colour"],
        ),
        (
            "[[edges]]\na = \"a\"\nb = \"b\"\ngain = [6.0, 6.0]\n",
            "",
            &["not connected", "{a}", "{b}"],
        ),
        (
            "r_pbc = { lambda = 1.0, gamma = 3.0 }\n\n[[agents]]",
            "ida_pbc = { kv = [1.0, 1.0] }\n\n[[agents]]",
            &["agents[0].r_pbc", "add an [agents.r_pbc] table"],
        ),
    ];
    for (from, to, needles) in cases {
        assert!(GOOD.contains(from), "fixture text {from:?} not found");
        let msg = error_of(&GOOD.replacen(from, to, 1));
        for n in *needles {
            assert!(msg.contains(n), "error {msg:?} should contain {n:?}");
        }
    }
}

#[test]
fn coop_check_exits_2_with_the_message_and_no_panic() {
    let dir = std::env::temp_dir().join(format!("coop-scenario-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, GOOD.replacen("gamma = 3.0", "gamma = 0.0", 1)).unwrap();
    for sub in ["check", "sim"] {
        let out = Command::new(env!("CARGO_BIN_EXE_coop"))
            .arg(sub)
            .arg(&file)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{sub}: {stderr}");
        assert!(
            stderr.contains("bad.toml:9:") && stderr.contains("agents[0].r_pbc.gamma = 0"),
            "{stderr}"
        );
        assert!(
            !stderr.contains("panicked") && !stderr.contains("backtrace"),
            "{stderr}"
        );
    }
    let out = Command::new(env!("CARGO_BIN_EXE_coop"))
        .args(["check", "/nonexistent/x.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
