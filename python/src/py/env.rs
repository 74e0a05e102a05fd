//! The warehouse case study for `tp2p.gym`: one environment (`WarehouseCore`, wrapped by
//! `WarehouseEnv`) and many stepped in one call (`VecWarehouseCore`, wrapped by
//! `WarehouseVectorEnv`), with Minigrid 3.2's observations, rewards and episode ends.

use numpy::IntoPyArray;
use numpy::PyReadonlyArray1;
use numpy::ndarray::{Array3, Array4};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use tp2p_warehouse::{
    Action, Config, DoorState, EVENTS, Event as WarehouseEvent, Item, Place, State, VIEW,
    Warehouse, WrongPickup,
};

use super::task::{PyRewardShaper, PyTaskFile};
use tp2p_monitor::RewardShaper;

use crate::render::rgb_array;
use tp2p_learn::vector::{Batch, NO_EVENT, TaskSpec, VecWarehouse};

/// The reference's mission text (`WarehouseEnv._gen_mission`).
pub(crate) const MISSION: &str =
    "pick up the key, open the door, close it behind you, drop the key, pick up the box";

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The reference's configuration from its keyword arguments.
fn config(width: u8, height: u8, max_steps: Option<u32>, wrong_pickup: &str) -> PyResult<Config> {
    let mut c = Config::with_size(width, height);
    if let Some(m) = max_steps {
        c.max_steps = m;
    }
    c.wrong_pickup = match wrong_pickup {
        "terminate" => WrongPickup::Terminate,
        "continue" => WrongPickup::Continue,
        other => {
            return Err(PyValueError::new_err(format!(
                "wrong_pickup = {other:?}: expected \"terminate\" or \"continue\""
            )));
        }
    };
    // Checks the size and max_steps with the warehouse's own rules.
    Warehouse::from_config_seed(c.clone(), 0).map_err(value_error)?;
    Ok(c)
}

fn check_actions(n_actions: u8) -> PyResult<u8> {
    if (6..=7).contains(&n_actions) {
        Ok(n_actions)
    } else {
        Err(PyValueError::new_err(format!(
            "n_actions = {n_actions}: expected 6 (the paper's actions) or 7 (with Minigrid's `done`)"
        )))
    }
}

/// One warehouse: its layout and its state.
#[pyclass(module = "tp2p._tp2p", name = "WarehouseCore")]
pub(crate) struct WarehouseCore {
    config: Config,
    layout_seed: Option<u64>,
    n_actions: u8,
    mission: bool,
    world: Warehouse,
    state: State,
}

impl WarehouseCore {
    fn obs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.world.observe(&self.state);
        let image = Array3::from_shape_vec((VIEW, VIEW, 3), o.image.to_vec())
            .map_err(value_error)?
            .into_pyarray(py);
        let d = PyDict::new(py);
        d.set_item(pyo3::intern!(py, "image"), image)?;
        d.set_item(pyo3::intern!(py, "direction"), o.direction.index())?;
        if self.mission {
            d.set_item(pyo3::intern!(py, "mission"), pyo3::intern!(py, MISSION))?;
        }
        Ok(d)
    }

    fn info<'py>(&self, py: Python<'py>, event: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item(pyo3::intern!(py, "stage"), self.state.stage)?;
        d.set_item(
            pyo3::intern!(py, "event"),
            event.map(|e| PyString::intern(py, e)),
        )?;
        Ok(d)
    }
}

#[pymethods]
impl WarehouseCore {
    #[new]
    #[pyo3(signature = (width = 11, height = 6, max_steps = None, n_actions = 6, wrong_pickup = "terminate", layout_seed = None, mission = false))]
    fn new(
        width: u8,
        height: u8,
        max_steps: Option<u32>,
        n_actions: u8,
        wrong_pickup: &str,
        layout_seed: Option<u64>,
        mission: bool,
    ) -> PyResult<Self> {
        let config = config(width, height, max_steps, wrong_pickup)?;
        let world = Warehouse::from_config_seed(config.clone(), layout_seed.unwrap_or(0))
            .map_err(value_error)?;
        Ok(Self {
            config,
            layout_seed,
            n_actions: check_actions(n_actions)?,
            mission,
            state: world.reset(),
            world,
        })
    }

    /// Starts an episode on the layout the reference draws for `reset(seed=seed)` (or the fixed
    /// `layout_seed`'s); returns `(obs, info)`.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyTuple>> {
        self.world =
            Warehouse::from_config_seed(self.config.clone(), self.layout_seed.unwrap_or(seed))
                .map_err(value_error)?;
        self.state = self.world.reset();
        PyTuple::new(
            py,
            [self.obs(py)?.into_any(), self.info(py, None)?.into_any()],
        )
    }

    /// One step; returns gymnasium's `(obs, reward, terminated, truncated, info)`, with the
    /// step's warehouse event (or `None`) and the ground-truth stage in `info`.
    fn step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<Bound<'py, PyTuple>> {
        let a = u8::try_from(action)
            .ok()
            .filter(|&a| a < self.n_actions)
            .and_then(Action::from_index)
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "action = {action}: expected an integer in 0..{}",
                    self.n_actions
                ))
            })?;
        let t = self.world.step(&self.state, a);
        let event = self
            .world
            .label(&self.state, a, &t.state)
            .map(WarehouseEvent::name);
        self.state = t.state;
        PyTuple::new(
            py,
            [
                self.obs(py)?.into_any(),
                t.reward.into_pyobject(py)?.into_any(),
                pyo3::types::PyBool::new(py, t.terminated)
                    .to_owned()
                    .into_any(),
                pyo3::types::PyBool::new(py, t.truncated)
                    .to_owned()
                    .into_any(),
                self.info(py, event)?.into_any(),
            ],
        )
    }

    /// Minigrid-style text picture (`render_mode="ansi"`).
    fn render_ansi(&self) -> String {
        self.world.render(&self.state)
    }

    /// The grid as an `(height·tile, width·tile, 3)` uint8 image (`render_mode="rgb_array"`).
    #[pyo3(signature = (tile = 32))]
    fn render_rgb<'py>(&self, py: Python<'py>, tile: usize) -> PyResult<Bound<'py, PyAny>> {
        if !(1..=256).contains(&tile) {
            return Err(PyValueError::new_err(format!(
                "tile = {tile}: expected 1..=256 pixels"
            )));
        }
        let (w, h) = (
            usize::from(self.world.width()),
            usize::from(self.world.height()),
        );
        let px = rgb_array(&self.world, &self.state, tile);
        Ok(Array3::from_shape_vec((h * tile, w * tile, 3), px)
            .map_err(value_error)?
            .into_pyarray(py)
            .into_any())
    }

    /// The whole state as a dict (`agent`, `dir`, `door`, `key`, `box`, `carrying`, `step_count`, `stage`).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.state;
        let d = PyDict::new(py);
        let place = |p: Place| -> Option<(u8, u8)> {
            match p {
                Place::Floor(q) => Some((q.x, q.y)),
                _ => None,
            }
        };
        d.set_item("agent", (s.agent.x, s.agent.y))?;
        d.set_item("dir", s.dir.index())?;
        d.set_item(
            "door",
            match s.door {
                DoorState::Locked => "locked",
                DoorState::Closed => "closed",
                DoorState::Open => "open",
            },
        )?;
        d.set_item("key", place(s.key))?;
        d.set_item("box", place(s.box_place))?;
        d.set_item(
            "carrying",
            s.carrying().map(|i| match i {
                Item::Key => "key",
                Item::Box => "box",
            }),
        )?;
        d.set_item("step_count", s.step_count)?;
        d.set_item("stage", s.stage)?;
        Ok(d)
    }

    /// The layout: door row, key, box, agent start and heading.
    fn layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = self.world.layout();
        let d = PyDict::new(py);
        d.set_item("door_y", l.door_y)?;
        d.set_item("key", (l.key.x, l.key.y))?;
        d.set_item("box", (l.box_pos.x, l.box_pos.y))?;
        d.set_item("agent", (l.agent.x, l.agent.y))?;
        d.set_item("dir", l.dir.index())?;
        Ok(d)
    }

    /// Grid width.
    #[getter]
    fn width(&self) -> u8 {
        self.world.width()
    }

    /// Grid height.
    #[getter]
    fn height(&self) -> u8 {
        self.world.height()
    }

    /// Episode length limit.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.world.max_steps()
    }

    /// The action space size.
    #[getter]
    fn n_actions(&self) -> u8 {
        self.n_actions
    }
}

/// Many warehouses, stepped (and monitored) in one call with the GIL released.
#[pyclass(module = "tp2p._tp2p", name = "VecWarehouseCore")]
pub(crate) struct VecWarehouseCore {
    inner: VecWarehouse,
}

fn batch_dict(py: Python<'_>, b: Batch) -> PyResult<Bound<'_, PyDict>> {
    let n = b.direction.len();
    let d = PyDict::new(py);
    let image = Array4::from_shape_vec((n, VIEW, VIEW, 3), b.image).map_err(value_error)?;
    d.set_item("image", image.into_pyarray(py))?;
    d.set_item("direction", b.direction.into_pyarray(py))?;
    d.set_item("reward", b.reward.into_pyarray(py))?;
    d.set_item("env_reward", b.env_reward.into_pyarray(py))?;
    d.set_item("shaping", b.shaping.into_pyarray(py))?;
    d.set_item("terminated", b.terminated.into_pyarray(py))?;
    d.set_item("truncated", b.truncated.into_pyarray(py))?;
    d.set_item("stage", b.stage.into_pyarray(py))?;
    d.set_item("event", b.event.into_pyarray(py))?;
    d.set_item("progress", b.progress.into_pyarray(py))?;
    Ok(d)
}

#[pymethods]
impl VecWarehouseCore {
    #[new]
    #[pyo3(signature = (num_envs, width = 11, height = 6, max_steps = None, n_actions = 6, wrong_pickup = "terminate", layout_seed = None, task = None, shaper = None, unknown = "off-task", terminate_on_done = false, num_threads = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        width: u8,
        height: u8,
        max_steps: Option<u32>,
        n_actions: u8,
        wrong_pickup: &str,
        layout_seed: Option<u64>,
        task: Option<PyRef<'_, PyTaskFile>>,
        shaper: Option<PyRef<'_, PyRewardShaper>>,
        unknown: &str,
        terminate_on_done: bool,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        let config = config(width, height, max_steps, wrong_pickup)?;
        let unknown = super::task::unknown_rule(unknown)?;
        let spec = match task {
            Some(t) => {
                let shaper = match shaper {
                    Some(s) => s.shaper,
                    None => RewardShaper::paper(1.0, 0.1).map_err(value_error)?,
                };
                Some(
                    TaskSpec::new(
                        t.task.wfa().clone(),
                        t.task.vocabulary(),
                        shaper,
                        unknown,
                        terminate_on_done,
                    )
                    .map_err(value_error)?,
                )
            }
            None => None,
        };
        let inner = VecWarehouse::new(
            num_envs,
            config,
            layout_seed,
            check_actions(n_actions)?,
            spec,
        )
        .map_err(value_error)?
        .with_threads(num_threads.unwrap_or(1));
        Ok(Self { inner })
    }

    /// Starts every environment (environment `i` from `seed + i`); returns the batch dict.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyDict>> {
        let inner = &mut self.inner;
        let b = py.detach(|| inner.reset(seed));
        batch_dict(py, b)
    }

    /// Steps every environment with `actions` (int64, one per environment), GIL released.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let acts = actions.as_slice().map_err(value_error)?.to_vec();
        let inner = &mut self.inner;
        let b = py.detach(|| inner.step(&acts)).map_err(value_error)?;
        batch_dict(py, b)
    }

    /// The number of environments.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// `n + 1` monitor states, or `None` without a task.
    #[getter]
    fn n_states(&self) -> Option<usize> {
        self.inner.task().map(|t| usize::from(t.len()) + 1)
    }

    /// Text picture of environment `i`.
    fn render_ansi(&self, i: usize) -> PyResult<String> {
        let (w, s) = self
            .inner
            .get(i)
            .ok_or_else(|| PyValueError::new_err(format!("index {i} out of range")))?;
        Ok(w.render(s))
    }

    /// Event codes of `batch["event"]`: `EVENTS[code]`, `-1` for none.
    #[staticmethod]
    fn no_event() -> i16 {
        NO_EVENT
    }
}

/// Warehouse event names as a NumPy-free list (index = code of `batch["event"]`).
pub(crate) fn event_names() -> Vec<&'static str> {
    EVENTS.to_vec()
}
