//! `coop netem`: the network between the agents. It reads every directed link's tx service,
//! passes each packet through that link's `coop_network::Link` (the simulator's links: same
//! models, same seeds, from `sim::links`), and publishes each packet at its due time on the
//! receiver's rx service.
//!
//! Lock-step: at tick k it offers the packets sent at step k-1, then releases those due at step k.
//!
//! Real time: it sleeps until a packet arrives (every agent rings the emulator's wake-up after
//! each send) or the earliest release instant of any packet in flight, whichever is first
//! (`ppoll` on the wake-up's descriptor: nanosecond timeouts, see [`super::wait`]; at least
//! [`MIN_SLEEP_NS`] between release passes). After a ring it offers what arrived to the links
//! (at the sender's nominal send time); then it publishes every packet whose release instant
//! passed. The instant is the packet's due time moved into the window in which the agent step
//! that `coop sim` would deliver it at reads it: from a quarter period after the step before
//! to half a period before that step ([`super::release`] says why: releasing exactly at a due
//! time that falls on a step would race that step's read and cost a period). Nothing spins:
//! with nothing in flight it sleeps until the next ring (at most 100 ms, to look for the
//! launcher's stop).
//!
//! Each packet carries its trip: the agent's publish time, the emulator's read and release
//! times and the scheduled instant (ns, `CLOCK_MONOTONIC`); the reading agent adds its read
//! time (see [`super::timing`]).

use super::control::{Control, Mode};
use super::error::DeployError;
use super::release::ReleaseSchedule;
use super::timing::{self, NetemStats};
use super::wire::{Phase, WireWave, NETEM};
use coop_engine;
use coop_network::{Link, WavePacket};
use coop_rt::{MonotonicClock, RtRequest};
use coop_transport::zenoh::ArrivalSignal;
use coop_transport::{
    PacketReceiver, PacketSender, Receiver, Sender, TransportError, TransportNode, Waiter,
    ZenohPacketReceiver, ZenohPacketSender,
};

/// Longest sleep with nothing due: the stop tick also rings, this only bounds a lost ring.
const IDLE_WAIT_NS: u64 = 100_000_000;

/// Shortest sleep between two release passes (ns). A wake-up costs ~30 µs of CPU in this VM
/// (timer programming and the switch, measured with `perf` on `coop bench netem`); with 100
/// links at 1 kHz whose due times are 10 µs apart, waking for each saturated the emulator's
/// CPU and, under SCHED_FIFO, RT throttling stopped it for 50 ms at a time (release error p99
/// 30 ms). Releases due within this of each other go out in one pass, each at most this late:
/// about one wake-up latency, which they would mostly have been anyway.
const MIN_SLEEP_NS: u64 = 20_000;

/// Slots of a link's stamp ring: packets in flight beyond it lose their stamps (not the packet).
const STAMP_SLOTS: usize = 4096;

#[derive(Clone, Copy)]
struct Stamp {
    seq: u64,
    sent_ns: u64,
    in_ns: u64,
}

/// The emulator's timestamps of the packets in flight on one link, by sequence number (the
/// `Link` holds only the packet). Fixed size, allocated once.
struct Stamps {
    slots: Vec<Stamp>,
}

impl Stamps {
    fn new() -> Self {
        Self {
            slots: vec![
                Stamp {
                    seq: u64::MAX,
                    sent_ns: 0,
                    in_ns: 0
                };
                STAMP_SLOTS
            ],
        }
    }

    fn put(&mut self, seq: u64, sent_ns: u64, in_ns: u64) {
        self.slots[seq as usize % STAMP_SLOTS] = Stamp {
            seq,
            sent_ns,
            in_ns,
        };
    }

    /// (sent, in) of `seq`, zeros when its slot was reused meanwhile.
    fn get(&self, seq: u64) -> (u64, u64) {
        let s = self.slots[seq as usize % STAMP_SLOTS];
        if s.seq == seq {
            (s.sent_ns, s.in_ns)
        } else {
            (0, 0)
        }
    }
}

/// One directed link this host emulates (its receiver runs here): where its packets come from
/// (the sender's tx service on this host, or Zenoh from the sender's host: [`PacketReceiver`]),
/// the link model, and the receiver's rx service.
pub struct DirectedLink {
    pub link: Link,
    tx: Box<dyn PacketReceiver<WireWave>>,
    rx: Sender<WireWave>,
    /// The sender runs on another host: its packets enter the link when they arrive here
    /// (the network's own delay comes on top of the scenario's), and its stamps, taken on
    /// another clock, are not used.
    remote_sender: bool,
    stamps: Stamps,
    /// The sender's last sequence number and cumulative sent energy seen on tx.
    last_from_sender: Option<(u64, f64)>,
    /// Packets published on rx so far (each carries the count before it, see
    /// [`WireWave::release_seq`]).
    released: u64,
}

/// A directed link whose sender runs on this host and whose receiver on another: this host
/// only forwards its packets; the receiver's host emulates the link.
pub struct ForwardLink {
    tx: Receiver<WireWave>,
    out: ZenohPacketSender<WireWave>,
    pub forwarded: u64,
}

impl ForwardLink {
    pub fn new(tx: Receiver<WireWave>, out: ZenohPacketSender<WireWave>) -> Self {
        Self {
            tx,
            out,
            forwarded: 0,
        }
    }

    /// Waits up to `timeout` until the receiving host's emulator subscribed to this link (see
    /// [`ZenohPacketSender::wait_for_receiver`]); false if it did not.
    pub fn wait_for_receiver(&self, timeout: std::time::Duration) -> Result<bool, TransportError> {
        self.out.wait_for_receiver(timeout)
    }

    /// Sends on whatever the agent published. Stamps of this host's clock are cleared: the
    /// other host cannot compare them with its own (its statistics use only its own clock).
    fn forward(&mut self) -> Result<(), TransportError> {
        while let Some(mut w) = self.tx.try_receive()? {
            w.sent_ns = 0;
            w.netem_in_ns = 0;
            w.netem_out_ns = 0;
            w.due_ns = 0;
            w.due_k = super::wire::NO_STEP;
            self.out.send(w)?;
            self.forwarded += 1;
        }
        Ok(())
    }
}

impl DirectedLink {
    pub fn new(link: Link, tx: Receiver<WireWave>, rx: Sender<WireWave>) -> Self {
        Self::with_source(link, Box::new(tx), rx, false)
    }

    /// A link whose sender runs on another host, received over Zenoh.
    pub fn remote(link: Link, tx: ZenohPacketReceiver<WireWave>, rx: Sender<WireWave>) -> Self {
        Self::with_source(link, Box::new(tx), rx, true)
    }

    fn with_source(
        mut link: Link,
        tx: Box<dyn PacketReceiver<WireWave>>,
        rx: Sender<WireWave>,
        remote_sender: bool,
    ) -> Self {
        // The release loop allocates nothing, also when packets from another host bunch up.
        link.preallocate();
        Self {
            link,
            tx,
            rx,
            remote_sender,
            stamps: Stamps::new(),
            last_from_sender: None,
            released: 0,
        }
    }

    /// Offers a packet read from tx to the link at `t_in_s`. A jump in the sender's sequence
    /// numbers means the tx queue overflowed while this emulator was stopped: those packets
    /// count as sent and lost on the link, with the energy the sender's cumulative counter says
    /// they carried, so the ledger balances (a number that goes back is a restarted sender).
    fn offer(&mut self, w: &WireWave, t_in_s: f64) {
        let p = &w.packet;
        if let Some((last_seq, last_energy_j)) = self.last_from_sender {
            if p.seq > last_seq + 1 {
                let missing = p.seq - last_seq - 1;
                let energy_j =
                    (p.energy_sent_j - last_energy_j - self.link.packet_energy_j(p)).max(0.0);
                self.link.record_lost_before_link(missing, energy_j);
            }
        }
        self.last_from_sender = Some((p.seq, p.energy_sent_j));
        self.link.send(p, t_in_s);
    }

    /// The release of the first packet in flight (`at_ns` = [`NOTHING`] when there is none).
    fn next_release(&self, schedule: &ReleaseSchedule) -> super::release::Release {
        match self.link.peek_next() {
            Some((due_s, p)) => schedule.release(due_s, p.t_send_s),
            None => super::release::Release {
                at_ns: NOTHING,
                k: super::wire::NO_STEP,
            },
        }
    }
}

/// The emulator: the links it emulates, those it forwards to other hosts, and in real time its
/// statistics.
pub struct Emulator {
    links: Vec<DirectedLink>,
    /// `(edge, direction)` of each of `links` (direction 0: a -> b).
    ids: Vec<(usize, usize)>,
    forwards: Vec<ForwardLink>,
    /// Rung by Zenoh when a packet from another host arrives.
    arrival: Option<ArrivalSignal>,
    /// Real time: release instant of each link's first packet ([`NOTHING`]: none in flight).
    next_at: Vec<u64>,
    pub stats: NetemStats,
}

/// [`Emulator::next_at`] of a link with nothing in flight.
const NOTHING: u64 = u64::MAX;

/// Publishes `w` on a link's rx service, numbered by the link's count of released packets
/// ([`WireWave::release_seq`]); keeps the first error.
fn publish(
    rx: &Sender<WireWave>,
    released: &mut u64,
    mut w: WireWave,
    error: &mut Option<TransportError>,
) {
    w.release_seq = *released;
    *released += 1;
    if let Err(e) = rx.send(w) {
        error.get_or_insert(e);
    }
}

/// How long a lock-step emulator waits for another host's packets of a step (its marker).
const REMOTE_STEP_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);

/// How long a lock-step emulator waits for the other hosts' emulators to subscribe to its links
/// (within the launcher's 20 s for every process to be ready).
const RECEIVER_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(15);

impl Emulator {
    /// Emulates `links`, in edge order `[a -> b, b -> a]` for each edge (one host). Allocates
    /// the statistics once.
    pub fn new(links: Vec<DirectedLink>) -> Self {
        let ids = (0..links.len()).map(|i| (i / 2, i % 2)).collect();
        Self::across_hosts(links, ids, Vec::new(), None)
    }

    /// Emulates `links` (`ids[i]` = (edge, direction) of `links[i]`) and forwards `forwards`;
    /// `arrival` is rung when packets from other hosts arrive.
    pub fn across_hosts(
        links: Vec<DirectedLink>,
        ids: Vec<(usize, usize)>,
        forwards: Vec<ForwardLink>,
        arrival: Option<ArrivalSignal>,
    ) -> Self {
        Self {
            next_at: vec![NOTHING; links.len()],
            links,
            ids,
            forwards,
            arrival,
            stats: NetemStats::default(),
        }
    }

    /// Packets forwarded to other hosts, per forwarded link.
    pub fn forwarded(&self) -> Vec<u64> {
        self.forwards.iter().map(|f| f.forwarded).collect()
    }

    /// Offers what every link's source has; a link from another host is waited for until its
    /// sender closed step `k` (lock-step), at most [`REMOTE_STEP_TIMEOUT`].
    fn offer_step(&mut self, k: u64, t_s: f64) -> Result<(), DeployError> {
        for f in &mut self.forwards {
            f.forward()?;
            f.out.end_of_step(k)?;
        }
        let since = std::time::Instant::now();
        for l in &mut self.links {
            loop {
                while let Some(w) = l.tx.try_receive()? {
                    l.offer(&w, t_s);
                }
                if l.tx.step_complete(k) {
                    break;
                }
                if since.elapsed() > REMOTE_STEP_TIMEOUT {
                    return Err(DeployError::RemotePackets {
                        k,
                        secs: REMOTE_STEP_TIMEOUT.as_secs(),
                    });
                }
                match &self.arrival {
                    Some(a) => {
                        let mut pfd = libc::pollfd {
                            fd: a.raw_fd(),
                            events: libc::POLLIN,
                            revents: 0,
                        };
                        // SAFETY: one valid pollfd on our eventfd, 10 ms.
                        unsafe { libc::poll(&mut pfd, 1, 10) };
                        a.drain();
                    }
                    None => std::thread::sleep(std::time::Duration::from_millis(1)),
                }
            }
        }
        Ok(())
    }

    /// Lock-step tick k: offers the packets sent at step k-1 (at `(k-1) Ts`), then releases
    /// those due by `k Ts`.
    pub fn lockstep_tick(&mut self, k: u64, ts: f64) -> Result<(), DeployError> {
        if k > 0 {
            self.offer_step(k - 1, (k - 1) as f64 * ts)?;
        }
        let t = k as f64 * ts;
        let mut error = None;
        for l in &mut self.links {
            let DirectedLink {
                link, rx, released, ..
            } = l;
            link.deliver_due(t, |p| {
                let now = MonotonicClock::read();
                let mut w = WireWave::sent(*p, 0);
                w.netem_in_ns = now;
                w.netem_out_ns = now;
                publish(rx, released, w, &mut error);
            });
        }
        error.map_or(Ok(()), |e| Err(e.into()))
    }

    /// Lock-step, at Stop: the last step's packets were sent but are never due; count them on
    /// their links as the simulator does (sent at t = steps * Ts, then in flight).
    pub fn lockstep_finish(&mut self, steps: u64, ts: f64) -> Result<(), DeployError> {
        self.offer_step(steps, steps as f64 * ts)
    }

    /// Every link's counters, as pairs `[a -> b, b -> a]` for `edges` edges in edge order; a
    /// link another host emulates reads `None`.
    pub fn link_stats(&self, edges: usize) -> Vec<[Option<coop_network::LinkStats>; 2]> {
        let mut out = vec![[None, None]; edges];
        for (l, (e, d)) in self.links.iter().zip(&self.ids) {
            out[*e][*d] = Some(*l.link.stats());
        }
        out
    }

    /// Frames refused and dropped for a full queue on each link from another host, by
    /// (edge, direction).
    pub fn remote_rejections(&self) -> Vec<((usize, usize), u64, u64)> {
        self.links
            .iter()
            .zip(&self.ids)
            .filter(|(l, _)| l.remote_sender)
            .map(|(l, id)| (*id, l.tx.rejected(), l.tx.overflowed()))
            .collect()
    }

    /// Real time: offers every waiting packet to its link at its nominal send time and
    /// refreshes the release instant of the links that got one. RT-safe.
    pub fn take(&mut self, schedule: &ReleaseSchedule) -> Result<(), TransportError> {
        for f in &mut self.forwards {
            f.forward()?;
        }
        for (l, next) in self.links.iter_mut().zip(self.next_at.iter_mut()) {
            let mut got = false;
            while let Some(w) = l.tx.try_receive()? {
                let in_ns = MonotonicClock::read();
                if w.sent_ns != 0 {
                    self.stats
                        .agent_to_netem
                        .record(in_ns.saturating_sub(w.sent_ns));
                }
                l.stamps.put(w.packet.seq, w.sent_ns, in_ns);
                // From another host a packet enters the link when it arrives here, on this
                // host's clock: the scenario's delay comes on top of the network's.
                let t_in_s = if l.remote_sender {
                    schedule.run_time_s(in_ns).max(w.packet.t_send_s)
                } else {
                    w.packet.t_send_s
                };
                l.offer(&w, t_in_s);
                got = true;
            }
            if got {
                *next = l.next_release(schedule).at_ns;
            }
        }
        Ok(())
    }

    /// Real time: publishes every packet whose release instant is at or before `now_ns`;
    /// returns the earliest release instant still pending. Per link in due order; a link is
    /// looked at only when its cached instant passed. RT-safe.
    pub fn release_due(
        &mut self,
        schedule: &ReleaseSchedule,
        now_ns: u64,
    ) -> Result<Option<u64>, TransportError> {
        let mut error = None;
        let stats = &self.stats;
        for (l, next) in self.links.iter_mut().zip(self.next_at.iter_mut()) {
            if *next > now_ns {
                continue;
            }
            let DirectedLink {
                link,
                rx,
                stamps,
                released,
                ..
            } = l;
            while let Some((due_s, p)) = link.peek_next() {
                let r = schedule.release(due_s, p.t_send_s);
                if r.at_ns > now_ns {
                    break;
                }
                link.deliver_due(due_s, |p: &WavePacket| {
                    let (sent_ns, in_ns) = stamps.get(p.seq);
                    let out_ns = MonotonicClock::read();
                    stats.release_error.record(out_ns.saturating_sub(r.at_ns));
                    if in_ns != 0 {
                        stats.hold.record(out_ns.saturating_sub(in_ns));
                    }
                    let w = WireWave {
                        packet: *p,
                        sent_ns,
                        netem_in_ns: in_ns,
                        netem_out_ns: out_ns,
                        due_ns: r.at_ns,
                        due_k: r.k,
                        release_seq: 0,
                    };
                    publish(rx, released, w, &mut error);
                });
                if let Some(e) = error.take() {
                    return Err(e);
                }
            }
            *next = l.next_release(schedule).at_ns;
        }
        let earliest = self.next_at.iter().copied().min().unwrap_or(NOTHING);
        Ok((earliest != NOTHING).then_some(earliest))
    }

    /// Real time until `stop()` says so: after a ring, read the tx services (and ask `stop`);
    /// release what is due; sleep on `waiter` (this process's wake-up, named `service` in
    /// errors) until a ring or the next release instant, at least [`MIN_SLEEP_NS`] when
    /// packets are in flight.
    pub fn run_realtime(
        &mut self,
        schedule: &ReleaseSchedule,
        waiter: &Waiter,
        service: &str,
        mut stop: impl FnMut() -> Result<bool, DeployError>,
    ) -> Result<(), DeployError> {
        // Senders publish, then ring: a ring collected means packets to read; a wake-up on a
        // release instant alone skips reading every tx service.
        let mut rung = true;
        loop {
            if rung {
                self.take(schedule)?;
            }
            let now = MonotonicClock::read();
            let next = self.release_due(schedule, now)?;
            if (rung || super::signals::stop_requested().is_some()) && stop()? {
                // What agents published up to the stop is on its links (in flight), not lost.
                self.take(schedule)?;
                return Ok(());
            }
            let deadline = next
                .map(|n| n.max(MonotonicClock::read() + MIN_SLEEP_NS))
                .unwrap_or(NOTHING)
                .min(now + IDLE_WAIT_NS);
            let rings = coop_transport::wait_until_either(
                waiter,
                self.arrival.as_ref(),
                deadline,
                service,
            )?;
            // The idle bound also looks for a stop whose ring was lost.
            rung = rings > 0 || MonotonicClock::read() >= now + IDLE_WAIT_NS;
        }
    }
}

/// Runs the emulator until the launcher says stop; then writes the tx-hop latency to `stats`
/// (and, for `coop bench loop`, its timing report, see [`super::timing`]), and every link's
/// counters to `links` (`[[a -> b, b -> a], ...]` in edge order).
pub fn run(
    ctl: Control,
    stats: Option<std::path::PathBuf>,
    links: Option<std::path::PathBuf>,
) -> Result<(), DeployError> {
    let mut net = None;
    let mut lead_ns = 0;
    let result = run_inner(&ctl, &mut net, &mut lead_ns);
    if let Some(net) = net.as_ref() {
        let s: &Emulator = net;
        if let Some(path) = stats {
            let hop = s.stats.agent_to_netem.snapshot().summary();
            write_json(&path, "the emulator's hop latency", &hop)?;
        }
        if let Some(path) = links {
            let edges = ctl.scenario.edges.len();
            write_json(&path, "the emulator's link counters", &s.link_stats(edges))?;
        }
        if let (Some(dir), Mode::RealTime) = (timing::timing_dir(), ctl.mode) {
            timing::write_report(&dir, timing::NETEM_FILE, &s.stats.report(lead_ns))?;
        }
    }
    result
}

/// Writes `value` (`what`, for messages) as JSON to `path`.
fn write_json<T: serde::Serialize>(
    path: &std::path::Path,
    what: &str,
    value: &T,
) -> Result<(), DeployError> {
    let json = serde_json::to_vec_pretty(value).map_err(|source| DeployError::Json {
        what: what.to_string(),
        source,
    })?;
    std::fs::write(path, json).map_err(|e| DeployError::file("writing", path, e))
}

fn run_inner(
    ctl: &Control,
    slot: &mut Option<Emulator>,
    lead: &mut u64,
) -> Result<(), DeployError> {
    let sc = &ctl.scenario;
    let node = TransportNode::named(NETEM).create()?;
    let svc = &ctl.services;
    // Across hosts this emulator speaks Zenoh for the links that cross: it forwards what its
    // agents send to another host, and emulates what arrives for them.
    let here = ctl.host;
    let zenoh = match here {
        Some(h) => Some(super::hosts::emulator_node(sc, h, &ctl.run)?),
        None => None,
    };
    let arrival = match &zenoh {
        Some(_) => Some(ArrivalSignal::new()?),
        None => None,
    };
    let on_here = |agent: usize| here.is_none_or(|h| sc.agents[agent].host == h);
    let mut links = Vec::new();
    let mut ids = Vec::new();
    let mut forwards = Vec::new();
    let mut forward_keys = Vec::new();
    // Links in the simulator's order: [a -> b, b -> a] per edge.
    for (e, pair) in coop_engine::links(sc)?.into_iter().enumerate() {
        let ends = [sc.edges[e].a, sc.edges[e].b];
        for (d, link) in pair.into_iter().enumerate() {
            let (from, to) = (ends[d], ends[1 - d]);
            let (fname, tname) = (&sc.agents[from].name, &sc.agents[to].name);
            let id = (2 * e + d) as u32;
            match (on_here(from), on_here(to)) {
                (true, true) => {
                    links.push(DirectedLink::new(
                        link,
                        svc.link_tx_receiver(&node, fname, tname)?,
                        svc.link_rx_sender(&node, fname, tname)?,
                    ));
                    ids.push((e, d));
                }
                (true, false) => {
                    let z = zenoh.as_ref().expect("a host's emulator has a Zenoh node");
                    let key = super::hosts::link_key(fname, tname);
                    let out = match ctl.mode {
                        Mode::LockStep => ZenohPacketSender::reliable(z, &key, id)?,
                        Mode::RealTime => ZenohPacketSender::best_effort(z, &key, id)?,
                    };
                    forwards.push(ForwardLink::new(
                        svc.link_tx_receiver(&node, fname, tname)?,
                        out,
                    ));
                    forward_keys.push(key);
                }
                (false, true) => {
                    let z = zenoh.as_ref().expect("a host's emulator has a Zenoh node");
                    let key = super::hosts::link_key(fname, tname);
                    let rx = ZenohPacketReceiver::new(
                        z,
                        &key,
                        id,
                        super::hosts::REMOTE_QUEUE,
                        arrival.clone().expect("with a Zenoh node"),
                    )?;
                    links.push(DirectedLink::remote(
                        link,
                        rx,
                        svc.link_rx_sender(&node, fname, tname)?,
                    ));
                    ids.push((e, d));
                }
                (false, false) => {}
            }
        }
    }
    // Lock-step loses no frame: the first step's are published only once the receiving
    // emulators are known here (every link is declared first, so no two hosts wait on each other).
    if ctl.mode == Mode::LockStep {
        for (f, key) in forwards.iter().zip(&forward_keys) {
            if !f.wait_for_receiver(RECEIVER_TIMEOUT)? {
                return Err(DeployError::LinkUnheard {
                    link: key.clone(),
                    secs: RECEIVER_TIMEOUT.as_secs(),
                });
            }
        }
    }
    let net = slot.insert(Emulator::across_hosts(links, ids, forwards, arrival));
    let ts = sc.period_s;
    let port = ctl.port(&node, NETEM, sc.agents.len() as u32)?;
    port.ack(Phase::Ready, 0)?;
    match ctl.mode {
        Mode::LockStep => loop {
            match port.next_tick()? {
                (Phase::Netem, k) => {
                    net.lockstep_tick(k, ts)?;
                    port.ack(Phase::Netem, k)?;
                }
                (Phase::Stop, _) => {
                    // The last step's packets were sent but are never due: count them on their
                    // links as the simulator does (sent at t = steps * Ts, then in flight).
                    net.lockstep_finish(ctl.steps, ts)?;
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
            // SCHED_OTHER threads sleep with 50 µs of timer slack by default: the release
            // instants want the hrtimer's precision.
            let _rt = coop_rt::apply(&RtRequest {
                timer_slack_ns: Some(1),
                ..RtRequest::default()
            });
            let schedule = ReleaseSchedule::for_agents(start, ts);
            *lead = schedule.lead_ns();
            let service = ctl.services.names.wake(NETEM)?;
            // Every waiting tick is read: a resent Start (for a restarted process) must not
            // hide a Stop behind it until the next wake-up.
            net.run_realtime(&schedule, &port.waiter, &service, || {
                while let Some((phase, _)) = port.try_tick()? {
                    if phase == Phase::Stop {
                        return Ok(true);
                    }
                }
                Ok(false)
            })
        }
    }
}
