//! Two edge sides joined by the canonical one-period links: transport timing, zero before the
//! first arrival, E_ch(k) >= 0 at every sample, and the IDA-PBC variant's hold/zero rules.

use coop_agents::potentials::{Quadratic, Scaled, ScaledProfile};
use coop_agents::Vector;
use coop_network::{
    ChannelLedger, Coupling, CouplingSolve, IdaEdgeSide, Link, LinkLedger, ReconstructionKind,
    RpbcEdgeSide, Scattering, Side, WavePacket,
};
use proptest::prelude::*;

type V2 = Vector<2>;
const TS: f64 = 1e-3;

#[test]
fn one_period_link_delivers_at_the_next_step() {
    let mut link = Link::one_period(TS);
    for k in 0..1000u64 {
        let t = k as f64 * TS;
        let mut got = Vec::new();
        link.deliver_due(t, |p| got.push(p.seq));
        if k == 0 {
            assert!(got.is_empty());
        } else {
            assert_eq!(got, vec![k - 1], "at step {k}");
        }
        let p = WavePacket::new(coop_network::PayloadKind::Wave, 0, 0, k, t, &[1.0], 0.0);
        link.send(&p, t);
    }
}

/// Run a two-sided edge for `steps` with the outputs given by `r_of(k, side)`; returns the
/// ledger and both sides.
fn run_pair<P: CouplingSolve<2> + Clone>(
    coupling: P,
    b: V2,
    z_star: V2,
    kind: ReconstructionKind,
    steps: u64,
    r_of: impl Fn(u64, Side) -> V2,
    mut each: impl FnMut(u64, &coop_network::EdgeStep<2>, &coop_network::EdgeStep<2>, &ChannelLedger),
) -> (
    RpbcEdgeSide<2, P>,
    RpbcEdgeSide<2, P>,
    Link,
    Link,
    ChannelLedger,
) {
    let st = Scattering::new(b).unwrap();
    let lambda = 1.0;
    let mut i = RpbcEdgeSide::new(
        Side::I,
        1,
        7,
        st,
        coupling.clone(),
        Side::I.r_star(lambda, &z_star),
        TS,
        kind,
    )
    .unwrap();
    let mut j = RpbcEdgeSide::new(
        Side::J,
        2,
        7,
        st,
        coupling,
        Side::J.r_star(lambda, &z_star),
        TS,
        kind,
    )
    .unwrap();
    let (mut ij, mut ji) = (Link::one_period(TS), Link::one_period(TS));
    let mut ledger = ChannelLedger::new();
    for k in 0..steps {
        let t = k as f64 * TS;
        ij.deliver_due(t, |p| j.receive(p));
        ji.deliver_due(t, |p| i.receive(p));
        let si = i.step(k, t, &r_of(k, Side::I));
        let sj = j.step(k, t, &r_of(k, Side::J));
        ij.send(&si.packet.unwrap(), t);
        ji.send(&sj.packet.unwrap(), t);
        ledger.record(TS, si.power_in_w);
        ledger.record(TS, sj.power_in_w);
        each(k, &si, &sj, &ledger);
    }
    (i, j, ij, ji, ledger)
}

#[test]
fn received_wave_is_zero_before_the_first_arrival_and_timing_is_one_period() {
    let gain = V2::new(6.0, 6.0);
    let mut outs_i = Vec::new();
    run_pair(
        Quadratic::new(gain),
        gain,
        V2::zeros(),
        ReconstructionKind::ZeroFill,
        5,
        |k, side| match side {
            Side::I => V2::new(0.1 * (k + 1) as f64, 0.0),
            Side::J => V2::new(-0.2, 0.3),
        },
        |k, si, sj, _| {
            if k == 0 {
                assert_eq!(si.s_hat_in, V2::zeros());
                assert_eq!(sj.s_hat_in, V2::zeros());
                assert!(!si.fresh && !sj.fresh);
            } else {
                // j uses exactly what i sent one step earlier.
                assert!(sj.fresh);
                assert_eq!(sj.s_hat_in, outs_i[k as usize - 1]);
            }
            outs_i.push(si.s_out);
        },
    );
}

/// Matched impedance, consensus offsets: the steady state of two constant outputs satisfies
/// r_j - r_i = lambda z*_ij (docs/algorithms.md 1.5) with tau -> 0 on both sides.
#[test]
fn steady_state_reproduces_the_formation_offset() {
    let gain = V2::new(6.0, 2.0);
    let z_star = V2::new(0.3, -0.2);
    let r_i = V2::new(0.1, 0.4);
    let r_j = r_i + z_star; // lambda = 1
    let (_, _, _, _, ledger) = run_pair(
        Quadratic::new(gain),
        gain,
        z_star,
        ReconstructionKind::EnergyBudget,
        50,
        |_, side| if side == Side::I { r_i } else { r_j },
        |k, si, sj, _| {
            if k > 5 {
                assert!(si.tau.amax() < 1e-12, "{}", si.tau);
                assert!(sj.tau.amax() < 1e-12);
            }
        },
    );
    assert!(ledger.min_energy_j() >= -1e-12);
}

fn v2(lim: f64) -> impl Strategy<Value = V2> {
    (-lim..lim, -lim..lim).prop_map(|(a, b)| V2::new(a, b))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// E_ch(k) >= 0 at every sample under the one-period link, for random smooth outputs,
    /// impedances (matched or not), offsets and both couplings; and the link ledger agrees.
    #[test]
    fn channel_energy_never_negative_one_period(
        b in (0.2..20.0f64, 0.2..20.0f64), gain in (0.5..10.0f64, 0.5..10.0f64), z_star in v2(1.0),
        amp in v2(2.0), freq in (0.5..20.0f64, 0.5..20.0f64), scaled in any::<bool>(),
        kind in prop_oneof![Just(ReconstructionKind::ZeroFill), Just(ReconstructionKind::EnergyBudget), Just(ReconstructionKind::Wvm)],
    ) {
        let coupling = if scaled {
            Coupling::Scaled(Scaled { gain: gain.0, profile: ScaledProfile::new(0.05, 0.5).unwrap() })
        } else {
            Coupling::Quadratic(Quadratic::new(V2::new(gain.0, gain.1)))
        };
        let r_of = |k: u64, side: Side| {
            let t = k as f64 * TS;
            let phase = if side == Side::I { 0.0 } else { 1.3 };
            V2::new(amp.x * (freq.0 * t + phase).sin(), amp.y * (freq.1 * t - phase).cos())
        };
        let mut min_seen = 0.0f64;
        let (i, j, ij, ji, ledger) = run_pair(coupling, V2::new(b.0, b.1), z_star, kind, 400, r_of,
            |_, si, sj, l| {
                min_seen = min_seen.min(l.energy_j());
                // Each port's power equals -tau^T r_virtual.
                for s in [si, sj] {
                    let port = -s.tau.dot(&s.r_virtual);
                    assert!((s.power_in_w - port).abs() <= 1e-9 * (1.0 + s.s_out.norm_squared()));
                }
            });
        prop_assert!(min_seen >= -1e-12, "E_ch went to {min_seen}");
        prop_assert!(ledger.min_energy_j() >= -1e-12);
        // Without loss, E_ch = energy in flight (one packet per direction) + held back.
        let to_j = LinkLedger::from_parts("i", "j", ij.stats(), &i.counters(), &j.counters());
        let to_i = LinkLedger::from_parts("j", "i", ji.stats(), &j.counters(), &i.counters());
        prop_assert!(to_j.stored_j() >= -1e-12 && to_i.stored_j() >= -1e-12);
        let stored = to_j.stored_j() + to_i.stored_j();
        prop_assert!((stored - ledger.energy_j()).abs() <= 1e-9 * (1.0 + stored.abs()), "{stored} vs {}", ledger.energy_j());
        prop_assert_eq!(to_j.packets_sent, 400);
        prop_assert_eq!(to_j.packets_lost, 0);
    }
}

#[test]
fn ida_edge_zero_before_first_arrival_then_holds_on_loss() {
    let gain = V2::new(6.0, 6.0);
    let z_star = V2::new(0.5, 0.0);
    let mut i = IdaEdgeSide::new(Side::I, 1, 3, Quadratic::new(gain), &z_star).unwrap();
    let mut j = IdaEdgeSide::new(Side::J, 2, 3, Quadratic::new(gain), &z_star).unwrap();
    let z_i = V2::new(0.0, 0.0);
    let z_j = V2::new(1.0, 1.0);
    let si = i.step(0, 0.0, &z_i);
    let sj = j.step(0, 0.0, &z_j);
    assert_eq!(si.force, V2::zeros());
    assert_eq!(sj.force, V2::zeros());
    j.receive(&si.packet);
    i.receive(&sj.packet);
    let si1 = i.step(1, TS, &z_i);
    let sj1 = j.step(1, TS, &z_j);
    // force on i = -A (z_i - z_j + z*_ij); on j = -A (z_j - z_i - z*_ij): equal and opposite.
    let expect = -(z_i - z_j + z_star).component_mul(&gain);
    assert!((si1.force - expect).amax() < 1e-15);
    assert!((sj1.force + expect).amax() < 1e-15);
    // No packet at step 2 (lost): hold the last sample.
    let si2 = i.step(2, 2.0 * TS, &z_i);
    assert!(!si2.fresh);
    assert_eq!(si2.force, si1.force);
    // A stale (older) packet is ignored and counted late.
    i.receive(&sj.packet);
    let si3 = i.step(3, 3.0 * TS, &z_i);
    assert!(!si3.fresh);
    assert_eq!(i.stats().packets_late, 1);
}

#[test]
fn non_finite_output_never_reaches_the_force() {
    let gain = V2::new(6.0, 6.0);
    let st = Scattering::new(gain).unwrap();
    let mut i = RpbcEdgeSide::new(
        Side::I,
        1,
        0,
        st,
        Quadratic::new(gain),
        V2::zeros(),
        TS,
        ReconstructionKind::EnergyBudget,
    )
    .unwrap();
    let s = i.step(0, 0.0, &V2::new(f64::NAN, 0.0));
    assert_eq!(s.tau, V2::zeros());
    assert!(s.s_out.iter().all(|v| v.is_finite()));
    assert!((s.power_in_w + s.tau.dot(&s.r_virtual)).abs() < 1e-15);
    assert_eq!(i.stats().steps_nonfinite, 1);
    // The next finite step works normally.
    let s = i.step(1, TS, &V2::new(0.1, 0.0));
    assert!(s.tau.norm() > 0.0 && s.tau.iter().all(|v| v.is_finite()));
}

/// Without gaps (constant delay, no loss) reconstruction never engages: every strategy gives
/// bit-identical forces, and the energy budget never clips a fresh wave.
#[test]
fn strategies_coincide_when_nothing_is_missing() {
    use coop_network::{DelayModel, LossModel};
    let gain = V2::new(6.0, 2.0);
    let st = Scattering::new(V2::new(3.0, 5.0)).unwrap();
    let run = |kind| {
        let side = |s: Side, id| {
            RpbcEdgeSide::new(s, id, 0, st, Quadratic::new(gain), V2::zeros(), TS, kind).unwrap()
        };
        let (mut i, mut j) = (side(Side::I, 1), side(Side::J, 2));
        let mut ij = Link::new(DelayModel::constant(0.05), LossModel::None, 0, TS, 128);
        let mut ji = Link::new(DelayModel::constant(0.05), LossModel::None, 0, TS, 128);
        let mut taus = Vec::new();
        for k in 0..3000u64 {
            let t = k as f64 * TS;
            ij.deliver_due(t, |p| j.receive(p));
            ji.deliver_due(t, |p| i.receive(p));
            let si = i.step(k, t, &V2::new((2.0 * t).sin(), 0.3));
            let sj = j.step(k, t, &V2::new(0.1, (3.0 * t).cos()));
            ij.send(&si.packet.unwrap(), t);
            ji.send(&sj.packet.unwrap(), t);
            taus.push((si.tau, sj.tau));
        }
        assert_eq!(i.stats().samples_reconstructed, 50, "only the initial wait");
        taus
    };
    let reference = run(ReconstructionKind::ZeroFill);
    for kind in [
        ReconstructionKind::EnergyBudget,
        ReconstructionKind::Wvm,
        ReconstructionKind::HoldLastSample,
    ] {
        assert!(run(kind) == reference, "{kind:?} differs");
    }
}
