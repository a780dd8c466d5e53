//! `coop._coop`: the native half of the Python package `coop` (the Python half, in
//! `python/pysrc/coop/`, is the documented surface). Every function here runs coop's own crates,
//! not a second implementation: scenarios go through `coop_scenario`'s loader (same checks, same
//! errors), runs through `coop_engine::run` (the code of `coop sim`), recordings through
//! `coop_record::RecordedRun`, sweeps through `coop_sweep::run`. Runs and sweeps release the GIL,
//! so runs from several Python threads proceed in parallel.

mod arrays;
mod errors;
mod series;
mod source;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use series::SeriesObserver;
use source::ScenarioSource;

/// Checks a scenario and returns a JSON description of it (name, agents, period, duration,
/// steps, method). `kind` is `"file"`, `"toml"` or `"dict"` (`source` is then JSON text).
#[pyfunction]
#[pyo3(signature = (kind, source, method=None, duration=None, max_steps=None))]
fn check(
    kind: &str,
    source: &str,
    method: Option<&str>,
    duration: Option<f64>,
    max_steps: Option<u64>,
) -> PyResult<String> {
    let scenario = ScenarioSource::new(kind, source)?.load(method, duration, max_steps)?;
    Ok(source::describe(&scenario, duration).to_string())
}

/// Runs a scenario in the simulator, the GIL released. Returns `(summary JSON, series,
/// stopped)`: the summary as `coop sim --summary` writes it, every agent's and edge's time series
/// as NumPy arrays, and the message of an agent that stopped the run early (else `None`; the
/// summary and series are then of the steps run).
#[pyfunction]
#[pyo3(signature = (kind, source, method=None, duration=None, max_steps=None))]
fn simulate<'py>(
    py: Python<'py>,
    kind: &str,
    source: &str,
    method: Option<&str>,
    duration: Option<f64>,
    max_steps: Option<u64>,
) -> PyResult<(String, Bound<'py, PyDict>, Option<String>)> {
    let scenario = ScenarioSource::new(kind, source)?.load(method, duration, max_steps)?;
    let (result, series) = py.detach(|| {
        let mut observer = SeriesObserver::new(scenario.steps(duration) as usize + 1);
        let options = coop_engine::SimOptions {
            duration_s: duration,
            ..Default::default()
        };
        let result = coop_engine::run(&scenario, &options, &mut [&mut observer]);
        (result, observer)
    });
    // An agent that stopped the run leaves a summary of the steps run: a result, with the
    // engine's message (which names the agent, step and fault).
    let (summary, stopped) = match result {
        Ok(summary) => (summary, None),
        Err(mut e) => {
            let steps_run = match &mut e {
                coop_engine::SimError::Agent { summary, .. } => summary.take(),
                _ => None,
            };
            match steps_run {
                Some(summary) => (*summary, Some(e.to_string())),
                None => return Err(errors::run_error(e)),
            }
        }
    };
    let json = serde_json::to_string(&summary).map_err(errors::internal)?;
    Ok((json, series.into_dict(py)?, stopped))
}

/// Reads a coop MCAP recording into the same arrays as [`simulate`]'s series, plus
/// `complete` and `stopped_early` (a file whose writer died is read up to its damage).
#[pyfunction]
fn read_mcap<'py>(py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyDict>> {
    let run = py
        .detach(|| coop_record::RecordedRun::open(path))
        .map_err(errors::record_error)?;
    arrays::recorded_run(py, &run)
}

/// Runs the sweep file `path` on `threads` threads (`None`: every core), the GIL released.
/// Returns the table as `(column names, columns)`: each column a NumPy array, or a list of str.
#[pyfunction]
#[pyo3(signature = (path, threads=None))]
fn sweep<'py>(
    py: Python<'py>,
    path: &str,
    threads: Option<usize>,
) -> PyResult<(Vec<String>, Vec<Bound<'py, PyAny>>)> {
    let spec =
        coop_sweep::SweepSpec::load(std::path::Path::new(path)).map_err(errors::sweep_error)?;
    let result = py
        .detach(|| coop_sweep::run(&spec, threads, &|_, _| {}).map_err(Box::new))
        .map_err(|e| errors::sweep_error(*e))?;
    arrays::table(py, &result.table)
}

#[pymodule]
fn _coop(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<errors::ScenarioError>())?;
    m.add("RunError", m.py().get_type::<errors::RunError>())?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    Ok(())
}
