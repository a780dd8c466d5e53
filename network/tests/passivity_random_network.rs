//! Channel passivity under arbitrary delay (including dT/dt > 1), loss (Bernoulli and
//! Gilbert–Elliott), reordering and duplication (docs/algorithms.md 1.3, 2.2-2.4, 8):
//! * zero fill and the energy budget never deliver more energy than was sent, on every link and
//!   at every sample, for arbitrary incoming waves;
//! * the same holds for E_ch(k) of a full two-sided r-PBC edge;
//! * hold-last-sample violates it, and the check catches that.

use coop_agents::potentials::Quadratic;
use coop_agents::Vector;
use coop_network::{
    ChannelLedger, DelayConfig, DuplicateConfig, Link, LinkConfig, LinkLedger, LossConfig,
    PayloadKind, ReconstructionKind, ReorderConfig, RpbcEdgeSide, Scattering, Side, WavePacket,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

type V2 = Vector<2>;
const TS: f64 = 0.01;

fn delay_config() -> impl Strategy<Value = DelayConfig> {
    prop_oneof![
        Just(DelayConfig::OnePeriod),
        (0.0..0.2f64).prop_map(|delay_s| DelayConfig::Constant { delay_s }),
        (0.0..0.1f64, 0.0..0.4f64, 0.0..3.0f64).prop_map(|(t_min_s, span, max_rate)| {
            DelayConfig::RandomWalk {
                t_min_s,
                t_max_s: t_min_s + span,
                max_rate,
                initial_s: None,
            }
        }),
    ]
}

fn loss_config() -> impl Strategy<Value = LossConfig> {
    prop_oneof![
        Just(LossConfig::None),
        (0.0..0.95f64).prop_map(|p| LossConfig::Bernoulli { p }),
        (0.0..0.5f64, 0.05..1.0f64, 0.0..0.2f64, 0.3..1.0f64).prop_map(|(a, b, g, l)| {
            LossConfig::GilbertElliott {
                p_good_to_bad: a,
                p_bad_to_good: b,
                loss_good: g,
                loss_bad: l,
            }
        }),
    ]
}

fn link_config() -> impl Strategy<Value = LinkConfig> {
    (
        delay_config(),
        loss_config(),
        proptest::option::of((0.0..0.5f64, 0.0..0.1f64)),
        proptest::option::of((0.0..0.5f64, 0.0..0.1f64)),
        any::<u64>(),
    )
        .prop_map(|(delay, loss, reorder, duplicate, seed)| LinkConfig {
            delay,
            loss,
            reorder: reorder.map(|(probability, max_extra_s)| ReorderConfig {
                probability,
                max_extra_s,
            }),
            duplicate: duplicate.map(|(probability, max_extra_s)| DuplicateConfig {
                probability,
                max_extra_s,
            }),
            seed,
            capacity: None,
        })
}

/// Packet intake: 0 newest wins (2.1), 1..=3 a playout buffer of that depth, 4 a fixed
/// playout delay of 0.15 s.
fn with_intake(side: RpbcEdgeSide<2, Quadratic<2>>, playout: u32) -> RpbcEdgeSide<2, Quadratic<2>> {
    if playout == 4 {
        side.with_playout_delay(0.15).unwrap()
    } else {
        side.with_playout_depth(playout).unwrap()
    }
}

fn receiver(kind: ReconstructionKind, gain: bool, playout: u32) -> RpbcEdgeSide<2, Quadratic<2>> {
    let q = Quadratic::new(V2::new(6.0, 6.0));
    let st = Scattering::new(V2::new(6.0, 6.0)).unwrap();
    let side = RpbcEdgeSide::new(Side::J, 2, 0, st, q, V2::zeros(), TS, kind).unwrap();
    let side = with_intake(side, playout);
    if gain {
        // A gain above 1 can amplify a fresh wave: only the energy budget clamps that.
        let cap = if kind == ReconstructionKind::EnergyBudget {
            4.0
        } else {
            1.0
        };
        side.with_delay_gain(coop_network::DelayGain::new(cap))
    } else {
        side
    }
}

/// Drive one link with arbitrary waves into one receiver; returns the smallest
/// `E_sent(so far) - E_used` seen (>= 0 means passive).
fn one_way_margin(
    config: &LinkConfig,
    kind: ReconstructionKind,
    gain: bool,
    wave_seed: u64,
    scale: f64,
    steps: u64,
    playout: u32,
) -> f64 {
    let mut link = config.build(TS, Path::new(".")).unwrap();
    let mut rx = receiver(kind, gain, playout);
    let mut rng = ChaCha8Rng::seed_from_u64(wave_seed);
    let mut sent_j = 0.0;
    let mut margin = f64::INFINITY;
    let r_i = V2::new(0.1, -0.2);
    for k in 0..steps {
        let t = k as f64 * TS;
        link.deliver_due(t, |p| rx.receive(p));
        rx.step(k, t, &r_i);
        margin = margin.min(sent_j - rx.stats().energy_used_j);
        let s = [
            scale * (2.0 * rng.random::<f64>() - 1.0),
            scale * (2.0 * rng.random::<f64>() - 1.0),
        ];
        sent_j += 0.5 * TS * (s[0] * s[0] + s[1] * s[1]);
        link.send(
            &WavePacket::new(PayloadKind::Wave, 1, 0, k, t, &s, sent_j),
            t,
        );
    }
    // The link's own books balance: sent = lost + delivered + in transit.
    let st = link.stats();
    assert!((st.energy_sent_j - sent_j).abs() <= 1e-9 * (1.0 + sent_j));
    assert!(st.energy_in_transit_j() >= -1e-9 * (1.0 + sent_j));
    margin
}

/// A full two-sided r-PBC edge under the given links; returns min_k E_ch(k) and checks both
/// link ledgers (energy out <= energy in) at the end.
#[allow(clippy::too_many_arguments)]
fn two_sided_min_ech(
    ij: &LinkConfig,
    ji: &LinkConfig,
    kind: ReconstructionKind,
    b: V2,
    gain: V2,
    amp: f64,
    seed: u64,
    steps: u64,
    playout: u32,
) -> (f64, f64, LinkLedger, LinkLedger) {
    let st = Scattering::new(b).unwrap();
    let q = Quadratic::new(gain);
    let side = |s: Side, id| {
        with_intake(
            RpbcEdgeSide::new(s, id, 0, st, q, V2::zeros(), TS, kind).unwrap(),
            playout,
        )
    };
    let (mut i, mut j) = (side(Side::I, 1), side(Side::J, 2));
    let mut l_ij = ij.build(TS, Path::new(".")).unwrap();
    let mut l_ji = ji.build(TS, Path::new(".")).unwrap();
    let mut ledger = ChannelLedger::new();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut r_i, mut r_j) = (V2::zeros(), V2::zeros());
    for k in 0..steps {
        let t = k as f64 * TS;
        l_ij.deliver_due(t, |p| j.receive(p));
        l_ji.deliver_due(t, |p| i.receive(p));
        // Random-walk outputs: arbitrary, but bounded in rate like a real r.
        for r in [&mut r_i, &mut r_j] {
            *r += V2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * amp;
        }
        let si = i.step(k, t, &r_i);
        let sj = j.step(k, t, &r_j);
        ledger.add(si.energy_in_j);
        ledger.add(sj.energy_in_j);
        l_ij.send(&si.packet.unwrap(), t);
        l_ji.send(&sj.packet.unwrap(), t);
    }
    (
        ledger.min_energy_j(),
        ledger.energy_j(),
        LinkLedger::from_parts("i", "j", l_ij.stats(), &i.counters(), &j.counters()),
        LinkLedger::from_parts("j", "i", l_ji.stats(), &j.counters(), &i.counters()),
    )
}

fn passive_kind() -> impl Strategy<Value = ReconstructionKind> {
    prop_oneof![
        Just(ReconstructionKind::ZeroFill),
        Just(ReconstructionKind::EnergyBudget)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60_000))]

    #[test]
    fn zero_fill_and_energy_budget_never_deliver_more_than_sent(
        config in link_config(), kind in passive_kind(), gain in any::<bool>(),
        wave_seed in any::<u64>(), scale in 0.01..100.0f64, playout in 0u32..5,
    ) {
        let margin = one_way_margin(&config, kind, gain, wave_seed, scale, 80, playout);
        prop_assert!(margin >= -1e-12 * (1.0 + scale * scale), "{kind:?}: E_used exceeded E_sent by {}", -margin);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40_000))]

    #[test]
    fn two_sided_channel_energy_never_negative(
        ij in link_config(), ji in link_config(), kind in passive_kind(),
        b in (0.2..20.0f64, 0.2..20.0f64), gain in (0.5..10.0f64, 0.5..10.0f64),
        amp in 0.001..0.5f64, seed in any::<u64>(), playout in 0u32..5,
    ) {
        let (min_ech, ech, to_j, to_i) = two_sided_min_ech(&ij, &ji, kind, V2::new(b.0, b.1), V2::new(gain.0, gain.1), amp, seed, 60, playout);
        prop_assert!(min_ech >= -1e-12, "{kind:?}: E_ch reached {min_ech}");
        prop_assert!(to_j.stored_j() >= -1e-12 && to_i.stored_j() >= -1e-12);
        // The ledger balances under every delay, loss, reordering and duplication, and agrees
        // with the channel energy.
        let stored = to_j.stored_j() + to_i.stored_j();
        prop_assert!((stored - ech).abs() <= 1e-12 * (1.0 + ech.abs()), "ledger {stored} vs E_ch {ech}");
        for l in [&to_j, &to_i] {
            prop_assert_eq!(l.packets_unaccounted, 0, "{:?}", l);
            prop_assert!(l.energy_unaccounted_j.abs() <= 1e-12 * (1.0 + l.energy_in_j), "{:?}", l);
        }
    }
}

/// A second counterexample, with matched impedance (b = A, no reflection: the case WVM's
/// per-sample argument covers) and no loss at all, only slight reordering: a held sample is paid
/// for by an outgoing wave the other side also consumes, and the skipped packet's energy is
/// never used, so E_ch goes negative.
#[test]
fn wvm_matched_without_loss_can_create_energy() {
    let ij = LinkConfig {
        reorder: Some(ReorderConfig {
            probability: 0.027722520886993864,
            max_extra_s: 0.008999038655128144,
        }),
        seed: 6485739695183214776,
        ..Default::default()
    };
    let ji = LinkConfig::default();
    let g = V2::new(0.5, 0.5);
    let run = |kind| two_sided_min_ech(&ij, &ji, kind, g, g, 0.001, 14345737967928163221, 60, 0).0;
    let wvm = run(ReconstructionKind::Wvm);
    assert!(wvm < -1e-10, "WVM min E_ch {wvm}");
    assert!(run(ReconstructionKind::EnergyBudget) >= -1e-12);
    assert!(run(ReconstructionKind::ZeroFill) >= -1e-12);
}

/// A counterexample found by proptest: with mismatched impedance (b != A) the authors' WVM lets
/// E_ch go negative (the caveat of docs/algorithms.md 2.3), while the energy budget on the same run
/// does not.
#[test]
fn wvm_with_mismatched_impedance_can_create_energy() {
    let ge = |loss_good: f64, seed: u64| LinkConfig {
        loss: LossConfig::GilbertElliott {
            p_good_to_bad: 0.0,
            p_bad_to_good: 0.05,
            loss_good,
            loss_bad: 0.3,
        },
        seed,
        ..Default::default()
    };
    let ij = ge(0.0, 0);
    let ji = ge(0.1979376014727256, 3417538247950360374);
    let b = V2::new(5.977408853993592, 0.2);
    let gain = V2::new(5.548934471547891, 0.5);
    let run =
        |kind| two_sided_min_ech(&ij, &ji, kind, b, gain, 0.001, 16530236864489811427, 60, 0).0;
    let wvm = run(ReconstructionKind::Wvm);
    assert!(wvm < -1e-9, "WVM min E_ch {wvm}");
    assert!(run(ReconstructionKind::EnergyBudget) >= -1e-12);
    assert!(run(ReconstructionKind::ZeroFill) >= -1e-12);
}

/// Hold-last-sample releases energy that was never sent, and the same check flags it: the
/// check is not vacuous.
#[test]
fn hold_last_sample_is_caught_by_the_check() {
    // One way: big waves get through, small ones are lost; holding the big one overdraws.
    let lossy = LinkConfig {
        loss: LossConfig::Bernoulli { p: 0.9 },
        seed: 5,
        ..Default::default()
    };
    let mut worst = f64::INFINITY;
    for wave_seed in 0..20 {
        worst = worst.min(one_way_margin(
            &lossy,
            ReconstructionKind::HoldLastSample,
            false,
            wave_seed,
            1.0,
            300,
            0,
        ));
    }
    assert!(worst < -1e-3, "HLS should overdraw, margin {worst}");
    // The passive strategies on exactly the same runs do not.
    for kind in [
        ReconstructionKind::ZeroFill,
        ReconstructionKind::EnergyBudget,
    ] {
        for wave_seed in 0..20 {
            assert!(one_way_margin(&lossy, kind, false, wave_seed, 1.0, 300, 0) >= -1e-12);
        }
    }
    // Two-sided (App. A.3 case): short delay, 90 % one-way loss -> E_ch < 0 under HLS.
    let clean = LinkConfig {
        delay: DelayConfig::Constant { delay_s: 0.02 },
        ..Default::default()
    };
    let lossy = LinkConfig {
        delay: DelayConfig::Constant { delay_s: 0.02 },
        loss: LossConfig::Bernoulli { p: 0.9 },
        seed: 3,
        ..Default::default()
    };
    let g = V2::new(6.0, 6.0);
    let min_hls = (0..20)
        .map(|seed| {
            two_sided_min_ech(
                &clean,
                &lossy,
                ReconstructionKind::HoldLastSample,
                g * 0.2,
                g,
                0.3,
                seed,
                300,
                0,
            )
            .0
        })
        .fold(f64::INFINITY, f64::min);
    assert!(min_hls < -1e-6, "HLS E_ch min {min_hls}");
    let min_ebr = (0..20)
        .map(|seed| {
            two_sided_min_ech(
                &clean,
                &lossy,
                ReconstructionKind::EnergyBudget,
                g * 0.2,
                g,
                0.3,
                seed,
                300,
                0,
            )
            .0
        })
        .fold(f64::INFINITY, f64::min);
    assert!(min_ebr >= -1e-12, "EBR E_ch min {min_ebr}");
}

#[test]
fn link_is_deterministic_for_a_seed() {
    let cfg = LinkConfig {
        delay: DelayConfig::RandomWalk {
            t_min_s: 0.3,
            t_max_s: 1.0,
            max_rate: 0.5,
            initial_s: None,
        },
        loss: LossConfig::Bernoulli { p: 0.05 },
        reorder: Some(ReorderConfig {
            probability: 0.1,
            max_extra_s: 0.05,
        }),
        duplicate: Some(DuplicateConfig {
            probability: 0.1,
            max_extra_s: 0.05,
        }),
        seed: 99,
        capacity: None,
    };
    let run = || {
        let mut link: Link = cfg.build(TS, Path::new(".")).unwrap();
        let mut log = Vec::new();
        for k in 0..2000u64 {
            let t = k as f64 * TS;
            link.deliver_due(t, |p| log.push((k, p.seq)));
            link.send(
                &WavePacket::new(PayloadKind::Wave, 1, 0, k, t, &[1.0], 0.0),
                t,
            );
        }
        (log, *link.stats())
    };
    let (a, sa) = run();
    let (b, sb) = run();
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    assert!(
        sa.packets_lost > 50 && sa.packets_duplicated > 100,
        "{sa:?}"
    );
    // Reordering happened: some packet arrived after a later one.
    assert!(a.windows(2).any(|w| w[1].1 < w[0].1));
}
