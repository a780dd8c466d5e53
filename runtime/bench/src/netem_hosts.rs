//! The two emulators of `coop bench netem --across-veth`, as `coop run` places them across two
//! hosts (docs/architecture.md 4.6): the senders' host's emulator forwards each link's packets
//! over Zenoh ([`ForwardLink`]), and the receivers' host's emulator, in a network namespace of
//! its own behind a veth pair, applies the link's delay from the packet's arrival on its own
//! clock ([`DirectedLink::remote`]) and publishes on the rx services. The load, the links and
//! their delays are those of the single-host measurement, so the two stand side by side.

use coop_deploy::hosts::{link_key, REMOTE_QUEUE};
use coop_deploy::netem::{DirectedLink, Emulator, ForwardLink};
use coop_deploy::release::ReleaseSchedule;
use coop_network::{DelayModel, Link, LossModel};
use coop_transport::zenoh::{ArrivalSignal, ZenohEndpoints, ZenohNode};
use coop_transport::{
    Receiver, RunId, TransportNode, Waiter, ZenohPacketReceiver, ZenohPacketSender,
};
use std::time::Duration;

use super::error::BenchError;
use super::netem::{ctl, load_delay_s, wave, Names, NetemPeerArgs, PeerRole};

/// How long the forwarding emulator waits for the other host's to subscribe to every link.
const SUBSCRIBE_TIMEOUT: Duration = Duration::from_secs(15);

fn deploy_error(what: &str) -> impl FnOnce(coop_deploy::DeployError) -> BenchError + '_ {
    move |source| BenchError::Deploy {
        what: format!("benchmark peer ({what})"),
        source: Box::new(source),
    }
}

/// The Zenoh key of load link `i`.
fn key(i: usize) -> String {
    link_key(&format!("bench-sender-{i}"), &format!("bench-receiver-{i}"))
}

/// Runs a forwarding or a remote emulator peer until the driver's stop.
pub(crate) fn peer(args: &NetemPeerArgs, run: &RunId, n: &Names) -> Result<(), BenchError> {
    let endpoint = args.zenoh.clone().ok_or(BenchError::Argument {
        arg: "--zenoh",
        reason: "an emulator across hosts needs the Zenoh endpoint".into(),
    })?;
    let link_err = |e: coop_transport::TransportError| BenchError::Link {
        transport: format!("zenoh ({endpoint})"),
        reason: e.to_string(),
    };
    let node = TransportNode::named("bench-netem").create()?;
    let schedule = ReleaseSchedule::exact(args.epoch_ns);
    // The Zenoh node is kept open until the end (`_zenoh`).
    let (mut emulator, _zenoh, stop, waiter, wake): (_, _, Receiver<u64>, Waiter, &str) =
        match args.role {
            PeerRole::Forward => {
                let endpoints = ZenohEndpoints {
                    listen: Vec::new(),
                    connect: vec![endpoint.clone()],
                    ..ZenohEndpoints::loopback()
                };
                let zenoh = ZenohNode::open(&endpoints, run).map_err(link_err)?;
                let mut forwards = Vec::with_capacity(n.load.len());
                for (i, (tx, _)) in n.load.iter().enumerate() {
                    let out = ZenohPacketSender::best_effort(&zenoh, &key(i), i as u32)?;
                    forwards.push(ForwardLink::new(wave(&node, tx).receiver()?, out));
                }
                // Best-effort frames published before the other end subscribed are lost.
                for (i, f) in forwards.iter().enumerate() {
                    if !f.wait_for_receiver(SUBSCRIBE_TIMEOUT)? {
                        return Err(BenchError::Link {
                            transport: format!("zenoh ({endpoint})"),
                            reason: format!(
                                "the other host's emulator did not subscribe to {} within {} s",
                                key(i),
                                SUBSCRIBE_TIMEOUT.as_secs()
                            ),
                        });
                    }
                }
                (
                    Emulator::across_hosts(Vec::new(), Vec::new(), forwards, None),
                    zenoh,
                    ctl(&node, &n.ctl).receiver()?,
                    node.wakeup(&n.wake_netem).waiter()?,
                    n.wake_netem.as_str(),
                )
            }
            PeerRole::Remote => {
                let endpoints = ZenohEndpoints {
                    listen: vec![endpoint.clone()],
                    connect: Vec::new(),
                    ..ZenohEndpoints::loopback()
                };
                let zenoh = ZenohNode::open(&endpoints, run).map_err(link_err)?;
                let arrival = ArrivalSignal::new()?;
                let ts = 1.0 / args.rate;
                let mut links = Vec::with_capacity(n.load.len());
                let mut ids = Vec::with_capacity(n.load.len());
                for (i, (_, rx)) in n.load.iter().enumerate() {
                    let delay = load_delay_s(args.delay_ms, args.rate, i, args.links);
                    let link = Link::new(
                        DelayModel::constant(delay),
                        LossModel::None,
                        i as u64,
                        ts,
                        coop_network::link::DEFAULT_CAPACITY,
                    );
                    let from_zenoh = ZenohPacketReceiver::new(
                        &zenoh,
                        &key(i),
                        i as u32,
                        REMOTE_QUEUE,
                        arrival.clone(),
                    )?;
                    links.push(DirectedLink::remote(link, from_zenoh, wave(&node, rx).sender()?));
                    ids.push((i, 0));
                }
                (
                    Emulator::across_hosts(links, ids, Vec::new(), Some(arrival)),
                    zenoh,
                    ctl(&node, &n.ctl_remote).receiver()?,
                    node.wakeup(&n.wake_remote).waiter()?,
                    n.wake_remote.as_str(),
                )
            }
            PeerRole::Local => unreachable!("the single-host peer is netem::peer's"),
        };
    println!("READY");
    emulator
        .run_realtime(&schedule, &waiter, wake, || Ok(stop.try_receive()?.is_some()))
        .map_err(deploy_error("netem across hosts"))
}
