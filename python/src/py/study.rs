//! `tp2p.study`'s Rust side: `tp2p study` ([`tp2p_learn::study`]) cut into its jobs, so that
//! each `(arm, seed)` can run wherever Python sends it (a Ray task) and the gathered results
//! are written by the same code as `tp2p study`'s files and table.
//!
//! A [`PyStudyPlan`] holds the study's [`StudySpec`] and its task; it and each job's
//! [`PyRunResult`] pickle as postcard bytes of the Rust values (f64 bit for bit), so a result
//! that crossed a process boundary is the value the worker computed.

use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use serde::{Deserialize, Serialize};
use tp2p_learn::study::{ArmSummary, Study, StudySpec};
use tp2p_learn::{Arm, LearnError, Learner, RunReport, RunSpec, ShapingParams, Task, WarehouseEnv};
use tp2p_pipeline::{PipelineConfig, Vocabulary};
use tp2p_task::Compiled;

use super::chain;
use super::learn::{PyBatch, run_train};
use super::task::{PyTaskFile, unknown_rule};

fn learn_error(e: &LearnError) -> PyErr {
    match e {
        LearnError::Write { .. } => PyOSError::new_err(chain(e)),
        _ => PyValueError::new_err(chain(e)),
    }
}

fn arm_named(name: &str) -> PyResult<Arm> {
    name.parse::<Arm>().map_err(|_| {
        let names: Vec<&str> = Arm::ALL.iter().map(|a| a.name()).collect();
        PyValueError::new_err(format!(
            "arm {name:?}: expected one of {}",
            names.join(", ")
        ))
    })
}

fn learner_named(name: &str) -> PyResult<Learner> {
    let all = [Learner::Ppo, Learner::Q, Learner::QCrm];
    all.into_iter().find(|l| l.name() == name).ok_or_else(|| {
        let names: Vec<&str> = all.iter().map(|l| l.name()).collect();
        PyValueError::new_err(format!(
            "learner {name:?}: expected one of {}",
            names.join(", ")
        ))
    })
}

fn to_bytes<T: Serialize>(value: &T) -> PyResult<Vec<u8>> {
    postcard::to_allocvec(value).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn from_bytes<'a, T: Deserialize<'a>>(bytes: &'a [u8], what: &str) -> PyResult<T> {
    postcard::from_bytes(bytes)
        .map_err(|e| PyValueError::new_err(format!("not a pickled {what}: {e}")))
}

/// Where a study's environment comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Environment {
    /// The warehouse with this slip probability (`tp2p study`'s).
    Warehouse { slip: f64 },
    /// Gymnasium environments that Python builds and steps (`tp2p.learn.train`'s).
    Python,
}

/// What a plan pickles as.
#[derive(Serialize, Deserialize)]
struct PlanState {
    spec: StudySpec,
    env: Environment,
    task: Vec<u8>,
}

/// A study: its jobs, the settings of every run, the environment and the task.
#[pyclass(frozen, module = "tp2p._tp2p", name = "StudyPlan")]
pub(crate) struct PyStudyPlan {
    spec: StudySpec,
    env: Environment,
    task: Compiled,
}

impl PyStudyPlan {
    fn learn_task(&self) -> Task {
        Task::new(self.task.vocabulary().to_vec(), self.task.wfa().clone())
    }
}

#[pymethods]
impl PyStudyPlan {
    /// The study `tp2p study` runs with the same flags; `slip = None` trains on Python
    /// environments instead of the warehouse (`run_python_job`).
    #[new]
    #[pyo3(signature = (task, *, arms, seeds, frames, threads, slip = Some(0.0), learner = "ppo", r_p = ShapingParams::default().r_p, r_c = ShapingParams::default().r_c, potential_scale = ShapingParams::default().potential_scale, eval_layouts = 100, unknown = "off-task"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: PyRef<'_, PyTaskFile>,
        arms: Vec<String>,
        seeds: u64,
        frames: u64,
        threads: usize,
        slip: Option<f64>,
        learner: &str,
        r_p: f64,
        r_c: f64,
        potential_scale: f64,
        eval_layouts: u64,
        unknown: &str,
    ) -> PyResult<Self> {
        if frames == 0 {
            return Err(PyValueError::new_err(
                "frames = 0: a run needs at least 1 frame to train on",
            ));
        }
        let arms = arms.iter().map(|a| arm_named(a)).collect::<PyResult<_>>()?;
        let spec = StudySpec {
            arms,
            seeds,
            threads: threads.max(1),
            base: RunSpec {
                arm: Arm::Plain,
                learner: learner_named(learner)?,
                frames,
                seed: 0,
                shaping: ShapingParams {
                    r_p,
                    r_c,
                    potential_scale,
                    ..ShapingParams::default()
                },
                eval_layouts,
                unknown: unknown_rule(unknown)?,
                ..RunSpec::default()
            },
        };
        let (env, task) = (
            slip.map_or(Environment::Python, |slip| Environment::Warehouse { slip }),
            task.task.clone(),
        );
        let plan = Self { spec, env, task };
        match plan.env {
            Environment::Warehouse { slip } => {
                let w = WarehouseEnv::new(slip).map_err(|e| PyValueError::new_err(chain(&e)))?;
                plan.spec
                    .check(&w, Some(&plan.learn_task()))
                    .map_err(|e| learn_error(&e))?;
            }
            Environment::Python if plan.spec.base.learner != Learner::Ppo => {
                return Err(PyValueError::new_err(format!(
                    "learner {:?}: Python environments train with ppo",
                    plan.spec.base.learner.name()
                )));
            }
            Environment::Python => {}
        }
        Ok(plan)
    }

    /// The jobs, arm-major: `(arm, seed)` pairs, the order of the study's runs and files.
    fn jobs(&self) -> Vec<(&'static str, u64)> {
        self.spec
            .jobs()
            .into_iter()
            .map(|(a, s)| (a.name(), s))
            .collect()
    }

    /// The task's file.
    fn task(&self) -> PyResult<PyTaskFile> {
        PyTaskFile::new(self.task.clone())
    }

    /// Frames per run (whole updates: a run may train a little more).
    #[getter]
    fn frames(&self) -> u64 {
        self.spec.base.frames
    }

    /// Held-out evaluation layouts (episodes) per run.
    #[getter]
    fn eval_layouts(&self) -> u64 {
        self.spec.base.eval_layouts
    }

    /// Runs job `(arm, seed)` on the warehouse, with the GIL released.
    fn run_warehouse_job(&self, py: Python<'_>, arm: &str, seed: u64) -> PyResult<PyRunResult> {
        let Environment::Warehouse { slip } = self.env else {
            return Err(PyValueError::new_err(
                "this study trains on Python environments: use run_python_job",
            ));
        };
        let arm = arm_named(arm)?;
        let env = WarehouseEnv::new(slip).map_err(|e| PyValueError::new_err(chain(&e)))?;
        let task = self.learn_task();
        let report = py
            .detach(|| {
                tp2p_learn::study::run_job(&env, Some(&task), &self.spec, (arm, seed), |_| {})
            })
            .map_err(|e| learn_error(&e))?;
        Ok(PyRunResult { report })
    }

    /// Runs job `(arm, seed)` with PPO on Python environments (`tp2p.learn.train`'s `step` and
    /// `reset` callbacks); the GIL is released while Rust computes.
    #[pyo3(signature = (step, reset, *, arm, seed, num_envs, obs_len, n_actions))]
    #[allow(clippy::too_many_arguments)]
    fn run_python_job(
        &self,
        py: Python<'_>,
        step: Py<PyAny>,
        reset: Py<PyAny>,
        arm: &str,
        seed: u64,
        num_envs: usize,
        obs_len: usize,
        n_actions: usize,
    ) -> PyResult<PyRunResult> {
        let mut spec = self.spec.run_spec(arm_named(arm)?, seed);
        spec.ppo.envs = num_envs;
        let batch = PyBatch {
            step,
            reset,
            num_envs,
            obs_len,
            n_actions,
        };
        let report = run_train(py, batch, &self.task, &spec)?;
        Ok(PyRunResult { report })
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let p = slf.get();
        let state = PlanState {
            spec: p.spec.clone(),
            env: p.env,
            task: p
                .task
                .to_bytes()
                .map_err(|e| PyValueError::new_err(chain(&e)))?,
        };
        let restore = slf.get_type().getattr("_from_bytes")?;
        Ok((restore, (PyBytes::new(slf.py(), &to_bytes(&state)?),)))
    }

    #[staticmethod]
    fn _from_bytes(bytes: &[u8]) -> PyResult<Self> {
        let state: PlanState = from_bytes(bytes, "StudyPlan")?;
        let task = Compiled::from_bytes(&state.task)
            .map_err(|e| PyValueError::new_err(format!("StudyPlan's task: {e}")))?;
        Ok(Self {
            spec: state.spec,
            env: state.env,
            task,
        })
    }

    fn __repr__(&self) -> String {
        let arms: Vec<&str> = self.spec.arms.iter().map(|a| a.name()).collect();
        format!(
            "StudyPlan(arms={arms:?}, seeds={}, frames={}, sigma_max={:?})",
            self.spec.seeds,
            self.spec.base.frames,
            self.task.sigma_max_names()
        )
    }
}

/// One job's result: the run's report (what `tp2p train --json` prints).
#[pyclass(frozen, module = "tp2p._tp2p", name = "RunResult")]
pub(crate) struct PyRunResult {
    report: RunReport,
}

#[pymethods]
impl PyRunResult {
    /// The arm's name.
    #[getter]
    fn arm(&self) -> &'static str {
        self.report.arm.name()
    }
    /// The seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.report.seed
    }
    /// Frames trained.
    #[getter]
    fn frames(&self) -> u64 {
        self.report.frames
    }
    /// Evaluation success rate on the held-out layouts.
    #[getter]
    fn success_rate(&self) -> f64 {
        self.report.success_rate
    }
    /// Evaluation mean environment return.
    #[getter]
    fn env_return(&self) -> f64 {
        self.report.env_return
    }
    /// Evaluation mean shaped return.
    #[getter]
    fn shaped_return(&self) -> f64 {
        self.report.shaped_return
    }
    /// First logged frame count with training success >= 0.9 (`None`: never).
    #[getter]
    fn frames_to_90(&self) -> Option<u64> {
        self.report.frames_to_90
    }
    /// Training frames per second in the worker.
    #[getter]
    fn frames_per_s(&self) -> f64 {
        self.report.frames_per_s
    }
    /// Wall-clock seconds of the run in the worker.
    #[getter]
    fn wall_s(&self) -> f64 {
        self.report.wall_s
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let restore = slf.get_type().getattr("_from_bytes")?;
        let bytes = to_bytes(&slf.get().report)?;
        Ok((restore, (PyBytes::new(slf.py(), &bytes),)))
    }

    #[staticmethod]
    fn _from_bytes(bytes: &[u8]) -> PyResult<Self> {
        Ok(Self {
            report: from_bytes(bytes, "RunResult")?,
        })
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.report == other.report
    }

    fn __repr__(&self) -> String {
        format!(
            "RunResult(arm={:?}, seed={}, frames={}, success_rate={})",
            self.report.arm.name(),
            self.report.seed,
            self.report.frames,
            self.report.success_rate
        )
    }
}

fn summary_dict<'py>(py: Python<'py>, a: &ArmSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("arm", a.arm.name())?;
    d.set_item("seeds", a.seeds)?;
    d.set_item("success_rates", a.success_rates.clone())?;
    d.set_item("success_rate", a.success_rate)?;
    d.set_item("frames_to_90", a.frames_to_90.clone())?;
    d.set_item("reached_90", a.reached_90)?;
    d.set_item("env_return", a.env_return)?;
    d.set_item("shaped_return", a.shaped_return)?;
    d.set_item("reward_loops", a.reward_loops)?;
    d.set_item("frames_per_s", a.frames_per_s)?;
    Ok(d)
}

/// A written study: its table, summary and files.
#[pyclass(frozen, module = "tp2p._tp2p", name = "StudyResult")]
pub(crate) struct PyStudyResult {
    /// The summary as `tp2p study`'s Markdown table.
    #[pyo3(get)]
    table: String,
    /// Per arm, the fields of `tp2p study --json`.
    #[pyo3(get)]
    summary: Vec<Py<PyDict>>,
    /// `study.csv`.
    #[pyo3(get)]
    csv: PathBuf,
    /// `study.json`.
    #[pyo3(get)]
    json: PathBuf,
    /// `study.svg`.
    #[pyo3(get)]
    svg: PathBuf,
    /// Wall-clock seconds of the study.
    #[pyo3(get)]
    wall_s: f64,
    /// `sigma_max` trained on.
    #[pyo3(get)]
    sigma_max: Vec<String>,
}

/// Gathers `results` (one per job of `plan`, any order) into the study and writes
/// `study.csv`, `study.json` and `study.svg` into `out`, as `tp2p study` does.
#[pyfunction]
pub(crate) fn write_study(
    py: Python<'_>,
    plan: PyRef<'_, PyStudyPlan>,
    results: Vec<PyRef<'_, PyRunResult>>,
    out: PathBuf,
    wall_s: f64,
) -> PyResult<PyStudyResult> {
    let runs = results.iter().map(|r| r.report.clone()).collect();
    let task = plan.learn_task();
    let study =
        Study::gather(&plan.spec, Some(&task), runs, wall_s).map_err(|e| learn_error(&e))?;
    let files = py
        .detach(|| tp2p_learn::study::write(&study, &out))
        .map_err(|e| learn_error(&e))?;
    let summary = study
        .summary
        .iter()
        .map(|a| summary_dict(py, a).map(Bound::unbind))
        .collect::<PyResult<_>>()?;
    Ok(PyStudyResult {
        table: study.table(),
        summary,
        csv: files.csv,
        json: files.json,
        svg: files.svg,
        wall_s,
        sigma_max: study.sigma_max,
    })
}

/// The task `tp2p study` trains on without `--wfa`: `sigma_max` of the simulated pipeline run
/// `pipeline_seed` whose rollouts record `vocab` (`"rooms"` or `"objects"`).
#[pyfunction]
#[pyo3(signature = (pipeline_seed = 0, vocab = "rooms"))]
pub(crate) fn learning_task(
    py: Python<'_>,
    pipeline_seed: u64,
    vocab: &str,
) -> PyResult<PyTaskFile> {
    let vocab = Vocabulary::ALL
        .into_iter()
        .find(|v| v.name() == vocab)
        .ok_or_else(|| {
            let names: Vec<&str> = Vocabulary::ALL.iter().map(|v| v.name()).collect();
            PyValueError::new_err(format!(
                "vocab = {vocab:?}: expected one of {}",
                names.join(", ")
            ))
        })?;
    let config = PipelineConfig::for_learning(pipeline_seed, vocab);
    let run = py
        .detach(|| tp2p_pipeline::run(&config, |_| {}))
        .map_err(|e| PyValueError::new_err(chain(&e)))?;
    let task = run.task.ok_or_else(|| {
        PyValueError::new_err(
            "the simulated judgments: the top-ranked behaviour is the empty word (nothing \
             happened); there is no sigma_max to learn",
        )
    })?;
    PyTaskFile::new(task)
}
