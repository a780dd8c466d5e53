//! Every host's recorder sees every agent (docs/architecture.md 4.6): the recorder of each host
//! publishes its own agents' output samples on Zenoh (`samples/<agent>`, reliable, in order)
//! and reads the other hosts' agents from there. Each host's recorder then rebuilds the whole
//! run's summary with the same arithmetic as on one host, and its MCAP holds every agent.
//!
//! Lock-step: at the Record tick of step k every recorder first publishes its agents' samples
//! of k, then waits for the others' ([`SampleExchange::wait_for_step`]); nobody waits before
//! publishing, so no two recorders wait on each other.

use super::error::DeployError;
use super::hosts::{samples_key, REMOTE_SAMPLES};
use super::wire::AgentOut;
use coop_scenario::Scenario;
use coop_transport::zenoh::{ArrivalSignal, ZenohNode};
use coop_transport::{
    PacketReceiver, PacketSender, RunId, TransportError, ZenohPacketReceiver, ZenohPacketSender,
};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Frame link ids of sample streams start here (wave links use 2e + d).
const SAMPLE_LINK_BASE: u32 = 1 << 20;

/// The samples this host's recorder sends and receives across hosts.
pub struct SampleExchange {
    /// This host's agents: (agent index, the reading host's name, the stream to it), one per
    /// agent and other host.
    outgoing: Vec<(usize, String, ZenohPacketSender<AgentOut>)>,
    /// The other hosts' agents: (agent index, its stream).
    incoming: Vec<(usize, ZenohPacketReceiver<AgentOut>)>,
    arrival: ArrivalSignal,
    /// Per incoming stream: its agent's final sample arrived.
    seen_last: Vec<bool>,
    /// Kept open for the streams' lifetime.
    _node: ZenohNode,
}

impl SampleExchange {
    /// Opens this host's recorder session and a stream per agent.
    pub fn open(sc: &Scenario, host: usize, run: &RunId) -> Result<Self, DeployError> {
        let node = super::hosts::emulator_node(sc, host, run)?;
        let arrival = ArrivalSignal::new()?;
        let mut outgoing = Vec::new();
        let mut incoming = Vec::new();
        let me = &sc.hosts[host].name;
        for (i, a) in sc.agents.iter().enumerate() {
            let id = SAMPLE_LINK_BASE + i as u32;
            if a.host == host {
                for (h, reader) in sc.hosts.iter().enumerate() {
                    if h != host {
                        let key = samples_key(&a.name, &reader.name);
                        let tx = ZenohPacketSender::reliable(&node, &key, id)?;
                        outgoing.push((i, reader.name.clone(), tx));
                    }
                }
            } else {
                let key = samples_key(&a.name, me);
                incoming.push((
                    i,
                    ZenohPacketReceiver::new(&node, &key, id, REMOTE_SAMPLES, arrival.clone())?,
                ));
            }
        }
        let seen_last = vec![false; incoming.len()];
        Ok(Self {
            outgoing,
            incoming,
            arrival,
            seen_last,
            _node: node,
        })
    }

    /// Lock-step: waits (at most `timeout`) until every other host's recorder subscribed to this
    /// host's agents, so that no sample of the first step is published to nobody.
    pub fn wait_for_receivers(
        &self,
        timeout: Duration,
        names: &[String],
    ) -> Result<(), DeployError> {
        for (i, reader, out) in &self.outgoing {
            if !out.wait_for_receiver(timeout)? {
                return Err(DeployError::SamplesUnheard {
                    agent: names[*i].clone(),
                    host: reader.clone(),
                    secs: timeout.as_secs(),
                });
            }
        }
        Ok(())
    }

    /// Whether agent `i` runs on another host (its samples come from here, not iceoryx2).
    pub fn is_remote(&self, i: usize) -> bool {
        self.incoming.iter().any(|(j, _)| *j == i)
    }

    /// Sends a sample of one of this host's agents to the other recorders.
    pub fn publish(&mut self, i: usize, s: &AgentOut) -> Result<(), TransportError> {
        for (_, _, out) in self.outgoing.iter_mut().filter(|(j, _, _)| *j == i) {
            out.send(*s)?;
        }
        Ok(())
    }

    /// Moves every sample that arrived from other hosts into the agents' queues.
    pub fn drain_into(&mut self, queues: &mut [VecDeque<AgentOut>]) -> Result<(), TransportError> {
        self.arrival.drain();
        for ((i, rx), seen) in self.incoming.iter_mut().zip(self.seen_last.iter_mut()) {
            while let Some(s) = rx.try_receive()? {
                *seen |= s.last == 1;
                queues[*i].push_back(s);
            }
        }
        Ok(())
    }

    /// At the end: waits until every other host's agent's final sample arrived (its counters
    /// complete the links' ledgers), at most `timeout`; returns the agents still missing.
    pub fn wait_for_last(
        &mut self,
        queues: &mut [VecDeque<AgentOut>],
        timeout: Duration,
    ) -> Result<Vec<usize>, TransportError> {
        let since = Instant::now();
        loop {
            self.drain_into(queues)?;
            let missing: Vec<usize> = self
                .incoming
                .iter()
                .zip(&self.seen_last)
                .filter(|(_, seen)| !**seen)
                .map(|((i, _), _)| *i)
                .collect();
            if missing.is_empty() || since.elapsed() > timeout {
                return Ok(missing);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Lock-step: waits until every other host's agent sent its sample of step `k` (or its
    /// last one), moving them into the queues. An error names the agents still missing after
    /// `timeout`.
    pub fn wait_for_step(
        &mut self,
        k: u64,
        queues: &mut [VecDeque<AgentOut>],
        timeout: Duration,
        names: &[String],
    ) -> Result<(), DeployError> {
        let since = Instant::now();
        loop {
            self.drain_into(queues)?;
            let missing: Vec<&str> = self
                .incoming
                .iter()
                .map(|(i, _)| *i)
                .filter(|i| !queues[*i].back().is_some_and(|s| s.k >= k || s.last == 1))
                .map(|i| names[i].as_str())
                .collect();
            if missing.is_empty() {
                return Ok(());
            }
            if since.elapsed() > timeout {
                return Err(DeployError::RemoteSamples {
                    k,
                    agents: missing.join(", "),
                    ms: timeout.as_millis(),
                });
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Samples from other hosts refused so far (another run, undecodable) and dropped because
    /// the recorder fell behind.
    pub fn refused(&self) -> (u64, u64) {
        self.incoming.iter().fold((0, 0), |(r, o), (_, rx)| {
            (r + rx.rejected(), o + rx.overflowed())
        })
    }
}
