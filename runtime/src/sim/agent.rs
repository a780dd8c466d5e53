//! One simulated agent: a model, a cooperative law and the plant state, behind an object-safe
//! trait so that a network of different models can be stepped in one loop. The cooperative space
//! is the plane (l = 2) for every agent the runtime builds.

use coop_agents::laws::{CooperativeInertia, IdaPbc, IdaPbcSolution, RPbc, SubtaskPotential};
use coop_agents::plant::{rk4, PlantState};
use coop_agents::{MechanicalModel, Vector};

pub type V2 = Vector<2>;

/// Largest configuration dimension the runtime's agents have (Panda: 7).
pub const MAX_N: usize = 8;
/// Most outline points an agent draws.
pub const MAX_OUTLINE: usize = 10;

/// What a law computed for one step, independent of the law.
#[derive(Clone, Copy, Debug)]
pub struct LawStep<const M: usize> {
    pub tau: Vector<M>,
    /// H_d (local part, IDA-PBC) or U (r-PBC), J.
    pub storage: f64,
    pub singular: bool,
}

/// A cooperative law as the simulator drives it: measure, then command.
pub trait CooperativeLaw<const N: usize, const M: usize, Mo: MechanicalModel<N, M, 2>> {
    type Prepared: Copy;
    fn method(&self) -> &'static str;
    fn prepare(&self, model: &Mo, q: &Vector<N>, q_dot: &Vector<N>) -> Self::Prepared;
    /// Sent to neighbours: z (IDA-PBC) or r (r-PBC).
    fn output(p: &Self::Prepared) -> V2;
    fn z(p: &Self::Prepared) -> V2;
    fn z_dot(p: &Self::Prepared) -> V2;
    /// `coop` is dVc/dz_i for IDA-PBC and tau_c,i for r-PBC.
    fn torque(&self, model: &Mo, p: &Self::Prepared, coop: &V2, t_s: f64) -> LawStep<M>;
}

impl<const N: usize, const M: usize, Mo, S> CooperativeLaw<N, M, Mo> for IdaPbc<S>
where
    Mo: MechanicalModel<N, M, 2>,
    S: IdaPbcSolution<N, M, 2, Mo>,
{
    type Prepared = coop_agents::laws::ida_pbc::IdaPrepared<N, M, 2>;
    fn method(&self) -> &'static str {
        "ida-pbc"
    }
    fn prepare(&self, model: &Mo, q: &Vector<N>, q_dot: &Vector<N>) -> Self::Prepared {
        IdaPbc::prepare(self, model, q, q_dot)
    }
    fn output(p: &Self::Prepared) -> V2 {
        p.output()
    }
    fn z(p: &Self::Prepared) -> V2 {
        p.z
    }
    fn z_dot(p: &Self::Prepared) -> V2 {
        p.z_dot
    }
    fn torque(&self, model: &Mo, p: &Self::Prepared, coop: &V2, _t_s: f64) -> LawStep<M> {
        let step = IdaPbc::torque(self, model, p, coop);
        LawStep {
            tau: step.tau,
            storage: step.hd_local,
            singular: false,
        }
    }
}

impl<const N: usize, Mo, Mz, Vp> CooperativeLaw<N, N, Mo> for RPbc<Mz, Vp>
where
    Mo: MechanicalModel<N, N, 2>,
    Mz: CooperativeInertia<2>,
    Vp: SubtaskPotential<N>,
{
    type Prepared = coop_agents::laws::r_pbc::RPbcPrepared<N, 2>;
    fn method(&self) -> &'static str {
        "r-pbc"
    }
    fn prepare(&self, model: &Mo, q: &Vector<N>, q_dot: &Vector<N>) -> Self::Prepared {
        RPbc::prepare(self, model, q, q_dot)
    }
    fn output(p: &Self::Prepared) -> V2 {
        p.output()
    }
    fn z(p: &Self::Prepared) -> V2 {
        p.z
    }
    fn z_dot(p: &Self::Prepared) -> V2 {
        p.z_dot
    }
    fn torque(&self, _model: &Mo, p: &Self::Prepared, coop: &V2, t_s: f64) -> LawStep<N> {
        let step = RPbc::torque(self, p, coop, t_s);
        LawStep {
            tau: step.tau,
            storage: step.storage,
            singular: step.singular,
        }
    }
}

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
    pub energy_j: f64,
    pub storage_j: f64,
    pub singular: bool,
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
}

/// A simulated agent as the loop sees it.
pub trait Agent {
    fn kind(&self) -> &'static str;
    fn method(&self) -> &'static str;
    fn dims(&self) -> (usize, usize);
    /// Step 1: measure the plant; returns the output for the neighbours.
    fn measure(&mut self) -> V2;
    fn z(&self) -> V2;
    fn z_dot(&self) -> V2;
    /// Step 2: compute and hold the input for the cooperative input `coop`.
    fn command(&mut self, coop: &V2, t_s: f64) -> Result<(), AgentFault>;
    /// Step 3: integrate the plant over `dt_s` with the held input.
    fn advance(&mut self, dt_s: f64, substeps: u32);
    /// The current step's signals (after `command`).
    fn signals(&self) -> &Signals;
}

/// The generic simulated agent.
pub struct SimAgent<const N: usize, const M: usize, Mo, La>
where
    Mo: MechanicalModel<N, M, 2>,
    La: CooperativeLaw<N, M, Mo>,
{
    model: Mo,
    law: La,
    state: PlantState<N>,
    prepared: Option<La::Prepared>,
    tau: Vector<M>,
    signals: Signals,
}

impl<const N: usize, const M: usize, Mo, La> SimAgent<N, M, Mo, La>
where
    Mo: MechanicalModel<N, M, 2>,
    La: CooperativeLaw<N, M, Mo>,
{
    pub fn new(model: Mo, law: La, q0: &[f64], q_dot0: &[f64]) -> Self {
        let q = Vector::<N>::from_column_slice(q0);
        let q_dot = Vector::<N>::from_column_slice(q_dot0);
        let state = PlantState::from_velocity(&model, q, q_dot);
        Self {
            model,
            law,
            state,
            prepared: None,
            tau: Vector::zeros(),
            signals: Signals {
                n: N,
                m: M,
                ..Signals::default()
            },
        }
    }
}

impl<const N: usize, const M: usize, Mo, La> Agent for SimAgent<N, M, Mo, La>
where
    Mo: MechanicalModel<N, M, 2>,
    La: CooperativeLaw<N, M, Mo>,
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
    fn measure(&mut self) -> V2 {
        let q_dot = self.state.velocity(&self.model);
        let p = self.law.prepare(&self.model, &self.state.q, &q_dot);
        self.prepared = Some(p);
        let s = &mut self.signals;
        s.q[..N].copy_from_slice(self.state.q.as_slice());
        s.q_dot[..N].copy_from_slice(q_dot.as_slice());
        s.z = [La::z(&p)[0], La::z(&p)[1]];
        s.z_dot = [La::z_dot(&p)[0], La::z_dot(&p)[1]];
        let y = La::output(&p);
        s.y = [y[0], y[1]];
        s.energy_j = self.model.energy(&self.state.q, &q_dot);
        s.outline_len = self.model.outline(&self.state.q, &mut s.outline);
        y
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
                q: self.state.q.iter().copied().collect(),
            });
        }
        self.tau = step.tau;
        let s = &mut self.signals;
        s.tau[..M].copy_from_slice(step.tau.as_slice());
        s.coop = [coop[0], coop[1]];
        s.storage_j = step.storage;
        s.singular = step.singular;
        Ok(())
    }
    fn advance(&mut self, dt_s: f64, substeps: u32) {
        self.state = rk4(&self.model, &self.state, &self.tau, dt_s, substeps);
    }
    fn signals(&self) -> &Signals {
        &self.signals
    }
}
