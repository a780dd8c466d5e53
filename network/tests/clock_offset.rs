//! Hosts' clocks are not synchronised (docs/architecture.md 4.6): a packet's send stamp is
//! the sender's clock, its arrival the receiver's. The delay-dependent gain uses only
//! differences of one clock (send intervals over receive intervals), so a constant offset of
//! seconds between the clocks changes nothing, and a drift of 100 ppm changes the slope by
//! 1e-4 only, which the gain's cap of 1 (the passive default) absorbs while the delay is
//! steady or growing. Checked on a delay that varies in time, as the paper's scenarios do.

use coop_network::DelayGain;

/// Receive times (s) of packets sent every `ts` on a delay T(t) = 0.3 + 0.2 sin(0.5 t).
fn trace(n: usize, ts: f64) -> Vec<(f64, f64)> {
    (0..n)
        .map(|k| {
            let t = k as f64 * ts;
            (t, t + 0.3 + 0.2 * (0.5 * t).sin())
        })
        .collect()
}

fn gains(samples: &[(f64, f64)], sender_clock: impl Fn(f64) -> f64, cap: f64) -> Vec<f64> {
    let mut g = DelayGain::new(cap);
    samples
        .iter()
        .map(|&(t_send, t_recv)| g.update(sender_clock(t_send), t_recv))
        .collect()
}

#[test]
fn a_constant_offset_between_the_hosts_clocks_changes_no_gain() {
    let s = trace(20_000, 0.001);
    for cap in [1.0, 2.0] {
        let base = gains(&s, |t| t, cap);
        for offset in [-7.5, 3.0, 1234.0] {
            let shifted = gains(&s, |t| t + offset, cap);
            for (k, (a, b)) in base.iter().zip(&shifted).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-9,
                    "cap {cap}, offset {offset} s, packet {k}: gain {b} instead of {a}"
                );
            }
        }
    }
}

#[test]
fn a_drift_of_100_ppm_moves_the_gain_by_at_most_its_size() {
    let s = trace(20_000, 0.001);
    let base = gains(&s, |t| t, 1.0);
    // The sender's clock runs 100 ppm fast and 5 s ahead.
    let drifted = gains(&s, |t| 5.0 + t * (1.0 + 1e-4), 1.0);
    let mut same = 0;
    for (a, b) in base.iter().zip(&drifted) {
        // f = sqrt(slope): a relative slope error of 1e-4 is at most 0.5e-4 in f (plus rounding).
        assert!((a - b).abs() <= 0.5e-4 * a.max(*b) + 1e-9, "{a} vs {b}");
        assert!(*b <= 1.0, "the passive cap was exceeded: {b}");
        if a == b {
            same += 1;
        }
    }
    // While the delay does not shrink the gain is capped at 1 either way: equal to the bit.
    assert!(
        same > base.len() / 3,
        "only {same} of {} gains equal",
        base.len()
    );
}
