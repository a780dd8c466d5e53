//! # coop
//!
//! coop as a library, for a lab's own programs: cooperative passivity-based control (the
//! paper's IDA-PBC and r-PBC over the scattering transformation) of agents built from a
//! scenario or from code, on simulated or real robots, stepped in your own loop.
//!
//! * [`CooperativeAgent`]: one agent with its ends of every edge it is on and its leader term.
//!   [`CooperativeAgent::step`] runs one control period; [`CooperativeAgent::control`] runs the
//!   loop with a per-step callback, paced by the robot (a Panda's 1 kHz FCI stream) or by a
//!   [`coop_rt::Clock`] you pass, the way `franka::Robot::control(callback)` runs one robot.
//! * [`AgentLinks`]: what carries the wave packets. [`SimulatedNetwork`] is the scenario's
//!   simulated network (delay and loss models) in this process.
//! * [`deploy::launch`]: the multi-agent deployment of `coop run` (one real-time process per
//!   agent over iceoryx2, across hosts over Zenoh), started from your own binary.
//! * The crates underneath, re-exported: [`agents`] (models and laws; a new law implements
//!   [`agents::laws::CooperativeLaw`]), [`network`], [`hal`] (robot backends), [`scenario`],
//!   [`engine`] (the simulator and its observers), [`rt`] (clocks and real-time set-up).
//!
//! Two agents of a scenario in one loop, over its simulated network, equal `coop sim` of the
//! same scenario to the bit:
//!
//! ```
//! use coop::{CooperativeAgent, SimulatedNetwork};
//! let scenario = coop::scenario::parse("two.toml", r#"
//!     name = "two point masses"
//!     method = "r-pbc"
//!     duration_s = 0.5
//!     [control]
//!     period_s = 0.001
//!     [[agents]]
//!     name = "a"
//!     model = "point-mass"
//!     q0 = [0.0, 0.0]
//!     r_pbc = { lambda = 1.0, gamma = 2.0, mz = [1.0, 1.0] }
//!     [[agents]]
//!     name = "b"
//!     model = "point-mass"
//!     q0 = [0.3, 0.1]
//!     r_pbc = { lambda = 1.0, gamma = 2.0, mz = [1.0, 1.0] }
//!     [[edges]]
//!     a = "a"
//!     b = "b"
//!     gain = [4.0, 4.0]
//! "#, "two")?;
//! let mut network = SimulatedNetwork::of(&scenario)?;
//! let mut agents = [
//!     CooperativeAgent::from_scenario(&scenario, "a")?,
//!     CooperativeAgent::from_scenario(&scenario, "b")?,
//! ];
//! for _ in 0..=agents[0].last_step() {
//!     for agent in agents.iter_mut() {
//!         agent.step(&mut network)?;
//!     }
//! }
//! let sim = coop::engine::run(&scenario, &Default::default(), &mut [])?;
//! assert_eq!(agents[1].signals().z, sim.agents[1].z_final);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod control;
pub mod sim_network;

pub use control::{AgentLinks, ControlError, CooperativeAgent, Step};
pub use sim_network::SimulatedNetwork;

pub use coop_agents as agents;
pub use coop_deploy as deploy;
pub use coop_engine as engine;
pub use coop_hal as hal;
pub use coop_network as network;
pub use coop_rt as rt;
pub use coop_scenario as scenario;
