//! The robot-backend trait and its lifecycle.
//!
//! Lifecycle (each state is a physical fact, after ros2_control's hardware lifecycle):
//!
//! ```text
//!  Unconfigured --configure--> Configured --activate--> Active --stop--> Stopped
//!        (nothing open)     (talking, not powered)  (commands move it)  (held safe, no motion)
//!                 any state --fault--> Error(reason)   (robot refuses motion until recovered)
//! ```

use coop_agents::Vector;

/// Where a backend is in its lifecycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lifecycle {
    /// Nothing is open: no connection to the robot.
    Unconfigured,
    /// Connected and reading state; commands are not applied (brakes on or zero speed).
    Configured,
    /// Commands move the robot.
    Active,
    /// Brought to a safe stop on request; state can still be read.
    Stopped,
    /// A fault (reflex, lost link, limit) stopped the robot; it must be recovered first.
    Error,
}

/// Who paces the control loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClockSource {
    /// The robot paces the loop: [`RobotBackend::read`] blocks until the next state arrives
    /// (the Panda's 1 kHz FCI stream). Period in seconds.
    Backend { period_s: f64 },
    /// The caller paces the loop with its own clock (simulated plant, Elisa-3 radio).
    External,
}

/// Measured joint state of an agent with `N` configuration coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState<const N: usize> {
    /// Time stamp of the measurement on the backend's clock (s).
    pub t_s: f64,
    /// Configuration `q` (rad or m).
    pub q: Vector<N>,
    /// Velocity `q_dot` (rad/s or m/s).
    pub q_dot: Vector<N>,
}

/// Command to an agent with `M` inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointCommand<const M: usize> {
    /// Generalised input `tau` of the model (N m for joint torques, m/s^2 for a point mass).
    pub tau: Vector<M>,
}

/// Why a backend refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    #[error("{backend}: cannot {action} in state {state:?}")]
    WrongState {
        backend: &'static str,
        action: &'static str,
        state: Lifecycle,
    },
    #[error(
        "{backend}: link to the robot is silent for {silent_ms:.1} ms (limit {limit_ms:.1} ms)"
    )]
    LinkSilent {
        backend: &'static str,
        silent_ms: f64,
        limit_ms: f64,
    },
    #[error("{backend}: command rejected: {reason}")]
    CommandRejected {
        backend: &'static str,
        reason: String,
    },
    #[error("{backend}: robot fault: {reason}")]
    Fault {
        backend: &'static str,
        reason: String,
    },
    #[error("{backend}: {source}")]
    Io {
        backend: &'static str,
        #[source]
        source: std::io::Error,
    },
}

/// What a backend did on its own to keep the robot safe, counted since it was made (a backend
/// that does neither, or cannot tell, reports zeros).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BackendCounters {
    /// Command periods in which the backend's torque limits (magnitude or rate) changed the
    /// command: the input saturated.
    pub limited_steps: u64,
    /// Times its watchdog engaged the brakes because the command went stale.
    pub watchdog_brakes: u64,
}

/// A robot as the control loop sees it. `N` configuration coordinates, `M` inputs.
///
/// `read` and `write` are on the real-time path: they must not allocate and make no system
/// call beyond the robot's I/O.
pub trait RobotBackend<const N: usize, const M: usize> {
    /// Name for messages, e.g. `"sim"`, `"panda-fci"`.
    fn name(&self) -> &'static str;
    /// Current lifecycle state.
    fn lifecycle(&self) -> Lifecycle;
    /// Who paces the loop.
    fn clock(&self) -> ClockSource;
    /// Open the link and start reading state (Unconfigured -> Configured).
    fn configure(&mut self) -> Result<(), BackendError>;
    /// Enable motion (Configured or Stopped -> Active). Returns the state at activation.
    fn activate(&mut self) -> Result<JointState<N>, BackendError>;
    /// Read the newest state. For [`ClockSource::Backend`] this waits for the next sample.
    fn read(&mut self) -> Result<JointState<N>, BackendError>;
    /// Apply a command (only in Active). Limits are enforced by the backend.
    fn write(&mut self, command: &JointCommand<M>) -> Result<(), BackendError>;
    /// Bring the robot to a safe stop (any state -> Stopped); must be safe to call repeatedly.
    fn stop(&mut self) -> Result<(), BackendError>;
    /// The caller's clock moved on by `dt_s` since the last command. A simulated plant
    /// integrates over it with the held command; a real robot moves on its own (the default:
    /// nothing to do). RT-safe.
    fn advance(&mut self, _dt_s: f64) {}
    /// The command the robot holds now, after the backend's limits, where the backend knows it.
    fn applied(&self) -> Option<JointCommand<M>> {
        None
    }
    /// Its [`BackendCounters`] so far. RT-safe.
    fn counters(&self) -> BackendCounters {
        BackendCounters::default()
    }
}
