//! `coop bench netem`: the real-time network emulator measured on its own, in two parts.
//!
//! 1. Two hops, in the same invocation: raw iceoryx2 ping-pong between this process and an
//!    echoing peer process (publisher → subscriber → publisher → subscriber, each woken by an
//!    iceoryx2 event, as `coop bench ipc`), against coop's agent → emulator → agent path: this
//!    process publishes a wave packet the way an agent does (tx service, ringing the emulator),
//!    a `coop bench netem-peer` process runs the emulator of `coop netem` ([`Emulator`]) with
//!    one zero-delay link and releases at the exact due time (already passed: at once) onto an
//!    rx service that rings this process. Same CPUs, same scheduling, one probe in flight, in
//!    ABBA rounds (raw, coop, coop, raw) against drifts of the machine's load.
//! 2. Release error under load: `--links` directed links, each sent one packet per period at
//!    `--rate` by a sender thread here (all links at each grid point, like agents, every send
//!    ringing the emulator), with delays `--delay-ms + i/N` of a period so that the release
//!    instants spread evenly over the period (a wake-up per link, the worst case). A receiver
//!    thread drains every rx service once per period, half a period off the senders. The
//!    release error of a packet is the emulator's publish time minus its due time (both
//!    stamped in the packet, `CLOCK_MONOTONIC`).
//!
//! 3. With `--across-veth`, the same load again across two "hosts" in the same invocation: the
//!    emulator of the senders' host forwards every link over Zenoh, through a veth pair into a
//!    network namespace of its own, where the receivers' host's emulator emulates the links
//!    ([`super::netem_hosts`]), as `coop run` across hosts does. Release error and losses next
//!    to the single-host figures of part 2.
//!
//! Nothing spins: the emulator sleeps in `ppoll` until a ring or the next due time, the
//! senders and the receiver in absolute clock sleeps, the ping-pong in event waits.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use coop_network::{DelayModel, Link, LossModel, PayloadKind, WavePacket};

use coop_deploy::netem::{DirectedLink, Emulator};
use coop_deploy::release::ReleaseSchedule;
use coop_deploy::wire::WireWave;
use coop_rt::{
    self, CatchUp, LatencySnapshot, LatencyStats, LatencySummary, MachineFacts, MonotonicClock,
    PeriodicClock, RtReport, RtRequest,
};
use coop_transport::{
    ChannelBuilder, Receiver, RunId, Sender, ServiceNames, TransportNode, Waiter,
};

use super::error::BenchError;
use super::{output, table};

/// Arguments of `coop bench netem`.
#[derive(Debug, Clone, clap::Args)]
pub struct NetemArgs {
    /// Directed links under load.
    #[arg(long, default_value_t = 100)]
    pub links: usize,
    /// Packets per second on every link (Hz).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Seconds of load.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Delay of link 0 (ms); link i gets i/N of a period more.
    #[arg(long, default_value_t = 2.0)]
    pub delay_ms: f64,
    /// Measured round trips of the two-hop comparison, per path (0: skip it).
    #[arg(long, default_value_t = 20_000)]
    pub round_trips: u64,
    /// Unmeasured round trips first.
    #[arg(long, default_value_t = 2_000)]
    pub warmup: u64,
    /// SCHED_FIFO priority of this process's threads and of the peers (0: SCHED_OTHER).
    #[arg(long, default_value_t = 80)]
    pub priority: i32,
    /// CPU of this process (senders, receiver, ping-pong driver).
    #[arg(long, default_value_t = 0)]
    pub cpu: usize,
    /// CPU of the emulator (and of the raw echo peer).
    #[arg(long, default_value_t = 1)]
    pub peer_cpu: usize,
    /// Also run the load across two hosts: a veth pair into a network namespace of its own,
    /// the links over Zenoh (needs root).
    #[arg(long)]
    pub across_veth: bool,
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Which emulator a peer process is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PeerRole {
    /// The single-host emulator: tx services in, delays, rx services out.
    Local,
    /// The senders' host across hosts: tx services in, forwarded over Zenoh.
    Forward,
    /// The receivers' host across hosts: Zenoh in, delays, rx services out.
    Remote,
}

/// Arguments of the hidden emulator peer.
#[derive(Debug, Clone, clap::Args)]
pub struct NetemPeerArgs {
    #[arg(long)]
    pub run: String,
    #[arg(long)]
    pub links: usize,
    #[arg(long)]
    pub rate: f64,
    #[arg(long)]
    pub delay_ms: f64,
    /// `t = 0` of every packet's send and due time (`CLOCK_MONOTONIC`, ns).
    #[arg(long)]
    pub epoch_ns: u64,
    #[arg(long)]
    pub cpu: usize,
    #[arg(long)]
    pub priority: i32,
    #[arg(long, value_enum, default_value = "local")]
    pub role: PeerRole,
    /// Across hosts: the Zenoh endpoint the remote peer listens on and the forward peer
    /// connects to.
    #[arg(long)]
    pub zenoh: Option<String>,
}

/// The two-hop comparison; part of the JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TwoHop {
    /// Per path, over the two rounds.
    pub round_trips: u64,
    /// Per round.
    pub warmup: u64,
    /// Raw iceoryx2 round trip: two hops through an echoing process.
    pub iceoryx2_raw: LatencySummary,
    /// coop: agent publish → emulator (zero-delay link) → agent read.
    pub coop: LatencySummary,
    /// Its legs: publish → emulator read, emulator read → publish, publish → read.
    pub coop_to_netem: LatencySummary,
    pub coop_in_netem: LatencySummary,
    pub coop_from_netem: LatencySummary,
    /// coop / raw at p50 and p99 (the goal: at most 1.2).
    pub ratio_p50: f64,
    pub ratio_p99: f64,
}

/// The release error under load; part of the JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Load {
    pub links: usize,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub delay_ms: f64,
    pub sent: u64,
    /// Read by the receiver; `sent - received` were lost (across hosts: best-effort Zenoh
    /// drops under congestion, as a real network does; the emulator counts such gaps as link
    /// losses in the ledger).
    pub received: u64,
    /// Packets read twice, out of their link's order, or after a packet the emulator
    /// released was not read (its release numbers jump): none, on a working path.
    pub disordered: u64,
    /// Emulator publish minus the packet's due time.
    pub release_error: LatencySummary,
    /// Sender publish → emulator read (on one host; across hosts the forwarding host clears
    /// its stamps, so this is empty there: see `grid_to_netem`).
    pub sender_to_netem: LatencySummary,
    /// The send grid point → the read of the emulator that applies the delay (the one of the
    /// receiving host across hosts): the sender's wake-up and, across hosts, forwarding and
    /// the network. The same definition on one host and across two.
    pub grid_to_netem: LatencySummary,
    /// Emulator publish → receiver read (the receiver reads once per period).
    pub netem_to_receiver: LatencySummary,
    /// The sender's wake-up latency.
    pub sender_wake: LatencySummary,
}

/// The report of `coop bench netem --json` (schema "coop.bench.netem/1").
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NetemReport {
    pub schema: String,
    pub priority: i32,
    pub cpu: usize,
    pub peer_cpu: usize,
    pub machine: MachineFacts,
    pub rt_driver: RtReport,
    pub two_hop: Option<TwoHop>,
    pub load: Load,
    /// The same load across two hosts (`--across-veth`).
    pub across_hosts: Option<Load>,
}

/// Schema tag of [`NetemReport`].
pub const NETEM_SCHEMA: &str = "coop.bench.netem/2";

/// A silent peer this long is treated as dead.
const SILENCE_NS: u64 = 5_000_000_000;
/// Period of a one-link emulator fed by round trips: any rate works, the link has no delay.
const PING_RATE_HZ: f64 = 1000.0;
/// After the last packet is due the receiver reads this much longer (ns).
const DRAIN_GRACE_NS: u64 = 200_000_000;
/// Edge id of the zero-delay link in the packets.
const PING_EDGE: u32 = u32::MAX;

/// The iceoryx2 service names of one measurement.
pub(crate) struct Names {
    ping_tx: String,
    ping_rx: String,
    /// The emulator's stop (across hosts: the forwarding one's).
    pub(crate) ctl: String,
    /// The emulator's wake-up, which the senders ring (across hosts: the forwarding one's).
    pub(crate) wake_netem: String,
    wake_driver: String,
    /// Across hosts: the receiving host's emulator's stop and wake-up.
    pub(crate) ctl_remote: String,
    pub(crate) wake_remote: String,
    /// Per load link: (tx service, rx service).
    pub(crate) load: Vec<(String, String)>,
}

fn names(run: &RunId, links: usize) -> Result<Names, BenchError> {
    let n = ServiceNames::for_run(run);
    let mut load = Vec::with_capacity(links);
    for i in 0..links {
        load.push((
            n.custom(&format!("bench/netem/load/{i}/tx"))?,
            n.custom(&format!("bench/netem/load/{i}/rx"))?,
        ));
    }
    Ok(Names {
        ping_tx: n.custom("bench/netem/ping/tx")?,
        ping_rx: n.custom("bench/netem/ping/rx")?,
        ctl: n.custom("bench/netem/ctl")?,
        wake_netem: n.wake("netem")?,
        wake_driver: n.wake("bench-driver")?,
        ctl_remote: n.custom("bench/netem/ctl-remote")?,
        wake_remote: n.wake("netem-remote")?,
        load,
    })
}

/// The settings of every wave service here: those of `coop run`'s links.
pub(crate) fn wave<'n>(node: &'n TransportNode, service: &str) -> ChannelBuilder<'n, WireWave> {
    node.channel::<WireWave>(service)
        .buffered(256)
        .with_ports(2, 2)
}

pub(crate) fn ctl<'n>(node: &'n TransportNode, service: &str) -> ChannelBuilder<'n, u64> {
    node.channel::<u64>(service).buffered(4).with_ports(2, 2)
}

fn rt_request(cpu: usize, priority: i32) -> RtRequest {
    RtRequest {
        cpu: Some(cpu),
        fifo_priority: (priority > 0).then_some(priority),
        lock_memory: true,
        pm_qos_zero: false,
        timer_slack_ns: Some(1),
    }
}

/// The delay of load link `i` of `n` at `rate` (s): spread over one period.
pub(crate) fn load_delay_s(delay_ms: f64, rate: f64, i: usize, n: usize) -> f64 {
    delay_ms * 1e-3 + (i as f64 / n.max(1) as f64) / rate
}

/// Runs the hidden emulator peer (started by [`run`]): one zero-delay link (rx rings the
/// driver) and `links` load links, released at their exact due times, until the driver's stop.
pub fn peer(args: &NetemPeerArgs) -> Result<(), BenchError> {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let session = coop_rt::apply(&rt_request(args.cpu, args.priority));
    let run = RunId::new(&args.run)?;
    let n = names(&run, args.links)?;
    if args.role != PeerRole::Local {
        let result = super::netem_hosts::peer(args, &run, &n);
        drop(session);
        return result;
    }
    let node = TransportNode::named("bench-netem").create()?;
    let ts = 1.0 / args.rate;
    let mut links = vec![DirectedLink::new(
        Link::new(
            DelayModel::constant(0.0),
            LossModel::None,
            0,
            1.0 / PING_RATE_HZ,
            64,
        ),
        wave(&node, &n.ping_tx).receiver()?,
        wave(&node, &n.ping_rx).ringing(&n.wake_driver).sender()?,
    )];
    for (i, (tx, rx)) in n.load.iter().enumerate() {
        let delay = load_delay_s(args.delay_ms, args.rate, i, args.links);
        links.push(DirectedLink::new(
            Link::new(
                DelayModel::constant(delay),
                LossModel::None,
                i as u64,
                ts,
                coop_network::link::DEFAULT_CAPACITY,
            ),
            wave(&node, tx).receiver()?,
            wave(&node, rx).sender()?,
        ));
    }
    let stop = ctl(&node, &n.ctl).receiver()?;
    let waiter: Waiter = node.wakeup(&n.wake_netem).waiter()?;
    let mut emulator = Emulator::new(links);
    println!("READY");
    let schedule = ReleaseSchedule::exact(args.epoch_ns);
    let result = emulator.run_realtime(&schedule, &waiter, &n.wake_netem, || {
        Ok(stop.try_receive()?.is_some())
    });
    drop(session);
    result.map_err(|source| BenchError::Deploy {
        what: "benchmark peer (netem)".into(),
        source: Box::new(source),
    })
}

struct Peer {
    child: Child,
    stop: Sender<u64>,
}

/// Where a peer runs and what it is.
struct Placement<'a> {
    role: PeerRole,
    /// Its network namespace (None: this one).
    netns: Option<&'a str>,
    /// Across hosts: the Zenoh endpoint of the receiving host's emulator.
    zenoh: Option<&'a str>,
}

const LOCAL: Placement<'static> = Placement {
    role: PeerRole::Local,
    netns: None,
    zenoh: None,
};

impl Peer {
    fn spawn(
        args: &NetemArgs,
        node: &TransportNode,
        run: &RunId,
        n: &Names,
        links: usize,
        epoch_ns: u64,
        place: &Placement<'_>,
    ) -> Result<Self, BenchError> {
        let peer_err = |reason: String| BenchError::Peer {
            transport: "netem".into(),
            reason,
        };
        let exe = std::env::current_exe()
            .map_err(|e| peer_err(format!("cannot find own executable: {e}")))?;
        let mut cmd = match place.netns {
            Some(ns) => {
                let mut c = Command::new("ip");
                c.args(["netns", "exec", ns]).arg(exe);
                c
            }
            None => Command::new(exe),
        };
        cmd.args(["bench", "netem-peer", "--run", run.as_str()])
            .args(["--links", &links.to_string()])
            .args(["--rate", &args.rate.to_string()])
            .args(["--delay-ms", &args.delay_ms.to_string()])
            .args(["--epoch-ns", &epoch_ns.to_string()])
            .args(["--cpu", &args.peer_cpu.to_string()])
            .args(["--priority", &args.priority.to_string()]);
        let role = clap::ValueEnum::to_possible_value(&place.role).expect("no hidden roles");
        cmd.args(["--role", role.get_name()]);
        if let Some(z) = place.zenoh {
            cmd.args(["--zenoh", z]);
        }
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| peer_err(format!("cannot start: {e}")))?;
        let stdout = child.stdout.take().expect("piped");
        let mut line = String::new();
        let read = BufReader::new(stdout).read_line(&mut line);
        if read.is_err() || line.trim() != "READY" {
            let _ = child.kill();
            let _ = child.wait();
            return Err(peer_err(format!(
                "did not become ready (said {:?})",
                line.trim()
            )));
        }
        let stop = match place.role {
            PeerRole::Remote => ctl(node, &n.ctl_remote).ringing(&n.wake_remote),
            PeerRole::Local | PeerRole::Forward => ctl(node, &n.ctl).ringing(&n.wake_netem),
        }
        .sender()?;
        Ok(Self { child, stop })
    }

    fn finish(mut self) -> Result<(), BenchError> {
        let sent = self.stop.send(1);
        let status = if sent.is_ok() {
            self.child.wait()
        } else {
            let _ = self.child.kill();
            self.child.wait()
        };
        sent?;
        match status {
            Ok(s) if s.success() => Ok(()),
            Ok(s) => Err(BenchError::Peer {
                transport: "netem".into(),
                reason: format!("exited with {s}"),
            }),
            Err(e) => Err(BenchError::Peer {
                transport: "netem".into(),
                reason: e.to_string(),
            }),
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn seconds_since(epoch_ns: u64, t_ns: u64) -> f64 {
    t_ns.saturating_sub(epoch_ns) as f64 * 1e-9
}

fn wave_packet(edge: u32, seq: u64, t_send_s: f64) -> WavePacket {
    WavePacket::new(PayloadKind::Wave, 0, edge, seq, t_send_s, &[0.1, -0.1], 0.0)
}

struct CoopRoundTrips {
    rtt: LatencySnapshot,
    to_netem: LatencySnapshot,
    in_netem: LatencySnapshot,
    from_netem: LatencySnapshot,
}

/// `count` round trips (after the warm-up) through the emulator's zero-delay link, one probe
/// in flight.
fn coop_round_trips(
    args: &NetemArgs,
    count: u64,
    node: &TransportNode,
    n: &Names,
    epoch_ns: u64,
) -> Result<CoopRoundTrips, BenchError> {
    let tx = wave(node, &n.ping_tx).ringing(&n.wake_netem).sender()?;
    let rx: Receiver<WireWave> = wave(node, &n.ping_rx).receiver()?;
    let waiter = node.wakeup(&n.wake_driver).waiter()?;
    let [rtt, to_netem, in_netem, from_netem] = [(); 4].map(|_| LatencyStats::new(0));
    for i in 0..args.warmup + count {
        let t0 = MonotonicClock::read();
        tx.send(WireWave::sent(
            wave_packet(PING_EDGE, i, seconds_since(epoch_ns, t0)),
            t0,
        ))?;
        let give_up = t0 + SILENCE_NS;
        let reply = loop {
            if let Some(w) = rx.try_receive()? {
                if w.packet.seq == i {
                    break w;
                }
                continue;
            }
            if MonotonicClock::read() > give_up {
                return Err(BenchError::Link {
                    transport: "netem".into(),
                    reason: format!(
                        "round trip {i}: nothing back for {} s: the emulator is silent",
                        SILENCE_NS / 1_000_000_000
                    ),
                });
            }
            waiter.wait(Duration::from_millis(100))?;
        };
        let t3 = MonotonicClock::read();
        if i >= args.warmup {
            rtt.record(t3 - t0);
            to_netem.record(reply.netem_in_ns.saturating_sub(t0));
            in_netem.record(reply.netem_out_ns.saturating_sub(reply.netem_in_ns));
            from_netem.record(t3.saturating_sub(reply.netem_out_ns));
        }
    }
    Ok(CoopRoundTrips {
        rtt: rtt.snapshot(),
        to_netem: to_netem.snapshot(),
        in_netem: in_netem.snapshot(),
        from_netem: from_netem.snapshot(),
    })
}

pub(crate) struct LoadMeasured {
    sent: u64,
    received: u64,
    disordered: u64,
    release_error: LatencySnapshot,
    sender_to_netem: LatencySnapshot,
    grid_to_netem: LatencySnapshot,
    netem_to_receiver: LatencySnapshot,
    sender_wake: LatencySnapshot,
}

impl LoadMeasured {
    fn summary(&self, args: &NetemArgs) -> Load {
        Load {
            links: args.links,
            rate_hz: args.rate,
            duration_s: args.duration,
            delay_ms: args.delay_ms,
            sent: self.sent,
            received: self.received,
            disordered: self.disordered,
            release_error: self.release_error.summary(),
            sender_to_netem: self.sender_to_netem.summary(),
            grid_to_netem: self.grid_to_netem.summary(),
            netem_to_receiver: self.netem_to_receiver.summary(),
            sender_wake: self.sender_wake.summary(),
        }
    }
}

/// The load part: a sender thread and a receiver thread on this process's CPU, each with its
/// own iceoryx2 node and ports (ports do not move between threads). The senders ring
/// `n.wake_netem`; the receiver reads whatever emulator publishes on the rx services.
pub(crate) fn load(args: &NetemArgs, n: &Names, epoch_ns: u64) -> Result<LoadMeasured, BenchError> {
    let period_ns = (1e9 / args.rate).round().max(1.0) as u64;
    let periods = (args.duration * args.rate).round().max(1.0) as u64;
    let max_delay_ns =
        (load_delay_s(args.delay_ms, args.rate, args.links, args.links) * 1e9) as u64;
    let (release_error, sender_to_netem, grid_to_netem, netem_to_receiver, sender_wake) = (
        LatencyStats::new(0),
        LatencyStats::new(0),
        LatencyStats::new(0),
        LatencyStats::new(0),
        LatencyStats::new(period_ns),
    );
    // Both threads open their ports, then the sender fixes the grid's start for both.
    let ready = std::sync::Barrier::new(2);
    let start = std::sync::atomic::AtomicU64::new(0);
    let started = std::sync::Barrier::new(2);
    let (sent, received) = std::thread::scope(|s| {
        let sender = s.spawn(|| -> Result<u64, BenchError> {
            let opened = (|| -> Result<_, BenchError> {
                let node = TransportNode::named("bench-senders").create()?;
                let mut txs = Vec::with_capacity(n.load.len());
                for (tx, _) in &n.load {
                    txs.push(wave(&node, tx).ringing(&n.wake_netem).sender()?);
                }
                Ok((node, txs))
            })();
            ready.wait();
            let t0 = MonotonicClock::read() + 20_000_000;
            start.store(t0, std::sync::atomic::Ordering::SeqCst);
            started.wait();
            let (_node, txs) = opened?;
            let mut clock = PeriodicClock::starting_at(
                MonotonicClock,
                Duration::from_nanos(period_ns),
                CatchUp::Skip,
                t0 - period_ns,
            );
            let mut sent = 0;
            loop {
                let tick = clock.wait();
                let k = tick.index - 1;
                if k >= periods {
                    return Ok(sent);
                }
                sender_wake.record(tick.latency_ns);
                // Nominal send time: the grid point, as an agent's step time.
                let t_send = seconds_since(epoch_ns, tick.deadline);
                for (i, tx) in txs.iter().enumerate() {
                    let p = wave_packet(i as u32, k, t_send);
                    tx.send(WireWave::sent(p, MonotonicClock::read()))?;
                    sent += 1;
                }
            }
        });
        let receiver = s.spawn(|| -> Result<(u64, u64), BenchError> {
            let opened = (|| -> Result<_, BenchError> {
                let node = TransportNode::named("bench-receiver").create()?;
                let mut rxs: Vec<Receiver<WireWave>> = Vec::with_capacity(n.load.len());
                for (_, rx) in &n.load {
                    rxs.push(wave(&node, rx).receiver()?);
                }
                Ok((node, rxs))
            })();
            ready.wait();
            started.wait();
            let (_node, rxs) = opened?;
            let t0 = start.load(std::sync::atomic::Ordering::SeqCst);
            // Half a period off the senders; on until every packet is due and read (with room
            // for a network between hosts that stalls for a moment).
            let last = t0 + periods * period_ns + max_delay_ns + DRAIN_GRACE_NS;
            let mut clock = PeriodicClock::starting_at(
                MonotonicClock,
                Duration::from_nanos(period_ns),
                CatchUp::Skip,
                t0 - period_ns / 2,
            );
            let mut received = 0;
            // Per link: the last (sequence number, release number) read.
            let mut last_read: Vec<Option<(u64, u64)>> = vec![None; rxs.len()];
            let mut disordered = 0;
            loop {
                let tick = clock.wait();
                for (rx, last_read) in rxs.iter().zip(last_read.iter_mut()) {
                    while let Some(w) = rx.try_receive()? {
                        let read = MonotonicClock::read();
                        // Each packet once and in order; the emulator numbers what it releases.
                        let expected_release = last_read.map_or(0, |(_, r)| r + 1);
                        if last_read.is_some_and(|(seq, _)| w.packet.seq <= seq)
                            || w.release_seq != expected_release
                        {
                            disordered += 1;
                        }
                        *last_read = Some((w.packet.seq, w.release_seq));
                        release_error.record(w.netem_out_ns.saturating_sub(w.due_ns));
                        // Zero: cleared by the forwarding host (another clock, in general).
                        if w.sent_ns != 0 {
                            sender_to_netem.record(w.netem_in_ns.saturating_sub(w.sent_ns));
                        }
                        let grid_ns = epoch_ns + (w.packet.t_send_s * 1e9).round() as u64;
                        grid_to_netem.record(w.netem_in_ns.saturating_sub(grid_ns));
                        netem_to_receiver.record(read.saturating_sub(w.netem_out_ns));
                        received += 1;
                    }
                }
                if tick.woke > last {
                    return Ok((received, disordered));
                }
            }
        });
        let sent = sender.join().map_err(|_| BenchError::ThreadPanicked)?;
        let received = receiver.join().map_err(|_| BenchError::ThreadPanicked)?;
        Ok::<_, BenchError>((sent?, received?))
    })?;
    let (received, disordered) = received;
    Ok(LoadMeasured {
        sent,
        received,
        disordered,
        release_error: release_error.snapshot(),
        sender_to_netem: sender_to_netem.snapshot(),
        grid_to_netem: grid_to_netem.snapshot(),
        netem_to_receiver: netem_to_receiver.snapshot(),
        sender_wake: sender_wake.snapshot(),
    })
}

/// Which path a round of the two-hop comparison measures.
#[derive(Clone, Copy)]
enum Path {
    Raw,
    Coop,
}

/// The two-hop comparison in ABBA rounds (raw, coop, coop, raw; half the round trips each, a
/// fresh peer per round) so that a drift of the machine's load hits both paths alike.
fn two_hops(args: &NetemArgs, epoch_ns: u64) -> Result<TwoHop, BenchError> {
    let half = args.round_trips.div_ceil(2);
    let mut raw = LatencySnapshot::empty(0);
    let mut coop = [(); 4].map(|_| LatencySnapshot::empty(0));
    for path in [Path::Raw, Path::Coop, Path::Coop, Path::Raw] {
        match path {
            Path::Raw => raw.merge(&super::ipc::raw_iceoryx2_round_trips(
                half,
                args.warmup,
                args.cpu,
                args.peer_cpu,
                args.priority,
            )?),
            Path::Coop => {
                let run = RunId::fresh();
                let n = names(&run, 0)?;
                let node = TransportNode::named("bench-driver").create()?;
                let peer = Peer::spawn(args, &node, &run, &n, 0, epoch_ns, &LOCAL)?;
                let measured = coop_round_trips(args, half, &node, &n, epoch_ns);
                peer.finish()?;
                let m = measured?;
                for (total, part) in
                    coop.iter_mut()
                        .zip([m.rtt, m.to_netem, m.in_netem, m.from_netem])
                {
                    total.merge(&part);
                }
            }
        }
    }
    let (r, c) = (raw.summary(), coop[0].summary());
    Ok(TwoHop {
        round_trips: 2 * half,
        warmup: args.warmup,
        iceoryx2_raw: r,
        coop: c,
        coop_to_netem: coop[1].summary(),
        coop_in_netem: coop[2].summary(),
        coop_from_netem: coop[3].summary(),
        ratio_p50: c.p50_ns as f64 / r.p50_ns.max(1) as f64,
        ratio_p99: c.p99_ns as f64 / r.p99_ns.max(1) as f64,
    })
}

fn check(args: &NetemArgs) -> Result<(), BenchError> {
    let bad = |arg: &'static str, reason: String| Err(BenchError::Argument { arg, reason });
    if args.links == 0 || args.links > 4096 {
        return bad("--links", format!("{}: must be 1..=4096", args.links));
    }
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 100_000.0) {
        return bad(
            "--rate",
            format!("{} Hz: must be in (0, 100000]", args.rate),
        );
    }
    if !(args.duration.is_finite() && args.duration > 0.0 && args.duration <= 3600.0) {
        return bad(
            "--duration",
            format!("{} s: must be in (0, 3600]", args.duration),
        );
    }
    if !(args.delay_ms.is_finite() && (0.0..=1000.0).contains(&args.delay_ms)) {
        return bad(
            "--delay-ms",
            format!("{} ms: must be in [0, 1000]", args.delay_ms),
        );
    }
    Ok(())
}

/// Runs `coop bench netem`.
pub fn run(args: &NetemArgs) -> Result<NetemReport, BenchError> {
    check(args)?;
    // First, so that a machine without root fails before minutes of measurement.
    let veth = if args.across_veth {
        Some(super::veth::Veth::create()?)
    } else {
        None
    };
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let machine = MachineFacts::read();
    let session = coop_rt::apply(&rt_request(args.cpu, args.priority));
    let epoch_ns = MonotonicClock::read();

    let two_hop = if args.round_trips > 0 {
        Some(two_hops(args, epoch_ns)?)
    } else {
        None
    };

    let run = RunId::fresh();
    let n = names(&run, args.links)?;
    let node = TransportNode::named("bench-driver").create()?;
    let peer = Peer::spawn(args, &node, &run, &n, args.links, epoch_ns, &LOCAL)?;
    let measured = load(args, &n, epoch_ns);
    peer.finish()?;
    let m = measured?;
    let across_hosts = match &veth {
        Some(v) => Some(across_hosts(args, &v.place(), epoch_ns)?.summary(args)),
        None => None,
    };
    let report = NetemReport {
        schema: NETEM_SCHEMA.into(),
        priority: args.priority,
        cpu: args.cpu,
        peer_cpu: args.peer_cpu,
        machine,
        rt_driver: session.report.clone(),
        two_hop,
        load: m.summary(args),
        across_hosts,
    };
    print_report(&report);
    if let Some(path) = &args.json {
        output::write_json(path, &report)?;
    }
    drop(session);
    Ok(report)
}

/// Part 3: the load across two hosts. The receiving host's emulator in the veth's namespace
/// listens on Zenoh and publishes on the rx services; the senders' host's emulator here
/// connects to it and forwards the tx services; the senders and the receiver are this
/// process's, as in part 2.
fn across_hosts(
    args: &NetemArgs,
    place: &super::veth::PeerPlace,
    epoch_ns: u64,
) -> Result<LoadMeasured, BenchError> {
    let run = RunId::fresh();
    let n = names(&run, args.links)?;
    let node = TransportNode::named("bench-driver").create()?;
    // A fresh namespace: nothing else listens there.
    let endpoint = format!("tcp/{}:7447", place.peer_ip);
    let remote = Placement {
        role: PeerRole::Remote,
        netns: place.netns.as_deref(),
        zenoh: Some(&endpoint),
    };
    let remote = Peer::spawn(args, &node, &run, &n, args.links, epoch_ns, &remote)?;
    let forward = Placement {
        role: PeerRole::Forward,
        netns: None,
        zenoh: Some(&endpoint),
    };
    let forward = Peer::spawn(args, &node, &run, &n, args.links, epoch_ns, &forward)?;
    let measured = load(args, &n, epoch_ns);
    forward.finish()?;
    remote.finish()?;
    measured
}

fn print_load(title: &str, l: &Load) {
    println!(
        "{title}; {} packets sent, {} received ({} lost, {} out of order)",
        l.sent,
        l.received,
        l.sent.saturating_sub(l.received),
        l.disordered
    );
    let columns: Vec<(&str, &LatencySummary)> = [
        ("release error", &l.release_error),
        ("sender->netem", &l.sender_to_netem),
        ("grid->netem", &l.grid_to_netem),
        ("netem->receiver", &l.netem_to_receiver),
        ("sender wake-up", &l.sender_wake),
    ]
    .into_iter()
    // Across hosts the sender's stamps do not reach the other host's emulator.
    .filter(|(_, s)| s.count > 0)
    .collect();
    table::print_latency_table(&columns, None);
}

fn print_report(r: &NetemReport) {
    let sched = if r.priority > 0 {
        format!("SCHED_FIFO {}", r.priority)
    } else {
        "SCHED_OTHER".into()
    };
    if let Some(t) = &r.two_hop {
        println!(
            "coop bench netem: two hops, {} round trips per path in ABBA rounds (each after {} warm-up), {sched}, driver CPU {}, peer CPU {}",
            t.round_trips, t.warmup, r.cpu, r.peer_cpu
        );
        table::print_latency_table(
            &[
                ("coop via netem", &t.coop),
                ("iceoryx2 raw", &t.iceoryx2_raw),
            ],
            Some("coop/raw"),
        );
        println!("\ncoop path legs");
        table::print_latency_table(
            &[
                ("agent->netem", &t.coop_to_netem),
                ("in netem", &t.coop_in_netem),
                ("netem->agent", &t.coop_from_netem),
            ],
            None,
        );
        println!(
            "\ntwo hops, coop / raw iceoryx2: p50 {:.2}, p99 {:.2} (goal <= 1.2)\n",
            t.ratio_p50, t.ratio_p99
        );
    }
    let l = &r.load;
    print_load(
        &format!(
            "coop bench netem: {} links at {} Hz for {} s, delays {} ms + i/N period, {sched}",
            l.links, l.rate_hz, l.duration_s, l.delay_ms
        ),
        l,
    );
    println!(
        "\nrelease error p99 {:.1} us (goal < 100 us); against the sender's timer wake-up in the same run: p50 {:.2}, p99 {:.2}",
        l.release_error.p99_ns as f64 / 1000.0,
        l.release_error.p50_ns as f64 / l.sender_wake.p50_ns.max(1) as f64,
        l.release_error.p99_ns as f64 / l.sender_wake.p99_ns.max(1) as f64
    );
    if let Some(a) = &r.across_hosts {
        println!();
        print_load(
            "across two hosts (veth, Zenoh): the same load, forwarded by this host's emulator and emulated by the other's",
            a,
        );
        println!(
            "\nacross hosts / one host: release error p50 {:.2}, p99 {:.2}; grid->netem p50 {:.2}, p99 {:.2}",
            a.release_error.p50_ns as f64 / l.release_error.p50_ns.max(1) as f64,
            a.release_error.p99_ns as f64 / l.release_error.p99_ns.max(1) as f64,
            a.grid_to_netem.p50_ns as f64 / l.grid_to_netem.p50_ns.max(1) as f64,
            a.grid_to_netem.p99_ns as f64 / l.grid_to_netem.p99_ns.max(1) as f64,
        );
    }
    table::print_context(&r.machine, &r.rt_driver);
}
