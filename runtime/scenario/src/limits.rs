//! What a scenario may cost, stated once. The loader refuses a file beyond any of these, naming
//! the field that asks for it; `scenarios/README.md` lists them for users. The network's own
//! bounds (delays, packets in flight per link, playout rings, delay traces) are coop-network's
//! and re-exported here, so this is the one list.

use crate::spec::{BackendSpec, ModelSpec};

pub use coop_network::config::{MAX_DELAY_S, MAX_LINK_PACKETS, MAX_PLAYOUT_SLOTS};
pub use coop_network::delay::MAX_TRACE_BYTES;

/// Largest scenario file read (bytes): 16 MiB, about nine times the largest file `coop generate`
/// writes (10 000 agents, 1.8 MB). A path that never ends (`/dev/zero`, a pipe) stops here.
pub const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// Shortest control period (s): 1 MHz, a thousand times the Panda's FCI rate. The real-time
/// loops count in nanoseconds (a wake-up costs tens of microseconds), only the simulator can go
/// near it, and [`MAX_STEPS`] still bounds the run.
pub const MIN_PERIOD_S: f64 = 1e-6;

/// Longest control period (s), of `control.period_s` and of every agent's `period_s`: 1 Hz. The
/// plant is integrated over one period with the input held; beyond a second that is no longer a
/// controller of these robots (the Elisa-3 runs at 100 Hz, the Panda at 1 kHz).
pub const MAX_PERIOD_S: f64 = 1.0;

/// Most control steps (`duration_s / control.period_s`) a run makes unless the command line
/// raises the bound (`--max-steps`): 10^7, 2.8 h of a 1 kHz run. Time is linear in steps
/// (about 5 us per step for two point masses, 30 us for two Pandas in `coop sim` here) and so is
/// a recording (about 150 bytes per agent and step), so 10^7 steps of two Pandas are about five
/// minutes of simulation and 3 GB of MCAP.
pub const MAX_STEPS: u64 = 10_000_000;

/// Most memory the links' in-flight buffers and the receivers' playout rings of one run may
/// take together (bytes): 2 GiB. Each is allocated once when the run starts (no allocation per
/// packet), at the size its delays need (see [`MAX_LINK_PACKETS`]).
pub const MAX_NETWORK_BYTES: u64 = 2 << 30;

/// Bounds the command line may raise for one load.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most control steps of the run ([`MAX_STEPS`] unless `--max-steps` says more).
    pub max_steps: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_steps: MAX_STEPS,
        }
    }
}

/// Control steps of a run of `duration_s` at `period_s`: `round(duration_s / period_s)`, as the
/// simulator and `coop run` count them (the run has steps + 1 samples). In f64, so that an
/// absurd ratio is compared, not wrapped.
pub fn steps(duration_s: f64, period_s: f64) -> f64 {
    (duration_s / period_s).round()
}

/// Why a duration cannot be run at a period within `limits`.
pub fn steps_problem(duration_s: f64, period_s: f64, limits: &Limits) -> Option<String> {
    let n = steps(duration_s, period_s);
    (n > limits.max_steps as f64).then(|| {
        format!(
            "{n:.3e} control steps of {period_s} s: more than {} (raise the bound with --max-steps if the run is meant to be this long)",
            limits.max_steps
        )
    })
}

/// Bound on each input of a model that has no documented limit (N m, N, m/s^2), when the file
/// sets no `torque_limit`: 10^4, about 300 times the largest input of any shipped scenario
/// (29 N m, paper-s6) and far below where an unstable loop's inputs end (4.5e207 N m was
/// published before the non-finite check fired). Exceeding it stops the agent: such an input
/// comes from gains that make the loop numerically unstable, not from a task. A scenario that
/// needs more says so with `torque_limit`.
pub const DEFAULT_INPUT_BOUND: f64 = 1e4;

/// How far beyond a robot's documented limit a law may ask before its agent is stopped (when
/// the file sets no `torque_limit`): twice. Up to the limit the command is sent; between the
/// limit and twice it the robot's backend saturates it (the FCI client and the simulated plant
/// clamp at the limit, with libfranka's rate limiter), as the shipped E1-E3 need: they ask
/// 1.16 x the Panda's joint-2 limit for their first 10 ms. A law asking more has left what
/// saturation can rescue (unstable gains: one that diverged published 4.5e207 N m).
pub const DOCUMENTED_LIMIT_MARGIN: f64 = 2.0;

/// The documented limit on each input of a model on a robot, |tau_j| <= limit[j], if it has
/// one that a command must not exceed: the Panda's joint torques (87, 87, 87, 87, 12, 12, 12 N m,
/// docs/hardware.md A.7, on what FCI is sent, `tau - g(q)`; in `coop sim` too, whose plant
/// applies them). The Elisa-3's 2 m/s^2 point acceleration is a saturation its backend applies
/// with the direction kept (the shipped E1-E3 ask for 7.5 m/s^2 at the start), not a fault; it
/// and the simulated planar arm, UAV and point mass have none.
pub fn documented_torque_limit(model: &ModelSpec, _backend: &BackendSpec) -> Option<Vec<f64>> {
    match model {
        ModelSpec::Panda { .. } => Some(coop_hal::franka::limits::PANDA_LIMITS.tau_max.to_vec()),
        _ => None,
    }
}

/// A number as an error shows it: `1e-320` rather than its 320 decimals.
pub fn show_number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
