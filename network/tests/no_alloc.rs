//! The per-step path allocates nothing after construction: edge sides of both methods with every
//! strategy and coupling, links with every delay/loss/reorder/duplication model, the ledger and
//! the packet codec. A counting global allocator armed on this thread only.

use std::path::Path;

use coop_agents::potentials::{Quadratic, Scaled, ScaledProfile};
use coop_agents::Vector;
use coop_network::{
    ChannelLedger, Coupling, DelayConfig, DuplicateConfig, IdaEdgeSide, LinkConfig, LossConfig,
    ReceiverConfig, ReconstructionKind, ReorderConfig, RpbcEdgeSide, Scattering, Side, WavePacket,
};

#[path = "../../tests/src/counting_alloc.rs"]
mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

type V2 = Vector<2>;
const TS: f64 = 1e-3;

fn allocations_during(f: impl FnOnce()) -> u64 {
    counting_alloc::allocations_during(f).0
}

#[test]
fn per_step_path_does_not_allocate() {
    // The counter works.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 8]))) > 0);
    let link_config = LinkConfig {
        delay: DelayConfig::RandomWalk {
            t_min_s: 0.01,
            t_max_s: 0.2,
            max_rate: 2.0,
            initial_s: None,
        },
        loss: LossConfig::GilbertElliott {
            p_good_to_bad: 0.05,
            p_bad_to_good: 0.3,
            loss_good: 0.05,
            loss_bad: 0.8,
        },
        reorder: Some(ReorderConfig {
            probability: 0.1,
            max_extra_s: 0.02,
        }),
        duplicate: Some(DuplicateConfig {
            probability: 0.1,
            max_extra_s: 0.02,
        }),
        seed: 4,
        capacity: None,
    };
    let couplings = [
        Coupling::Quadratic(Quadratic::new(V2::new(6.0, 3.0))),
        Coupling::Scaled(Scaled {
            gain: 6.0,
            profile: ScaledProfile::new(0.05, 0.5).unwrap(),
        }),
    ];
    let kinds = [
        ReconstructionKind::ZeroFill,
        ReconstructionKind::EnergyBudget,
        ReconstructionKind::Wvm,
        ReconstructionKind::HoldLastSample,
    ];
    for coupling in couplings {
        for kind in kinds {
            let st = Scattering::new(V2::new(6.0, 6.0)).unwrap();
            let rx = ReceiverConfig {
                reconstruction: kind,
                delay_gain: true,
                delay_gain_max: None,
                playout_depth: 3,
                playout_delay_s: None,
            };
            let mut i = RpbcEdgeSide::new(Side::I, 1, 0, st, coupling, V2::zeros(), TS, kind)
                .unwrap()
                .with_receiver_config(&rx);
            let mut j = RpbcEdgeSide::new(Side::J, 2, 0, st, coupling, V2::zeros(), TS, kind)
                .unwrap()
                .with_receiver_config(&rx)
                .with_rate_transition(5)
                .unwrap()
                .with_playout_delay(0.1)
                .unwrap();
            let mut ij = link_config.build(TS, Path::new(".")).unwrap();
            let mut ji = link_config.build(TS, Path::new(".")).unwrap();
            let mut ledger = ChannelLedger::new();
            let mut run = |from: u64, to: u64| {
                for k in from..to {
                    let t = k as f64 * TS;
                    ij.deliver_due(t, |p| j.receive(p));
                    ji.deliver_due(t, |p| {
                        let bytes = p.encode();
                        if let Ok(p) = WavePacket::decode(&bytes) {
                            i.receive(&p)
                        }
                    });
                    let r = V2::new((3.0 * t).sin(), (2.0 * t).cos()) * 0.3;
                    let si = i.step(k, t, &r);
                    let sj = j.step(k, t, &-r);
                    ledger.record(TS, si.power_in_w);
                    ledger.record(TS, sj.power_in_w);
                    if let Some(p) = si.packet {
                        ij.send(&p, t);
                    }
                    if let Some(p) = sj.packet {
                        ji.send(&p, t);
                    }
                }
            };
            run(0, 1000); // warm-up: fills the in-flight heaps once
            let n = allocations_during(|| run(1000, 4000));
            assert_eq!(n, 0, "{coupling:?} {kind:?}: {n} allocations");
        }
    }
    // IDA-PBC edge side.
    let q = Quadratic::new(V2::new(6.0, 6.0));
    let mut i = IdaEdgeSide::new(Side::I, 1, 0, q, &V2::zeros()).unwrap();
    let mut j = IdaEdgeSide::new(Side::J, 2, 0, q, &V2::zeros()).unwrap();
    let mut ij = link_config.build(TS, Path::new(".")).unwrap();
    let mut ji = link_config.build(TS, Path::new(".")).unwrap();
    let mut run = |from: u64, to: u64| {
        for k in from..to {
            let t = k as f64 * TS;
            ij.deliver_due(t, |p| j.receive(p));
            ji.deliver_due(t, |p| i.receive(p));
            let si = i.step(k, t, &V2::new(t.sin(), 0.0));
            let sj = j.step(k, t, &V2::new(0.0, t.cos()));
            ij.send(&si.packet, t);
            ji.send(&sj.packet, t);
        }
    };
    run(0, 1000);
    assert_eq!(allocations_during(|| run(1000, 4000)), 0);
}

#[test]
fn a_preallocated_link_takes_a_burst_without_allocating() {
    // Across hosts packets arrive bunched after a stall of the network: a constant-delay link
    // then holds more than its delay's worth, up to its capacity.
    let config = LinkConfig {
        delay: DelayConfig::Constant { delay_s: 0.002 },
        loss: LossConfig::None,
        reorder: None,
        duplicate: None,
        seed: 1,
        capacity: Some(64),
    };
    let mut link = config.build(TS, Path::new(".")).unwrap();
    link.preallocate();
    let p = coop_network::WavePacket::new(
        coop_network::PayloadKind::Wave,
        0,
        0,
        0,
        0.0,
        &[0.1, -0.1],
        0.0,
    );
    let n = allocations_during(|| {
        for _ in 0..64 {
            link.send(&p, 0.0);
        }
    });
    assert_eq!(n, 0, "a burst of 64 packets allocated");
}
