//! The shipped Section-6 scenarios run in the simulator and show what the paper reports; the
//! simulator is deterministic to the bit.

use coop_runtime::observe::{AgentSample, EdgeSample, RunMeta, RunObserver};
use coop_runtime::scenario;
use coop_runtime::sim::{self, summary::Summary, SimOptions};
use std::path::PathBuf;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(format!("{name}.toml"))
}

fn run(name: &str) -> Summary {
    let s = scenario::load(&path(name)).unwrap_or_else(|e| panic!("{e}"));
    sim::run(&s, &SimOptions::default(), &mut []).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Folds every sample's bits into one hash.
#[derive(Default)]
struct BitHash(u64, u64);
impl BitHash {
    fn mix(&mut self, xs: &[f64]) {
        for x in xs {
            self.0 = (self.0 ^ x.to_bits()).wrapping_mul(0x100000001b3);
            self.1 += 1;
        }
    }
}
impl RunObserver for BitHash {
    fn start(&mut self, _meta: &RunMeta) -> anyhow::Result<()> {
        Ok(())
    }
    fn agent(&mut self, _i: usize, s: &AgentSample<'_>) {
        self.mix(&[s.t_s, s.energy_j, s.storage_j]);
        self.mix(s.q);
        self.mix(s.q_dot);
        self.mix(s.tau);
        self.mix(s.r);
    }
    fn edge(&mut self, _i: usize, s: &EdgeSample<'_>) {
        self.mix(s.wave_a);
        self.mix(s.wave_b);
        self.mix(&[s.ledger_j, s.error_m]);
    }
    fn finish(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

#[test]
fn the_same_file_gives_bit_identical_runs() {
    let s = scenario::load(&path("paper-s2-rpbc-two-arms")).unwrap();
    let opts = SimOptions {
        duration_s: Some(2.0),
        progress: false,
    };
    let (mut h1, mut h2) = (BitHash::default(), BitHash::default());
    let mut a = sim::run(&s, &opts, &mut [&mut h1]).unwrap();
    let mut b = sim::run(&s, &opts, &mut [&mut h2]).unwrap();
    assert_eq!((h1.0, h1.1), (h2.0, h2.1));
    assert!(h1.1 > 2000 * 20, "the hash saw every step");
    a.wall_time_s = 0.0;
    b.wall_time_s = 0.0;
    assert_eq!(a, b);
}

#[test]
fn ida_pbc_two_arms_reach_consensus_and_hd_never_rises() {
    let s = run("paper-s1-ida-two-arms");
    assert!(s.edges[0].error_final_m < 1e-3, "{:?}", s.edges[0]);
    // H_d of the whole network never rises by more than integration error (Thm 1).
    assert!(
        s.energy.hd_max_increase_per_step_j.unwrap() < 1e-8,
        "{:?}",
        s.energy
    );
    assert_eq!(s.agents.iter().map(|a| a.singular_steps).sum::<u64>(), 0);
}

#[test]
fn r_pbc_two_arms_reach_consensus_with_a_passive_channel_and_shorter_paths() {
    let r = run("paper-s2-rpbc-two-arms");
    let ida = run("paper-s1-ida-two-arms");
    assert!(r.edges[0].error_final_m < 5e-3, "{:?}", r.edges[0]);
    assert!(
        r.energy.channel_min_j.unwrap() >= -1e-12,
        "the channel created energy: {:?}",
        r.energy
    );
    // "its end effectors travel less than IDA-PBC's" (scenarios.md, Section 6).
    for (a, b) in r.agents.iter().zip(&ida.agents) {
        assert!(
            a.path_length_m < b.path_length_m,
            "{}: r-PBC path {} vs IDA-PBC {}",
            a.name,
            a.path_length_m,
            b.path_length_m
        );
    }
}

#[test]
fn subtask_tracks_the_first_joint_while_consensus_is_reached() {
    let s = run("paper-s5-rpbc-subtask");
    let q1 = s.agents[0].q_final[0];
    assert!(
        (q1 - std::f64::consts::FRAC_PI_4).abs() < 1e-3,
        "arm A's first joint ends at {q1}"
    );
    assert!(s.edges[0].error_final_m < 5e-3);
}

#[test]
fn uav_and_arm_reach_consensus_and_the_uav_ends_upright() {
    let s = run("paper-s4-uav-arm");
    let uav = s.agents.iter().find(|a| a.model == "uav").unwrap();
    assert!(
        uav.q_final[2].abs() < 1e-2,
        "roll angle at the end {}",
        uav.q_final[2]
    );
    assert!(s.edges[0].error_final_m < 2e-2, "{:?}", s.edges[0]);
    assert!(
        s.energy.hd_max_increase_per_step_j.unwrap() < 1e-5,
        "{:?}",
        s.energy
    );
}

#[test]
fn scaled_potential_speeds_up_ida_pbc_near_consensus() {
    let scaled = run("paper-s6-scaled-ida");
    let plain = run("paper-s1-ida-two-arms");
    assert!(scaled.edges[0].error_final_m < plain.edges[0].error_final_m);
    assert!(scaled.edges[0].t_below_1mm_s.unwrap() < plain.edges[0].t_below_1mm_s.unwrap());
}
