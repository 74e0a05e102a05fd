//! `tp2p.learn.train`'s Rust side: the project's PPO ([`tp2p_learn::run_ppo`], the learner of
//! `tp2p train`) on Gymnasium environments that Python steps, one callback per batch.
//!
//! Python (`python/tp2p/learn.py`) owns the environments and the labeler: its `step(actions)`
//! steps every environment once and returns the flattened observations, rewards, episode
//! flags, events (names or `None`) and success flags; its `reset(i, seed)` starts environment
//! `i`. Rust owns everything else: each environment's monitor and the arm's product step
//! ([`TaskState`], the same as the warehouse learner's), the network, PPO and the evaluation.
//! The GIL is released while Rust computes and taken back for each callback.

use std::collections::HashMap;

use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString};
use rand_chacha::ChaCha8Rng;
use tp2p_learn::{
    Arm, Learner, Outcome, ProductEnvs, ProductStep, RunReport, RunSpec, ShapingParams, Task,
    TaskState,
};
use tp2p_monitor::{Event, UnknownEvent};

use super::chain;
use super::task::{PyTaskFile, unknown_rule};

/// Environments stepped by Python callbacks, each in product with the task's monitor.
struct PyEnvs {
    step_fn: Py<PyAny>,
    reset_fn: Py<PyAny>,
    /// Environment observations, `n × d` (the WFA part is added from `tasks`).
    obs: Vec<f32>,
    d: usize,
    n_actions: usize,
    tasks: Vec<TaskState>,
    /// Event name → task event, by the rule; `None`: refused.
    names: HashMap<String, Option<Event>>,
    task: Task,
    unknown: UnknownEvent,
}

impl PyEnvs {
    /// The task event for one event object from Python.
    fn event(&mut self, e: &Bound<'_, PyAny>) -> PyResult<Event> {
        if e.is_none() {
            return Ok(Event::EPSILON);
        }
        let s = e.cast::<PyString>().map_err(|_| {
            PyValueError::new_err(format!(
                "labeler returned {}: expected an event name (str) or None",
                e.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string())
            ))
        })?;
        let name = s.to_cow()?;
        let found = if let Some(&e) = self.names.get(name.as_ref()) {
            e
        } else {
            let r = self.task.resolve(&name, self.unknown);
            self.names.insert(name.to_string(), r);
            r
        };
        found.ok_or_else(|| {
            PyValueError::new_err(format!(
                "labeler returned {name:?}, which is not in the task's vocabulary ({}); \
                 unknown=\"off-task\" or \"ignore\" accepts names outside it",
                self.task.vocabulary().join(", ")
            ))
        })
    }

    fn copy_row(&mut self, i: usize, row: &[f32]) -> PyResult<()> {
        let d = self.d;
        if row.len() != d {
            return Err(PyValueError::new_err(format!(
                "observation of environment {i}: {} values, expected {d}",
                row.len()
            )));
        }
        if let Some(dst) = self.obs.get_mut(i * d..(i + 1) * d) {
            dst.copy_from_slice(row);
        }
        Ok(())
    }
}

/// The columns Python's `step` returns: observations (an array), then lists (for a few
/// environments, lists are cheaper to read than arrays).
type StepColumns<'py> = (
    PyReadonlyArray2<'py, f32>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
    Bound<'py, PyList>,
    Vec<bool>,
);

impl ProductEnvs for PyEnvs {
    type Error = PyErr;

    fn len(&self) -> usize {
        self.tasks.len()
    }

    fn obs_len(&self) -> usize {
        self.d + self.tasks.first().map_or(0, TaskState::obs_len)
    }

    fn n_actions(&self) -> usize {
        self.n_actions
    }

    fn start(&mut self, i: usize, layout: u64) -> PyResult<()> {
        let row: Vec<f32> = Python::attach(|py| {
            let r = self.reset_fn.call1(py, (i, layout))?;
            let a: PyReadonlyArray1<'_, f32> = r.extract(py)?;
            Ok::<_, PyErr>(a.as_slice()?.to_vec())
        })?;
        self.copy_row(i, &row)?;
        if let Some(t) = self.tasks.get_mut(i) {
            t.reset();
        }
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        let full = self.obs_len();
        for (i, row) in out.chunks_exact_mut(full.max(1)).enumerate() {
            let (env_part, wfa_part) = row.split_at_mut(self.d);
            if let Some(src) = self.obs.get(i * self.d..(i + 1) * self.d) {
                env_part.copy_from_slice(src);
            }
            if let Some(t) = self.tasks.get(i) {
                t.observe(wfa_part);
            }
        }
    }

    fn step(
        &mut self,
        actions: &[usize],
        _rng: &mut ChaCha8Rng,
        out: &mut [ProductStep],
    ) -> PyResult<()> {
        Python::attach(|py| {
            let acts = PyList::new(py, actions)?;
            let r = self.step_fn.call1(py, (acts,))?;
            let (obs, reward, terminated, truncated, events, success): StepColumns<'_> = r
                .extract(py)
                .map_err(|e| PyValueError::new_err(format!("tp2p.learn: bad step columns: {e}")))?;
            let n = self.tasks.len();
            let obs = obs.as_slice()?;
            if obs.len() != n * self.d || events.len() != n {
                return Err(PyValueError::new_err(format!(
                    "tp2p.learn: step returned {} observation values and {} events for {n} \
                     environments of {} values",
                    obs.len(),
                    events.len(),
                    self.d
                )));
            }
            self.obs.copy_from_slice(obs);
            for (i, o) in out.iter_mut().enumerate().take(n) {
                let e = self.event(&events.get_item(i)?)?;
                let outcome = Outcome {
                    reward: reward.get(i).copied().unwrap_or(0.0),
                    terminated: terminated.get(i).copied().unwrap_or(false),
                    truncated: truncated.get(i).copied().unwrap_or(false),
                    event: None,
                    success: success.get(i).copied().unwrap_or(false),
                };
                if let Some(t) = self.tasks.get_mut(i) {
                    *o = t.step(outcome, e);
                }
            }
            Ok(())
        })
    }
}

/// Trains `arm` with PPO on the Python environments behind `step` and `reset`; returns the
/// report of `tp2p train --json` as a dict.
#[pyfunction]
#[pyo3(signature = (step, reset, *, num_envs, obs_len, n_actions, task, arm, frames, seed, r_p, r_c, eval_episodes, unknown))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn train_report<'py>(
    py: Python<'py>,
    step: Py<PyAny>,
    reset: Py<PyAny>,
    num_envs: usize,
    obs_len: usize,
    n_actions: usize,
    task: PyRef<'_, PyTaskFile>,
    arm: &str,
    frames: u64,
    seed: u64,
    r_p: f64,
    r_c: f64,
    eval_episodes: u64,
    unknown: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let arm: Arm = arm.parse().map_err(|_| {
        let names: Vec<&str> = Arm::ALL.iter().map(|a| a.name()).collect();
        PyValueError::new_err(format!(
            "arm = {arm:?}: expected one of {}",
            names.join(", ")
        ))
    })?;
    let unknown = unknown_rule(unknown)?;
    let spec = RunSpec {
        arm,
        learner: Learner::Ppo,
        frames,
        seed,
        shaping: ShapingParams {
            r_p,
            r_c,
            ..ShapingParams::default()
        },
        eval_layouts: eval_episodes,
        unknown,
        ..RunSpec::default()
    };
    let envs = PyBatch {
        step,
        reset,
        num_envs,
        obs_len,
        n_actions,
    };
    let report = run_train(py, envs, &task.task, &spec)?;
    super::to_python(py, &report)
}

/// The Python environments of one run: `step`, `reset` and their sizes.
pub(crate) struct PyBatch {
    pub(crate) step: Py<PyAny>,
    pub(crate) reset: Py<PyAny>,
    pub(crate) num_envs: usize,
    pub(crate) obs_len: usize,
    pub(crate) n_actions: usize,
}

/// Trains `spec` with PPO on the Python environments of `batch`, with the GIL released while
/// Rust computes (shared by `tp2p.learn.train` and `tp2p.study`).
pub(crate) fn run_train(
    py: Python<'_>,
    batch: PyBatch,
    task: &tp2p_task::Compiled,
    spec: &RunSpec,
) -> PyResult<RunReport> {
    let t = Task::new(task.vocabulary().to_vec(), task.wfa().clone());
    let state = TaskState::new(spec.arm, Some(&t), &spec.shaping)
        .map_err(|e| PyValueError::new_err(chain(&e)))?;
    let envs = PyEnvs {
        step_fn: batch.step,
        reset_fn: batch.reset,
        obs: vec![0.0; batch.num_envs * batch.obs_len],
        d: batch.obs_len,
        n_actions: batch.n_actions,
        tasks: vec![state; batch.num_envs],
        names: HashMap::new(),
        unknown: spec.unknown,
        task: t,
    };
    let sigma_max = envs
        .task
        .sigma_max()
        .into_iter()
        .map(str::to_owned)
        .collect();
    py.detach(|| tp2p_learn::run_ppo(envs, None, spec, sigma_max, |_| {}))
        .map_err(|e| match e {
            tp2p_learn::LearnError::Step(inner) => match inner.downcast::<PyErr>() {
                Ok(err) => *err,
                Err(other) => PyValueError::new_err(other.to_string()),
            },
            other => PyValueError::new_err(chain(&other)),
        })
}
