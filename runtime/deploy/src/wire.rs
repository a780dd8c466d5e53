//! The `#[repr(C)]` payloads the processes of `coop run` exchange, and the settings of every
//! service (both ends must open a service with the same settings, so they live here, once).
//!
//! | service | payload | writer → reader |
//! |---|---|---|
//! | `coop/<run>/link/<from>/<to>/tx` | [`WireWave`] | agent `from` → netem |
//! | `coop/<run>/link/<from>/<to>/rx` | [`WireWave`] | netem → agent `to` |
//! | `coop/<run>/agent/<name>/out` | [`AgentOut`] | agent → recorder |
//! | `coop/<run>/agent/<name>/fault` | [`FaultOut`] | agent → recorder, once, as it stops on an error |
//! | `coop/<run>/agent/<name>/fault/seen` | [`FaultSeen`] | recorder → agent: the fault is logged |
//! | `coop/<run>/clock/tick` | [`Tick`] | launcher → every process |
//! | `coop/<run>/ctl/ack` | [`Ack`] | every process → launcher |
//! | `coop/<run>/wake/<process>` | event | any writer → that process |

use coop_engine::agent::{MAX_N, MAX_OUTLINE};
use coop_network::WavePacket;
use coop_transport::{
    Receiver, RunId, Sender, ServiceNames, TransportError, TransportNode, ZeroCopySend,
};

/// Most edge ends one agent process carries in its output sample (the scenario's rule, which
/// `coop check` applies).
pub use coop_scenario::runnable::MAX_ENDS;

/// A wave packet on the shared-memory links, with the monotonic times it passed each hop (ns),
/// for the agent → emulator → agent latency.
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct WireWave {
    pub packet: WavePacket,
    /// `CLOCK_MONOTONIC` when the agent published it (ns).
    pub sent_ns: u64,
    /// When the emulator read it from the tx service (ns).
    pub netem_in_ns: u64,
    /// When the emulator published it on the rx service (ns).
    pub netem_out_ns: u64,
    /// The release instant the emulator scheduled for it (`CLOCK_MONOTONIC`, ns); 0 before
    /// the emulator. `netem_out_ns - due_ns` is the release error.
    pub due_ns: u64,
    /// The agent step meant to read it (real time), [`NO_STEP`] when none is (lock-step, or
    /// an emulator that releases at the exact due time).
    pub due_k: u64,
    /// The emulator's count of packets it published on this link before this one: a reader
    /// that sees it jump knows its queue overflowed (it was stopped) and counts the loss.
    pub release_seq: u64,
}

/// [`WireWave::due_k`] of a packet no particular agent step is meant to read.
pub const NO_STEP: u64 = u64::MAX;

impl WireWave {
    /// A packet as an agent publishes it at `sent_ns`: no emulator stamps yet.
    pub fn sent(packet: WavePacket, sent_ns: u64) -> Self {
        Self {
            packet,
            sent_ns,
            netem_in_ns: 0,
            netem_out_ns: 0,
            due_ns: 0,
            due_k: NO_STEP,
            release_seq: 0,
        }
    }
}

impl coop_transport::FramePayload for WireWave {
    const LEN: usize = coop_network::packet::PACKET_SIZE + 6 * 8;

    fn encode(&self, out: &mut [u8]) {
        let p = coop_network::packet::PACKET_SIZE;
        out[..p].copy_from_slice(&self.packet.encode());
        for (i, v) in [
            self.sent_ns,
            self.netem_in_ns,
            self.netem_out_ns,
            self.due_ns,
            self.due_k,
            self.release_seq,
        ]
        .iter()
        .enumerate()
        {
            out[p + 8 * i..p + 8 * i + 8].copy_from_slice(&v.to_le_bytes());
        }
    }

    fn decode(bytes: &[u8]) -> Option<Self> {
        let p = coop_network::packet::PACKET_SIZE;
        if bytes.len() != Self::LEN {
            return None;
        }
        let packet = WavePacket::decode(&bytes[..p]).ok()?;
        let at = |i: usize| {
            u64::from_le_bytes(bytes[p + 8 * i..p + 8 * i + 8].try_into().expect("8 bytes"))
        };
        Some(Self {
            packet,
            sent_ns: at(0),
            netem_in_ns: at(1),
            netem_out_ns: at(2),
            due_ns: at(3),
            due_k: at(4),
            release_seq: at(5),
        })
    }
}

// SAFETY: WavePacket is #[repr(C)] plain data (integers, f64 arrays), no pointers; the wrapper
// adds only u64 fields.
unsafe impl ZeroCopySend for WireWave {}

/// What the launcher asks for. In lock-step mode one tick per phase and step.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct Tick {
    /// Step index k, or for [`Phase::Start`] the shared start time (`CLOCK_MONOTONIC`, ns).
    pub k: u64,
    /// A [`Phase`] as u32.
    pub phase: u32,
    pub _pad: u32,
}

/// The phases of one lock-step tick, and the run-control messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Phase {
    /// Emulator: read the waves sent at step k-1, release those due at step k.
    Netem = 0,
    /// Agents: run step k.
    Agents = 1,
    /// Recorder: consume the outputs of step k.
    Record = 2,
    /// Real-time mode: start the periodic loops at time `k` (ns).
    Start = 3,
    /// Recorder: drain, write the summary and close the file.
    Finish = 4,
    /// Everyone: exit.
    Stop = 5,
    /// (acks only) the process created its ports and waits for ticks.
    Ready = 6,
    /// (acks only) an agent ran its last step and published its final statistics.
    Done = 7,
}

impl Phase {
    pub fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            0 => Self::Netem,
            1 => Self::Agents,
            2 => Self::Record,
            3 => Self::Start,
            4 => Self::Finish,
            5 => Self::Stop,
            6 => Self::Ready,
            7 => Self::Done,
            _ => return None,
        })
    }
}

/// A process's answer to a tick.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct Ack {
    /// Agents 0..n, then the emulator (n), then the recorder (n + 1).
    pub who: u32,
    pub phase: u32,
    pub k: u64,
}

/// One edge end's tick in an agent's output sample, with its counters so far (the fields of
/// `coop_network::EndCounters`, for the run's link ledger).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct EndOut {
    pub edge: u32,
    pub slot: u32,
    /// Wave sent this step (r-PBC) or zero.
    pub wave: [f64; 2],
    /// Power into the channel at this port (W).
    pub power_w: f64,
    /// Energy into the channel this step at the agent's own period (J).
    pub energy_in_j: f64,
    /// Packets received on this end so far: used, late (stale, duplicate, superseded),
    /// rejected, and buffered now.
    pub received: u64,
    pub used: u64,
    pub late: u64,
    pub rejected: u64,
    pub waiting: u64,
    /// Packets sent on the outgoing link so far.
    pub sent: u64,
    /// Energy drawn from the channel (packet level), released at the port, sent in packets
    /// and emitted at the port, so far (J).
    pub energy_used_j: f64,
    pub energy_released_j: f64,
    pub energy_sent_j: f64,
    pub energy_emitted_j: f64,
    /// Scaled coupling: loop samples with several solutions, and the profile piece taken.
    pub loop_multiple: u64,
    pub loop_taken: [u64; 3],
    /// Packets the emulator released towards this end that never reached it (the receive queue
    /// overflowed while this process was stopped), so far: lost, in the ledger.
    pub rx_dropped: u64,
    /// 1 when no packet arrived for longer than the silence timeout (peer or emulator dead).
    pub silent: u32,
    pub _pad: u32,
}

impl EndOut {
    /// The end's tick and counters.
    pub fn new(
        edge: u32,
        slot: u32,
        tick: &coop_engine::node::EndTick,
        c: &coop_network::EndCounters,
    ) -> Self {
        Self {
            edge,
            slot,
            wave: tick.wave,
            power_w: tick.power_w,
            energy_in_j: tick.energy_in_j,
            received: c.packets_received,
            used: c.packets_used,
            late: c.packets_late,
            rejected: c.packets_rejected,
            waiting: c.packets_waiting,
            sent: c.packets_sent,
            energy_used_j: c.energy_drawn_j,
            energy_released_j: c.energy_released_j,
            energy_sent_j: c.energy_sent_j,
            energy_emitted_j: c.energy_emitted_j,
            loop_multiple: c.loop_multiple,
            loop_taken: c.loop_taken,
            rx_dropped: c.packets_dropped,
            silent: 0,
            _pad: 0,
        }
    }

    /// The counters it carries.
    pub fn counters(&self) -> coop_network::EndCounters {
        coop_network::EndCounters {
            packets_received: self.received,
            packets_used: self.used,
            packets_late: self.late,
            packets_rejected: self.rejected,
            packets_waiting: self.waiting,
            packets_dropped: self.rx_dropped,
            energy_drawn_j: self.energy_used_j,
            energy_released_j: self.energy_released_j,
            packets_sent: self.sent,
            energy_sent_j: self.energy_sent_j,
            energy_emitted_j: self.energy_emitted_j,
            loop_multiple: self.loop_multiple,
            loop_taken: self.loop_taken,
        }
    }
}

/// Timing statistics of an agent's loop (ns); cumulative, complete in the final sample.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct TimingOut {
    pub cycles: u64,
    /// Cycles whose wake-up latency plus compute time exceeded the period.
    pub deadline_misses: u64,
    /// Grid points skipped after late wake-ups.
    pub skipped: u64,
    pub wake_latency_ns: u64,
    pub compute_ns: u64,
    /// Final sample only: wake-up latency quantiles p50, p90, p99, p99.9, p99.99, max.
    pub wake_q_ns: [u64; 6],
    /// Final sample only: compute time p50, p99, max.
    pub compute_q_ns: [u64; 3],
    /// Final sample only: emulator release → read by this agent (ns), p50, p99, max. Includes
    /// the wait for this agent's next cycle (see `process::release` for when a packet leaves).
    pub hop_rx_q_ns: [u64; 3],
    /// Cycles that woke at least [`super::agent::STALL_NS`] late: the process was stopped or
    /// starved. With the step and the lateness of the last one.
    pub stalls: u64,
    pub last_stall_k: u64,
    pub last_stall_ns: u64,
}

/// One agent at one control step: what the recorder needs to write the same MCAP and summary as
/// `coop sim` (signals, edge ticks, running statistics).
#[derive(Debug, Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct AgentOut {
    pub k: u64,
    pub t_s: f64,
    pub n: u32,
    pub m: u32,
    pub outline_len: u32,
    pub ends: u32,
    pub singular: u32,
    /// 1 in the agent's final sample.
    pub last: u32,
    pub q: [f64; MAX_N],
    pub q_dot: [f64; MAX_N],
    pub z: [f64; 2],
    /// `agent.z()` right after measure: what the simulator's edge error uses.
    pub z_edge: [f64; 2],
    pub z_dot: [f64; 2],
    pub r: [f64; 2],
    pub tau: [f64; MAX_N],
    pub tau_c: [f64; 2],
    pub energy_j: f64,
    pub storage_j: f64,
    pub leader_potential_j: f64,
    /// The robot backend's own safety actions so far (`coop_hal::BackendCounters`): command
    /// periods its torque limits changed the input, times its watchdog braked.
    pub limited_steps: u64,
    pub watchdog_brakes: u64,
    pub outline: [[f64; 2]; MAX_OUTLINE],
    pub end: [EndOut; MAX_ENDS],
    pub timing: TimingOut,
}

impl Default for AgentOut {
    fn default() -> Self {
        Self {
            k: 0,
            t_s: 0.0,
            n: 0,
            m: 0,
            outline_len: 0,
            ends: 0,
            singular: 0,
            last: 0,
            q: [0.0; MAX_N],
            q_dot: [0.0; MAX_N],
            z: [0.0; 2],
            z_edge: [0.0; 2],
            z_dot: [0.0; 2],
            r: [0.0; 2],
            tau: [0.0; MAX_N],
            tau_c: [0.0; 2],
            energy_j: 0.0,
            storage_j: 0.0,
            leader_potential_j: 0.0,
            limited_steps: 0,
            watchdog_brakes: 0,
            outline: [[0.0; 2]; MAX_OUTLINE],
            end: [EndOut::default(); MAX_ENDS],
            timing: TimingOut::default(),
        }
    }
}

/// Bytes of a [`FaultOut`]'s text.
pub const FAULT_TEXT: usize = 1024;

/// Why an agent process stopped on an error (a fault of its law or robot: a torque beyond its
/// bound, a reflex, a robot's watchdog; or its transport), sent once after its loop ended and its
/// robot was brought to a safe stop, never from the control step.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct FaultOut {
    /// The step it stopped at, and its time (s).
    pub k: u64,
    pub t_s: f64,
    /// The error with its causes, UTF-8, `len` bytes of `text` (cut at a character boundary).
    pub len: u32,
    pub _pad: u32,
    pub text: [u8; FAULT_TEXT],
}

impl FaultOut {
    /// The record of `what` at step `k`, time `t_s`.
    pub fn new(k: u64, t_s: f64, what: &str) -> Self {
        let mut n = what.len().min(FAULT_TEXT);
        while !what.is_char_boundary(n) {
            n -= 1;
        }
        let mut text = [0u8; FAULT_TEXT];
        text[..n].copy_from_slice(&what.as_bytes()[..n]);
        Self {
            k,
            t_s,
            len: n as u32,
            _pad: 0,
            text,
        }
    }

    /// Its text (what of it is valid UTF-8).
    pub fn what(&self) -> String {
        let n = (self.len as usize).min(FAULT_TEXT);
        String::from_utf8_lossy(&self.text[..n]).into_owned()
    }
}

/// The recorder's answer to a [`FaultOut`]: it is logged, the agent may exit (a sample still
/// queued when its sender's process exits is not delivered).
#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
pub struct FaultSeen {
    pub k: u64,
}

/// The ports of a run, with the settings both ends use.
pub struct Services {
    pub names: ServiceNames,
    /// Agents in the scenario (sizes the control services).
    pub agents: usize,
}

/// Process name of the emulator and the recorder in wake-up service names.
pub const NETEM: &str = "netem";
pub const RECORDER: &str = "recorder";
pub const LAUNCHER: &str = "launcher";

impl Services {
    pub fn new(run: &RunId, agents: usize) -> Self {
        Self {
            names: ServiceNames::for_run(run),
            agents,
        }
    }

    /// Processes that ack: agents, emulator, recorder (a restarted process counts twice).
    fn processes(&self) -> usize {
        self.agents + 2
    }

    pub fn tick_sender(&self, node: &TransportNode) -> Result<Sender<Tick>, TransportError> {
        self.tick(node).sender()
    }

    pub fn tick_receiver(&self, node: &TransportNode) -> Result<Receiver<Tick>, TransportError> {
        self.tick(node).receiver()
    }

    fn tick<'n>(&self, node: &'n TransportNode) -> coop_transport::ChannelBuilder<'n, Tick> {
        node.channel::<Tick>(&self.names.clock_tick())
            .buffered(64)
            .with_ports(1, 2 * self.processes())
    }

    pub fn ack_sender(&self, node: &TransportNode) -> Result<Sender<Ack>, TransportError> {
        self.ack(node)?
            .ringing(&self.names.wake(LAUNCHER)?)
            .sender()
    }

    pub fn ack_receiver(&self, node: &TransportNode) -> Result<Receiver<Ack>, TransportError> {
        self.ack(node)?.receiver()
    }

    fn ack<'n>(
        &self,
        node: &'n TransportNode,
    ) -> Result<coop_transport::ChannelBuilder<'n, Ack>, TransportError> {
        Ok(node
            .channel::<Ack>(&self.names.custom("ctl/ack")?)
            .buffered(4 * self.processes() + 16)
            .with_ports(2 * self.processes(), 1))
    }

    fn wave(node: &TransportNode, service: String) -> coop_transport::ChannelBuilder<'_, WireWave> {
        node.channel::<WireWave>(&service)
            .buffered(256)
            .with_ports(2, 2)
    }

    pub fn link_tx_sender(
        &self,
        node: &TransportNode,
        from: &str,
        to: &str,
    ) -> Result<Sender<WireWave>, TransportError> {
        Self::wave(node, self.names.link_tx(from, to)?).sender()
    }

    /// The agent's tx sender; rings the emulator after every packet.
    pub fn link_tx_sender_ringing(
        &self,
        node: &TransportNode,
        from: &str,
        to: &str,
    ) -> Result<Sender<WireWave>, TransportError> {
        Self::wave(node, self.names.link_tx(from, to)?)
            .ringing(&self.names.wake(NETEM)?)
            .sender()
    }

    pub fn link_tx_receiver(
        &self,
        node: &TransportNode,
        from: &str,
        to: &str,
    ) -> Result<Receiver<WireWave>, TransportError> {
        Self::wave(node, self.names.link_tx(from, to)?).receiver()
    }

    pub fn link_rx_sender(
        &self,
        node: &TransportNode,
        from: &str,
        to: &str,
    ) -> Result<Sender<WireWave>, TransportError> {
        Self::wave(node, self.names.link_rx(from, to)?).sender()
    }

    pub fn link_rx_receiver(
        &self,
        node: &TransportNode,
        from: &str,
        to: &str,
    ) -> Result<Receiver<WireWave>, TransportError> {
        Self::wave(node, self.names.link_rx(from, to)?).receiver()
    }

    fn out<'n>(
        &self,
        node: &'n TransportNode,
        agent: &str,
    ) -> Result<coop_transport::ChannelBuilder<'n, AgentOut>, TransportError> {
        Ok(node
            .channel::<AgentOut>(&self.names.agent_out(agent)?)
            .buffered(4096)
            .with_ports(2, 2))
    }

    pub fn out_sender(
        &self,
        node: &TransportNode,
        agent: &str,
    ) -> Result<Sender<AgentOut>, TransportError> {
        self.out(node, agent)?.sender()
    }

    pub fn out_receiver(
        &self,
        node: &TransportNode,
        agent: &str,
    ) -> Result<Receiver<AgentOut>, TransportError> {
        self.out(node, agent)?.receiver()
    }

    fn fault<'n>(
        &self,
        node: &'n TransportNode,
        agent: &str,
    ) -> Result<coop_transport::ChannelBuilder<'n, FaultOut>, TransportError> {
        Ok(node
            .channel::<FaultOut>(&self.names.custom(&format!("agent/{agent}/fault"))?)
            .buffered(4)
            .with_ports(2, 2))
    }

    /// The agent's fault sender; rings the recorder, which may be waiting for a tick.
    pub fn fault_sender(
        &self,
        node: &TransportNode,
        agent: &str,
    ) -> Result<Sender<FaultOut>, TransportError> {
        self.fault(node, agent)?
            .ringing(&self.names.wake(RECORDER)?)
            .sender()
    }

    pub fn fault_receiver(
        &self,
        node: &TransportNode,
        agent: &str,
    ) -> Result<Receiver<FaultOut>, TransportError> {
        self.fault(node, agent)?.receiver()
    }

    fn fault_seen<'n>(
        &self,
        node: &'n TransportNode,
        agent: &str,
    ) -> Result<coop_transport::ChannelBuilder<'n, FaultSeen>, TransportError> {
        Ok(node
            .channel::<FaultSeen>(&self.names.custom(&format!("agent/{agent}/fault/seen"))?)
            .buffered(4)
            .with_ports(2, 2))
    }

    pub fn fault_seen_sender(
        &self,
        node: &TransportNode,
        agent: &str,
    ) -> Result<Sender<FaultSeen>, TransportError> {
        self.fault_seen(node, agent)?.sender()
    }

    pub fn fault_seen_receiver(
        &self,
        node: &TransportNode,
        agent: &str,
    ) -> Result<Receiver<FaultSeen>, TransportError> {
        self.fault_seen(node, agent)?.receiver()
    }

    /// The waiting end of process `process`'s wake-up.
    pub fn waiter(
        &self,
        node: &TransportNode,
        process: &str,
    ) -> Result<coop_transport::Waiter, TransportError> {
        node.wakeup(&self.names.wake(process)?).waiter()
    }

    pub fn ringer(
        &self,
        node: &TransportNode,
        process: &str,
    ) -> Result<coop_transport::Ringer, TransportError> {
        node.wakeup(&self.names.wake(process)?).ringer()
    }
}

/// Wake-up process name of agent `name`.
pub fn agent_process(name: &str) -> String {
    coop_scenario::runnable::agent_process(name)
}

impl AgentOut {
    /// Its edge ends in use.
    pub fn ends(&self) -> &[EndOut] {
        &self.end[..(self.ends as usize).min(MAX_ENDS)]
    }

    /// Its end of edge `e`, if it has one.
    pub fn end_of(&self, e: usize) -> Option<&EndOut> {
        self.ends().iter().find(|x| x.edge as usize == e)
    }

    /// Whether its lengths fit its arrays: a sample from another host is read only then.
    pub fn is_well_formed(&self) -> bool {
        self.n as usize <= MAX_N
            && self.m as usize <= MAX_N
            && self.outline_len as usize <= MAX_OUTLINE
            && self.ends as usize <= MAX_ENDS
    }
}

/// An agent's samples cross hosts to every host's recorder ([`super::samples_across`]) as
/// their bytes: the struct is `#[repr(C)]` plain numbers without padding (checked by
/// `bytemuck::Pod`), any bit pattern is a value, and the lengths are checked on the way in.
impl coop_transport::FramePayload for AgentOut {
    const LEN: usize = std::mem::size_of::<AgentOut>();

    fn encode(&self, out: &mut [u8]) {
        out[..Self::LEN].copy_from_slice(bytemuck::bytes_of(self));
    }

    fn decode(bytes: &[u8]) -> Option<Self> {
        let s: AgentOut = bytemuck::try_pod_read_unaligned(bytes).ok()?;
        s.is_well_formed().then_some(s)
    }
}
