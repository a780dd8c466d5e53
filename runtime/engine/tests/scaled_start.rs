//! The scaled r-PBC start-up (issue 15): below the uniqueness bound (b = 6 against 18.9) the
//! scaled coupling's loop has several solutions; coop takes the stable one nearest consensus
//! (network/src/scaled_loop.rs), so `paper-s6-scaled-rpbc` converges instead of staying on the
//! flat piece where the coupling exerts no force, and the summary says how often there was a
//! choice and which piece was taken.

use coop_engine::{self as sim, SimOptions};
use std::path::PathBuf;

#[test]
fn s6_scaled_rpbc_leaves_its_start_and_reports_the_loop_choices() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-s6-scaled-rpbc.toml");
    let sc = coop_scenario::load(&path).unwrap();
    let s = sim::run(&sc, &SimOptions::default(), &mut []).unwrap();
    let e = &s.edges[0];
    // An independent implementation of the same definition gets below 1 cm at about 7.5 s.
    let t = e.t_below_1cm_s.expect("s6 converges below 1 cm");
    assert!(t < 9.0, "below 1 cm only at {t} s");
    for a in &s.agents {
        assert!(
            a.path_length_m > 0.2,
            "{} moved {} m",
            a.name,
            a.path_length_m
        );
    }
    let l = e
        .loop_solutions
        .as_ref()
        .expect("a scaled edge reports its loop");
    assert!(l.samples_multiple > 0, "{l:?}");
    assert_eq!(
        l.taken_inner + l.taken_outer + l.taken_flat,
        l.samples_multiple
    );
    assert_eq!(l.taken_flat, 0, "{l:?}");
    assert!(e.channel_min_j.unwrap() >= -1e-12);
}
