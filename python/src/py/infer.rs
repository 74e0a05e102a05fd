//! `tp2p.infer`: Bradley–Terry over a preference dataset (paper Sec. 4.1, eq. 5/6). The
//! report is that of `tp2p infer --json`, handed over as a dict built from the same serde form
//! (pythonize, no JSON text in between), so both give the same numbers by construction; [`PyInference::compile`] is `tp2p compile PREFS`'s
//! [`tp2p_task::task_from_ranking`].

use std::io::Cursor;
use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use tp2p_bt::{FitParams, GoldCheck, Method, Model, Ranking, SummaryOptions, rank_checked};
use tp2p_prefs::{Dataset, DatasetError, Format, Gold, GoldError, GoldPolicy, ReadOptions, Screen};

use super::task::{PyTaskFile, names_arg, params_arg};
use super::{chain, to_python};

/// A ranked dataset: the dataset and its Bradley–Terry ranking.
#[pyclass(frozen, module = "tp2p._tp2p", name = "Inference")]
pub(crate) struct PyInference {
    pub(crate) dataset: Dataset,
    pub(crate) ranking: Ranking,
}

#[pymethods]
impl PyInference {
    /// The report of `tp2p infer --json`, as a dict.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.ranking)
    }

    /// `sigma_max` as a task file with weights `p` and `c`; the vocabulary is every event of
    /// the dataset, then `events` (as `tp2p compile PREFS --events` does).
    #[pyo3(signature = (p = tp2p_monitor::Params::PAPER_PROGRESS, c = tp2p_monitor::Params::PAPER_STATIONARY, events = None))]
    fn compile(&self, p: f64, c: f64, events: Option<&Bound<'_, PyAny>>) -> PyResult<PyTaskFile> {
        let extra = match events {
            Some(e) => names_arg(e, "events")?,
            None => Vec::new(),
        };
        let task = tp2p_task::task_from_ranking(
            &self.dataset,
            &self.ranking.sigma_max,
            params_arg(p, c)?,
            &extra,
        )
        .map_err(|e| PyValueError::new_err(chain(&e)))?;
        PyTaskFile::new(task)
    }
}

/// Reads the dataset from `path` or from `text` (named `source` in messages) and fits it.
/// The GIL is released while reading and fitting.
#[pyfunction]
#[pyo3(signature = (*, path = None, text = None, source = "<judgments>".to_owned(), format = None, method = "map".to_owned(), alpha = None, skip_invalid = false, model = "bt".to_owned(), gold = None, gold_min = None, gold_policy = "drop".to_owned()))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn infer_ranking(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<String>,
    source: String,
    format: Option<String>,
    method: String,
    alpha: Option<f64>,
    skip_invalid: bool,
    model: String,
    gold: Option<PathBuf>,
    gold_min: Option<f64>,
    gold_policy: String,
) -> PyResult<PyInference> {
    let gold = gold_arg(gold, gold_min, &gold_policy)?;
    let model: Model = model
        .parse()
        .map_err(|e| PyValueError::new_err(format!("model: {e}")))?;
    let method: Method = method
        .parse()
        .map_err(|e| PyValueError::new_err(format!("method: {e}")))?;
    let d = FitParams::default();
    let params = FitParams::new(method, alpha.unwrap_or(d.alpha), d.tol, d.max_iter)
        .map_err(|e| PyValueError::new_err(format!("alpha: {e}")))?;
    let format: Option<Format> = format
        .map(|f| f.parse())
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("format: {e}")))?;
    let opts = ReadOptions {
        format,
        skip_invalid,
    };
    py.detach(move || {
        let dataset = match (path, text) {
            (Some(p), None) => Dataset::read_path(&p, &opts),
            (None, Some(t)) => Dataset::read(
                Cursor::new(t.into_bytes()),
                &source,
                format.unwrap_or(Format::Jsonl),
                &opts,
            ),
            _ => {
                return Err(PyValueError::new_err("give exactly one of path= and text="));
            }
        }
        .map_err(|e| match e {
            DatasetError::Io { .. } => PyOSError::new_err(chain(&e)),
            _ => PyValueError::new_err(chain(&e)),
        })?;
        let check = gold.as_ref().map(|(gold, screen)| GoldCheck {
            gold,
            screen: *screen,
        });
        let ranking = rank_checked(
            &dataset,
            model,
            &params,
            &SummaryOptions::default(),
            check.as_ref(),
        )
        .map_err(|e| PyValueError::new_err(chain(&e)))?;
        Ok(PyInference { dataset, ranking })
    })
}

/// `gold=`, `gold_min=` and `gold_policy=` (`tp2p infer --gold/--gold-min/--gold-policy`): the
/// gold questions, read before the dataset, and the screen (`None`: only report accuracies).
fn gold_arg(
    gold: Option<PathBuf>,
    gold_min: Option<f64>,
    gold_policy: &str,
) -> PyResult<Option<(Gold, Option<Screen>)>> {
    let policy: GoldPolicy = gold_policy
        .parse()
        .map_err(|e| PyValueError::new_err(format!("gold_policy: {e}")))?;
    let screen = gold_min
        .map(|m| Screen::new(m, policy))
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("gold_min: {e}")))?;
    let Some(path) = gold else {
        return match screen {
            Some(_) => Err(PyValueError::new_err(
                "gold_min: needs gold= (a file of gold questions)",
            )),
            None => Ok(None),
        };
    };
    let gold = Gold::read_path(&path).map_err(|e| match e {
        GoldError::Read(DatasetError::Io { .. }) => PyOSError::new_err(chain(&e)),
        _ => PyValueError::new_err(chain(&e)),
    })?;
    Ok(Some((gold, screen)))
}
