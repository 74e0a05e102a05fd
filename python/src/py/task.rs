//! `tp2p.TaskFile`, `tp2p.Monitor`, `tp2p.Step`, `tp2p.RewardShaper`: the task file of
//! `sigma_max`, its O(1) monitor (the accepting WFA of Def. 4.3) and the shaping of Def. 4.7.

use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyString};
use tp2p_monitor::{
    EnvStep, EpisodeEnd, Event, Monitor, MonitorState, ParamError, Params, ProductRule,
    RewardShaper as Shaper, Step, StepKind, UnknownEvent,
};
use tp2p_task::{Compiled, HOST_CAPACITY};

use super::chain;

/// A compiled task: the vocabulary and the accepting WFA of `sigma_max`.
#[pyclass(frozen, module = "tp2p._tp2p", name = "TaskFile")]
pub(crate) struct PyTaskFile {
    pub(crate) task: Compiled,
    bytes: Vec<u8>,
}

impl PyTaskFile {
    /// The task and its encoded bytes.
    pub(crate) fn new(task: Compiled) -> PyResult<Self> {
        let bytes = task
            .to_bytes()
            .map_err(|e| PyValueError::new_err(chain(&e)))?;
        Ok(Self { task, bytes })
    }

    /// Resolves an event with the CLI's rule ([`Compiled::resolve_name`]): a vocabulary name,
    /// else one of the ε tokens; an id below the vocabulary size; `None` is ε. Dispatches on
    /// the type first: a failed extraction builds a Python exception, which costs microseconds.
    pub(crate) fn resolve(&self, e: &Bound<'_, PyAny>) -> PyResult<Event> {
        self.resolve_with(e, UnknownEvent::Error)
    }

    /// As [`PyTaskFile::resolve`], a name outside the vocabulary following `rule` (refused:
    /// `ValueError`).
    pub(crate) fn resolve_with(&self, e: &Bound<'_, PyAny>, rule: UnknownEvent) -> PyResult<Event> {
        if e.is_none() {
            return Ok(Event::EPSILON);
        }
        if let Ok(s) = e.cast::<PyString>() {
            let name = s.to_cow()?;
            let name = name.as_ref();
            return rule
                .resolve(self.task.resolve_name(name))
                .ok_or_else(|| self.unknown(name));
        }
        let id: i64 = e.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "event {}: expected an event name, an id or None for ε",
                e.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string())
            ))
        })?;
        u16::try_from(id)
            .ok()
            .filter(|&i| usize::from(i) < self.task.vocabulary().len())
            .map(Event::new)
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "event id {id}: expected 0..{} (the vocabulary size) or None for ε",
                    self.task.vocabulary().len()
                ))
            })
    }

    fn unknown(&self, name: &str) -> PyErr {
        let known = self.task.known_events();
        PyValueError::new_err(format!(
            "event {name:?} is not in the task's vocabulary ({known}); None is the empty event ε \
             (unknown=\"off-task\" or \"ignore\" accepts names outside the vocabulary)"
        ))
    }
}

/// The rule for event names outside the vocabulary, from its Python name: `"off-task"`,
/// `"ignore"` or `"error"` (`"raise"` is the old name of `"error"`).
pub(crate) fn unknown_rule(name: &str) -> PyResult<UnknownEvent> {
    if name == "raise" {
        return Ok(UnknownEvent::Error);
    }
    name.parse()
        .map_err(|e| PyValueError::new_err(format!("unknown = {name:?}: {e}")))
}

#[pymethods]
impl PyTaskFile {
    /// Loads a task file from `bytes` or a path.
    #[staticmethod]
    fn load(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (bytes, name) = if let Ok(b) = source.cast::<PyBytes>() {
            (b.as_bytes().to_vec(), "<bytes>".to_owned())
        } else {
            let path: PathBuf = source.extract().map_err(|_| {
                PyValueError::new_err("source: expected bytes or a path (str or os.PathLike)")
            })?;
            let bytes = std::fs::read(&path).map_err(|e| {
                PyOSError::new_err(format!("cannot read task file {}: {e}", path.display()))
            })?;
            (bytes, path.display().to_string())
        };
        let task = Compiled::from_bytes(&bytes)
            .map_err(|e| PyValueError::new_err(format!("task file {name}: {e}")))?;
        Self::new(task)
    }

    /// Compiles `sequence` (`sigma_max` by event name, a list or "a,b,c") into its accepting
    /// WFA with weights `p` and `c`; `events` adds further names to the vocabulary.
    #[staticmethod]
    #[pyo3(signature = (sequence, p = Params::PAPER_PROGRESS, c = Params::PAPER_STATIONARY, events = None))]
    fn compile(
        sequence: &Bound<'_, PyAny>,
        p: f64,
        c: f64,
        events: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let names = names_arg(sequence, "sequence")?;
        let extra = match events {
            Some(e) => names_arg(e, "events")?,
            None => Vec::new(),
        };
        let task = tp2p_task::compile(&names, &extra, params_arg(p, c)?)
            .map_err(|e| PyValueError::new_err(chain(&e)))?;
        Self::new(task)
    }

    /// The encoded task file.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.bytes)
    }

    /// Writes the task file atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.task
            .write(&path, &[])
            .map(|_| ())
            .map_err(|e| PyOSError::new_err(chain(&e)))
    }

    /// A fresh monitor at the initial state.
    fn monitor(slf: Bound<'_, Self>) -> PyMonitor {
        let task = slf.get();
        PyMonitor {
            monitor: task.task.wfa().monitor(),
            task: slf.clone().unbind(),
        }
    }

    /// The event names; `vocabulary[i]` names event `i`.
    #[getter]
    fn vocabulary(&self) -> Vec<String> {
        self.task.vocabulary().to_vec()
    }

    /// `sigma_max` as event names.
    #[getter]
    fn sigma_max(&self) -> Vec<String> {
        self.task
            .sigma_max_names()
            .into_iter()
            .map(str::to_owned)
            .collect()
    }

    /// Progress factor `p`.
    #[getter]
    fn p(&self) -> f64 {
        self.task.params().progress()
    }

    /// Stationary factor `c`.
    #[getter]
    fn c(&self) -> f64 {
        self.task.params().stationary()
    }

    /// `n + 1`.
    #[getter]
    fn n_states(&self) -> usize {
        self.task.wfa().n_states()
    }

    /// `f(sigma_max) = p^n`.
    #[getter]
    fn max_score(&self) -> f64 {
        self.task.wfa().max_score()
    }

    /// The id of `name`, or `None`.
    fn event_id(&self, name: &str) -> Option<u16> {
        self.task.event(name).map(Event::id)
    }

    /// `f(word)` for a word of event names or ids.
    fn score(&self, word: Vec<Bound<'_, PyAny>>) -> PyResult<f64> {
        let events = word
            .iter()
            .map(|e| self.resolve(e))
            .collect::<PyResult<Vec<_>>>()?;
        self.task
            .wfa()
            .score(&events)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The summary of `tp2p inspect --json`, as JSON text.
    fn summary_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.task.summary(None, self.bytes.len()))
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The automaton in Graphviz DOT (as `tp2p dot`).
    fn dot(&self) -> String {
        tp2p_task::dot(&self.task)
    }

    fn __len__(&self) -> usize {
        self.task.len()
    }

    /// Pickles as its bytes (for `copy`, multiprocessing and `gymnasium`'s env specs).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let load = slf.get_type().getattr("load")?;
        Ok((load, (PyBytes::new(slf.py(), &slf.get().bytes),)))
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.task == other.task
    }

    fn __repr__(&self) -> String {
        format!(
            "TaskFile(sigma_max={:?}, p={}, c={}, vocabulary={} events)",
            self.task.sigma_max_names(),
            self.p(),
            self.c(),
            self.task.vocabulary().len()
        )
    }
}

/// `p` and `c`, naming the argument a bad value came from.
pub(crate) fn params_arg(p: f64, c: f64) -> PyResult<Params> {
    Params::new(p, c).map_err(|e| {
        let (field, value) = match e {
            ParamError::Stationary => ("c", c),
            _ => ("p", p),
        };
        PyValueError::new_err(format!("{field} = {value}: {e}"))
    })
}

/// A list of names, or one comma-separated string.
pub(crate) fn names_arg(v: &Bound<'_, PyAny>, field: &'static str) -> PyResult<Vec<String>> {
    let names: Vec<String> = if let Ok(s) = v.extract::<String>() {
        if s.trim().is_empty() {
            Vec::new()
        } else {
            s.split(',').map(|n| n.trim().to_owned()).collect()
        }
    } else {
        v.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "{field}: expected a list of event names or a comma-separated string"
            ))
        })?
    };
    if let Some(i) = names.iter().position(String::is_empty) {
        return Err(PyValueError::new_err(format!(
            "{field}[{i}]: event names must not be empty"
        )));
    }
    Ok(names)
}

/// A step kind's name as `tp2p score --json` writes it (its serde name, so there is no second
/// table to keep in step).
fn kind_name(py: Python<'_>, kind: StepKind) -> PyResult<Bound<'_, PyAny>> {
    super::to_python(py, &kind)
}

/// One monitor step: what happened, and the monitor after it.
#[pyclass(frozen, module = "tp2p._tp2p", name = "Step")]
pub(crate) struct PyStep {
    step: Step,
    /// `n`.
    #[pyo3(get)]
    length: u16,
    /// `f(w)` after the step.
    #[pyo3(get)]
    score: f64,
    /// `ln f(w)` after the step.
    #[pyo3(get)]
    log_score: f64,
}

#[pymethods]
impl PyStep {
    /// `"advanced"`, `"deviated"` or `"epsilon"`.
    #[getter]
    fn kind<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        kind_name(py, self.step.kind)
    }

    /// Progress after the step.
    #[getter]
    fn progress(&self) -> u16 {
        self.step.to
    }

    /// Progress before the step.
    #[getter]
    fn previous(&self) -> u16 {
        self.step.from
    }

    /// Whether `sigma_max` is complete.
    #[getter]
    fn done(&self) -> bool {
        self.step.to == self.length
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Step(kind='{}', progress={}, length={}, score={}, log_score={})",
            self.kind(py)?,
            self.step.to,
            self.length,
            self.score,
            self.log_score
        ))
    }
}

/// The monitor of a task: progress `k` and off-task count `m`.
#[pyclass(module = "tp2p._tp2p", name = "Monitor")]
pub(crate) struct PyMonitor {
    monitor: Monitor<HOST_CAPACITY>,
    task: Py<PyTaskFile>,
}

#[pymethods]
impl PyMonitor {
    /// Reads one event (a name, an id, or `None` for ε). On error nothing changes.
    #[pyo3(signature = (event))]
    fn step(&mut self, event: &Bound<'_, PyAny>) -> PyResult<PyStep> {
        let e = self.task.get().resolve(event)?;
        let step = self
            .monitor
            .step(e)
            .map_err(|err| PyValueError::new_err(err.to_string()))?;
        Ok(PyStep {
            step,
            length: self.monitor.len(),
            score: self.monitor.score(),
            log_score: self.monitor.log_score(),
        })
    }

    /// Reads a word; returns the kinds of its steps.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        word: Vec<Bound<'py, PyAny>>,
    ) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let task = self.task.get();
        let events = word
            .iter()
            .map(|e| task.resolve(e))
            .collect::<PyResult<Vec<_>>>()?;
        let mut kinds = Vec::with_capacity(events.len());
        for e in events {
            let s = self
                .monitor
                .step(e)
                .map_err(|err| PyValueError::new_err(err.to_string()))?;
            kinds.push(kind_name(py, s.kind)?);
        }
        Ok(kinds)
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.monitor.reset();
    }

    /// Progress `k`.
    #[getter]
    fn progress(&self) -> u16 {
        self.monitor.progress()
    }

    /// Off-task events `m`.
    #[getter]
    fn deviations(&self) -> u64 {
        self.monitor.state().deviations
    }

    /// `(progress, deviations)`, restorable with `set_state`.
    #[getter]
    fn state(&self) -> (u16, u64) {
        let s = self.monitor.state();
        (s.progress, s.deviations)
    }

    /// Restores a state from `state`.
    fn set_state(&mut self, state: (i64, i64)) -> PyResult<()> {
        let n = self.monitor.len();
        let progress = u16::try_from(state.0)
            .ok()
            .filter(|&k| k <= n)
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "state: progress {} is not in 0..={n} (the task's length)",
                    state.0
                ))
            })?;
        let deviations = u64::try_from(state.1).map_err(|_| {
            PyValueError::new_err(format!("state: deviations {} is negative", state.1))
        })?;
        self.monitor
            .set_state(MonitorState {
                progress,
                deviations,
            })
            .map_err(|e| PyValueError::new_err(format!("state: {e}")))
    }

    /// Whether `sigma_max` is complete.
    #[getter]
    fn done(&self) -> bool {
        self.monitor.is_done()
    }

    /// The name of the event that would advance the monitor, or `None` when done.
    #[getter]
    fn expected(&self) -> Option<String> {
        let e = self.monitor.expected()?;
        self.task.get().task.name(e).map(str::to_owned)
    }

    /// `f(w)`.
    #[getter]
    fn score(&self) -> f64 {
        self.monitor.score()
    }

    /// `ln f(w)`.
    #[getter]
    fn log_score(&self) -> f64 {
        self.monitor.log_score()
    }

    /// The task.
    #[getter]
    fn task(&self, py: Python<'_>) -> Py<PyTaskFile> {
        self.task.clone_ref(py)
    }

    fn __len__(&self) -> usize {
        usize::from(self.monitor.len())
    }

    fn __repr__(&self) -> String {
        format!(
            "Monitor(progress={}/{}, deviations={}, score={})",
            self.monitor.progress(),
            self.monitor.len(),
            self.monitor.state().deviations,
            self.monitor.score()
        )
    }
}

/// A shaped reward: the environment's part and the shaping term.
#[pyclass(frozen, module = "tp2p._tp2p", name = "Reward")]
pub(crate) struct PyReward {
    /// `R(s)`.
    #[pyo3(get)]
    env: f64,
    /// The shaping term.
    #[pyo3(get)]
    shaping: f64,
}

#[pymethods]
impl PyReward {
    /// `env + shaping`.
    #[getter]
    fn total(&self) -> f64 {
        self.env + self.shaping
    }

    fn __repr__(&self) -> String {
        format!("Reward(env={}, shaping={})", self.env, self.shaping)
    }
}

/// Reward shaping from the monitor: Def. 4.7 (`paper`) or potential-based (`potential`).
#[pyclass(frozen, module = "tp2p._tp2p", name = "RewardShaper")]
pub(crate) struct PyRewardShaper {
    pub(crate) shaper: Shaper,
}

#[pymethods]
impl PyRewardShaper {
    /// Def. 4.7: `+r_p` when the score rose, `−r_c` when it fell.
    #[staticmethod]
    #[pyo3(signature = (r_p = 1.0, r_c = 0.1))]
    fn paper(r_p: f64, r_c: f64) -> PyResult<Self> {
        Shaper::paper(r_p, r_c)
            .map(|shaper| Self { shaper })
            .map_err(|e| PyValueError::new_err(format!("r_p = {r_p}, r_c = {r_c}: {e}")))
    }

    /// `F = γ Φ(k') − Φ(k)` with `Φ(k) = scale · k / n`.
    #[staticmethod]
    #[pyo3(signature = (gamma = 0.99, scale = 1.0))]
    fn potential(gamma: f64, scale: f64) -> PyResult<Self> {
        Shaper::potential(gamma, scale)
            .map(|shaper| Self { shaper })
            .map_err(|e| PyValueError::new_err(format!("gamma = {gamma}, scale = {scale}: {e}")))
    }

    /// The shaped reward of one monitor step; `terminal` marks a step that ended the episode in
    /// a terminal state, `truncated` one cut off by a time limit (the potential rule keeps
    /// `γΦ(k')` there: see the docs of `tp2p_monitor::shaper`).
    #[pyo3(signature = (env_reward, step, terminal = false, truncated = false))]
    fn reward(&self, env_reward: f64, step: &PyStep, terminal: bool, truncated: bool) -> PyReward {
        let end = EpisodeEnd::from_flags(terminal, truncated);
        let r = self.shaper.reward(env_reward, &step.step, step.length, end);
        PyReward {
            env: r.env,
            shaping: r.shaping,
        }
    }

    fn __repr__(&self) -> String {
        format!("RewardShaper({:?})", self.shaper.shaping())
    }
}

/// The core of `tp2p.gym.TaskMonitor`: the monitor of a task, the rule for names outside its
/// vocabulary and the product step of every consumer ([`ProductRule::step`]), so the wrapper
/// prices steps exactly as the learner, the vector environment and the daemon do.
#[pyclass(module = "tp2p._tp2p", name = "TaskMonitorCore")]
pub(crate) struct PyTaskMonitorCore {
    task: Py<PyTaskFile>,
    monitor: Monitor<HOST_CAPACITY>,
    rule: ProductRule,
    unknown: UnknownEvent,
}

#[pymethods]
impl PyTaskMonitorCore {
    #[new]
    #[pyo3(signature = (task, shaper, unknown = "off-task", terminate_on_done = false))]
    fn new(
        task: Bound<'_, PyTaskFile>,
        shaper: &PyRewardShaper,
        unknown: &str,
        terminate_on_done: bool,
    ) -> PyResult<Self> {
        Ok(Self {
            monitor: task.get().task.wfa().monitor(),
            task: task.unbind(),
            rule: ProductRule::new(Some(shaper.shaper), terminate_on_done),
            unknown: unknown_rule(unknown)?,
        })
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.monitor.reset();
    }

    /// One product step: `event` (a name, an id or `None`) after an environment step with
    /// `env_reward`, `terminated`, `truncated`. Returns `(kind, progress, shaping, terminated)`;
    /// `terminated` includes the end at completion. On error nothing changes.
    fn step<'py>(
        &mut self,
        event: &Bound<'py, PyAny>,
        env_reward: f64,
        terminated: bool,
        truncated: bool,
    ) -> PyResult<(Bound<'py, PyAny>, u16, f64, bool)> {
        let e = self.task.get().resolve_with(event, self.unknown)?;
        let env = EnvStep {
            reward: env_reward,
            end: EpisodeEnd::from_flags(terminated, truncated),
        };
        let p = self
            .rule
            .step(&mut self.monitor, e, env)
            .map_err(|err| PyValueError::new_err(err.to_string()))?;
        let ended = p.end == EpisodeEnd::Terminated;
        Ok((
            kind_name(event.py(), p.step.kind)?,
            p.step.to,
            p.reward.shaping,
            ended,
        ))
    }

    /// `(k, k', shaping)` for every WFA state `k`: what the same step would have done there.
    fn counterfactual(
        &self,
        event: &Bound<'_, PyAny>,
        terminated: bool,
        truncated: bool,
    ) -> PyResult<Vec<(u16, u16, f64)>> {
        let e = self.task.get().resolve_with(event, self.unknown)?;
        let env = EnvStep {
            reward: 0.0,
            end: EpisodeEnd::from_flags(terminated, truncated),
        };
        let wfa = self.monitor.wfa();
        (0..=wfa.len())
            .map(|k| {
                self.rule
                    .step_from(wfa, k, e, env)
                    .map(|p| (k, p.step.to, p.reward.shaping))
                    .map_err(|err| PyValueError::new_err(err.to_string()))
            })
            .collect()
    }

    /// Progress `k`.
    #[getter]
    fn progress(&self) -> u16 {
        self.monitor.progress()
    }

    /// The monitor's state `(progress, deviations)`.
    #[getter]
    fn state(&self) -> (u16, u64) {
        let s = self.monitor.state();
        (s.progress, s.deviations)
    }

    /// `f(w)` so far.
    #[getter]
    fn score(&self) -> f64 {
        self.monitor.score()
    }
}
