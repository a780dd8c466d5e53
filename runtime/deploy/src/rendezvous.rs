//! How the launchers of a run across hosts meet, start together, tick together and notice each
//! other's end, over Zenoh. Barriers are liveliness tokens (robust to who starts first: a token
//! that exists is seen by every later watcher); lock-step ticks and acks are reliable frames.
//!
//! 1. **Meeting.** Every launcher declares `coop/meet/<scenario>/hello/<host>/<sha>` (the
//!    SHA-256 prefix of the scenario bytes it validated). The leading host (the first of the
//!    scenario's `[[hosts]]`) waits until every host is there with the same scenario, then
//!    declares `coop/meet/<scenario>/run/<run id>`; the others take the run id from it. A host
//!    that does not come within the timeout, or comes with another scenario, is named.
//! 2. **Start.** Each launcher starts its processes, and once they are ready declares
//!    `coop/<run>/ready/<host>`. The leader, once every host is ready, declares
//!    `coop/<run>/go`; every host starts its loops [`START_DELAY`] after it sees that (the
//!    hosts' clocks are not compared: each counts from its own reading).
//! 3. **Ticks** (lock-step): the leader publishes each phase on `ctl/tick`; every other
//!    launcher relays it to its processes and acks on `ctl/ack/<host>` once they all acked.
//! 4. **Presence.** `coop/<run>/alive/<host>` lives as long as the host's launcher: a host
//!    whose processes were killed, or whose network went silent for a lease, disappears.
//! 5. **End.** `coop/<run>/done/<host>` when a host's agents finished; each waits (bounded) for
//!    the others before stopping its emulator, so packets still on their way are counted.

use super::wire::Phase;
use coop_scenario::Scenario;
use coop_transport::zenoh::{
    frame, AliveToken, ArrivalSignal, FrameKind, FrameReceiver, FrameSender, PresenceWatch,
    ZenohNode,
};
use coop_transport::RunId;
use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

mod error;
pub use error::RendezvousError;

/// After the leader's go, every host starts its loops this much later (ns): room for the go to
/// reach every host (one network latency) and for each to arm its loops.
pub const START_DELAY_NS: u64 = 200_000_000;
pub const START_DELAY: Duration = Duration::from_nanos(START_DELAY_NS);

/// How long hosts wait for each other to meet and to be ready.
pub const MEET_TIMEOUT: Duration = Duration::from_secs(60);

/// A scenario name as one chunk of a Zenoh key.
fn key_chunk(s: &str) -> String {
    let c: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if c.is_empty() {
        "scenario".into()
    } else {
        c
    }
}

/// This launcher's place in a run across hosts.
pub struct HostLink {
    pub run: RunId,
    pub me: String,
    pub leader: bool,
    /// The other hosts, by name.
    pub others: Vec<String>,
    node: ZenohNode,
    arrival: ArrivalSignal,
    _alive: AliveToken,
    alive: PresenceWatch,
    /// Hosts seen alive, and those that left (with when this launcher learnt it).
    present: BTreeSet<String>,
    left: BTreeMap<String, Instant>,
    tick_tx: Option<FrameSender>,
    tick_rx: Option<FrameReceiver>,
    ack_tx: Option<FrameSender>,
    ack_rx: Vec<(String, FrameReceiver)>,
    _ready: Option<AliveToken>,
    _go: Option<AliveToken>,
    _done: Option<AliveToken>,
}

/// Meets the other hosts of `sc` as host `me` with the scenario's `sha` (hex): returns the run.
pub fn meet(
    sc: &Scenario,
    me: usize,
    sha: &str,
    timeout: Duration,
) -> Result<HostLink, RendezvousError> {
    let host = &sc.hosts[me];
    let leader = me == 0;
    let sha16 = &sha[..16.min(sha.len())];
    let scn = key_chunk(&sc.name);
    let endpoints = super::hosts::launcher_endpoints(host);
    let meet_node = ZenohNode::open_under(
        &endpoints,
        &format!("coop/meet/{scn}"),
        frame::tag_of(sha.as_bytes()),
    )
    .map_err(|source| RendezvousError::Session {
        host: host.name.clone(),
        endpoints: endpoints.describe(),
        source,
    })?;
    let arrival = ArrivalSignal::new()?;
    let _hello = meet_node.declare_alive(&format!("hello/{}/{sha16}", host.name))?;
    let others: Vec<String> = sc
        .hosts
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != me)
        .map(|(_, h)| h.name.clone())
        .collect();
    let since = Instant::now();
    let run = if leader {
        let hellos = meet_node.watch_alive("hello/**", Some(arrival.clone()))?;
        let mut seen: BTreeMap<String, String> = BTreeMap::new();
        loop {
            for c in hellos.changes() {
                let mut parts = c.key.split('/');
                let (_, h, s) = (parts.next(), parts.next(), parts.next());
                if let (Some(h), Some(s)) = (h, s) {
                    if c.alive {
                        seen.insert(h.to_string(), s.to_string());
                    } else {
                        seen.remove(h);
                    }
                }
            }
            for o in &others {
                if let Some(s) = seen.get(o) {
                    if s != sha16 {
                        return Err(RendezvousError::OtherScenario {
                            host: o.clone(),
                            theirs: s.clone(),
                            ours: sha16.to_string(),
                        });
                    }
                }
            }
            if others.iter().all(|o| seen.contains_key(o)) {
                break;
            }
            if since.elapsed() > timeout {
                let missing: Vec<String> = others
                    .iter()
                    .filter(|o| !seen.contains_key(*o))
                    .cloned()
                    .collect();
                return Err(RendezvousError::DidNotCome {
                    hosts: missing,
                    secs: timeout.as_secs(),
                    scenario: sc.name.clone(),
                    listen: host.listen.join(", "),
                });
            }
            wait(&arrival, Duration::from_millis(50));
        }
        RunId::fresh()
    } else {
        let runs = meet_node.watch_alive("run/*", Some(arrival.clone()))?;
        loop {
            if let Some(c) = runs.changes().into_iter().rev().find(|c| c.alive) {
                let id = c.key.rsplit('/').next().unwrap_or_default().to_string();
                break RunId::new(&id)
                    .map_err(|source| RendezvousError::BadRunId { id, source })?;
            }
            if since.elapsed() > timeout {
                return Err(RendezvousError::NoRunAnnounced {
                    leader: sc.hosts[0].name.clone(),
                    secs: timeout.as_secs(),
                });
            }
            wait(&arrival, Duration::from_millis(50));
        }
    };
    let announce = if leader {
        Some(meet_node.declare_alive(&format!("run/{}", run.as_str()))?)
    } else {
        None
    };
    let node = meet_node.with_prefix(&format!("coop/{}", run.as_str()), frame::run_tag(&run));
    let alive_token = node.declare_alive(&format!("alive/{}", host.name))?;
    let alive = node.watch_alive("alive/*", Some(arrival.clone()))?;
    let (tick_tx, tick_rx, ack_tx, ack_rx) = if leader {
        let mut acks = Vec::new();
        for o in &others {
            acks.push((
                o.clone(),
                node.frame_receiver(
                    &format!("ctl/ack/{o}"),
                    CONTROL_LINK,
                    4096,
                    Some(arrival.clone()),
                )?,
            ));
        }
        (
            Some(node.reliable_frame_sender("ctl/tick", CONTROL_LINK)?),
            None,
            None,
            acks,
        )
    } else {
        (
            None,
            Some(node.frame_receiver("ctl/tick", CONTROL_LINK, 4096, Some(arrival.clone()))?),
            Some(node.reliable_frame_sender(&format!("ctl/ack/{}", host.name), CONTROL_LINK)?),
            Vec::new(),
        )
    };
    // The announcement is kept until every host has joined the run (their alive tokens).
    let mut link = HostLink {
        run,
        me: host.name.clone(),
        leader,
        others,
        node,
        arrival,
        _alive: alive_token,
        alive,
        present: BTreeSet::new(),
        left: BTreeMap::new(),
        tick_tx,
        tick_rx,
        ack_tx,
        ack_rx,
        _ready: None,
        _go: None,
        _done: None,
    };
    let since = Instant::now();
    while !link.others.iter().all(|o| link.present.contains(o)) {
        link.presence();
        if since.elapsed() > timeout {
            return Err(RendezvousError::DidNotJoin {
                hosts: link.missing(),
                run: link.run.to_string(),
            });
        }
        wait(&link.arrival, Duration::from_millis(20));
    }
    drop(announce);
    drop(_hello);
    Ok(link)
}

/// The control channel's link id in frames.
const CONTROL_LINK: u32 = u32::MAX - 1;

fn wait(arrival: &ArrivalSignal, timeout: Duration) {
    let mut pfd = libc::pollfd {
        fd: arrival.raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd on our eventfd; a signal may end the wait early.
    unsafe {
        libc::poll(
            &mut pfd,
            1,
            timeout.as_millis().min(i32::MAX as u128) as i32,
        )
    };
    arrival.drain();
}

/// A lock-step tick as a control payload: phase (u32) and step (u64).
fn tick_payload(phase: Phase, k: u64) -> [u8; 12] {
    let mut b = [0u8; 12];
    b[..4].copy_from_slice(&(phase as u32).to_le_bytes());
    b[4..].copy_from_slice(&k.to_le_bytes());
    b
}

fn read_tick(f: &coop_transport::zenoh::Frame) -> Option<(Phase, u64)> {
    let p = f.payload();
    if f.kind != FrameKind::Control || p.len() != 12 {
        return None;
    }
    let phase = Phase::from_u32(u32::from_le_bytes(p[..4].try_into().ok()?))?;
    Some((phase, u64::from_le_bytes(p[4..].try_into().ok()?)))
}

impl HostLink {
    /// Takes the liveliness changes: hosts that came, left or came back. Returns the events.
    pub fn presence(&mut self) -> Vec<String> {
        let mut events = Vec::new();
        for c in self.alive.changes() {
            let Some(h) = c.key.strip_prefix("alive/") else {
                continue;
            };
            if h == self.me {
                continue;
            }
            if c.alive {
                if self.present.insert(h.to_string()) && self.left.remove(h).is_some() {
                    events.push(format!("host {h} is back in the run"));
                }
            } else if self.present.remove(h) {
                self.left.insert(h.to_string(), c.at);
                events.push(format!(
                    "host {h} left the run: its launcher's Zenoh session closed or went silent (its processes were stopped or killed, or the network to it is down)"
                ));
            }
        }
        events
    }

    /// Hosts expected but not present now.
    pub fn missing(&self) -> Vec<String> {
        self.others
            .iter()
            .filter(|o| !self.present.contains(*o))
            .cloned()
            .collect()
    }

    /// Hosts that left and have not come back, with when this launcher learnt it.
    pub fn gone(&self) -> &BTreeMap<String, Instant> {
        &self.left
    }

    /// The wake-up Zenoh rings (ticks, acks, presence).
    pub fn arrival(&self) -> &ArrivalSignal {
        &self.arrival
    }

    /// Start barrier: this host's processes are ready; returns once every host is and the
    /// leader said go, with this host's `CLOCK_MONOTONIC` start instant.
    pub fn start_together(&mut self, timeout: Duration) -> Result<u64, RendezvousError> {
        self._ready = Some(self.node.declare_alive(&format!("ready/{}", self.me))?);
        let since = Instant::now();
        if self.leader {
            let ready = self
                .node
                .watch_alive("ready/*", Some(self.arrival.clone()))?;
            let mut seen = BTreeSet::new();
            loop {
                for c in ready.changes() {
                    if let Some(h) = c.key.strip_prefix("ready/") {
                        if c.alive {
                            seen.insert(h.to_string());
                        }
                    }
                }
                if self.others.iter().all(|o| seen.contains(o)) {
                    break;
                }
                if since.elapsed() > timeout {
                    let missing: Vec<String> = self
                        .others
                        .iter()
                        .filter(|o| !seen.contains(*o))
                        .cloned()
                        .collect();
                    return Err(RendezvousError::NotReady {
                        hosts: missing,
                        secs: timeout.as_secs(),
                    });
                }
                wait(&self.arrival, Duration::from_millis(20));
            }
            self._go = Some(self.node.declare_alive("go")?);
            Ok(coop_rt::MonotonicClock::read() + START_DELAY_NS)
        } else {
            let go = self.node.watch_alive("go", Some(self.arrival.clone()))?;
            loop {
                if let Some(c) = go.changes().into_iter().find(|c| c.alive) {
                    // Counted from when this host learnt of it, on its own clock.
                    let seen_ns = coop_rt::MonotonicClock::read()
                        .saturating_sub(c.at.elapsed().as_nanos() as u64);
                    return Ok(seen_ns + START_DELAY_NS);
                }
                if since.elapsed() > timeout {
                    return Err(RendezvousError::NotStarted {
                        leader: self.leader_name(),
                        secs: timeout.as_secs(),
                    });
                }
                wait(&self.arrival, Duration::from_millis(20));
            }
        }
    }

    fn leader_name(&self) -> String {
        if self.leader {
            self.me.clone()
        } else {
            self.others.first().cloned().unwrap_or_default()
        }
    }

    /// Leader, lock-step: publishes phase `phase` of step `k` to the other launchers.
    pub fn send_tick(&mut self, phase: Phase, k: u64) -> Result<(), RendezvousError> {
        if let Some(tx) = self.tick_tx.as_mut() {
            tx.send_control(k, &tick_payload(phase, k))?;
        }
        Ok(())
    }

    /// Leader, lock-step: waits until every other host acked `phase` of step `k`.
    pub fn wait_acks(
        &mut self,
        phase: Phase,
        k: u64,
        timeout: Duration,
    ) -> Result<(), RendezvousError> {
        let mut missing: BTreeSet<String> = self.ack_rx.iter().map(|(h, _)| h.clone()).collect();
        let since = Instant::now();
        while !missing.is_empty() {
            for (h, rx) in &self.ack_rx {
                while let Some(f) = rx.try_receive() {
                    if read_tick(&f) == Some((phase, k)) {
                        missing.remove(h);
                    }
                }
            }
            if missing.is_empty() {
                break;
            }
            let events = self.presence();
            if let Some(h) = missing.iter().find(|h| self.left.contains_key(*h)) {
                return Err(RendezvousError::HostLeft {
                    host: h.clone(),
                    phase,
                    k,
                    event: events.first().cloned(),
                });
            }
            if since.elapsed() > timeout {
                return Err(RendezvousError::AckTimeout {
                    hosts: missing.iter().cloned().collect(),
                    phase,
                    k,
                    ms: timeout.as_millis(),
                });
            }
            if let Some(sig) = super::signals::stop_requested() {
                return Err(RendezvousError::Stopped {
                    signal: super::signals::name(sig),
                });
            }
            wait(&self.arrival, Duration::from_millis(5));
        }
        Ok(())
    }

    /// Follower, lock-step: the leader's next tick (within `timeout`).
    pub fn next_tick(&mut self, timeout: Duration) -> Result<(Phase, u64), RendezvousError> {
        let since = Instant::now();
        loop {
            if let Some(rx) = &self.tick_rx {
                while let Some(f) = rx.try_receive() {
                    if let Some(t) = read_tick(&f) {
                        return Ok(t);
                    }
                }
            }
            self.presence();
            if self.left.contains_key(&self.leader_name()) {
                return Err(RendezvousError::LeaderLeft {
                    leader: self.leader_name(),
                });
            }
            if since.elapsed() > timeout {
                return Err(RendezvousError::TickTimeout {
                    leader: self.leader_name(),
                    secs: timeout.as_secs(),
                });
            }
            if let Some(sig) = super::signals::stop_requested() {
                return Err(RendezvousError::Stopped {
                    signal: super::signals::name(sig),
                });
            }
            wait(&self.arrival, Duration::from_millis(5));
        }
    }

    /// Follower, lock-step: acks `phase` of step `k` to the leader.
    pub fn ack(&mut self, phase: Phase, k: u64) -> Result<(), RendezvousError> {
        if let Some(tx) = self.ack_tx.as_mut() {
            tx.send_control(k, &tick_payload(phase, k))?;
        }
        Ok(())
    }

    /// End barrier: this host's agents are done; waits (at most `timeout`) for the other hosts
    /// that are still present. Returns the hosts that did not finish.
    pub fn finish_together(&mut self, timeout: Duration) -> Result<Vec<String>, RendezvousError> {
        self._done = Some(self.node.declare_alive(&format!("done/{}", self.me))?);
        let done = self
            .node
            .watch_alive("done/*", Some(self.arrival.clone()))?;
        let mut seen = BTreeSet::new();
        let since = Instant::now();
        loop {
            for c in done.changes() {
                if let Some(h) = c.key.strip_prefix("done/") {
                    if c.alive {
                        seen.insert(h.to_string());
                    }
                }
            }
            self.presence();
            let waiting: Vec<String> = self
                .others
                .iter()
                .filter(|o| !seen.contains(*o) && !self.left.contains_key(*o))
                .cloned()
                .collect();
            if waiting.is_empty() || since.elapsed() > timeout {
                return Ok(waiting);
            }
            if super::signals::stop_requested().is_some() {
                return Ok(waiting);
            }
            wait(&self.arrival, Duration::from_millis(20));
        }
    }
}
