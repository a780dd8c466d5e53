//! `coop netem`: the network between the agents. It reads every directed link's tx service,
//! passes each packet through that link's `coop_network::Link` (the simulator's links: same
//! models, same seeds, from `sim::links`), and publishes each packet at its due time on the
//! receiver's rx service.
//!
//! Lock-step: at tick k it offers the packets sent at step k-1, then releases those due at step k.
//! Real time: it wakes on a grid half a period before each agent step (absolute sleeps on
//! `CLOCK_MONOTONIC`), offers what was sent and releases what is due by that step.

use super::control::{Control, Mode};
use super::wire::{Phase, WireWave, NETEM};
use crate::rt::{Clock, MonotonicClock};
use crate::sim;
use crate::transport::{Receiver, Sender, TransportNode};
use coop_network::Link;

struct Netem {
    links: Vec<[Link; 2]>,
    /// tx[e][d], rx[e][d]: d = 0 is a -> b, d = 1 is b -> a (the simulator's link order).
    tx: Vec<[Receiver<WireWave>; 2]>,
    rx: Vec<[Sender<WireWave>; 2]>,
    /// Agent publish → emulator read at its next grid point (ns).
    hop_tx: crate::rt::LatencyStats,
    realtime: bool,
}

impl Netem {
    /// Offers every waiting tx packet to its link, at send time `t_send(packet)`.
    fn take(&mut self, t_send: impl Fn(&WireWave) -> f64) -> anyhow::Result<()> {
        for (e, pair) in self.tx.iter().enumerate() {
            for (d, rx) in pair.iter().enumerate() {
                while let Some(mut w) = rx.try_receive()? {
                    w.netem_in_ns = MonotonicClock::read();
                    if self.realtime {
                        self.hop_tx.record(w.netem_in_ns.saturating_sub(w.sent_ns));
                    }
                    self.links[e][d].send(&w.packet, t_send(&w));
                }
            }
        }
        Ok(())
    }

    /// Releases every packet due by `t_s`, in the simulator's order.
    fn release(&mut self, t_s: f64) -> anyhow::Result<()> {
        let mut error = None;
        for (e, links) in self.links.iter_mut().enumerate() {
            for slot in 0..2 {
                let d = 1 - slot;
                let out = &self.rx[e][d];
                links[d].deliver_due(t_s, |p| {
                    let now = MonotonicClock::read();
                    let w = WireWave {
                        packet: *p,
                        sent_ns: 0,
                        netem_in_ns: now,
                        netem_out_ns: now,
                    };
                    if let Err(err) = out.send(w) {
                        error.get_or_insert(err);
                    }
                });
            }
        }
        match error {
            Some(e) => Err(e.into()),
            None => Ok(()),
        }
    }
}

/// Runs the emulator until the launcher says stop; then writes the tx-hop latency to `stats`
/// and every link's counters to `links` (`[[a -> b, b -> a], ...]` in edge order).
pub fn run(
    ctl: Control,
    stats: Option<std::path::PathBuf>,
    links: Option<std::path::PathBuf>,
) -> anyhow::Result<()> {
    let mut net = None;
    let result = run_inner(&ctl, &mut net);
    if let (Some(path), Some(net)) = (links, net.as_ref()) {
        let s: &Netem = net;
        let all: Vec<[coop_network::LinkStats; 2]> = s
            .links
            .iter()
            .map(|pair| [*pair[0].stats(), *pair[1].stats()])
            .collect();
        std::fs::write(&path, serde_json::to_vec(&all)?)?;
    }
    if let (Some(path), Some(net)) = (stats, net.as_ref()) {
        let s: &Netem = net;
        let json = serde_json::to_string_pretty(&s.hop_tx.snapshot().summary())?;
        std::fs::write(&path, json)?;
    }
    result
}

fn run_inner(ctl: &Control, slot: &mut Option<Netem>) -> anyhow::Result<()> {
    let sc = &ctl.scenario;
    let node = TransportNode::named(NETEM).create()?;
    let svc = &ctl.services;
    let mut tx = Vec::new();
    let mut rx = Vec::new();
    for e in &sc.edges {
        let (a, b) = (&sc.agents[e.a].name, &sc.agents[e.b].name);
        tx.push([
            svc.link_tx_receiver(&node, a, b)?,
            svc.link_tx_receiver(&node, b, a)?,
        ]);
        rx.push([
            svc.link_rx_sender(&node, a, b)?,
            svc.link_rx_sender(&node, b, a)?,
        ]);
    }
    let net = slot.insert(Netem {
        links: sim::links(sc).map_err(anyhow::Error::new)?,
        tx,
        rx,
        hop_tx: crate::rt::LatencyStats::new(0),
        realtime: ctl.mode == Mode::RealTime,
    });
    let ts = sc.period_s;
    let port = ctl.port(&node, NETEM, sc.agents.len() as u32)?;
    port.ack(Phase::Ready, 0)?;
    match ctl.mode {
        Mode::LockStep => loop {
            match port.next_tick()? {
                (Phase::Netem, k) => {
                    if k > 0 {
                        let t_prev = (k - 1) as f64 * ts;
                        net.take(|_| t_prev)?;
                    }
                    net.release(k as f64 * ts)?;
                    port.ack(Phase::Netem, k)?;
                }
                (Phase::Stop, _) => {
                    // The last step's packets were sent but are never due: count them on their
                    // links as the simulator does (sent at t = steps * Ts, then in flight).
                    let t_last = ctl.steps as f64 * ts;
                    net.take(|_| t_last)?;
                    return Ok(());
                }
                _ => {}
            }
        },
        Mode::RealTime => {
            let start = loop {
                match port.next_tick()? {
                    (Phase::Start, s) => break s,
                    (Phase::Stop, _) => return Ok(()),
                    _ => {}
                }
            };
            let period_ns = (ts * 1e9).round() as u64;
            let half = period_ns / 2;
            // Release grid: half a period before each agent step, on an absolute clock sleep
            // (an event wait with a timeout woke up to ~0.5 ms late here, which pushed releases
            // past the agent's read and added a period of delay). At grid point
            // start + kT - T/2 it releases what is due by the agent's step k at start + kT.
            let mut k: u64 = 0;
            loop {
                let grid = (start + k * period_ns).saturating_sub(half);
                MonotonicClock.sleep_until(grid);
                net.take(|w| w.packet.t_send_s)?;
                net.release(k as f64 * ts)?;
                // Skip grid points that passed while this one ran late.
                let now = MonotonicClock.now();
                k = ((now + half).saturating_sub(start) / period_ns + 1).max(k + 1);
                if let Some((Phase::Stop, _)) = port.try_tick()? {
                    return Ok(());
                }
            }
        }
    }
}
