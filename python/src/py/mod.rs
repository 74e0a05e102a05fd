//! The `PyO3` module `tp2p._tp2p`; the Python package `tp2p` re-exports it and adds the
//! Gymnasium classes (`python/tp2p/`).

// PyO3 hands extracted arguments over by value; borrowing them would not save a copy.
#![allow(clippy::needless_pass_by_value)]

mod env;
mod infer;
mod learn;
mod pipeline;
mod study;
mod task;

use pyo3::prelude::*;
use tp2p_warehouse::{STAGE_NAMES, TRUE_TASK};

/// An error and its sources, `outer: inner: …`, so a Python message says what the CLI says.
pub(crate) fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(inner) = cur {
        s.push_str(": ");
        s.push_str(&inner.to_string());
        cur = inner.source();
    }
    s
}

/// `value`'s serde form as Python objects (dicts, lists, str, int, float, None), built here
/// rather than written as JSON text and parsed back in Python.
pub(crate) fn to_python<'py>(
    py: Python<'py>,
    value: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, value)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
}

#[pymodule]
#[pyo3(name = "_tp2p")]
fn tp2p_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<task::PyTaskFile>()?;
    m.add_class::<task::PyMonitor>()?;
    m.add_class::<task::PyStep>()?;
    m.add_class::<task::PyRewardShaper>()?;
    m.add_class::<task::PyReward>()?;
    m.add_class::<task::PyTaskMonitorCore>()?;
    m.add_class::<env::WarehouseCore>()?;
    m.add_class::<env::VecWarehouseCore>()?;
    m.add_class::<infer::PyInference>()?;
    m.add_function(wrap_pyfunction!(infer::infer_ranking, m)?)?;
    m.add_class::<pipeline::PyLearned>()?;
    m.add_function(wrap_pyfunction!(pipeline::learn_from_files, m)?)?;
    m.add_function(wrap_pyfunction!(learn::train_report, m)?)?;
    m.add_class::<study::PyStudyPlan>()?;
    m.add_class::<study::PyRunResult>()?;
    m.add_class::<study::PyStudyResult>()?;
    m.add_function(wrap_pyfunction!(study::write_study, m)?)?;
    m.add_function(wrap_pyfunction!(study::learning_task, m)?)?;
    m.add("WAREHOUSE_EVENTS", env::event_names())?;
    m.add(
        "WAREHOUSE_TASK",
        TRUE_TASK.iter().map(|e| e.name()).collect::<Vec<_>>(),
    )?;
    m.add("STAGE_NAMES", STAGE_NAMES.to_vec())?;
    m.add("MISSION", env::MISSION)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
