//! Energy-preserving rate transition (docs/algorithms.md 2.3, last point): a fast side (1 kHz, the
//! Panda) and a side `n` times slower (the Elisa-3 at 100 Hz for `n = 10`) on one edge, network
//! at the slower rate. Compression and expansion move exactly the energy of the waves,
//! `E_ch(k) >= 0` at every sample, and the per-link ledger agrees with the channel energy and
//! balances, for rate ratios 1, 2, 3 and 10, with and without delay and loss, and with the run
//! ending inside a block.

use coop_agents::potentials::Quadratic;
use coop_agents::Vector;
use coop_network::{
    ChannelLedger, DelayConfig, Link, LinkConfig, LinkLedger, LossConfig, ReconstructionKind,
    RpbcEdgeSide, Scattering, Side,
};
use std::path::Path;

type V2 = Vector<2>;
const TS_FAST: f64 = 1e-3;

struct Run {
    min_ech: f64,
    ech: f64,
    to_slow: LinkLedger,
    to_fast: LinkLedger,
    last_tau: V2,
    sent_fast: f64,
    fast_energy_sent: f64,
}

/// `steps` fast steps of the pair with rate ratio `n`, the links built from `config` with the
/// packet period `packet_period_s` (the engine's: the slower side's period).
fn run(
    n: u64,
    config: &LinkConfig,
    kind: ReconstructionKind,
    steps: u64,
    packet_period_s: f64,
) -> Run {
    let ts_slow = TS_FAST * n as f64;
    let gain = V2::new(6.0, 6.0);
    let st = Scattering::new(gain).unwrap();
    let q = Quadratic::new(gain);
    let mut fast = RpbcEdgeSide::new(Side::I, 1, 0, st, q, V2::zeros(), TS_FAST, kind)
        .unwrap()
        .with_rate_transition(n as u32)
        .unwrap();
    let mut slow = RpbcEdgeSide::new(Side::J, 2, 0, st, q, V2::zeros(), ts_slow, kind).unwrap();
    assert_eq!(fast.network_period_s(), slow.network_period_s());
    let build = |seed: u64| {
        let c = LinkConfig {
            seed,
            ..config.clone()
        };
        c.build(TS_FAST, Path::new("."))
            .unwrap()
            .with_packet_period(packet_period_s)
    };
    let (mut to_slow, mut to_fast): (Link, Link) = (build(1), build(2));
    let mut ledger = ChannelLedger::new();
    let mut sent_fast = 0.0;
    let mut last_tau = V2::zeros();
    for k in 0..steps {
        let t = k as f64 * TS_FAST;
        to_fast.deliver_due(t, |p| fast.receive(p));
        // A moving fast agent approaching a fixed slow one.
        let r_fast = V2::new(
            0.3 * (-(t / 2.0)).exp() * (3.0 * t).cos(),
            0.2 * (5.0 * t).sin() * (-t).exp(),
        );
        let s = fast.step(k, t, &r_fast);
        sent_fast += 0.5 * TS_FAST * s.s_out.norm_squared();
        let mut energy_j = s.energy_in_j;
        if let Some(p) = s.packet {
            assert_eq!(k % n, n - 1);
            to_slow.send(&p, t);
        }
        if k % n == 0 {
            to_slow.deliver_due(t, |p| slow.receive(p));
            let s = slow.step(k / n, t, &V2::zeros());
            energy_j += s.energy_in_j;
            to_fast.send(&s.packet.unwrap(), t);
            last_tau = s.tau;
        }
        ledger.add(energy_j);
        assert!(
            ledger.energy_j() >= -1e-12,
            "n = {n} {kind:?} step {k}: E_ch = {}",
            ledger.energy_j()
        );
    }
    Run {
        min_ech: ledger.min_energy_j(),
        ech: ledger.energy_j(),
        to_slow: LinkLedger::from_parts(
            "fast",
            "slow",
            to_slow.stats(),
            &fast.counters(),
            &slow.counters(),
        ),
        to_fast: LinkLedger::from_parts(
            "slow",
            "fast",
            to_fast.stats(),
            &slow.counters(),
            &fast.counters(),
        ),
        last_tau,
        sent_fast,
        fast_energy_sent: fast.counters().energy_emitted_j,
    }
}

fn networks() -> Vec<(&'static str, LinkConfig)> {
    vec![
        ("one period", LinkConfig::default()),
        (
            "50 ms delay",
            LinkConfig {
                delay: DelayConfig::Constant { delay_s: 0.05 },
                ..Default::default()
            },
        ),
        (
            "random-walk delay and 20 % loss",
            LinkConfig {
                delay: DelayConfig::RandomWalk {
                    t_min_s: 0.02,
                    t_max_s: 0.1,
                    max_rate: 0.5,
                    initial_s: None,
                },
                loss: LossConfig::Bernoulli { p: 0.2 },
                ..Default::default()
            },
        ),
    ]
}

#[test]
fn every_rate_ratio_creates_no_energy_and_the_ledger_agrees_with_the_channel() {
    for n in [1u64, 2, 3, 10] {
        for (name, config) in networks() {
            for kind in [
                ReconstructionKind::EnergyBudget,
                ReconstructionKind::ZeroFill,
            ] {
                // 20 s plus a few steps: the run ends inside a block for n > 1.
                let steps = 20_000 + n / 2 + 1;
                let r = run(n, &config, kind, steps, TS_FAST * n as f64);
                let what = format!("n = {n}, {name}, {kind:?}");
                assert!(r.min_ech >= -1e-12, "{what}: min E_ch {}", r.min_ech);
                // The port emits exactly the fast side's waves.
                assert!((r.fast_energy_sent - r.sent_fast).abs() <= 1e-12 * r.sent_fast);
                for l in [&r.to_slow, &r.to_fast] {
                    assert!(l.stored_j() >= -1e-12, "{what}: E_out > E_in: {l:?}");
                    assert_eq!(l.packets_unaccounted, 0, "{what}: {l:?}");
                    assert!(
                        l.energy_unaccounted_j.abs() <= 1e-12 * (1.0 + l.energy_in_j),
                        "{what}: {l:?}"
                    );
                    assert!(l.energy_in_transit_j >= -1e-12, "{what}: {l:?}");
                }
                let stored = r.to_slow.stored_j() + r.to_fast.stored_j();
                assert!(
                    (stored - r.ech).abs() <= 1e-12 * (1.0 + r.ech),
                    "{what}: ledger {stored} vs E_ch {}",
                    r.ech
                );
                if kind == ReconstructionKind::EnergyBudget && name == "one period" {
                    // The pair still cooperates: the force dies out as the fast agent settles.
                    assert!(r.last_tau.norm() < 1e-3, "{what}: {}", r.last_tau);
                }
            }
        }
    }
}

/// The bug of issue 12: packets of a rate-transition link charged with the control period
/// instead of the network period. The ledger's energy identity catches it.
#[test]
fn charging_packets_with_the_control_period_is_caught_by_the_ledger() {
    let r = run(
        10,
        &LinkConfig::default(),
        ReconstructionKind::EnergyBudget,
        2_000,
        TS_FAST,
    );
    // The link saw a tenth of the energy the fast side packed: 90 % of it unaccounted.
    let l = &r.to_slow;
    assert!(
        l.energy_unaccounted_j > 0.85 * l.energy_in_j
            && l.energy_unaccounted_j < 0.9 * l.energy_in_j,
        "{l:?}"
    );
}
