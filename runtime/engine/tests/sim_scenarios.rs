//! The shipped Section-6 scenarios run in the simulator and show what the paper reports; the
//! simulator is deterministic to the bit.

use coop_engine::observe::{AgentSample, EdgeSample, RunMeta, RunObserver};
use coop_engine::{self as sim, summary::Summary, SimOptions};
use coop_scenario as scenario;
use std::path::PathBuf;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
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
    fn start(&mut self, _meta: &RunMeta) -> Result<(), coop_engine::observe::ObserverError> {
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
    fn finish(&mut self) -> Result<(), coop_engine::observe::ObserverError> {
        Ok(())
    }
}

#[test]
fn the_same_file_gives_bit_identical_runs() {
    let s = scenario::load(&path("paper-s2-rpbc-two-arms")).unwrap();
    let opts = SimOptions {
        duration_s: Some(2.0),
        ..Default::default()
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
    // "its end effectors travel less than IDA-PBC's" (docs/scenarios.md, Section 6).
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

#[test]
fn with_delays_r_pbc_converges_at_about_the_undelayed_rate_and_no_channel_creates_energy() {
    let plain = run("paper-s2-rpbc-two-arms");
    for name in ["paper-s3-delay-rpbc", "paper-s3-delay-loss-rpbc"] {
        let s = run(name);
        let (delayed, undelayed) = (
            s.edges[0].t_below_1cm_s.unwrap(),
            plain.edges[0].t_below_1cm_s.unwrap(),
        );
        assert!(
            delayed < 1.2 * undelayed,
            "{name}: below 1 cm at {delayed} s vs {undelayed} s without delay"
        );
        assert!(
            s.energy.channel_min_j.unwrap() >= -1e-12,
            "{name}: {:?}",
            s.energy
        );
        for l in &s.links {
            assert!(
                l.energy_out_j <= l.energy_in_j + 1e-12,
                "{name}: link {} -> {} released more than it was given: {l:?}",
                l.from,
                l.to
            );
            assert!(l.packets_sent > 9000);
        }
    }
    let lossy = run("paper-s3-delay-loss-rpbc");
    let lost: u64 = lossy.links.iter().map(|l| l.packets_lost).sum();
    let sent: u64 = lossy.links.iter().map(|l| l.packets_sent).sum();
    assert!(
        (0.04..0.06).contains(&(lost as f64 / sent as f64)),
        "Bernoulli p = 0.05: lost {lost} of {sent}"
    );
}

#[test]
fn with_delays_ida_pbc_degrades_near_consensus_but_stays_stable() {
    let delayed = run("paper-s3-delay-ida");
    let plain = run("paper-s1-ida-two-arms");
    let e = delayed.edges[0].error_final_m;
    assert!(
        e > 10.0 * plain.edges[0].error_final_m,
        "delays should slow IDA-PBC near consensus: {e}"
    );
    assert!(e < 0.1, "but it stays bounded: {e}");
    assert!(delayed
        .agents
        .iter()
        .all(|a| a.max_abs_tau.iter().all(|t| t.is_finite() && *t < 100.0)));
}

#[test]
fn panda_and_elisa3_reach_consensus_with_both_methods() {
    let s = scenario::load(&path("paper-e2-leaderless")).unwrap();
    for method in ["r-pbc", "ida-pbc"] {
        let sc = scenario::validate::with_method(s.clone(), method).unwrap();
        let sum = sim::run(&sc, &SimOptions::default(), &mut []).unwrap();
        assert!(
            sum.edges[0].t_below_1cm_s.is_some(),
            "{method}: {:?}",
            sum.edges[0]
        );
        // The flange height is held near 0.4 m by V_s / V_p while x, y reach consensus.
        let model = coop_hal::franka::emulator::panda_model().unwrap();
        let q = coop_agents::Vector::<7>::from_column_slice(&sum.agents[0].q_final);
        let height = model.flange_position(&q).z;
        assert!(
            (height - 0.4).abs() < 0.02,
            "{method}: flange height {height}"
        );
        assert!(sum.agents[0].singular_steps == 0);
        let (panda, elisa) = (sum.agents[0].path_length_m, sum.agents[1].path_length_m);
        match method {
            // "both systems have an approximately equal part in reaching consensus"
            "r-pbc" => assert!(
                (panda / elisa - 1.0).abs() < 0.25,
                "r-PBC paths {panda} / {elisa}"
            ),
            // "the driving robot is compensating for the slow convergence rate of the manipulator"
            _ => assert!(elisa > 1.3 * panda, "IDA-PBC paths {panda} / {elisa}"),
        }
    }
}
