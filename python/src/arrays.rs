//! Rows of numbers into NumPy arrays, and coop's recordings and sweep tables into the Python
//! shapes of the package.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use coop_record::RecordedRun;
use coop_sweep::table::{Column, Table};

use crate::series::{agent_dict, edge_dict, AgentSeries, EdgeSeries};

/// Rows of equal width, flat (row-major). The width is the first row's; a row of another width
/// (never made by coop) is cut or padded with NaN so that the array keeps its shape.
#[derive(Default)]
pub struct Rows {
    data: Vec<f64>,
    width: Option<usize>,
    rows: usize,
}

impl Rows {
    pub fn push(&mut self, row: &[f64]) {
        let w = *self.width.get_or_insert(row.len());
        self.data.extend(row.iter().take(w));
        self.data
            .extend(std::iter::repeat_n(f64::NAN, w.saturating_sub(row.len())));
        self.rows += 1;
    }
}

/// A 1-D `float64` array.
pub fn column(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A `(rows, width)` `float64` array (`(0, 0)` for no rows).
pub fn matrix(py: Python<'_>, r: Rows) -> PyResult<Bound<'_, PyAny>> {
    let shape = [r.rows, r.width.unwrap_or(0)];
    Ok(PyArray1::from_vec(py, r.data).reshape(shape)?.into_any())
}

/// A recording in the shape of `coop.simulate`'s series, plus `complete` and `stopped_early`.
pub fn recorded_run<'py>(py: Python<'py>, run: &RecordedRun) -> PyResult<Bound<'py, PyDict>> {
    let agents = PyDict::new(py);
    for track in &run.agents {
        let mut a = AgentSeries {
            name: track.name.clone(),
            ..AgentSeries::default()
        };
        for s in &track.samples {
            a.t.push(s.t_s);
            a.q.push(&s.q);
            a.q_dot.push(&s.q_dot);
            a.z.push(&s.z);
            a.z_dot.push(&s.z_dot);
            a.r.push(&s.r);
            a.tau.push(&s.tau);
            a.tau_c.push(&s.tau_c);
            a.energy.push(s.energy_j);
            a.storage.push(s.storage_j);
            a.singular.push(s.singular);
        }
        agents.set_item(track.name.clone(), agent_dict(py, a)?)?;
    }
    let mut edges = Vec::new();
    for track in &run.edges {
        let mut e = EdgeSeries {
            a: track.a.clone(),
            b: track.b.clone(),
            ..EdgeSeries::default()
        };
        for s in &track.samples {
            e.t.push(s.t_s);
            e.error.push(s.error_m);
            e.channel_energy.push(s.ledger_j);
            e.power_a.push(s.power_a_w);
            e.power_b.push(s.power_b_w);
            e.wave_a.push(&s.wave_a);
            e.wave_b.push(&s.wave_b);
        }
        edges.push(edge_dict(py, e)?);
    }
    let out = PyDict::new(py);
    out.set_item("agents", agents)?;
    out.set_item("edges", edges)?;
    out.set_item("complete", run.complete)?;
    out.set_item("stopped_early", run.stopped_early.clone())?;
    Ok(out)
}

/// A sweep table as (names, columns): numbers as NumPy arrays, text as lists of str.
pub fn table<'py>(py: Python<'py>, t: &Table) -> PyResult<(Vec<String>, Vec<Bound<'py, PyAny>>)> {
    let mut names = Vec::with_capacity(t.columns.len());
    let mut columns = Vec::with_capacity(t.columns.len());
    for (name, c) in &t.columns {
        names.push(name.clone());
        columns.push(match c {
            Column::Float(v) => PyArray1::from_slice(py, v).into_any(),
            Column::Int(v) => PyArray1::from_slice(py, v).into_any(),
            Column::Text(v) => v.clone().into_pyobject(py)?.into_any(),
        });
    }
    Ok((names, columns))
}
