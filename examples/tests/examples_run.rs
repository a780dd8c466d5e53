//! Every example runs to completion and prints what it promises (`examples/README.md`).

use std::process::Command;

fn run(exe: &str) -> String {
    let out = Command::new(exe).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{exe} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn a_custom_law_forms_the_formation() {
    let out = run(env!("CARGO_BIN_EXE_custom_law"));
    assert!(out.contains("final formation error"), "{out}");
}

#[test]
fn the_own_loop_equals_coop_sim() {
    let out = run(env!("CARGO_BIN_EXE_own_loop"));
    assert!(out.contains("equal to coop sim to the bit: true"), "{out}");
    assert!(out.contains("t = 10.0 s"), "{out}");
}

#[test]
fn an_observer_of_ones_own_sees_a_passive_channel() {
    let out = run(env!("CARGO_BIN_EXE_observer"));
    assert!(out.contains("smallest channel energy"), "{out}");
    assert!(out.contains("max |tau|"), "{out}");
}
