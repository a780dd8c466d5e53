//! coop's typed errors as Python exceptions. A bad scenario is `coop.ScenarioError` (a
//! `ValueError`) with the loader's `file`, `line`, `column`, `field`, `value` and `message` as
//! attributes; a run that cannot go on is `coop.RunError` (a `RuntimeError`); an unreadable
//! recording is an `OSError` naming the file.

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use coop_record::RecordError;
use coop_scenario::ScenarioError as LoaderError;
use coop_sweep::SweepError;

pyo3::create_exception!(
    _coop,
    ScenarioError,
    PyValueError,
    "A scenario the loader refuses: file, line, column, field, value and message as attributes."
);
pyo3::create_exception!(
    _coop,
    RunError,
    PyRuntimeError,
    "A run or sweep that cannot go on (not an agent stopping it: that is a result)."
);

/// Why a scenario was not loaded.
pub enum Refusal {
    /// The loader's own error, with its place.
    Scenario(Box<LoaderError>),
    /// An argument of the Python call (`method`, `duration`, the source kind).
    Argument(String),
}

impl From<LoaderError> for Refusal {
    fn from(e: LoaderError) -> Self {
        Refusal::Scenario(Box::new(e))
    }
}

impl From<Refusal> for PyErr {
    fn from(r: Refusal) -> Self {
        match r {
            Refusal::Argument(message) => PyValueError::new_err(message),
            Refusal::Scenario(e) => scenario_error(&e),
        }
    }
}

/// `coop.ScenarioError(str(e))` with the error's parts as attributes.
pub fn scenario_error(e: &LoaderError) -> PyErr {
    Python::attach(|py| {
        let err = ScenarioError::new_err(e.to_string());
        let value = err.value(py);
        let set = |name: &str, v: Bound<'_, PyAny>| value.setattr(name, v);
        let parts = (|| -> PyResult<()> {
            set("file", e.file.clone().into_pyobject(py)?.into_any())?;
            set("line", e.line.into_pyobject(py)?.into_any())?;
            set("column", e.column.into_pyobject(py)?.into_any())?;
            set("field", e.field.clone().into_pyobject(py)?.into_any())?;
            set("value", e.value.clone().into_pyobject(py)?.into_any())?;
            set("message", e.message.clone().into_pyobject(py)?.into_any())?;
            Ok(())
        })();
        match parts {
            Ok(()) => err,
            Err(failed) => failed,
        }
    })
}

/// A dict the loader never saw: refused at `field` (a path such as `agents[0].q0`).
pub fn dict_refusal(field: &str, message: &str) -> Refusal {
    Refusal::from(LoaderError {
        file: "<dict>".into(),
        line: None,
        column: None,
        field: field.into(),
        value: String::new(),
        message: message.into(),
    })
}

pub fn run_error(e: coop_engine::SimError) -> PyErr {
    RunError::new_err(e.to_string())
}

pub fn record_error(e: RecordError) -> PyErr {
    match e {
        RecordError::Read { .. } => PyOSError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

pub fn sweep_error(e: SweepError) -> PyErr {
    match e {
        SweepError::Base { error, sweep } => {
            let mut error = error;
            error.message = format!("base scenario of {sweep}: {}", error.message);
            scenario_error(&error)
        }
        SweepError::Spec { .. } | SweepError::Run { .. } => PyValueError::new_err(e.to_string()),
        other => RunError::new_err(other.to_string()),
    }
}

/// A failure of our own making (serialising a summary): says so.
pub fn internal(e: impl std::fmt::Display) -> PyErr {
    RunError::new_err(format!("coop internal error: {e}"))
}
