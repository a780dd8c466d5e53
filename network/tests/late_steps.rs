//! Real-time order: the two ends of an edge step on a common time grid, but in wall time one end
//! can run behind the other (a late wake-up, a busy CPU). With no transport delay, the end that
//! runs behind then holds packets the other end stamped after its current step. Used at once,
//! they would release energy the discrete channel has not received yet, and the ledger over the
//! grid (what the recorder computes, docs/algorithms.md 1.3) would go negative. A packet waits
//! until the receiver's clock reaches its stamp (`coop_network::playout`), so `E_ch(k) >= 0` at
//! every grid step for any interleaving, also on a two-rate edge.

use coop_agents::potentials::Quadratic;
use coop_agents::Vector;
use coop_network::{ReconstructionKind, RpbcEdgeSide, Scattering, Side};

type V2 = Vector<2>;
const TS_FAST: f64 = 1e-3;

/// A small deterministic generator, so that each schedule is reproducible.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `steps` fast steps of an edge whose side J acts every `n` fast steps; the two sides take
/// turns in a random order with at most `max_lag` fast steps between them; every packet reaches
/// the other side the moment it is sent. Returns the smallest grid-ledger `E_ch(k)` (J) and the
/// packets each side used.
fn run(n: u64, max_lag: u64, seed: u64, kind: ReconstructionKind, steps: u64) -> (f64, u64, u64) {
    let gain = V2::new(6.0, 6.0);
    let st = Scattering::new(gain).unwrap();
    let q = Quadratic::new(gain);
    let mut i = RpbcEdgeSide::new(Side::I, 1, 0, st, q, V2::zeros(), TS_FAST, kind)
        .unwrap()
        .with_rate_transition(n as u32)
        .unwrap();
    let ts_j = TS_FAST * n as f64;
    let mut j = RpbcEdgeSide::new(Side::J, 2, 0, st, q, V2::zeros(), ts_j, kind).unwrap();
    // Energy into the channel per grid step, from each side.
    let mut energy = vec![0.0; steps as usize];
    let (mut ki, mut kj) = (0u64, 0u64); // next fast step of each side (kj a multiple of n)
    let mut rng = Lcg(seed);
    while ki < steps || kj < steps {
        let i_may = ki < steps && ki < kj + max_lag;
        let j_may = kj < steps && kj < ki + max_lag;
        let i_next = i_may && (!j_may || rng.next() < 0.5);
        if i_next {
            let t = ki as f64 * TS_FAST;
            let r = V2::new(0.3 * (3.0 * t).cos(), 0.2 * (5.0 * t).sin());
            let s = i.step(ki, t, &r);
            energy[ki as usize] += s.energy_in_j;
            if let Some(p) = s.packet {
                j.receive(&p);
            }
            ki += 1;
        } else {
            let t = kj as f64 * TS_FAST;
            let s = j.step(kj / n, t, &V2::new(-0.1, 0.05));
            energy[kj as usize] += s.energy_in_j;
            if let Some(p) = s.packet {
                i.receive(&p);
            }
            kj += n;
        }
    }
    let (mut e_ch, mut min) = (0.0f64, 0.0f64);
    for e in energy {
        e_ch += e;
        min = min.min(e_ch);
    }
    (min, i.counters().packets_used, j.counters().packets_used)
}

#[test]
fn a_side_running_behind_never_draws_energy_ahead_of_the_grid() {
    for kind in [
        ReconstructionKind::EnergyBudget,
        ReconstructionKind::ZeroFill,
    ] {
        for n in [1, 10] {
            for max_lag in [1, 3, 25] {
                for seed in 1..=8 {
                    let (min, used_i, used_j) = run(n, max_lag, seed, kind, 3000);
                    assert!(
                        min >= -1e-12,
                        "{kind:?} n = {n} lag <= {max_lag} seed {seed}: E_ch min = {min:e} J"
                    );
                    // The waves still flow: most packets are used (some are superseded).
                    let sent = 3000 / n;
                    assert!(
                        used_i * 2 > sent && used_j * 2 > sent,
                        "{used_i} {used_j} of {sent}"
                    );
                }
            }
        }
    }
}
