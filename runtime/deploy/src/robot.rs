//! The robot each agent process drives: the scenario's `backend` of the agent. The control law
//! is built exactly as for the simulator (`sim::build`); only what finishes it differs: the
//! simulated plant, a Panda over FCI, or an Elisa-3 on the radio base station.

use coop_agents::laws::CooperativeLaw;
use coop_agents::models::PointMass;
use coop_agents::MechanicalModel;
use coop_engine::agent::{Agent, RobotAgent};
use coop_engine::build::{self, Finish, PlacedPanda};
use coop_hal::elisa3::backend::{Elisa3Backend, Elisa3Config};
use coop_hal::elisa3::command_packet::RobotAddress;
use coop_hal::elisa3::linearisation::Pose2;
use coop_hal::elisa3::socket_link::SocketLink;
use coop_hal::elisa3::station::{Station, StationConfig};
use coop_hal::elisa3::transport::BaseStationTransport;
use coop_hal::elisa3::usb::UsbBaseStation;
use coop_hal::franka::backend::PandaFci;
use coop_hal::franka::client::ConnectOptions;
use coop_scenario::{BackendSpec, ModelSpec, Scenario};

mod error;
pub use error::RobotError;

/// The law on a Panda over FCI. FCI's `tau_J_d` excludes gravity (the robot adds `g(q)`), so the
/// agent sends `tau - g(q)`; the robot's limits, rate limiter and filter are the client's.
struct OnPanda(PandaFci);

impl Finish<7, PlacedPanda> for OnPanda {
    fn finish<La: CooperativeLaw<7, 7, 2, PlacedPanda> + Send + 'static>(
        self,
        model: PlacedPanda,
        law: La,
    ) -> Box<dyn Agent>
    where
        La::Prepared: Send,
    {
        Box::new(RobotAgent::new(model, law, self.0).robot_adds(|m, q| m.potential_gradient(q)))
    }
}

/// The law on one Elisa-3's feedback-linearised point (M = I_2: tau is its acceleration).
struct OnElisa3(Elisa3Backend);

impl Finish<2, PointMass<2>> for OnElisa3 {
    fn finish<La: CooperativeLaw<2, 2, 2, PointMass<2>> + Send + 'static>(
        self,
        model: PointMass<2>,
        law: La,
    ) -> Box<dyn Agent>
    where
        La::Prepared: Send,
    {
        Box::new(RobotAgent::new(model, law, self.0))
    }
}

/// Agent `index` of `scenario` on its robot, refusing any input beyond its bound
/// ([`build::bounded`]) before it is sent. Nothing moves yet: a robot is opened (connected,
/// reading state) by the agent's `configure` and powered by `start`.
pub fn agent(scenario: &Scenario, index: usize) -> Result<Box<dyn Agent>, RobotError> {
    let spec = scenario.agents.get(index).ok_or(RobotError::NoSuchIndex {
        index,
        agents: scenario.agents.len(),
    })?;
    match (&spec.backend, &spec.model) {
        (BackendSpec::Sim, _) => Ok(build::agent(spec, scenario)),
        (
            BackendSpec::PandaFci { robot, protocol },
            ModelSpec::Panda {
                base,
                gaz,
                reflected_inertia,
            },
        ) => {
            let fci = PandaFci::new(*robot, *protocol, ConnectOptions::default());
            let variant = build::PandaVariant {
                gaz: *gaz,
                reflected_inertia: *reflected_inertia,
            };
            let agent = build::panda(spec, *base, variant, scenario, OnPanda(fci));
            Ok(build::bounded(agent, spec))
        }
        (
            BackendSpec::Elisa3 {
                station,
                address,
                origin,
                watchdog_ms,
            },
            ModelSpec::PointMass { mass },
        ) => {
            let addr = RobotAddress::new(*address).ok_or(RobotError::AddressZero)?;
            let transport: Box<dyn BaseStationTransport> = match station {
                None => Box::new(UsbBaseStation::open().map_err(RobotError::UsbStation)?),
                Some(path) => Box::new(SocketLink::connect(path).map_err(|source| {
                    RobotError::SocketStation {
                        path: path.clone(),
                        source,
                    }
                })?),
            };
            let mut station_config = StationConfig::new(&[addr]);
            station_config.watchdog_timeout =
                std::time::Duration::from_secs_f64(watchdog_ms * 1e-3);
            let station =
                Station::start(station_config, transport).map_err(RobotError::StartStation)?;
            let mut config = Elisa3Config::new(addr);
            config.control_period_s = scenario.period_s * spec.every as f64;
            config.odometry_origin = Pose2 {
                x_m: origin[0],
                y_m: origin[1],
                theta_rad: origin[2],
            };
            let backend =
                Elisa3Backend::new(&station, config).map_err(|source| RobotError::Elisa3 {
                    address: *address,
                    source,
                })?;
            let agent = build::fully_actuated(
                PointMass::<2> { mass: *mass },
                spec,
                scenario,
                OnElisa3(backend),
            );
            Ok(build::bounded(agent, spec))
        }
        (b, m) => Err(RobotError::Mismatch {
            backend: b.kind(),
            model: m.kind(),
        }),
    }
}
