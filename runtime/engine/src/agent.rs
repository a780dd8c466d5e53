//! One agent: a model, a cooperative law and a robot behind [`RobotBackend`] (the simulated plant
//! of `coop_hal::sim`, or a real robot), behind an object-safe trait so that a network of
//! different models can be stepped in one loop. The law seam itself, [`CooperativeLaw`], lives
//! with the laws in `coop-agents` and is generic in the cooperative dimension L.
//!
//! The engine instantiates it at L = 2 (the plane) for every agent: the paper's networks
//! cooperate in the plane, and the wave packets (`coop_network::WavePacket`), the recorder's
//! samples and the edge couplings are laid out for two cooperative coordinates. A 3-D network
//! would need those made generic too; that is not cheap and not needed by any shipped scenario.

use coop_agents::laws::CooperativeLaw;
use coop_agents::{MechanicalModel, Vector};
use coop_hal::{
    BackendCounters, BackendError, ClockSource, JointCommand, Lifecycle, RobotBackend,
    SimulatedBackend, TorqueLimits,
};

pub type V2 = Vector<2>;

/// Largest configuration dimension the runtime's agents have (Panda: 7).
pub const MAX_N: usize = 8;
/// Most outline points an agent draws.
pub const MAX_OUTLINE: usize = 10;

/// Signals of one agent at the current step, in flat arrays (no allocation).
#[derive(Clone, Copy, Debug, Default)]
pub struct Signals {
    pub n: usize,
    pub m: usize,
    pub q: [f64; MAX_N],
    pub q_dot: [f64; MAX_N],
    pub z: [f64; 2],
    pub z_dot: [f64; 2],
    pub y: [f64; 2],
    pub tau: [f64; MAX_N],
    pub coop: [f64; 2],
    /// The model's energy `H(q, q_dot)` (J), eq. 1c, for observers only: not computed (left at
    /// its last value) while the agent is unobserved ([`Agent::set_observed`]).
    pub energy_j: f64,
    pub storage_j: f64,
    pub singular: bool,
    /// The model's outline (`MechanicalModel::outline`), for observers only, as `energy_j`.
    pub outline: [[f64; 2]; MAX_OUTLINE],
    pub outline_len: usize,
}

/// Why a step could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum AgentFault {
    #[error(
        "non-finite input tau = {tau:?} at t = {t_s:.4} s (state q = {q:?}); refusing to apply it"
    )]
    NonFiniteInput {
        t_s: f64,
        tau: Vec<f64>,
        q: Vec<f64>,
    },
    /// The law asked for more than the agent's bound on an input (the scenario's
    /// `torque_limit`, the robot's documented limit, or the stated ceiling of a simulated model:
    /// [`coop_scenario::AgentSpec::torque_bound`]). Nothing of the step was sent or published.
    #[error(
        "input {input} commands {value:e} at t = {t_s:.4} s, beyond its bound {bound} ({from}); the agent stops before sending it (tau = {tau:?}, state q = {q:?})"
    )]
    TorqueLimit {
        t_s: f64,
        /// Index j of the input, |tau_j| > bound.
        input: usize,
        /// The commanded tau_j (net of what the robot adds itself, gravity on a Panda).
        value: f64,
        bound: f64,
        /// Where the bound comes from (`torque_limit`, a documented limit, the default bound).
        from: &'static str,
        tau: Vec<f64>,
        q: Vec<f64>,
    },
    #[error("robot backend: {0}")]
    Backend(#[from] BackendError),
}

impl AgentFault {
    /// The time of the step that faulted (s), when the fault is the law's.
    pub fn t_s(&self) -> Option<f64> {
        match self {
            AgentFault::NonFiniteInput { t_s, .. } | AgentFault::TorqueLimit { t_s, .. } => {
                Some(*t_s)
            }
            AgentFault::Backend(_) => None,
        }
    }
}

/// The bound on each input an agent may command, checked before anything is sent: `|tau_j -
/// g_j(q)| <= bound[j]` where `g` is the potential force when the robot adds it itself (the
/// Panda's FCI `tau_J_d` excludes gravity; its documented limits are on what is sent), else
/// `|tau_j| <= bound[j]`.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueBound {
    pub bound: Vec<f64>,
    /// The bound is on the command net of the potential force (the Panda).
    pub net_of_potential: bool,
    /// Where it comes from, for the error (`torque_limit`, `the Panda's documented limit`...).
    pub source: &'static str,
}

/// An agent as the loop sees it: a control law on a robot (simulated or real). `Send`: the
/// simulator steps its agents on several threads ([`crate::simulate`]), each agent on one
/// thread at a time.
pub trait Agent: Send {
    fn kind(&self) -> &'static str;
    fn method(&self) -> &'static str;
    fn dims(&self) -> (usize, usize);
    /// Open the robot: connected and reading state, not powered (a robot's lifecycle,
    /// [`RobotBackend`]). Nothing to do when already past it.
    fn configure(&mut self) -> Result<(), AgentFault>;
    /// Power the robot: commands move it from now on (configures first if needed).
    fn start(&mut self) -> Result<(), AgentFault>;
    /// Bring the robot to a safe stop; safe to call repeatedly.
    fn stop(&mut self) -> Result<(), AgentFault>;
    /// Who paces the loop: the robot (the Panda's 1 kHz stream) or the caller's clock.
    fn clock(&self) -> ClockSource;
    /// Step 1: read the robot's state; returns the output for the neighbours.
    fn measure(&mut self) -> Result<V2, AgentFault>;
    fn z(&self) -> V2;
    fn z_dot(&self) -> V2;
    /// Step 2: compute the input for the cooperative input `coop` and send it to the robot.
    fn command(&mut self, coop: &V2, t_s: f64) -> Result<(), AgentFault>;
    /// Step 3: the caller's clock moved on by `dt_s` (a simulated plant integrates over it).
    fn advance(&mut self, dt_s: f64);
    /// The current step's signals (after `command`).
    fn signals(&self) -> &Signals;
    /// What its robot's backend did on its own so far: saturated inputs, watchdog brakes.
    fn backend_counters(&self) -> BackendCounters;
    /// From now on, `command` refuses an input beyond `bound` ([`AgentFault::TorqueLimit`])
    /// before it reaches the robot.
    fn set_torque_bound(&mut self, bound: TorqueBound);
    /// Whether anyone reads the step's [`Signals::energy_j`] and [`Signals::outline`] (on by
    /// default). A simulation that nobody observes turns them off: on a two-arm scenario the two
    /// evaluations were 7 % of the run, and no result depends on them.
    fn set_observed(&mut self, observed: bool);
}

/// A cooperative law on a robot backend: the law runs on `model`, the robot is `backend`.
pub struct RobotAgent<const N: usize, const M: usize, Mo, La, B>
where
    Mo: MechanicalModel<N, M, 2>,
    La: CooperativeLaw<N, M, 2, Mo>,
    B: RobotBackend<N, M>,
{
    model: Mo,
    law: La,
    backend: B,
    /// Joint torques the robot adds itself, subtracted from the law's input before it is sent
    /// (the Panda's FCI adds g(q): `tau_J_d = tau - g(q)`).
    robot_adds: Option<fn(&Mo, &Vector<N>) -> Vector<M>>,
    q: Vector<N>,
    prepared: Option<La::Prepared>,
    signals: Signals,
    /// |tau_j| bound (net of the potential force when `net_of_potential`), checked in `command`.
    bound: Option<(Vector<M>, bool, &'static str)>,
    /// [`Agent::set_observed`].
    observed: bool,
}

/// The simulated agent: a law on the simulated plant of the same model.
pub type SimAgent<const N: usize, const M: usize, Mo, La> =
    RobotAgent<N, M, Mo, La, SimulatedBackend<N, M, 2, Mo>>;

impl<const N: usize, const M: usize, Mo, La> SimAgent<N, M, Mo, La>
where
    Mo: MechanicalModel<N, M, 2> + Clone + Send,
    La: CooperativeLaw<N, M, 2, Mo> + Send,
    La::Prepared: Send,
{
    /// The law on a simulated plant starting at `(q0, q_dot0)`, commanded every `period_s`
    /// and integrated with `substeps` RK4 steps per period.
    pub fn simulated(
        model: Mo,
        law: La,
        q0: &[f64],
        q_dot0: &[f64],
        period_s: f64,
        substeps: u32,
    ) -> Self {
        let backend = SimulatedBackend::new(
            model.clone(),
            Vector::<N>::from_column_slice(q0),
            Vector::<N>::from_column_slice(q_dot0),
            period_s,
            substeps,
        );
        let mut agent = RobotAgent::new(model, law, backend);
        // A fresh simulated robot configures and activates without fail.
        let _ = agent.start();
        agent
    }

    /// The same agent with its plant's input limited (the robot's documented limits).
    pub fn limited(mut self, limits: TorqueLimits<M>) -> Self {
        self.backend = self.backend.with_limits(limits);
        let _ = self.start();
        self
    }
}

impl<const N: usize, const M: usize, Mo, La, B> RobotAgent<N, M, Mo, La, B>
where
    Mo: MechanicalModel<N, M, 2>,
    La: CooperativeLaw<N, M, 2, Mo>,
    B: RobotBackend<N, M>,
{
    pub fn new(model: Mo, law: La, backend: B) -> Self {
        Self {
            model,
            law,
            backend,
            robot_adds: None,
            q: Vector::zeros(),
            prepared: None,
            signals: Signals {
                n: N,
                m: M,
                ..Signals::default()
            },
            bound: None,
            observed: true,
        }
    }

    /// The robot adds `adds(model, q)` to every command itself (gravity on the Panda's FCI).
    pub fn robot_adds(mut self, adds: fn(&Mo, &Vector<N>) -> Vector<M>) -> Self {
        self.robot_adds = Some(adds);
        self
    }

    pub fn backend(&self) -> &B {
        &self.backend
    }
}

impl<const N: usize, const M: usize, Mo, La, B> Agent for RobotAgent<N, M, Mo, La, B>
where
    Mo: MechanicalModel<N, M, 2> + Send,
    La: CooperativeLaw<N, M, 2, Mo> + Send,
    La::Prepared: Send,
    B: RobotBackend<N, M> + Send,
{
    fn kind(&self) -> &'static str {
        self.model.kind()
    }
    fn method(&self) -> &'static str {
        self.law.method()
    }
    fn dims(&self) -> (usize, usize) {
        (N, M)
    }
    fn configure(&mut self) -> Result<(), AgentFault> {
        if self.backend.lifecycle() == Lifecycle::Unconfigured {
            self.backend.configure()?;
        }
        Ok(())
    }
    fn start(&mut self) -> Result<(), AgentFault> {
        self.configure()?;
        if self.backend.lifecycle() != Lifecycle::Active {
            self.backend.activate()?;
        }
        Ok(())
    }
    fn stop(&mut self) -> Result<(), AgentFault> {
        Ok(self.backend.stop()?)
    }
    fn clock(&self) -> ClockSource {
        self.backend.clock()
    }
    fn measure(&mut self) -> Result<V2, AgentFault> {
        let state = self.backend.read()?;
        let (q, q_dot) = (state.q, state.q_dot);
        // The law's terms put into their slot and read from there (z, z_dot and y no more
        // taken from a copy on the stack); the move into the slot may still be one copy.
        let p = self
            .prepared
            .insert(self.law.prepare(&self.model, &q, &q_dot));
        self.q = q;
        let s = &mut self.signals;
        s.q[..N].copy_from_slice(q.as_slice());
        s.q_dot[..N].copy_from_slice(q_dot.as_slice());
        let (z, z_dot, y) = (La::z(p), La::z_dot(p), La::output(p));
        s.z = [z[0], z[1]];
        s.z_dot = [z_dot[0], z_dot[1]];
        s.y = [y[0], y[1]];
        if self.observed {
            s.energy_j = self.model.energy(&q, &q_dot);
            s.outline_len = self.model.outline(&q, &mut s.outline);
        }
        Ok(y)
    }
    fn z(&self) -> V2 {
        V2::new(self.signals.z[0], self.signals.z[1])
    }
    fn z_dot(&self) -> V2 {
        V2::new(self.signals.z_dot[0], self.signals.z_dot[1])
    }
    fn command(&mut self, coop: &V2, t_s: f64) -> Result<(), AgentFault> {
        let Some(p) = self.prepared.as_ref() else {
            return Ok(());
        };
        let step = self.law.torque(&self.model, p, coop, t_s);
        if step.tau.iter().any(|x| !x.is_finite()) {
            return Err(AgentFault::NonFiniteInput {
                t_s,
                tau: step.tau.iter().copied().collect(),
                q: self.q.iter().copied().collect(),
            });
        }
        // What the robot adds itself (gravity on the Panda), computed once per step.
        let adds = self
            .robot_adds
            .map_or_else(Vector::<M>::zeros, |f| f(&self.model, &self.q));
        if let Some((bound, net_of_potential, source)) = &self.bound {
            // The bound is on what the robot is sent: net of gravity on the Panda, whether the
            // robot (FCI) or the simulated plant adds it.
            let net = match (*net_of_potential, self.robot_adds.is_some()) {
                (false, _) => step.tau,
                (true, true) => step.tau - adds,
                (true, false) => {
                    let dv = self.model.potential_gradient(&self.q);
                    step.tau - Vector::<M>::from_fn(|i, _| if i < N { dv[i] } else { 0.0 })
                }
            };
            if let Some(j) = (0..M).find(|&j| net[j].abs() > bound[j]) {
                return Err(AgentFault::TorqueLimit {
                    t_s,
                    input: j,
                    value: net[j],
                    bound: bound[j],
                    from: source,
                    tau: net.iter().copied().collect(),
                    q: self.q.iter().copied().collect(),
                });
            }
        }
        self.backend.write(&JointCommand {
            tau: step.tau - adds,
        })?;
        // What the robot holds, after its limits, in the law's terms (with what it adds).
        let held = self.backend.applied().map_or(step.tau, |c| c.tau + adds);
        let s = &mut self.signals;
        s.tau[..M].copy_from_slice(held.as_slice());
        s.coop = [coop[0], coop[1]];
        s.storage_j = step.storage;
        s.singular = step.singular;
        Ok(())
    }
    fn advance(&mut self, dt_s: f64) {
        self.backend.advance(dt_s);
    }
    fn signals(&self) -> &Signals {
        &self.signals
    }
    fn backend_counters(&self) -> BackendCounters {
        self.backend.counters()
    }
    fn set_torque_bound(&mut self, b: TorqueBound) {
        let v = Vector::<M>::from_fn(|i, _| b.bound.get(i).copied().unwrap_or(f64::INFINITY));
        self.bound = Some((v, b.net_of_potential, b.source));
    }
    fn set_observed(&mut self, observed: bool) {
        self.observed = observed;
    }
}
