//! The simulated backend: the open-loop plant of paper eq. 1a behind [`RobotBackend`],
//! integrated in step with the agent's clock.
//!
//! The agent's clock drives it ([`ClockSource::External`]): each control period the caller
//! reads the state, writes a command, then calls [`RobotBackend::advance`] with the period, and
//! the plant moves on under that command held (zero-order hold, RK4 substeps). The caller's
//! clock may be real time (`coop run`) or virtual (`coop sim`, `coop run --lockstep`); the plant
//! does not know which, so both give the same trajectory.
//!
//! Limits: with [`TorqueLimits`] the backend clamps and rate-limits the command as the robot it
//! stands for would. For a robot that compensates gravity itself (the Panda's FCI: `tau_J_d`
//! excludes `g(q)`), the limits apply to `tau - dV/dq`, the part the controller commands, and the
//! rate limit starts from zero at activation as libfranka's does from the state's `tau_J_d`.
//!
//! Watchdog: like the robots it stands for, the simulated robot does not drive on under a stale
//! command. Once one command has been held for [`SimulatedBackend::watchdog_s`] (20 command
//! periods, at least 50 ms) its brakes hold it (momenta zero, configuration kept) until the next
//! command releases them, as the Elisa-3 station's 50 ms watchdog stops the motors until the
//! next command. In `coop sim` and lock-step every command is held for exactly one period, so
//! the watchdog never engages there; in real time it catches a stopped or starved controller
//! process, which without it would find its arm wherever 0.8 s of a held torque had thrown it.

use coop_agents::plant::{rk4_from, PlantState};
use coop_agents::{MechanicalModel, Vector};

use crate::backend::{
    BackendError, ClockSource, JointCommand, JointState, Lifecycle, RobotBackend,
};

const NAME: &str = "sim";

/// The watchdog engages after this many command periods without a command...
const WATCHDOG_PERIODS: f64 = 20.0;
/// ...and never sooner than this (s): the stall limit of the agent processes.
const WATCHDOG_MIN_S: f64 = 0.05;

/// Limits on the commanded input, per input coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueLimits<const M: usize> {
    /// Largest |commanded input| (N m, or N, m/s^2 for a point mass).
    pub tau_max: Vector<M>,
    /// Largest rate of change of the commanded input (per second); `None`: no rate limit.
    pub dtau_max: Option<Vector<M>>,
    /// The robot adds `dV/dq` itself (gravity-compensating arm, `M == N` only): the limits apply
    /// to `tau - dV/dq(q)`.
    pub robot_compensates_potential: bool,
}

/// A simulated robot: a mechanical model and its plant state `(q, p)`.
pub struct SimulatedBackend<const N: usize, const M: usize, const L: usize, Mo>
where
    Mo: MechanicalModel<N, M, L>,
{
    model: Mo,
    state: PlantState<N>,
    initial: PlantState<N>,
    /// Control period the rate limit is taken over (s).
    period_s: f64,
    substeps: u32,
    t_s: f64,
    lifecycle: Lifecycle,
    limits: Option<TorqueLimits<M>>,
    /// Input held over the current period (after limits).
    applied: JointCommand<M>,
    /// Last commanded part (`tau - dV/dq` when the robot compensates), for the rate limit.
    last_commanded: Vector<M>,
    /// Periods in which a limit changed the command.
    limited_steps: u64,
    /// How long the current command has been held (s).
    held_s: f64,
    /// The brakes hold the robot: the current command is older than the watchdog allows.
    braked: bool,
    /// Times the watchdog engaged the brakes.
    watchdog_brakes: u64,
    /// `(q_dot, dH/dq)` at the state they were evaluated at, by the last [`RobotBackend::read`]:
    /// the next RK4 step starts from the same state (its first stage) unless the state moved.
    rhs_at: Option<(PlantState<N>, Vector<N>, Vector<N>)>,
}

impl<const N: usize, const M: usize, const L: usize, Mo> SimulatedBackend<N, M, L, Mo>
where
    Mo: MechanicalModel<N, M, L>,
{
    /// A robot in state `(q0, q_dot0)`, commanded every `period_s` seconds and integrated with
    /// `substeps` RK4 steps per period. Nothing is "open" yet: Unconfigured.
    pub fn new(model: Mo, q0: Vector<N>, q_dot0: Vector<N>, period_s: f64, substeps: u32) -> Self {
        let state = PlantState::from_velocity(&model, q0, q_dot0);
        Self {
            model,
            state,
            initial: state,
            period_s,
            substeps: substeps.max(1),
            t_s: 0.0,
            lifecycle: Lifecycle::Unconfigured,
            limits: None,
            applied: JointCommand {
                tau: Vector::zeros(),
            },
            last_commanded: Vector::zeros(),
            limited_steps: 0,
            held_s: 0.0,
            braked: false,
            watchdog_brakes: 0,
            rhs_at: None,
        }
    }

    /// How long a command may be held before the brakes engage (s): 20 command periods, and
    /// at least 50 ms.
    pub fn watchdog_s(&self) -> f64 {
        (WATCHDOG_PERIODS * self.period_s).max(WATCHDOG_MIN_S)
    }

    /// Times the watchdog engaged the brakes (the controller went silent).
    pub fn watchdog_brakes(&self) -> u64 {
        self.watchdog_brakes
    }

    /// The same robot with the command limited as `limits` says.
    pub fn with_limits(mut self, limits: TorqueLimits<M>) -> Self {
        self.limits = Some(limits);
        self
    }

    /// The mechanical model.
    pub fn model(&self) -> &Mo {
        &self.model
    }

    /// Phase-space state `(q, p)`.
    pub fn plant(&self) -> &PlantState<N> {
        &self.state
    }

    /// Periods in which a limit changed the command.
    pub fn limited_steps(&self) -> u64 {
        self.limited_steps
    }

    fn wrong(&self, action: &'static str) -> BackendError {
        BackendError::WrongState {
            backend: NAME,
            action,
            state: self.lifecycle,
        }
    }

    /// `dV/dq` as an input vector when the robot adds it itself, else zero.
    fn compensated(&self) -> Vector<M> {
        match self.limits {
            Some(l) if l.robot_compensates_potential && M == N => {
                let dv = self.model.potential_gradient(&self.state.q);
                Vector::<M>::from_fn(|i, _| dv[i])
            }
            _ => Vector::zeros(),
        }
    }

    /// Applies the limits to `tau`; RT-safe.
    fn limit(&mut self, tau: &Vector<M>) -> Vector<M> {
        let dt_s = self.period_s;
        let Some(limits) = self.limits else {
            return *tau;
        };
        let hold = self.compensated();
        let mut commanded = tau - hold;
        let before = commanded;
        if let Some(rate) = limits.dtau_max {
            for i in 0..M {
                let step = rate[i] * dt_s;
                let last = self.last_commanded[i];
                commanded[i] = commanded[i].clamp(last - step, last + step);
            }
        }
        for i in 0..M {
            commanded[i] = commanded[i].clamp(-limits.tau_max[i], limits.tau_max[i]);
        }
        if commanded != before {
            self.limited_steps += 1;
        }
        self.last_commanded = commanded;
        commanded + hold
    }
}

impl<const N: usize, const M: usize, const L: usize, Mo> RobotBackend<N, M>
    for SimulatedBackend<N, M, L, Mo>
where
    Mo: MechanicalModel<N, M, L>,
{
    fn name(&self) -> &'static str {
        NAME
    }

    fn lifecycle(&self) -> Lifecycle {
        self.lifecycle
    }

    fn clock(&self) -> ClockSource {
        ClockSource::External
    }

    fn configure(&mut self) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Unconfigured {
            return Err(self.wrong("configure"));
        }
        self.lifecycle = Lifecycle::Configured;
        Ok(())
    }

    fn activate(&mut self) -> Result<JointState<N>, BackendError> {
        if !matches!(self.lifecycle, Lifecycle::Configured | Lifecycle::Stopped) {
            return Err(self.wrong("activate"));
        }
        self.lifecycle = Lifecycle::Active;
        self.last_commanded = Vector::zeros();
        self.held_s = 0.0;
        self.braked = false;
        self.read()
    }

    /// RT-safe: `q_dot = M^-1 p`, with `dH/dq` kept for the next RK4 step's first stage.
    fn read(&mut self) -> Result<JointState<N>, BackendError> {
        if self.lifecycle == Lifecycle::Unconfigured {
            return Err(self.wrong("read"));
        }
        let (q_dot, dh_dq) = self
            .model
            .velocity_and_gradient(&self.state.q, &self.state.p);
        self.rhs_at = Some((self.state, q_dot, dh_dq));
        Ok(JointState {
            t_s: self.t_s,
            q: self.state.q,
            q_dot,
        })
    }

    /// Holds `command` (limited) for the period that follows. A non-finite input is refused
    /// and the plant goes to Error, as a robot's own checks would stop it.
    fn write(&mut self, command: &JointCommand<M>) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Active {
            return Err(self.wrong("write"));
        }
        if command.tau.iter().any(|x| !x.is_finite()) {
            self.lifecycle = Lifecycle::Error;
            self.applied.tau = Vector::zeros();
            return Err(BackendError::CommandRejected {
                backend: NAME,
                reason: format!("non-finite input tau = {:?}", command.tau.as_slice()),
            });
        }
        self.applied.tau = self.limit(&command.tau);
        // A fresh command releases the watchdog's brakes.
        self.held_s = 0.0;
        self.braked = false;
        Ok(())
    }

    /// Integrates eq. 1a over `dt_s` with the held input. Stopped or Error, or the command held
    /// longer than the watchdog allows: the brakes hold the robot (momenta zero, configuration
    /// kept). RT-safe.
    fn advance(&mut self, dt_s: f64) {
        match self.lifecycle {
            Lifecycle::Active => {
                self.held_s += dt_s;
                // A small tolerance: a command held for exactly its period is never stale.
                if self.held_s > self.watchdog_s() * (1.0 + 1e-9) {
                    if !self.braked {
                        self.braked = true;
                        self.watchdog_brakes += 1;
                    }
                    self.state.p = Vector::zeros();
                    self.t_s += dt_s;
                    return;
                }
                let at_state = match self.rhs_at.take() {
                    Some((x, q_dot, dh_dq)) if x == self.state => (q_dot, dh_dq),
                    _ => self
                        .model
                        .velocity_and_gradient(&self.state.q, &self.state.p),
                };
                self.state = rk4_from(
                    &self.model,
                    &self.state,
                    at_state,
                    &self.applied.tau,
                    dt_s,
                    self.substeps,
                );
            }
            Lifecycle::Stopped | Lifecycle::Error => {
                self.state.p = Vector::zeros();
            }
            _ => {}
        }
        self.t_s += dt_s;
    }

    fn applied(&self) -> Option<JointCommand<M>> {
        Some(self.applied)
    }

    fn counters(&self) -> crate::BackendCounters {
        crate::BackendCounters {
            limited_steps: self.limited_steps,
            watchdog_brakes: self.watchdog_brakes,
        }
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        if self.lifecycle != Lifecycle::Error {
            self.lifecycle = Lifecycle::Stopped;
        }
        self.state.p = Vector::zeros();
        self.applied.tau = Vector::zeros();
        Ok(())
    }
}

impl<const N: usize, const M: usize, const L: usize, Mo> SimulatedBackend<N, M, L, Mo>
where
    Mo: MechanicalModel<N, M, L>,
{
    /// Back to the initial state, Unconfigured (a restarted simulated robot).
    pub fn reset(&mut self) {
        self.state = self.initial;
        self.t_s = 0.0;
        self.lifecycle = Lifecycle::Unconfigured;
        self.applied.tau = Vector::zeros();
        self.last_commanded = Vector::zeros();
        self.held_s = 0.0;
        self.braked = false;
    }
}
