//! `tp2p.pipeline`: Algorithm 1 lines 2–4 of [`tp2p_pipeline`] on a rollouts file and its
//! answer file ([`tp2p_pipeline::learn_from_files`]): the questions of `tp2p label`'s session
//! answered by a simulated human (B-Pref's presets, from the rollouts' hidden returns) or
//! already in the file (a person's), Bradley–Terry, and `sigma_max` as a task file.

use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use tp2p_bt::{FitParams, Method};
use tp2p_label::simulated::{Preset, SimulatedHuman};
use tp2p_label::store::StoreError;
use tp2p_label::{SessionConfig, Stop, Strategy};
use tp2p_pipeline::PipelineError;

use super::chain;
use super::infer::PyInference;
use super::task::{PyTaskFile, params_arg};

/// What the answers say the task is.
#[pyclass(frozen, module = "tp2p._tp2p", name = "Learned")]
pub(crate) struct PyLearned {
    /// Questions asked (judgments and can't-tells in the answer file).
    #[pyo3(get)]
    asked: usize,
    /// Answered with a preference or a tie.
    #[pyo3(get)]
    answered: usize,
    /// Answered "can't tell".
    #[pyo3(get)]
    skipped: usize,
    /// Ties among the answers.
    #[pyo3(get)]
    ties: usize,
    /// Why the session stopped asking: `"confident"`, `"budget"`, or `None`.
    #[pyo3(get)]
    stop: Option<&'static str>,
    /// The answer file.
    #[pyo3(get)]
    answers: String,
    /// The ranking (`None` without judgments).
    #[pyo3(get)]
    inference: Option<Py<PyInference>>,
    /// `sigma_max` compiled (`None` without judgments or when it is the empty word).
    #[pyo3(get)]
    task: Option<Py<PyTaskFile>>,
}

#[pymethods]
impl PyLearned {
    fn __repr__(&self) -> String {
        format!(
            "Learned(asked={}, answered={}, skipped={}, stop={:?}, answers={:?})",
            self.asked, self.answered, self.skipped, self.stop, self.answers
        )
    }
}

fn by_name<T: Copy>(
    all: &[T],
    name: impl Fn(T) -> &'static str,
    value: &str,
    what: &str,
) -> PyResult<T> {
    all.iter()
        .copied()
        .find(|&x| name(x) == value)
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|&x| name(x)).collect();
            PyValueError::new_err(format!(
                "{what} {value:?}: expected one of {}",
                names.join(", ")
            ))
        })
}

/// The Python exception of a pipeline error: an unreadable file is an `OSError`.
fn py_error(e: &PipelineError) -> PyErr {
    let io = match e {
        PipelineError::Answers(StoreError::Io { .. }) => true,
        PipelineError::Rollouts(tp2p_label::rollouts::RolloutsError::File(r)) => {
            std::error::Error::source(r).is_some_and(<dyn std::error::Error>::is::<std::io::Error>)
        }
        _ => false,
    };
    if io {
        PyOSError::new_err(chain(e))
    } else {
        PyValueError::new_err(chain(e))
    }
}

/// Reads the rollouts, opens (or resumes) the answer file, lets `simulate` answer until the
/// session stops, ranks and compiles. The GIL is released meanwhile.
#[pyfunction]
#[pyo3(signature = (rollouts, answers, *, simulate = None, strategy = "auto".to_owned(), budget = 15, stop_at = 0.9, seed = 0, p = tp2p_monitor::Params::PAPER_PROGRESS, c = tp2p_monitor::Params::PAPER_STATIONARY, method = "map".to_owned(), alpha = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn learn_from_files(
    py: Python<'_>,
    rollouts: PathBuf,
    answers: PathBuf,
    simulate: Option<String>,
    strategy: String,
    budget: usize,
    stop_at: f64,
    seed: u64,
    p: f64,
    c: f64,
    method: String,
    alpha: Option<f64>,
) -> PyResult<PyLearned> {
    let human = simulate
        .map(|s| by_name(&Preset::ALL, Preset::name, &s, "simulate").map(SimulatedHuman::preset))
        .transpose()?;
    let strategy = by_name(&Strategy::ALL, Strategy::name, &strategy, "strategy")?;
    if !(stop_at > 0.0 && stop_at <= 1.0) {
        return Err(PyValueError::new_err(format!(
            "stop_at = {stop_at}: expected (0, 1]"
        )));
    }
    let params = params_arg(p, c)?;
    let method: Method = method
        .parse()
        .map_err(|e| PyValueError::new_err(format!("method: {e}")))?;
    let d = FitParams::default();
    let fit = FitParams::new(method, alpha.unwrap_or(d.alpha), d.tol, d.max_iter)
        .map_err(|e| PyValueError::new_err(format!("alpha: {e}")))?;
    let session = SessionConfig {
        strategy,
        budget,
        stop_at,
        seed,
        prefetch: 1,
        ..SessionConfig::default()
    };
    let learned = py
        .detach(|| {
            tp2p_pipeline::learn_from_files(&rollouts, &answers, human, session, &fit, params)
        })
        .map_err(|e| py_error(&e))?;
    let status = learned.session.status();
    let j = &learned.judgments;
    let inference = match (learned.ranking, &j.dataset) {
        (Some(ranking), Some(dataset)) => Some(Py::new(
            py,
            PyInference {
                dataset: dataset.clone(),
                ranking,
            },
        )?),
        _ => None,
    };
    let task = learned
        .task
        .map(|t| PyTaskFile::new(t).and_then(|t| Py::new(py, t)))
        .transpose()?;
    Ok(PyLearned {
        asked: j.asked,
        answered: status.answered,
        skipped: j.skipped,
        ties: j.ties,
        stop: status.stop.map(|s| match s {
            Stop::Confident => "confident",
            Stop::Budget => "budget",
        }),
        answers: answers.display().to_string(),
        inference,
        task,
    })
}
