//! Fuzz the packet decoder: any bytes either fail with a reason or give a valid packet that
//! round-trips, and a decoded packet fed to an r-PBC edge side never yields a non-finite force
//! or wave.
#![no_main]

use coop_agents::potentials::Quadratic;
use coop_agents::Vector;
use coop_network::{ReconstructionKind, RpbcEdgeSide, Scattering, Side, WavePacket};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(packet) = WavePacket::decode(data) else {
        return;
    };
    assert!(packet.validate().is_ok());
    assert_eq!(WavePacket::decode(&packet.encode()), Ok(packet));
    let gain = Vector::<2>::new(6.0, 6.0);
    let st = Scattering::new(gain).unwrap();
    for kind in [ReconstructionKind::EnergyBudget, ReconstructionKind::Wvm] {
        let mut side = RpbcEdgeSide::new(Side::I, 1, packet.edge, st, Quadratic::new(gain), Vector::zeros(), 1e-3, kind)
            .unwrap();
        side.receive(&packet);
        for k in 0..3 {
            let out = side.step(k, k as f64 * 1e-3, &Vector::<2>::new(0.1, -0.1));
            assert!(out.tau.iter().chain(out.s_out.iter()).all(|v| v.is_finite()));
            assert!(out.power_in_w.is_finite());
        }
    }
});
