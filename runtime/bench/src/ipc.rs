//! `coop bench ipc`: ping-pong between this process (the driver, pinned to `--cpu`) and a
//! re-executed `coop bench ipc-peer` (pinned to `--peer-cpu`), over four links in one
//! invocation: iceoryx2 through coop's transport, raw iceoryx2, Unix datagram socket, UDP on
//! 127.0.0.1. Round trip is measured by the driver; each one-way leg is the receiver's clock
//! minus the sender's timestamp (both CLOCK_MONOTONIC, shared by the processes).
//!
//! Wake-up modes, chosen so nothing spins under SCHED_FIFO (RT throttling would stop a FIFO
//! spinner ~50 ms per second and corrupt the tail):
//! - `poll`: both processes stay SCHED_OTHER (pinned, mlocked) and busy-poll the link;
//! - `event`: both run SCHED_FIFO `--priority` and sleep until woken: iceoryx2 Listener
//!   (notified after each send), poll(2) on the socket.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use iceoryx2::prelude::*;

use coop_rt::{
    self, LatencySnapshot, LatencyStats, LatencySummary, MachineFacts, MonotonicClock, RtReport,
    RtRequest,
};
use coop_transport::{RunId, ServiceNames, TransportNode};

use super::error::BenchError;
use super::ipc_links::{CoopEndpoint, Endpoint, Probe, RawEndpoint, SocketEndpoint};
use super::output::{self, LogEntry, PlotSeries};
use super::veth::{PeerPlace, Veth};
use super::{progress, table};

/// How a receiver learns that a message arrived.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Wake {
    Poll,
    Event,
}

/// The links compared.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Link {
    /// iceoryx2 through coop's transport module.
    Coop,
    /// iceoryx2 used directly.
    Iceoryx2,
    /// Unix datagram socket.
    Uds,
    /// UDP on 127.0.0.1.
    Udp,
    /// coop's Zenoh frames over TCP on 127.0.0.1 (the links between hosts).
    CoopZenoh,
    /// Zenoh used directly over TCP on 127.0.0.1.
    Zenoh,
}

impl Link {
    fn name(self) -> &'static str {
        match self {
            Link::Coop => "coop",
            Link::Iceoryx2 => "iceoryx2",
            Link::Uds => "uds",
            Link::Udp => "udp",
            Link::CoopZenoh => "coop-zenoh",
            Link::Zenoh => "zenoh",
        }
    }
}

/// Payload sizes (bytes) a probe can have: 32 bytes of timestamps plus padding.
pub const PAYLOADS: [usize; 8] = [32, 64, 128, 256, 512, 1024, 4096, 16384];

/// Arguments of `coop bench ipc`.
#[derive(Debug, Clone, clap::Args)]
pub struct IpcArgs {
    /// Message size in bytes (one of 32, 64, 128, 256, 512, 1024, 4096, 16384).
    #[arg(long, default_value_t = 128)]
    pub payload: usize,
    /// Measured round trips per link (after the warm-up).
    #[arg(long, default_value_t = 20_000)]
    pub count: u64,
    /// Unmeasured round trips first.
    #[arg(long, default_value_t = 2_000)]
    pub warmup: u64,
    /// poll: SCHED_OTHER busy-poll; event: SCHED_FIFO, sleep until woken.
    #[arg(long, value_enum, default_value_t = Wake::Event)]
    pub wake: Wake,
    /// CPU of the driver (this process).
    #[arg(long, default_value_t = 0)]
    pub cpu: usize,
    /// CPU of the peer process.
    #[arg(long, default_value_t = 1)]
    pub peer_cpu: usize,
    /// SCHED_FIFO priority in event mode.
    #[arg(long, default_value_t = 80)]
    pub priority: i32,
    /// Hold /dev/cpu_dma_latency at 0 (idle CPUs poll: wake-ups ~6x faster in a VM).
    #[arg(long)]
    pub pm_qos: bool,
    /// Links to measure, in order.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "coop,iceoryx2,uds,udp"
    )]
    pub links: Vec<Link>,
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[arg(long)]
    pub hist: Option<PathBuf>,
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Run the peer in a network namespace of its own, joined to this one by a veth pair, so
    /// that the links cross a network as between two hosts (root; udp, zenoh and coop-zenoh).
    #[arg(long)]
    pub across_veth: bool,
    /// Where the peer runs (set by `run` from `--across-veth`).
    #[arg(skip)]
    pub place: PeerPlace,
}

/// Arguments of the hidden peer.
#[derive(Debug, Clone, clap::Args)]
pub struct IpcPeerArgs {
    #[arg(long, value_enum)]
    pub link: Link,
    #[arg(long)]
    pub payload: usize,
    #[arg(long, value_enum)]
    pub wake: Wake,
    #[arg(long)]
    pub cpu: usize,
    #[arg(long)]
    pub priority: i32,
    #[arg(long)]
    pub pm_qos: bool,
    #[arg(long)]
    pub run: String,
    /// The driver's socket address (UDS path, UDP port, or the TCP port of its Zenoh session).
    #[arg(long)]
    pub driver_addr: Option<String>,
    /// The driver's IP address (UDP and Zenoh).
    #[arg(long, default_value = "127.0.0.1")]
    pub driver_ip: String,
}

/// One link's results; part of the JSON schema.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IpcLinkResult {
    pub link: Link,
    pub round_trip: LatencySummary,
    /// Driver → peer.
    pub one_way_ping: LatencySummary,
    /// Peer → driver.
    pub one_way_pong: LatencySummary,
}

/// The report of `coop bench ipc --json` (schema "coop.bench.ipc/1").
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IpcReport {
    pub schema: String,
    pub payload_bytes: usize,
    pub count: u64,
    pub warmup: u64,
    pub wake: Wake,
    pub machine: MachineFacts,
    pub rt_driver: RtReport,
    pub links: Vec<IpcLinkResult>,
    /// The peer ran in its own network namespace behind a veth pair (`--across-veth`).
    #[serde(default)]
    pub across_veth: bool,
    /// p50 and p99 of each link's round trip divided by raw iceoryx2's, when both ran.
    pub round_trip_ratio_vs_iceoryx2: Vec<(Link, f64, f64)>,
}

/// Schema tag of [`IpcReport`].
pub const IPC_SCHEMA: &str = "coop.bench.ipc/1";

const STOP: u64 = u64::MAX;
/// A peer or driver silent this long is treated as dead.
const SILENCE: Duration = Duration::from_secs(5);

fn rt_request(wake: Wake, cpu: usize, priority: i32, pm_qos: bool) -> RtRequest {
    RtRequest {
        cpu: Some(cpu),
        fifo_priority: (wake == Wake::Event && priority > 0).then_some(priority),
        lock_memory: true,
        pm_qos_zero: pm_qos,
        timer_slack_ns: (wake == Wake::Event).then_some(1),
    }
}

/// Receives the next probe, polling or sleeping per `wake`; bounded by [`SILENCE`].
fn receive<const PAD: usize>(
    ep: &mut dyn Endpoint<PAD>,
    wake: Wake,
) -> Result<Probe<PAD>, BenchError> {
    let give_up = MonotonicClock::read() + SILENCE.as_nanos() as u64;
    let mut spins = 0u32;
    loop {
        if let Some(p) = ep.try_recv()? {
            return Ok(p);
        }
        match wake {
            Wake::Poll => {
                std::hint::spin_loop();
                spins = spins.wrapping_add(1);
                if spins & 4095 != 0 {
                    continue;
                }
            }
            Wake::Event => ep.wait(Duration::from_millis(100))?,
        }
        if MonotonicClock::read() > give_up {
            return Err(BenchError::Link {
                transport: "ipc".into(),
                reason: format!("no message for {SILENCE:?}: the other process is silent"),
            });
        }
    }
}

struct Measured {
    rtt: LatencySnapshot,
    ping: LatencySnapshot,
    pong: LatencySnapshot,
    rtt_trace: Vec<u32>,
}

fn ping_pong<const PAD: usize>(
    ep: &mut dyn Endpoint<PAD>,
    args: &IpcArgs,
    bar: &indicatif::ProgressBar,
    done: u64,
) -> Result<Measured, BenchError> {
    let (rtt, ping, pong) = (
        LatencyStats::new(0),
        LatencyStats::new(0),
        LatencyStats::new(0),
    );
    let mut trace = Vec::with_capacity(args.count as usize);
    for i in 0..args.warmup + args.count {
        let t0 = MonotonicClock::read();
        ep.send(&Probe::new(i, t0))?;
        let reply = loop {
            let r = receive(ep, args.wake)?;
            if r.seq == i {
                break r;
            }
        };
        let t3 = MonotonicClock::read();
        if i >= args.warmup {
            rtt.record(t3 - t0);
            ping.record(reply.t_peer_recv.saturating_sub(t0));
            pong.record(t3.saturating_sub(reply.t_peer_send));
            trace.push((t3 - t0).min(u32::MAX as u64) as u32);
            if i % 1024 == 0 {
                bar.set_position(done + i - args.warmup);
            }
        }
    }
    ep.send(&Probe::new(STOP, 0))?;
    Ok(Measured {
        rtt: rtt.snapshot(),
        ping: ping.snapshot(),
        pong: pong.snapshot(),
        rtt_trace: trace,
    })
}

fn spawn_peer(
    args: &IpcArgs,
    link: Link,
    run: &RunId,
    driver_addr: Option<String>,
) -> Result<(Child, String), BenchError> {
    let peer_err = |reason: String| BenchError::Peer {
        transport: link.name().into(),
        reason,
    };
    let exe = std::env::current_exe()
        .map_err(|e| peer_err(format!("cannot find own executable: {e}")))?;
    let mut cmd = match &args.place.netns {
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns]).arg(exe);
            c
        }
        None => Command::new(exe),
    };
    cmd.args(["bench", "ipc-peer", "--link", link.name()])
        .args(["--driver-ip", &args.place.driver_ip])
        .args(["--payload", &args.payload.to_string()])
        .args([
            "--wake",
            if args.wake == Wake::Poll {
                "poll"
            } else {
                "event"
            },
        ])
        .args(["--cpu", &args.peer_cpu.to_string()])
        .args(["--priority", &args.priority.to_string()])
        .args(["--run", run.as_str()]);
    if args.pm_qos {
        cmd.arg("--pm-qos");
    }
    if let Some(a) = driver_addr {
        cmd.args(["--driver-addr", &a]);
    }
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| peer_err(format!("cannot start: {e}")))?;
    let stdout = child.stdout.take().expect("piped");
    // The peer prints one line "READY [addr]" once its end is open; EOF means it died.
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .map_err(|e| peer_err(e.to_string()))?;
    let Some(rest) = line.trim().strip_prefix("READY") else {
        let _ = child.kill();
        let _ = child.wait();
        return Err(peer_err(format!(
            "did not become ready (said {:?})",
            line.trim()
        )));
    };
    Ok((child, rest.trim().to_string()))
}

struct Names {
    ping: String,
    pong: String,
    wake_driver: String,
    wake_peer: String,
}

fn names(run: &RunId, link: Link) -> Result<Names, BenchError> {
    let n = ServiceNames::for_run(run);
    Ok(Names {
        ping: n.custom(&format!("bench/{}/ping", link.name()))?,
        pong: n.custom(&format!("bench/{}/pong", link.name()))?,
        wake_driver: n.wake(&format!("{}-driver", link.name()))?,
        wake_peer: n.wake(&format!("{}-peer", link.name()))?,
    })
}

fn uds_path(run: &RunId, who: &str) -> PathBuf {
    std::env::temp_dir().join(format!("coop-bench-{run}-{who}.sock"))
}

fn measure_link<const PAD: usize>(
    args: &IpcArgs,
    link: Link,
    bar: &indicatif::ProgressBar,
    done: u64,
) -> Result<Measured, BenchError> {
    let run = RunId::fresh();
    let n = names(&run, link)?;
    let wake_out = (args.wake == Wake::Event).then_some(n.wake_peer.as_str());
    let node = TransportNode::named("bench-driver").create()?;
    let (result, child) = match link {
        Link::Coop => {
            let mut ep =
                CoopEndpoint::<PAD>::open(&node, &n.ping, &n.pong, wake_out, &n.wake_driver)?;
            let (child, _) = spawn_peer(args, link, &run, None)?;
            (ping_pong(&mut ep, args, bar, done), child)
        }
        Link::Iceoryx2 => {
            let mut ep =
                RawEndpoint::<PAD>::open(node.raw(), &n.ping, &n.pong, wake_out, &n.wake_driver)?;
            let (child, _) = spawn_peer(args, link, &run, None)?;
            (ping_pong(&mut ep, args, bar, done), child)
        }
        Link::Uds => {
            let mine = uds_path(&run, "driver");
            let sock =
                std::os::unix::net::UnixDatagram::bind(&mine).map_err(|e| BenchError::Link {
                    transport: "uds".into(),
                    reason: format!("bind {}: {e}", mine.display()),
                })?;
            let (child, peer) = spawn_peer(args, link, &run, Some(mine.display().to_string()))?;
            let r = sock
                .connect(&peer)
                .and_then(|_| sock.set_nonblocking(true))
                .map_err(|e| BenchError::Link {
                    transport: "uds".into(),
                    reason: format!("connect {peer}: {e}"),
                });
            let result =
                r.and_then(|_| ping_pong::<PAD>(&mut SocketEndpoint::Uds(sock), args, bar, done));
            let _ = std::fs::remove_file(&mine);
            (result, child)
        }
        Link::Udp => {
            let place = &args.place;
            let sock =
                std::net::UdpSocket::bind(format!("{}:0", place.driver_ip)).map_err(|e| {
                    BenchError::Link {
                        transport: "udp".into(),
                        reason: e.to_string(),
                    }
                })?;
            let port = sock.local_addr().map(|a| a.port()).unwrap_or(0);
            let (child, peer) = spawn_peer(args, link, &run, Some(port.to_string()))?;
            let r = sock
                .connect(format!("{}:{peer}", place.peer_ip))
                .and_then(|_| sock.set_nonblocking(true))
                .map_err(|e| BenchError::Link {
                    transport: "udp".into(),
                    reason: format!("connect port {peer}: {e}"),
                });
            (
                r.and_then(|_| ping_pong::<PAD>(&mut SocketEndpoint::Udp(sock), args, bar, done)),
                child,
            )
        }
        Link::CoopZenoh | Link::Zenoh => {
            // This end subscribes first: the peer says READY once it sees that.
            let ip = &args.place.driver_ip;
            let port = super::ipc_zenoh::free_port(ip)?;
            let zn = super::ipc_zenoh::open(&run, true, ip, port)?;
            if link == Link::CoopZenoh {
                let mut ep =
                    super::ipc_zenoh::CoopZenohEndpoint::open(zn, "bench/ping", "bench/pong")?;
                let (child, _) = spawn_peer(args, link, &run, Some(port.to_string()))?;
                let r = ep.wait_for_peer();
                (
                    r.and_then(|_| ping_pong::<PAD>(&mut ep, args, bar, done)),
                    child,
                )
            } else {
                let mut ep =
                    super::ipc_zenoh::RawZenohEndpoint::open(zn, "bench/ping", "bench/pong")?;
                let (child, _) = spawn_peer(args, link, &run, Some(port.to_string()))?;
                let r = ep.wait_for_peer();
                (
                    r.and_then(|_| ping_pong::<PAD>(&mut ep, args, bar, done)),
                    child,
                )
            }
        }
    };
    let mut child = child;
    if result.is_err() {
        let _ = child.kill();
    }
    let status = child.wait().map_err(|e| BenchError::Peer {
        transport: link.name().into(),
        reason: e.to_string(),
    })?;
    let measured = result?;
    if !status.success() {
        return Err(BenchError::Peer {
            transport: link.name().into(),
            reason: format!("exited with {status}"),
        });
    }
    Ok(measured)
}

fn peer_loop<const PAD: usize>(ep: &mut dyn Endpoint<PAD>, wake: Wake) -> Result<(), BenchError> {
    loop {
        let mut p = receive(ep, wake)?;
        if p.seq == STOP {
            return Ok(());
        }
        p.t_peer_recv = MonotonicClock::read();
        p.t_peer_send = MonotonicClock::read();
        ep.send(&p)?;
    }
}

fn run_peer<const PAD: usize>(args: &IpcPeerArgs) -> Result<(), BenchError> {
    let session = coop_rt::apply(&rt_request(args.wake, args.cpu, args.priority, args.pm_qos));
    let run = RunId::new(&args.run)?;
    let n = names(&run, args.link)?;
    let wake_out = (args.wake == Wake::Event).then_some(n.wake_driver.as_str());
    let node = TransportNode::named("bench-peer").create()?;
    let link_err = |e: std::io::Error| BenchError::Link {
        transport: args.link.name().into(),
        reason: e.to_string(),
    };
    let driver = args.driver_addr.clone().unwrap_or_default();
    let result = match args.link {
        Link::Coop => {
            let mut ep =
                CoopEndpoint::<PAD>::open(&node, &n.pong, &n.ping, wake_out, &n.wake_peer)?;
            println!("READY");
            peer_loop(&mut ep, args.wake)
        }
        Link::Iceoryx2 => {
            let mut ep =
                RawEndpoint::<PAD>::open(node.raw(), &n.pong, &n.ping, wake_out, &n.wake_peer)?;
            println!("READY");
            peer_loop(&mut ep, args.wake)
        }
        Link::Uds => {
            let mine = uds_path(&run, "peer");
            let sock = std::os::unix::net::UnixDatagram::bind(&mine).map_err(link_err)?;
            sock.connect(&driver).map_err(link_err)?;
            sock.set_nonblocking(true).map_err(link_err)?;
            println!("READY {}", mine.display());
            let r = peer_loop::<PAD>(&mut SocketEndpoint::Uds(sock), args.wake);
            let _ = std::fs::remove_file(&mine);
            r
        }
        Link::Udp => {
            // Any local address: the route to the driver picks loopback or the veth.
            let sock = std::net::UdpSocket::bind("0.0.0.0:0").map_err(link_err)?;
            sock.connect(format!("{}:{driver}", args.driver_ip))
                .map_err(link_err)?;
            sock.set_nonblocking(true).map_err(link_err)?;
            println!("READY {}", sock.local_addr().map_err(link_err)?.port());
            peer_loop::<PAD>(&mut SocketEndpoint::Udp(sock), args.wake)
        }
        Link::CoopZenoh | Link::Zenoh => {
            let port: u16 = driver.parse().map_err(|_| BenchError::Argument {
                arg: "--driver-addr",
                reason: format!("{driver:?} is not a TCP port"),
            })?;
            let zn = super::ipc_zenoh::open(&run, false, &args.driver_ip, port)?;
            if args.link == Link::CoopZenoh {
                let mut ep =
                    super::ipc_zenoh::CoopZenohEndpoint::open(zn, "bench/pong", "bench/ping")?;
                ep.wait_for_peer()?;
                println!("READY");
                peer_loop::<PAD>(&mut ep, args.wake)
            } else {
                let mut ep =
                    super::ipc_zenoh::RawZenohEndpoint::open(zn, "bench/pong", "bench/ping")?;
                ep.wait_for_peer()?;
                println!("READY");
                peer_loop::<PAD>(&mut ep, args.wake)
            }
        }
    };
    drop(session);
    result
}

macro_rules! by_payload {
    ($bytes:expr, $f:ident, $($arg:expr),*) => {
        match $bytes {
            32 => $f::<0>($($arg),*),
            64 => $f::<32>($($arg),*),
            128 => $f::<96>($($arg),*),
            256 => $f::<224>($($arg),*),
            512 => $f::<480>($($arg),*),
            1024 => $f::<992>($($arg),*),
            4096 => $f::<4064>($($arg),*),
            16384 => $f::<16352>($($arg),*),
            other => Err(BenchError::Argument {
                arg: "--payload",
                reason: format!("{other} bytes is not one of {PAYLOADS:?}"),
            }),
        }
    };
}

/// Runs the hidden peer (started by [`run`]).
pub fn peer(args: &IpcPeerArgs) -> Result<(), BenchError> {
    by_payload!(args.payload, run_peer, args)
}

/// Runs `coop bench ipc`.
pub fn run(args: &IpcArgs) -> Result<IpcReport, BenchError> {
    if !PAYLOADS.contains(&args.payload) {
        return Err(BenchError::Argument {
            arg: "--payload",
            reason: format!("{} bytes is not one of {PAYLOADS:?}", args.payload),
        });
    }
    if args.count == 0 || args.links.is_empty() {
        return Err(BenchError::Argument {
            arg: "--count/--links",
            reason: "need at least one round trip and one link".into(),
        });
    }
    // Across a veth only the network links make sense: shared memory and Unix sockets do not
    // cross network namespaces' boundaries (they are not networks).
    let veth = if args.across_veth {
        if let Some(l) = args
            .links
            .iter()
            .find(|l| !matches!(l, Link::Udp | Link::Zenoh | Link::CoopZenoh))
        {
            return Err(BenchError::Argument {
                arg: "--across-veth",
                reason: format!(
                    "link {} does not cross a network: use udp, zenoh or coop-zenoh",
                    l.name()
                ),
            });
        }
        Some(Veth::create()?)
    } else {
        None
    };
    let mut placed = args.clone();
    placed.place = veth.as_ref().map(Veth::place).unwrap_or_default();
    let args = &placed;
    set_log_level(LogLevel::Error);
    let machine = MachineFacts::read();
    let session = coop_rt::apply(&rt_request(args.wake, args.cpu, args.priority, args.pm_qos));
    let bar = progress::bar(
        args.count * args.links.len() as u64,
        Duration::from_secs(10),
        "round trips",
    );
    let mut measured = Vec::new();
    for (i, &link) in args.links.iter().enumerate() {
        bar.set_message(link.name());
        let m = by_payload!(
            args.payload,
            measure_link,
            args,
            link,
            &bar,
            i as u64 * args.count
        )?;
        measured.push((link, m));
    }
    bar.finish_and_clear();
    let links: Vec<IpcLinkResult> = measured
        .iter()
        .map(|(link, m)| IpcLinkResult {
            link: *link,
            round_trip: m.rtt.summary(),
            one_way_ping: m.ping.summary(),
            one_way_pong: m.pong.summary(),
        })
        .collect();
    let raw = links
        .iter()
        .find(|l| l.link == Link::Iceoryx2)
        .map(|l| l.round_trip);
    let ratios = match raw {
        Some(r) => links
            .iter()
            .map(|l| {
                (
                    l.link,
                    l.round_trip.p50_ns as f64 / r.p50_ns.max(1) as f64,
                    l.round_trip.p99_ns as f64 / r.p99_ns.max(1) as f64,
                )
            })
            .collect(),
        None => Vec::new(),
    };
    let report = IpcReport {
        schema: IPC_SCHEMA.into(),
        payload_bytes: args.payload,
        count: args.count,
        warmup: args.warmup,
        wake: args.wake,
        machine,
        rt_driver: session.report.clone(),
        links,
        across_veth: args.across_veth,
        round_trip_ratio_vs_iceoryx2: ratios,
    };

    println!(
        "coop bench ipc: {} B, {} round trips per link after {} warm-up, wake {:?} ({}), driver CPU {}, peer CPU {}, PM-QoS 0 {}",
        args.payload, args.count, args.warmup, args.wake,
        if args.wake == Wake::Event { format!("SCHED_FIFO {}, sleep until woken", args.priority) } else { "SCHED_OTHER busy poll".into() },
        args.cpu, args.peer_cpu, if args.pm_qos { "held" } else { "off" }
    );
    for (title, pick) in [
        (
            "round trip",
            (|l: &IpcLinkResult| l.round_trip) as fn(&IpcLinkResult) -> LatencySummary,
        ),
        ("one way, driver -> peer", |l| l.one_way_ping),
        ("one way, peer -> driver", |l| l.one_way_pong),
    ] {
        println!("\n{title}");
        let sums: Vec<LatencySummary> = report.links.iter().map(pick).collect();
        let cols: Vec<(&str, &LatencySummary)> = report
            .links
            .iter()
            .zip(&sums)
            .map(|(l, s)| (l.link.name(), s))
            .collect();
        let label = (report.links.len() >= 2
            && report.links[0].link == Link::Coop
            && report.links[1].link == Link::Iceoryx2)
            .then_some("coop/iox2");
        table::print_latency_table(&cols, label);
    }
    if !report.round_trip_ratio_vs_iceoryx2.is_empty() {
        println!("\nround trip vs raw iceoryx2 (p50, p99):");
        for (link, p50, p99) in &report.round_trip_ratio_vs_iceoryx2 {
            println!("  {:<10} {p50:>6.2} {p99:>6.2}", link.name());
        }
    }
    let rtt_of = |which: Link| {
        report
            .links
            .iter()
            .find(|l| l.link == which)
            .map(|l| l.round_trip)
    };
    if let (Some(c), Some(z)) = (rtt_of(Link::CoopZenoh), rtt_of(Link::Zenoh)) {
        println!(
            "\ncoop's Zenoh frames vs raw Zenoh, round trip (p50, p99): {:.2} {:.2}",
            c.p50_ns as f64 / z.p50_ns.max(1) as f64,
            c.p99_ns as f64 / z.p99_ns.max(1) as f64
        );
    }
    table::print_context(&report.machine, &report.rt_driver);
    if let Some(path) = &args.json {
        output::write_json(path, &report)?;
    }
    if let Some(path) = &args.hist {
        let tags: Vec<(String, &LatencySnapshot)> = measured
            .iter()
            .flat_map(|(l, m)| {
                [
                    (format!("{}-rtt", l.name()), &m.rtt),
                    (format!("{}-ping", l.name()), &m.ping),
                    (format!("{}-pong", l.name()), &m.pong),
                ]
            })
            .collect();
        let entries: Vec<LogEntry<'_>> = tags
            .iter()
            .map(|(t, s)| LogEntry {
                tag: t,
                start: Duration::ZERO,
                length: Duration::from_secs(1),
                snapshot: s,
            })
            .collect();
        output::write_hdr_log(path, &entries)?;
    }
    if let Some(path) = &args.plot {
        let series: Vec<PlotSeries<'_>> = measured
            .iter()
            .map(|(l, m)| PlotSeries {
                name: l.name(),
                snapshot: &m.rtt,
            })
            .collect();
        // Over time: the first link's round trips, one per message (x axis: message index in ms).
        let trace = &measured[0].1.rtt_trace;
        output::write_plot(
            path,
            &format!("coop bench ipc ({} round trip)", measured[0].0.name()),
            &series,
            trace,
            Duration::from_millis(1),
        )?;
    }
    drop(session);
    Ok(report)
}

/// Raw iceoryx2 round trips (128-byte probes, event wake-ups, SCHED_FIFO `priority` when
/// positive) between the calling thread and an echoing `coop bench ipc-peer` on `peer_cpu`:
/// the two-hop baseline of other benchmarks. The caller applies its own RT setup.
pub(crate) fn raw_iceoryx2_round_trips(
    count: u64,
    warmup: u64,
    cpu: usize,
    peer_cpu: usize,
    priority: i32,
) -> Result<LatencySnapshot, BenchError> {
    let args = IpcArgs {
        payload: 128,
        count,
        warmup,
        wake: Wake::Event,
        cpu,
        peer_cpu,
        priority,
        pm_qos: false,
        links: vec![Link::Iceoryx2],
        json: None,
        hist: None,
        plot: None,
        across_veth: false,
        place: PeerPlace::default(),
    };
    let bar = indicatif::ProgressBar::hidden();
    measure_link::<96>(&args, Link::Iceoryx2, &bar, 0).map(|m| m.rtt)
}
