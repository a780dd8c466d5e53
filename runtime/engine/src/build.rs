//! Builds the agents of a checked scenario: each model's control law, finished on the simulated
//! plant (here) or on a robot (`super::robot`).

use super::agent::{Agent, SimAgent, TorqueBound};
use coop_agents::laws::r_pbc::NullSpace;
use coop_agents::laws::CooperativeLaw;
use coop_agents::laws::{
    ConstantInertia, GravityCompensation, IdaPbc, JointQuadratic, RPbc, SingularityGuard,
    Theorem6Form, UavJ2, UavSolution,
};
use coop_agents::models::panda::reflected_inertia::FRANKA_REFLECTED_INERTIA;
use coop_agents::models::panda::{FlangeHeightPotential, HeldHeight, PandaModel};
use coop_agents::models::planar_arm::Link;
use coop_agents::models::{Placed, PlanarArm, PointMass, Uav};
use coop_agents::{Matrix, MechanicalModel, Vector};
use coop_hal::TorqueLimits;
use coop_scenario::validate::RpbcSpec;
use coop_scenario::{AgentSpec, Method, ModelSpec, Scenario};

/// The agents of `scenario`, in file order.
pub fn agents(scenario: &Scenario) -> Vec<Box<dyn Agent>> {
    scenario.agents.iter().map(|a| agent(a, scenario)).collect()
}

/// One agent of `scenario` on the simulated plant.
pub fn agent(spec: &AgentSpec, scenario: &Scenario) -> Box<dyn Agent> {
    bounded(simulated(spec, scenario), spec)
}

/// `agent` refusing any input beyond the agent's bound ([`AgentSpec::torque_bound`]), checked
/// before anything is sent or published. Every agent `coop sim` and `coop run` build is.
pub fn bounded(mut agent: Box<dyn Agent>, spec: &AgentSpec) -> Box<dyn Agent> {
    let (bound, source) = spec.torque_bound();
    agent.set_torque_bound(TorqueBound {
        bound,
        net_of_potential: spec.bound_net_of_gravity(),
        source,
    });
    agent
}

fn simulated(spec: &AgentSpec, scenario: &Scenario) -> Box<dyn Agent> {
    let clock = (scenario.period_s * spec.every as f64, scenario.substeps);
    match &spec.model {
        ModelSpec::PlanarArm {
            links,
            base,
            gravity,
        } => match links.len() {
            2 => fully_actuated(
                arm::<2>(links, *base, *gravity),
                spec,
                scenario,
                Simulated::of(spec, scenario, None),
            ),
            3 => fully_actuated(
                arm::<3>(links, *base, *gravity),
                spec,
                scenario,
                Simulated::of(spec, scenario, None),
            ),
            _ => fully_actuated(
                arm::<4>(links, *base, *gravity),
                spec,
                scenario,
                Simulated::of(spec, scenario, None),
            ),
        },
        ModelSpec::PointMass { mass } => fully_actuated(
            PointMass::<2> { mass: *mass },
            spec,
            scenario,
            Simulated::of(spec, scenario, None),
        ),
        ModelSpec::Panda {
            base,
            gaz,
            reflected_inertia,
        } => panda(
            spec,
            *base,
            PandaVariant {
                gaz: *gaz,
                reflected_inertia: *reflected_inertia,
            },
            scenario,
            Simulated::of(spec, scenario, Some(panda_limits())),
        ),
        ModelSpec::Uav {
            epsilon,
            gravity,
            coordinates,
        } => {
            // Validation guarantees IDA-PBC with the solution gains for a UAV.
            let ida = spec.ida.as_ref().expect("validated: UAV has ida_pbc");
            let (k1, k2, k3) = ida.uav_gains.unwrap_or((2.0, 6.67, 1.02));
            let model = Uav {
                epsilon: *epsilon,
                gravity: *gravity,
                coordinates: *coordinates,
            };
            let solution = UavSolution {
                k1,
                k2,
                k3,
                epsilon: *epsilon,
                gravity: *gravity,
                damping: Vector::<2>::from_column_slice(&ida.kv),
                j2: UavJ2::Corrected,
            };
            Box::new(SimAgent::<3, 2, _, _>::simulated(
                model,
                IdaPbc::new(solution),
                &spec.q0,
                &spec.q_dot0,
                clock.0,
                clock.1,
            ))
        }
    }
}

fn arm<const N: usize>(links: &[Link], base: [f64; 2], gravity: f64) -> PlanarArm<N> {
    PlanarArm {
        links: std::array::from_fn(|k| links[k]),
        base,
        gravity,
    }
}

/// What turns a model and its law into an agent: the simulated plant, or a robot.
pub trait Finish<const N: usize, Mo: MechanicalModel<N, N, 2>> {
    fn finish<La: CooperativeLaw<N, N, 2, Mo> + Send + 'static>(
        self,
        model: Mo,
        law: La,
    ) -> Box<dyn Agent>
    where
        La::Prepared: Send;
}

/// The simulated plant of the model, from the agent's initial state, with optional limits.
pub struct Simulated<'a, const N: usize> {
    pub spec: &'a AgentSpec,
    pub period_s: f64,
    pub substeps: u32,
    pub limits: Option<TorqueLimits<N>>,
}

impl<'a, const N: usize> Simulated<'a, N> {
    /// The plant of `spec` on `scenario`'s control period and substeps.
    pub fn of(spec: &'a AgentSpec, scenario: &Scenario, limits: Option<TorqueLimits<N>>) -> Self {
        Simulated {
            spec,
            period_s: scenario.period_s * spec.every as f64,
            substeps: scenario.substeps,
            limits,
        }
    }
}

impl<const N: usize, Mo: MechanicalModel<N, N, 2> + Clone + Send + 'static> Finish<N, Mo>
    for Simulated<'_, N>
{
    fn finish<La: CooperativeLaw<N, N, 2, Mo> + Send + 'static>(
        self,
        model: Mo,
        law: La,
    ) -> Box<dyn Agent>
    where
        La::Prepared: Send,
    {
        let agent = SimAgent::<N, N, _, _>::simulated(
            model,
            law,
            &self.spec.q0,
            &self.spec.q_dot0,
            self.period_s,
            self.substeps,
        );
        match self.limits {
            Some(l) => Box::new(agent.limited(l)),
            None => Box::new(agent),
        }
    }
}

/// The law of a fully actuated agent (n = m), finished by `finish`.
pub fn fully_actuated<const N: usize, Mo>(
    model: Mo,
    spec: &AgentSpec,
    scenario: &Scenario,
    finish: impl Finish<N, Mo>,
) -> Box<dyn Agent>
where
    Mo: MechanicalModel<N, N, 2> + Clone + 'static,
{
    let (method, guard) = (scenario.method, &scenario.guard);
    match method {
        Method::IdaPbc => {
            let ida = spec.ida.as_ref().expect("validated: ida_pbc present");
            let law = IdaPbc::new(GravityCompensation::<N>::new(
                Vector::<N>::from_column_slice(&ida.kv),
            ));
            finish.finish(model, law)
        }
        Method::RPbc => {
            let r = spec.rpbc.as_ref().expect("validated: r_pbc present");
            let law = rpbc_law(r, guard, r.subtask.map(|s| JointQuadratic { ..s }));
            finish.finish(model, law)
        }
    }
}

/// The Panda as the control laws see it: placed at `base` in the cooperative plane.
pub type PlacedPanda = Placed<PandaModel, 2>;

/// Which Panda model a scenario asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PandaVariant {
    /// Gaz et al.'s identified arm instead of the URDF with the hand.
    pub gaz: bool,
    /// Each motor's reflected inertia on `M`'s diagonal (`drives = "panda"`).
    pub reflected_inertia: bool,
}

impl PandaVariant {
    /// The variant of a `model = "panda"` agent; `None` for every other model.
    pub fn of(model: &ModelSpec) -> Option<PandaVariant> {
        match *model {
            ModelSpec::Panda {
                gaz,
                reflected_inertia,
                ..
            } => Some(PandaVariant {
                gaz,
                reflected_inertia,
            }),
            _ => None,
        }
    }
}

/// The Panda, placed at `base` in the cooperative plane, with the Section-7 flange-height
/// potential as V_s (IDA-PBC) or as Theorem 4's subtask V_p (r-PBC). The model is the one the FCI
/// emulator simulates (URDF inertials with the hand), or Gaz et al.'s identified arm; with
/// `reflected_inertia`, plus the drives' inertia of the emulator's default plant.
pub fn panda(
    spec: &AgentSpec,
    base: [f64; 2],
    variant: PandaVariant,
    scenario: &Scenario,
    finish: impl Finish<7, PlacedPanda>,
) -> Box<dyn Agent> {
    let (method, guard) = (scenario.method, &scenario.guard);
    let inner = panda_model(variant);
    let held = |h: Option<(f64, f64)>| {
        h.map(|(k, z_ref)| HeldHeight {
            model: inner.clone(),
            potential: FlangeHeightPotential { k, z_ref },
        })
    };
    let model = Placed {
        inner: inner.clone(),
        offset: Vector::<2>::new(base[0], base[1]),
    };
    match method {
        Method::IdaPbc => {
            let ida = spec.ida.as_ref().expect("validated: ida_pbc present");
            let law = IdaPbc::new(GravityCompensation::<7, _> {
                damping: Vector::<7>::from_column_slice(&ida.kv),
                local: held(ida.height),
            });
            finish.finish(model, law)
        }
        Method::RPbc => {
            let r = spec.rpbc.as_ref().expect("validated: r_pbc present");
            let law = rpbc_law(r, guard, held(r.height));
            finish.finish(model, law)
        }
    }
}

/// The Panda model a scenario asks for: the one the FCI emulator simulates (URDF inertials with
/// the hand) or Gaz et al.'s identified arm, with the drives' reflected inertia if asked. Also
/// what the live view draws the arm's links with.
pub fn panda_model(variant: PandaVariant) -> PandaModel {
    let rigid = if variant.gaz {
        PandaModel::gaz_identified()
    } else {
        coop_hal::franka::emulator::panda_model().expect("the built-in Panda URDF parses")
    };
    if variant.reflected_inertia {
        rigid.with_reflected_inertia(FRANKA_REFLECTED_INERTIA)
    } else {
        rigid
    }
}

/// The Panda's joint torque limits (docs/hardware.md A.7) on what a controller commands through FCI,
/// `tau - g(q)` (the robot adds gravity), with libfranka 0.9's torque-rate limiter.
pub fn panda_limits() -> TorqueLimits<7> {
    let l = coop_hal::franka::limits::PANDA_LIMITS;
    TorqueLimits {
        tau_max: Vector::<7>::from(l.tau_max),
        dtau_max: Some(Vector::<7>::from(
            coop_hal::franka::limits::rate_limiter_dtau(&l),
        )),
        robot_compensates_potential: true,
    }
}

/// The r-PBC law of an agent's gains: M_z (Thm 6, constant), the null-space term of Thm 4 with
/// `subtask` as V_p when `null_space_xi` is set.
fn rpbc_law<Vp>(
    r: &RpbcSpec,
    guard: &SingularityGuard,
    subtask: Vp,
) -> RPbc<ConstantInertia<2>, Vp> {
    let mz = Matrix::<2, 2>::from_diagonal(&Vector::<2>::new(r.mz[0], r.mz[1]));
    RPbc {
        lambda: r.lambda,
        gamma: r.gamma,
        inertia: ConstantInertia::new(mz).expect("validated: M_z > 0"),
        null_space: r.null_space_xi.map(|xi| NullSpace { xi, subtask }),
        guard: *guard,
        form: Theorem6Form::Corrected,
    }
}
