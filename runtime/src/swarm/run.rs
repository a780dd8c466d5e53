//! The parallel step loop (see the module documentation).

use super::PARALLEL_MIN_AGENTS;
use crate::observe::{AgentSample, EdgeSample, RunObserver};
use crate::scenario::{AgentSpec, Method, Scenario};
use crate::sim::agent::{Agent, AgentFault, CooperativeLaw, SimAgent, V2};
use crate::sim::edges::{EdgeTick, SimEdge};
use crate::sim::summary::{AgentSummary, EdgeSummary, EnergySummary, LinkSummary, Summary};
use crate::sim::{meta, SimError, SimOptions};
use coop_agents::laws::r_pbc::NullSpace;
use coop_agents::laws::{
    ConstantInertia, GravityCompensation, IdaPbc, JointQuadratic, RPbc, Theorem6Form,
};
use coop_agents::models::PointMass;
use coop_agents::{Matrix, Vector};
use rayon::prelude::*;
use std::time::Instant;

type Pm = PointMass<2>;

/// Runs a scenario that [`super::supports`]; mirrors [`crate::sim::run`]. Parallel from
/// [`PARALLEL_MIN_AGENTS`] agents on.
pub fn run(
    scenario: &Scenario,
    options: &SimOptions,
    observers: &mut [&mut dyn RunObserver],
) -> Result<Summary, SimError> {
    let parallel = scenario.agents.len() >= PARALLEL_MIN_AGENTS;
    run_parallel(scenario, options, observers, parallel)
}

/// [`run`] with the choice of threads made by the caller (`parallel = false`: one thread).
pub fn run_parallel(
    scenario: &Scenario,
    options: &SimOptions,
    observers: &mut [&mut dyn RunObserver],
    parallel: bool,
) -> Result<Summary, SimError> {
    match scenario.method {
        Method::IdaPbc => {
            let agents = scenario
                .agents
                .iter()
                .map(|a| {
                    let kv = &a.ida.as_ref().expect("validated: ida_pbc present").kv;
                    let law = IdaPbc::new(GravityCompensation::<2> {
                        damping: Vector::<2>::from_column_slice(kv),
                    });
                    SimAgent::<2, 2, Pm, _>::new(point_mass(a), law, &a.q0, &a.q_dot0)
                })
                .collect();
            run_with(scenario, options, observers, agents, parallel)
        }
        Method::RPbc => {
            let agents = scenario
                .agents
                .iter()
                .map(|a| {
                    let r = a.rpbc.as_ref().expect("validated: r_pbc present");
                    let inertia = ConstantInertia::new(Matrix::<2, 2>::from_diagonal(
                        &Vector::<2>::new(r.mz[0], r.mz[1]),
                    ))
                    .expect("validated: M_z > 0");
                    let law = RPbc {
                        lambda: r.lambda,
                        gamma: r.gamma,
                        inertia,
                        null_space: r.null_space_xi.map(|xi| NullSpace {
                            xi,
                            subtask: r.subtask.map(|s| JointQuadratic { ..s }),
                        }),
                        guard: scenario.guard,
                        form: Theorem6Form::Corrected,
                    };
                    SimAgent::<2, 2, Pm, _>::new(point_mass(a), law, &a.q0, &a.q_dot0)
                })
                .collect();
            run_with(scenario, options, observers, agents, parallel)
        }
    }
}

fn point_mass(a: &AgentSpec) -> Pm {
    match a.model {
        crate::scenario::ModelSpec::PointMass { mass } => PointMass { mass },
        // `supports` admits point masses only.
        _ => PointMass { mass: 1.0 },
    }
}

/// Per-agent state of one step, filled in parallel.
#[derive(Clone, Copy, Default)]
struct Measured {
    output: V2,
    z: V2,
}

fn run_with<La>(
    scenario: &Scenario,
    options: &SimOptions,
    observers: &mut [&mut dyn RunObserver],
    mut agents: Vec<SimAgent<2, 2, Pm, La>>,
    parallel: bool,
) -> Result<Summary, SimError>
where
    La: CooperativeLaw<2, 2, Pm> + Send + Sync,
    La::Prepared: Send + Sync,
{
    let wall = Instant::now();
    let duration = options.duration_s.unwrap_or(scenario.duration_s);
    let ts = scenario.period_s;
    let steps = (duration / ts).round() as u64;
    let mut edges: Vec<SimEdge> = scenario
        .edges
        .iter()
        .enumerate()
        .map(|(k, e)| SimEdge::new(k, e, scenario))
        .collect::<Result<_, _>>()?;
    let meta = meta(scenario);
    for o in observers.iter_mut() {
        o.start(&meta).map_err(SimError::Observer)?;
    }
    let n = agents.len();
    // Incident edges of each agent, ascending, with the agent's end (0 = a, 1 = b).
    let mut incident: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    for (k, e) in scenario.edges.iter().enumerate() {
        incident[e.a].push((k, 0));
        incident[e.b].push((k, 1));
    }
    let leaders: Vec<Option<(V2, V2, f64)>> = scenario
        .agents
        .iter()
        .map(|spec| {
            spec.leader.as_ref().map(|l| {
                (
                    V2::new(l.b[0], l.b[1]),
                    V2::new(l.z_star[0], l.z_star[1]),
                    spec.rpbc.as_ref().map_or(1.0, |r| r.lambda),
                )
            })
        })
        .collect();
    let method = scenario.method;
    let mut measured = vec![Measured::default(); n];
    let mut coop = vec![V2::zeros(); n];
    let mut ticks = vec![EdgeTick::default(); edges.len()];
    let mut faults: Vec<Option<AgentFault>> = (0..n).map(|_| None).collect();
    let mut path = vec![0.0f64; n];
    let mut last_z: Vec<V2> = agents
        .iter_mut()
        .map(|a| {
            a.measure();
            a.z()
        })
        .collect();
    let mut max_tau = vec![[0.0f64; 2]; n];
    let mut singular = vec![0u64; n];
    let mut edge_error = vec![f64::NAN; edges.len()];
    let mut last_above_cm: Vec<Option<f64>> = vec![None; edges.len()];
    let mut last_above_mm: Vec<Option<f64>> = vec![None; edges.len()];
    let mut hd_prev: Option<f64> = None;
    let mut hd_max_increase = f64::NEG_INFINITY;

    for k in 0..=steps {
        let t = k as f64 * ts;
        // 1. Measure.
        let measure = |(a, m): (&mut SimAgent<2, 2, Pm, La>, &mut Measured)| {
            m.output = a.measure();
            m.z = a.z();
        };
        if parallel {
            agents
                .par_iter_mut()
                .zip(measured.par_iter_mut())
                .for_each(measure);
        } else {
            agents.iter_mut().zip(measured.iter_mut()).for_each(measure);
        }
        // 2. Edges.
        let m = &measured;
        let step_edge = |(edge, tick): (&mut SimEdge, &mut EdgeTick)| {
            let (ia, ib) = (edge.spec.a, edge.spec.b);
            *tick = edge.step(k, t, ts, [m[ia].output, m[ib].output]);
        };
        if parallel {
            edges
                .par_iter_mut()
                .zip(ticks.par_iter_mut())
                .for_each(step_edge);
        } else {
            edges.iter_mut().zip(ticks.iter_mut()).for_each(step_edge);
        }
        let mut potential_total = 0.0;
        for (e, edge) in edges.iter().enumerate() {
            let tick = &ticks[e];
            potential_total += tick.potential_j;
            let (ia, ib) = (edge.spec.a, edge.spec.b);
            // Consensus error on the true coordinates, eq. 5.
            let err =
                (m[ia].z - m[ib].z + V2::new(edge.spec.z_star[0], edge.spec.z_star[1])).norm();
            edge_error[e] = err;
            if err >= 0.01 {
                last_above_cm[e] = Some(t);
            }
            if err >= 0.001 {
                last_above_mm[e] = Some(t);
            }
            if !observers.is_empty() {
                let sample = EdgeSample {
                    t_s: t,
                    wave_a: &tick.wave[0],
                    wave_b: &tick.wave[1],
                    power_a_w: tick.power_w[0],
                    power_b_w: tick.power_w[1],
                    ledger_j: edge.ledger.energy_j(),
                    error_m: err,
                };
                for o in observers.iter_mut() {
                    o.edge(e, &sample);
                }
            }
        }
        // 3. Gather, in ascending edge order, then the leader term (eqs 24 and 30).
        let t_ = &ticks;
        let gather = |(i, c): (usize, &mut V2)| {
            let mut sum = V2::zeros();
            for &(e, end) in &incident[i] {
                sum += t_[e].coop[end];
            }
            if let Some((b, zs, lambda)) = leaders[i] {
                match method {
                    Method::RPbc => sum += (zs * lambda - m[i].output).component_mul(&b),
                    Method::IdaPbc => sum += (m[i].z - zs).component_mul(&b),
                }
            }
            *c = sum;
        };
        if parallel {
            coop.par_iter_mut().enumerate().for_each(gather);
        } else {
            coop.iter_mut().enumerate().for_each(gather);
        }
        if method == Method::IdaPbc {
            for (i, l) in leaders.iter().enumerate() {
                if let Some((b, zs, _)) = l {
                    let e = m[i].z - zs;
                    potential_total += 0.5 * e.dot(&e.component_mul(b));
                }
            }
        }
        // 4. Command.
        let command =
            |((a, c), f): ((&mut SimAgent<2, 2, Pm, La>, &V2), &mut Option<AgentFault>)| {
                if let Err(fault) = a.command(c, t) {
                    *f = Some(fault);
                }
            };
        if parallel {
            agents
                .par_iter_mut()
                .zip(coop.par_iter())
                .zip(faults.par_iter_mut())
                .for_each(command);
        } else {
            agents
                .iter_mut()
                .zip(coop.iter())
                .zip(faults.iter_mut())
                .for_each(command);
        }
        let mut hd = potential_total;
        for (i, a) in agents.iter().enumerate() {
            if let Some(fault) = faults[i].take() {
                return Err(SimError::Agent {
                    agent: scenario.agents[i].name.clone(),
                    fault,
                });
            }
            let s = a.signals();
            hd += s.storage_j;
            let z = a.z();
            path[i] += (z - last_z[i]).norm();
            last_z[i] = z;
            for (mt, tau) in max_tau[i].iter_mut().zip(&s.tau[..2]) {
                *mt = mt.max(tau.abs());
            }
            singular[i] += u64::from(s.singular);
            if !observers.is_empty() {
                let sample = AgentSample {
                    t_s: t,
                    q: &s.q[..s.n],
                    q_dot: &s.q_dot[..s.n],
                    z: &s.z,
                    z_dot: &s.z_dot,
                    r: &s.y,
                    tau: &s.tau[..s.m],
                    tau_c: &s.coop,
                    energy_j: s.energy_j,
                    storage_j: s.storage_j,
                    outline: &s.outline[..s.outline_len],
                    singular: s.singular,
                };
                for o in observers.iter_mut() {
                    o.agent(i, &sample);
                }
            }
        }
        if method == Method::IdaPbc {
            if let Some(prev) = hd_prev {
                hd_max_increase = hd_max_increase.max(hd - prev);
            }
            hd_prev = Some(hd);
        }
        if k == steps {
            break;
        }
        let substeps = scenario.substeps;
        if parallel {
            agents.par_iter_mut().for_each(|a| a.advance(ts, substeps));
        } else {
            agents.iter_mut().for_each(|a| a.advance(ts, substeps));
        }
    }
    for o in observers.iter_mut() {
        o.finish().map_err(SimError::Observer)?;
    }

    let names = |i: usize| scenario.agents[i].name.clone();
    let channel_min = edges
        .iter()
        .map(|e| e.ledger.min_energy_j())
        .fold(f64::INFINITY, f64::min);
    Ok(Summary {
        scenario: scenario.name.clone(),
        duration_s: steps as f64 * ts,
        agents: agents
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let s = a.signals();
                AgentSummary {
                    name: names(i),
                    model: a.kind().to_string(),
                    method: a.method().to_string(),
                    z_final: s.z,
                    q_final: s.q[..s.n].to_vec(),
                    path_length_m: path[i],
                    max_abs_tau: max_tau[i].to_vec(),
                    singular_steps: singular[i],
                }
            })
            .collect(),
        edges: edges
            .iter()
            .enumerate()
            .map(|(e, edge)| {
                let below = |last: Option<f64>| match last {
                    None => Some(0.0),
                    Some(t) if t + 0.5 * ts < steps as f64 * ts => Some(t + ts),
                    Some(_) => None,
                };
                EdgeSummary {
                    a: names(edge.spec.a),
                    b: names(edge.spec.b),
                    error_final_m: edge_error[e],
                    t_below_1cm_s: below(last_above_cm[e]),
                    t_below_1mm_s: below(last_above_mm[e]),
                    channel_min_j: (method == Method::RPbc).then(|| edge.ledger.min_energy_j()),
                }
            })
            .collect(),
        energy: EnergySummary {
            hd_max_increase_per_step_j: (method == Method::IdaPbc && hd_max_increase.is_finite())
                .then_some(hd_max_increase),
            channel_min_j: (method == Method::RPbc && channel_min.is_finite())
                .then_some(channel_min),
        },
        wall_time_s: wall.elapsed().as_secs_f64(),
        method: method.as_str().to_string(),
        period_s: ts,
        steps,
        integrator: format!(
            "rk4 x{} per period (zero-order hold); parallel point-mass path",
            scenario.substeps
        ),
        links: Vec::<LinkSummary>::new(),
    })
}
