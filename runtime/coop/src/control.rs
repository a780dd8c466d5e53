//! One cooperative agent in the caller's loop: [`CooperativeAgent::step`] runs one control period
//! (measure, receive, exchange waves, command), and [`CooperativeAgent::control`] runs the whole
//! loop with a per-step callback, as `franka::Robot::control(callback)` does for one robot.
//!
//! The agent is the engine's [`Node`]: the same object the simulator and the agent processes
//! step, in the same order, so an agent driven from here over the scenario's simulated links
//! equals `coop sim` to the bit (`runtime/coop/tests/control.rs`).

use std::ops::ControlFlow;

use coop_engine::agent::{Agent, AgentFault, Signals};
use coop_engine::build;
use coop_engine::node::{EdgeBuildError, EndTick, Node};
use coop_hal::ClockSource;
use coop_network::WavePacket;
use coop_rt::{Clock, MonoNanos};
use coop_scenario::{BackendSpec, Scenario};

/// What carries an agent's wave packets: one directed channel per edge end.
///
/// [`SimulatedNetwork`](crate::SimulatedNetwork) is the scenario's simulated network (delay and
/// loss models) in this process; a deployment puts iceoryx2 or Zenoh behind the same two calls.
pub trait AgentLinks {
    /// Hands every packet for end `slot` (0 = the edge's `a`, 1 = `b`) of edge `edge` that is due
    /// at `t_s` (s) to `deliver`.
    fn deliver_due(
        &mut self,
        edge: usize,
        slot: usize,
        t_s: f64,
        deliver: &mut dyn FnMut(&WavePacket),
    );
    /// Sends `packet` from end `slot` of edge `edge` at `t_s` (s).
    fn send(&mut self, edge: usize, slot: usize, packet: &WavePacket, t_s: f64);
}

/// Why an agent could not be built or stepped.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error("scenario {scenario}: no agent named {name:?} (agents: {known})")]
    UnknownAgent {
        scenario: String,
        name: String,
        known: String,
    },
    #[error(transparent)]
    Edge(#[from] EdgeBuildError),
    /// Opening the robot the scenario names (a Panda over FCI, an Elisa-3 station).
    #[error("agent {agent}: opening its robot")]
    Robot {
        agent: String,
        #[source]
        source: coop_deploy::robot::RobotError,
    },
    /// The law or the robot refused a step; the robot has been brought to a safe stop.
    #[error("agent {agent} at step {k} (t = {t_s:.3} s): {fault}")]
    Fault {
        agent: String,
        k: u64,
        t_s: f64,
        #[source]
        fault: Box<AgentFault>,
    },
}

/// What the callback of [`CooperativeAgent::control`] sees after each step.
pub struct Step<'a> {
    /// Control step (of the scenario's period) and its time (s).
    pub k: u64,
    pub t_s: f64,
    /// q, q_dot, z, z_dot, the output sent to the neighbours, tau, the cooperative input...
    pub signals: &'a Signals,
    /// What each edge end did this step, in edge order: its force, wave and channel power.
    pub ends: &'a [EndTick],
}

/// A cooperative agent of a scenario on its robot, with its ends of every edge it is on.
pub struct CooperativeAgent {
    name: String,
    node: Node,
    period_s: f64,
    steps: u64,
    k: u64,
    ticks: Vec<EndTick>,
    started: bool,
}

impl CooperativeAgent {
    /// Agent `name` of `scenario` on the robot its `backend` names: the simulated plant, or a
    /// real robot, which is opened (connected, reading state) here and powered by the first
    /// step or [`control`](Self::control).
    pub fn from_scenario(scenario: &Scenario, name: &str) -> Result<Self, ControlError> {
        let index = Self::index(scenario, name)?;
        let agent = match scenario.agents[index].backend {
            BackendSpec::Sim => build::agent(&scenario.agents[index], scenario),
            _ => coop_deploy::robot::agent(scenario, index).map_err(|source| {
                ControlError::Robot {
                    agent: name.to_string(),
                    source,
                }
            })?,
        };
        Self::with_agent(scenario, name, agent)
    }

    /// Agent `name` of `scenario` with `agent` in place of the one the scenario describes: a
    /// law of your own ([`coop_agents::laws::CooperativeLaw`]) on a backend of your choice
    /// ([`coop_engine::agent::RobotAgent`]). Its edges, leader term and period come from the
    /// scenario.
    pub fn with_agent(
        scenario: &Scenario,
        name: &str,
        agent: Box<dyn Agent>,
    ) -> Result<Self, ControlError> {
        let index = Self::index(scenario, name)?;
        let node = Node::new(index, agent, scenario)?;
        let ticks = vec![EndTick::default(); node.ends.len()];
        Ok(Self {
            name: name.to_string(),
            node,
            period_s: scenario.period_s,
            steps: (scenario.duration_s / scenario.period_s).round() as u64,
            k: 0,
            ticks,
            started: false,
        })
    }

    fn index(scenario: &Scenario, name: &str) -> Result<usize, ControlError> {
        scenario
            .agents
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| ControlError::UnknownAgent {
                scenario: scenario.name.clone(),
                name: name.to_string(),
                known: scenario
                    .agents
                    .iter()
                    .map(|a| a.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// The agent's name in the scenario.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The next control step to run.
    pub fn next_step(&self) -> u64 {
        self.k
    }

    /// The scenario's last control step (`duration_s / period_s`).
    pub fn last_step(&self) -> u64 {
        self.steps
    }

    /// The engine's node (the agent, its edge ends, its leader term).
    pub fn node(&self) -> &Node {
        &self.node
    }

    /// The latest step's signals.
    pub fn signals(&self) -> &Signals {
        self.node.agent.signals()
    }

    /// One control period at step [`next_step`](Self::next_step): measure, take the packets due
    /// from `links`, step every edge end (sending its packet), command the robot, and (for a
    /// simulated plant) integrate over the period. Allocation-free after the first call.
    ///
    /// Several agents in one loop may be stepped one after the other: a packet sent at step `k`
    /// is due at `k + 1` at the earliest (the canonical "no delay" is one period), so the order
    /// of the agents within a step does not matter.
    ///
    /// On a fault the robot is brought to a safe stop and the error names the step.
    pub fn step(&mut self, links: &mut impl AgentLinks) -> Result<Step<'_>, ControlError> {
        let (k, t) = (self.k, self.k as f64 * self.period_s);
        if !self.started {
            self.started = true;
            self.node.agent.start().map_err(|f| self.fault(k, t, f))?;
        }
        if let Err(f) = self.node.measure(k) {
            return Err(self.fault(k, t, f));
        }
        let node = &mut self.node;
        for j in 0..node.ends.len() {
            let (edge, slot) = (node.ends[j].edge, node.ends[j].slot);
            let end = &mut node.ends[j];
            links.deliver_due(edge, slot, t, &mut |p| end.receive(p));
        }
        let ticks = &mut self.ticks;
        let mut j = 0;
        node.exchange(k, t, |end, tick, packet| {
            ticks[j] = *tick;
            j += 1;
            if let Some(p) = packet {
                links.send(end.edge, end.slot, p, t);
            }
        });
        if let Err(f) = self.node.command(k, t) {
            return Err(self.fault(k, t, f));
        }
        // The caller's clock moves on by one control period (as in `coop sim` and the agent
        // processes: a slower agent's plant integrates its own period in steps of this one).
        if k < self.steps {
            self.node.agent.advance(self.period_s);
        }
        self.k += 1;
        Ok(Step {
            k,
            t_s: t,
            signals: self.node.agent.signals(),
            ends: &self.ticks,
        })
    }

    /// Runs the agent until the scenario's last step or until `callback` breaks, then brings
    /// the robot to a safe stop. Returns the number of steps run.
    ///
    /// Pacing: a robot with its own clock (the Panda's 1 kHz FCI stream) paces the loop by
    /// itself; otherwise each step starts on `clock`'s absolute grid of the scenario's period
    /// from the call (pass [`coop_rt::MonotonicClock`] for real time, a clock of your own for
    /// tests or for a loop faster than real time).
    pub fn control<L: AgentLinks, C: Clock>(
        &mut self,
        links: &mut L,
        clock: &C,
        mut callback: impl FnMut(&Step<'_>) -> ControlFlow<()>,
    ) -> Result<u64, ControlError> {
        let paced_by_robot = matches!(self.node.agent.clock(), ClockSource::Backend { .. });
        let period_ns = (self.period_s * self.node.every as f64 * 1e9).round() as MonoNanos;
        let start = clock.now();
        let first = self.k;
        let result = loop {
            if self.k > self.steps {
                break Ok(());
            }
            if !paced_by_robot && self.node.acts_at(self.k) {
                let own = (self.k - first) / self.node.every;
                clock.sleep_until(start + own * period_ns);
            }
            match self.step(links) {
                Ok(step) => {
                    if callback(&step).is_break() {
                        break Ok(());
                    }
                }
                Err(e) => break Err(e),
            }
        };
        let stopped = self.node.agent.stop();
        // A later step or `control` powers the robot again.
        self.started = false;
        result?;
        let k = self.k;
        stopped.map_err(|f| self.fault(k, k as f64 * self.period_s, f))?;
        Ok(self.k - first)
    }

    /// Brings the robot to a safe stop (safe to call repeatedly; dropping the agent does too
    /// for the robots coop drives).
    pub fn stop(&mut self) -> Result<(), ControlError> {
        let k = self.k;
        self.started = false;
        self.node
            .agent
            .stop()
            .map_err(|f| self.fault(k, k as f64 * self.period_s, f))
    }

    fn fault(&mut self, k: u64, t_s: f64, fault: AgentFault) -> ControlError {
        // Whatever failed, the robot does not stay powered.
        let _ = self.node.agent.stop();
        self.started = false;
        ControlError::Fault {
            agent: self.name.clone(),
            k,
            t_s,
            fault: Box::new(fault),
        }
    }
}
