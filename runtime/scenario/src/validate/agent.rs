//! One agent: its name, its model and the model's own settings, the gains of each method it
//! carries (checked against the model: dimensions, IDA-PBC's M_d, the Panda-only potentials),
//! its leader term and its robot (see [`super::backend`]).

use super::{show, Check};
use crate::error::ScenarioError;
use crate::limits::documented_torque_limit;
use crate::method::{method_fits, MethodMismatch};
use crate::schema::*;
use crate::spec::{AgentSpec, BackendSpec, IdaSpec, LeaderSpec, Method, ModelSpec, RpbcSpec};
use coop_agents::laws::JointQuadratic;
use coop_agents::models::planar_arm::Link;
use coop_agents::models::UavCoordinates;
use std::collections::HashMap;
use toml::Spanned;

impl Check<'_> {
    /// Every agent, with its period in control periods; names unique. Returns the agents and
    /// name -> index (uniqueness and edge lookups in O(1) each, not a scan per agent or edge).
    pub(super) fn agents(
        &self,
        raw: &RawScenario,
        method: Method,
        period_s: f64,
    ) -> Result<(Vec<AgentSpec>, HashMap<String, usize>), ScenarioError> {
        if raw.agents.is_empty() {
            return Err(self
                .src
                .error(None, "agents", "", "a scenario needs at least one agent"));
        }
        let mut agents = Vec::with_capacity(raw.agents.len());
        let mut index: HashMap<String, usize> = HashMap::with_capacity(raw.agents.len());
        for (i, a) in raw.agents.iter().enumerate() {
            let mut spec = self.agent(a, i, method)?;
            if let Some(p) = &a.period_s {
                let field = format!("agents[{i}].period_s");
                let own = self.period(p, &field)?;
                let ratio = own / period_s;
                let every = ratio.round();
                if every < 1.0 || (ratio - every).abs() > 1e-9 * ratio || every > 1e6 {
                    return self.err(
                        p.span(),
                        &field,
                        own,
                        format!("must be a whole multiple of control.period_s = {period_s} s"),
                    );
                }
                spec.every = every as u64;
            }
            if let Some(first) = index.get(&spec.name) {
                return self.err(
                    a.name.span(),
                    &format!("agents[{i}].name"),
                    &spec.name,
                    format!("is used by agents[{first}] too; names must be unique"),
                );
            }
            index.insert(spec.name.clone(), i);
            agents.push(spec);
        }
        Ok((agents, index))
    }

    fn agent(&self, a: &RawAgent, i: usize, method: Method) -> Result<AgentSpec, ScenarioError> {
        let field = |f: &str| format!("agents[{i}].{f}");
        let name = a.name.get_ref().trim().to_string();
        if name.is_empty() || name.contains(['/', ' ']) {
            return self.err(
                a.name.span(),
                &field("name"),
                &name,
                "must be non-empty, without spaces or '/' (it names shared-memory services)",
            );
        }
        let model = self.model(a, i)?;
        let (n, m) = model.dims();
        let q0 = self.vector(&a.q0, n, &field("q0"))?;
        let q_dot0 = match &a.q_dot0 {
            Some(v) => self.vector(v, n, &field("q_dot0"))?,
            None => vec![0.0; n],
        };
        let ida = match &a.ida_pbc {
            Some(ida) => Some(IdaSpec {
                kv: self.positive_diagonal(&ida.kv, m, &field("ida_pbc.kv"))?,
                uav_gains: match &model {
                    ModelSpec::Uav {
                        coordinates: UavCoordinates::Assumption1 { k1, k2, k3 },
                        ..
                    } => Some((*k1, *k2, *k3)),
                    _ => None,
                },
                height: self.height(ida.height.as_ref(), &model, &field("ida_pbc.height"))?,
            }),
            None => None,
        };
        let rpbc = match &a.r_pbc {
            Some(r) => {
                let null_space_xi = match &r.null_space_xi {
                    Some(x) => Some(self.positive(x, &field("r_pbc.null_space_xi"))?),
                    None => None,
                };
                let subtask = match &r.subtask {
                    Some(s) => {
                        if null_space_xi.is_none() {
                            return self.err(
                                s.joint.span(),
                                &field("r_pbc.subtask"),
                                "",
                                "a subtask acts in the null space: set r_pbc.null_space_xi too",
                            );
                        }
                        if *s.joint.get_ref() >= n {
                            return self.err(
                                s.joint.span(),
                                &field("r_pbc.subtask.joint"),
                                s.joint.get_ref(),
                                format!("the model has joints 0..{}", n - 1),
                            );
                        }
                        let stiffness =
                            self.finite(&s.stiffness, &field("r_pbc.subtask.stiffness"))?;
                        if stiffness < 0.0 {
                            return self.err(
                                s.stiffness.span(),
                                &field("r_pbc.subtask.stiffness"),
                                stiffness,
                                "must be >= 0",
                            );
                        }
                        Some(JointQuadratic {
                            joint: *s.joint.get_ref(),
                            stiffness,
                            reference: self
                                .finite(&s.reference, &field("r_pbc.subtask.reference"))?,
                        })
                    }
                    None => None,
                };
                Some(RpbcSpec {
                    lambda: self.positive(&r.lambda, &field("r_pbc.lambda"))?,
                    gamma: self.positive(&r.gamma, &field("r_pbc.gamma"))?,
                    mz: match &r.mz {
                        Some(mz) => {
                            Self::pair(&self.positive_diagonal(mz, 2, &field("r_pbc.mz"))?)
                        }
                        None => [1.0, 1.0],
                    },
                    null_space_xi,
                    subtask,
                    height: {
                        let h = self.height(r.height.as_ref(), &model, &field("r_pbc.height"))?;
                        if h.is_some() && null_space_xi.is_none() {
                            return self.err(a.name.span(), &field("r_pbc.height"), "", "the height subtask acts in the null space: set r_pbc.null_space_xi too");
                        }
                        h
                    },
                })
            }
            None => None,
        };
        if let Err(mismatch) = method_fits(method, ida.is_some(), rpbc.is_some(), (n, m)) {
            return match mismatch {
                MethodMismatch::NoIdaGains => self.err(
                    a.name.span(),
                    &field("ida_pbc"),
                    "",
                    "the scenario's method is ida-pbc: add an [agents.ida_pbc] table with kv",
                ),
                MethodMismatch::NoRpbcGains => self.err(
                    a.name.span(),
                    &field("r_pbc"),
                    "",
                    "the scenario's method is r-pbc: add an [agents.r_pbc] table with lambda and gamma",
                ),
                MethodMismatch::Underactuated => self.err(
                    a.model.span(),
                    &field("model"),
                    model.kind(),
                    "r-PBC needs a fully actuated agent (Section 5); use ida-pbc",
                ),
            };
        }
        let leader = match &a.leader {
            Some(l) => {
                let b = self.vector(&l.b, 2, &field("leader.b"))?;
                if b.iter().any(|&x| x < 0.0) || b.iter().all(|&x| x == 0.0) {
                    return self.err(
                        l.b.span(),
                        &field("leader.b"),
                        show(&b),
                        "is the diagonal of B_i: entries >= 0, not all zero",
                    );
                }
                Some(LeaderSpec {
                    b: Self::pair(&b),
                    z_star: Self::pair(&self.vector(&l.z_star, 2, &field("leader.z_star"))?),
                })
            }
            None => None,
        };
        let backend = match &a.backend {
            Some(b) => self.backend(b, &model, i)?,
            None => BackendSpec::Sim,
        };
        let restart_on_failure = match &a.restart {
            None => false,
            Some(r) => match r.get_ref().as_str() {
                "never" => false,
                "on-failure" => true,
                other => {
                    return self.err(
                        r.span(),
                        &field("restart"),
                        other,
                        "must be \"never\" or \"on-failure\"",
                    )
                }
            },
        };
        let torque_limit = match &a.torque_limit {
            Some(v) => Some(self.torque_limit(v, &model, &backend, &field("torque_limit"))?),
            None => None,
        };
        Ok(AgentSpec {
            name,
            model,
            backend,
            restart_on_failure,
            host: 0,
            every: 1,
            q0,
            q_dot0,
            ida,
            rpbc,
            leader,
            torque_limit,
        })
    }

    /// A bound on each of the m inputs: positive, finite, and within the documented limits of
    /// the model and robot ([`documented_torque_limit`]) where it has them.
    fn torque_limit(
        &self,
        v: &SVec,
        model: &ModelSpec,
        backend: &BackendSpec,
        field: &str,
    ) -> Result<Vec<f64>, ScenarioError> {
        let limit = self.vector(v, model.dims().1, field)?;
        if let Some(j) = limit.iter().position(|&x| x <= 0.0) {
            return self.err(
                v.span(),
                field,
                show(&limit),
                format!("entry {j} must be > 0: a bound on |tau_{j}|"),
            );
        }
        if let Some(documented) = documented_torque_limit(model, backend) {
            if let Some(j) = (0..limit.len()).find(|&j| limit[j] > documented[j]) {
                return self.err(
                    v.span(),
                    field,
                    show(&limit),
                    format!(
                        "entry {j} is above the documented limit {} of this robot (limits {}); a scenario may only lower them",
                        documented[j],
                        show(&documented)
                    ),
                );
            }
        }
        Ok(limit)
    }

    /// The model of agent `i` and its own settings.
    fn model(&self, a: &RawAgent, i: usize) -> Result<ModelSpec, ScenarioError> {
        let field = |f: &str| format!("agents[{i}].{f}");
        let gravity = match &a.gravity {
            Some(g) => self.finite(g, &field("gravity"))?,
            None => 9.81,
        };
        for (name, value) in [("parameters", &a.parameters), ("drives", &a.drives)] {
            if let Some(v) = value {
                if a.model.get_ref() != "panda" {
                    return self.err(
                        v.span(),
                        &field(name),
                        v.get_ref(),
                        "only a model = \"panda\" has it",
                    );
                }
            }
        }
        let model = match a.model.get_ref().as_str() {
            "planar-arm" => {
                let Some(links) = &a.links else {
                    return self.err(
                        a.model.span(),
                        &field("links"),
                        "",
                        "a planar-arm needs `links = [{ length, mass, inertia }, ...]`",
                    );
                };
                if !(2..=4).contains(&links.len()) {
                    return self.err(
                        a.model.span(),
                        &field("links"),
                        links.len(),
                        "planar arms with 2 to 4 links are supported",
                    );
                }
                let mut out = Vec::with_capacity(links.len());
                for (k, l) in links.iter().enumerate() {
                    let inertia =
                        self.finite(&l.inertia, &field(&format!("links[{k}].inertia")))?;
                    if inertia < 0.0 {
                        return self.err(
                            l.inertia.span(),
                            &field(&format!("links[{k}].inertia")),
                            inertia,
                            "must be >= 0",
                        );
                    }
                    out.push(Link {
                        length: self.positive(&l.length, &field(&format!("links[{k}].length")))?,
                        mass: self.positive(&l.mass, &field(&format!("links[{k}].mass")))?,
                        inertia,
                    });
                }
                let base = match &a.base {
                    Some(b) => Self::pair(&self.vector(b, 2, &field("base"))?),
                    None => [0.0, 0.0],
                };
                ModelSpec::PlanarArm {
                    links: out,
                    base,
                    gravity,
                }
            }
            "uav" => {
                let epsilon = match &a.epsilon {
                    Some(e) => self.positive(e, &field("epsilon"))?,
                    None => 0.1,
                };
                let coordinates = match a.coordinates.as_ref().map(|c| c.get_ref().as_str()) {
                    None | Some("assumption-1") => {
                        let ida = a.ida_pbc.as_ref();
                        let get = |v: Option<&SF64>, n: &str| -> Result<f64, ScenarioError> {
                            match v {
                                Some(v) => self.positive(v, &field(&format!("ida_pbc.{n}"))),
                                None => self.err(a.model.span(), &field(&format!("ida_pbc.{n}")), "", "the UAV's cooperative coordinates need the IDA-PBC gains k1, k2, k3"),
                            }
                        };
                        let (k1, k2, k3) = (
                            get(ida.and_then(|x| x.k1.as_ref()), "k1")?,
                            get(ida.and_then(|x| x.k2.as_ref()), "k2")?,
                            get(ida.and_then(|x| x.k3.as_ref()), "k3")?,
                        );
                        let k2_span = ida
                            .and_then(|x| x.k2.as_ref())
                            .map(|v| v.span())
                            .unwrap_or(a.model.span());
                        if k1 - epsilon * k2 <= 0.0 {
                            return self.err(
                                k2_span,
                                &field("ida_pbc.k2"),
                                k2,
                                format!(
                                    "needs k1 - epsilon k2 > 0 (k1 = {k1}, epsilon = {epsilon})"
                                ),
                            );
                        }
                        if k3 <= epsilon * k1 || k2 * k3 <= k1 * k1 {
                            return self.err(k2_span, &field("ida_pbc.k3"), k3, "M_d must be positive definite: needs k3 > epsilon k1 and k2 k3 > k1^2 (docs/algorithms.md 4.2)");
                        }
                        UavCoordinates::Assumption1 { k1, k2, k3 }
                    }
                    Some("landing-gear") => UavCoordinates::LandingGear,
                    Some(other) => {
                        return self.err(
                            a.coordinates.as_ref().unwrap().span(),
                            &field("coordinates"),
                            other,
                            "use \"assumption-1\" or \"landing-gear\"",
                        )
                    }
                };
                ModelSpec::Uav {
                    epsilon,
                    gravity,
                    coordinates,
                }
            }
            "panda" => {
                let base = match &a.base {
                    Some(b) => Self::pair(&self.vector(b, 2, &field("base"))?),
                    None => [0.0, 0.0],
                };
                let gaz =
                    self.either(a.parameters.as_ref(), &field("parameters"), ["urdf", "gaz"])?;
                let reflected_inertia =
                    self.either(a.drives.as_ref(), &field("drives"), ["rigid", "panda"])?;
                ModelSpec::Panda {
                    base,
                    gaz,
                    reflected_inertia,
                }
            }
            "point-mass" => {
                let mass = match &a.mass {
                    Some(m) => self.positive(m, &field("mass"))?,
                    None => 1.0,
                };
                ModelSpec::PointMass { mass }
            }
            other => {
                return self.err(
                    a.model.span(),
                    &field("model"),
                    other,
                    "unknown model; use \"planar-arm\", \"uav\", \"point-mass\" or \"panda\"",
                )
            }
        };
        Ok(model)
    }

    /// A choice of two names, the first the default: false for it, true for the other.
    fn either(
        &self,
        value: Option<&Spanned<String>>,
        field: &str,
        [no, yes]: [&str; 2],
    ) -> Result<bool, ScenarioError> {
        match value.map(|v| (v, v.get_ref().as_str())) {
            None => Ok(false),
            Some((_, name)) if name == no => Ok(false),
            Some((_, name)) if name == yes => Ok(true),
            Some((v, other)) => {
                self.err(v.span(), field, other, format!("use \"{no}\" or \"{yes}\""))
            }
        }
    }

    /// A flange-height potential, only for the Panda.
    fn height(
        &self,
        h: Option<&RawHeight>,
        model: &ModelSpec,
        field: &str,
    ) -> Result<Option<(f64, f64)>, ScenarioError> {
        let Some(h) = h else { return Ok(None) };
        if !matches!(model, ModelSpec::Panda { .. }) {
            return self.err(
                h.stiffness.span(),
                field,
                "",
                "a flange-height potential needs model = \"panda\"",
            );
        }
        let k = self.finite(&h.stiffness, &format!("{field}.stiffness"))?;
        if k < 0.0 {
            return self.err(
                h.stiffness.span(),
                &format!("{field}.stiffness"),
                k,
                "must be >= 0",
            );
        }
        let z_ref = match &h.z_ref {
            Some(z) => self.finite(z, &format!("{field}.z_ref"))?,
            None => 0.4,
        };
        Ok(Some((k, z_ref)))
    }
}
