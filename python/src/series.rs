//! The run's time series, collected while it runs: every agent's and every edge's samples, as
//! flat rows of `f64`, turned into NumPy arrays at the end ([`SeriesObserver::into_dict`]).

use coop_engine::observe::{AgentSample, EdgeSample, ObserverError, RunMeta, RunObserver};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{column, matrix, Rows};

/// One agent's samples: a row per control step at which it reported.
#[derive(Default)]
pub struct AgentSeries {
    pub name: String,
    pub t: Vec<f64>,
    pub q: Rows,
    pub q_dot: Rows,
    pub z: Rows,
    pub z_dot: Rows,
    pub r: Rows,
    pub tau: Rows,
    pub tau_c: Rows,
    pub energy: Vec<f64>,
    pub storage: Vec<f64>,
    pub singular: Vec<bool>,
}

/// One edge's samples (both sides).
#[derive(Default)]
pub struct EdgeSeries {
    pub a: String,
    pub b: String,
    pub t: Vec<f64>,
    pub error: Vec<f64>,
    pub channel_energy: Vec<f64>,
    pub power_a: Vec<f64>,
    pub power_b: Vec<f64>,
    pub wave_a: Rows,
    pub wave_b: Rows,
}

/// Collects a run's samples; `capacity` rows are reserved per series up front.
pub struct SeriesObserver {
    capacity: usize,
    pub agents: Vec<AgentSeries>,
    pub edges: Vec<EdgeSeries>,
}

impl SeriesObserver {
    pub fn new(capacity: usize) -> Self {
        Self {
            capacity,
            agents: Vec::new(),
            edges: Vec::new(),
        }
    }

    /// `{"agents": {name: {"t": ..., "q": ...}}, "edges": [{"a", "b", "t", "error_m", ...}]}`.
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let agents = PyDict::new(py);
        for a in self.agents {
            agents.set_item(a.name.clone(), agent_dict(py, a)?)?;
        }
        let edges = self
            .edges
            .into_iter()
            .map(|e| edge_dict(py, e))
            .collect::<PyResult<Vec<_>>>()?;
        let out = PyDict::new(py);
        out.set_item("agents", agents)?;
        out.set_item("edges", edges)?;
        Ok(out)
    }
}

pub fn agent_dict(py: Python<'_>, a: AgentSeries) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", column(py, a.t))?;
    d.set_item("q", matrix(py, a.q)?)?;
    d.set_item("q_dot", matrix(py, a.q_dot)?)?;
    d.set_item("z", matrix(py, a.z)?)?;
    d.set_item("z_dot", matrix(py, a.z_dot)?)?;
    d.set_item("r", matrix(py, a.r)?)?;
    d.set_item("tau", matrix(py, a.tau)?)?;
    d.set_item("tau_c", matrix(py, a.tau_c)?)?;
    d.set_item("energy_j", column(py, a.energy))?;
    d.set_item("storage_j", column(py, a.storage))?;
    d.set_item("singular", numpy::PyArray1::from_vec(py, a.singular))?;
    Ok(d)
}

pub fn edge_dict(py: Python<'_>, e: EdgeSeries) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("a", e.a)?;
    d.set_item("b", e.b)?;
    d.set_item("t", column(py, e.t))?;
    d.set_item("error_m", column(py, e.error))?;
    d.set_item("channel_energy_j", column(py, e.channel_energy))?;
    d.set_item("power_a_w", column(py, e.power_a))?;
    d.set_item("power_b_w", column(py, e.power_b))?;
    d.set_item("wave_a", matrix(py, e.wave_a)?)?;
    d.set_item("wave_b", matrix(py, e.wave_b)?)?;
    Ok(d)
}

impl RunObserver for SeriesObserver {
    fn start(&mut self, meta: &RunMeta) -> Result<(), ObserverError> {
        let cap = self.capacity;
        self.agents = meta
            .agents
            .iter()
            .map(|a| AgentSeries {
                name: a.name.clone(),
                t: Vec::with_capacity(cap),
                energy: Vec::with_capacity(cap),
                storage: Vec::with_capacity(cap),
                ..AgentSeries::default()
            })
            .collect();
        self.edges = meta
            .edges
            .iter()
            .map(|e| EdgeSeries {
                a: meta.agents[e.a].name.clone(),
                b: meta.agents[e.b].name.clone(),
                t: Vec::with_capacity(cap),
                error: Vec::with_capacity(cap),
                channel_energy: Vec::with_capacity(cap),
                ..EdgeSeries::default()
            })
            .collect();
        Ok(())
    }

    fn agent(&mut self, index: usize, s: &AgentSample<'_>) {
        let Some(a) = self.agents.get_mut(index) else {
            return;
        };
        a.t.push(s.t_s);
        a.q.push(s.q);
        a.q_dot.push(s.q_dot);
        a.z.push(s.z);
        a.z_dot.push(s.z_dot);
        a.r.push(s.r);
        a.tau.push(s.tau);
        a.tau_c.push(s.tau_c);
        a.energy.push(s.energy_j);
        a.storage.push(s.storage_j);
        a.singular.push(s.singular);
    }

    fn edge(&mut self, index: usize, s: &EdgeSample<'_>) {
        let Some(e) = self.edges.get_mut(index) else {
            return;
        };
        e.t.push(s.t_s);
        e.error.push(s.error_m);
        e.channel_energy.push(s.ledger_j);
        e.power_a.push(s.power_a_w);
        e.power_b.push(s.power_b_w);
        e.wave_a.push(s.wave_a);
        e.wave_b.push(s.wave_b);
    }

    fn finish(&mut self) -> Result<(), ObserverError> {
        Ok(())
    }
}
