"""Gymnasium side of tp2p: the warehouse case study and a task-monitor wrapper for any env.

- :class:`WarehouseEnv` is the Rust warehouse (Minigrid 3.2's rules, observations and rewards,
  checked byte for byte against the real library) as a ``gymnasium.Env``, registered as
  ``tp2p/Warehouse-v0``.
- :class:`WarehouseVectorEnv` steps many of them, and optionally their monitors, in one Rust
  call with the GIL released (``gymnasium.vector.VectorEnv``, ``NEXT_STEP`` autoreset).
- :class:`TaskMonitor` wraps any environment: a labeling function turns each step into an event
  (or ``None``), the monitor of sigma_max (the accepting WFA, Def. 4.3) reads it, its state is
  added to the observation, and the shaping term (Def. 4.7, or potential-based) is added to the
  reward, with both parts reported in ``info``.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Optional, Union

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tp2p._tp2p import (
    MISSION,
    WAREHOUSE_EVENTS,
    WAREHOUSE_TASK,
    RewardShaper,
    TaskFile,
    TaskMonitorCore,
    VecWarehouseCore,
    WarehouseCore,
)

__all__ = [
    "WAREHOUSE_EVENTS",
    "WAREHOUSE_TASK",
    "TaskMonitor",
    "WarehouseEnv",
    "WarehouseVectorEnv",
    "warehouse_labeler",
    "warehouse_task",
    "register_envs",
]

VIEW = 7
_MISSION_CHARS = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 ,.'"
_U63 = 2**63


def _int(name: str, value, lo: int, hi: int, optional: bool = False):
    """`value` as an int in [lo, hi], or ValueError naming `name` (instead of Rust's OverflowError)."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= int(value) <= hi:
        raise ValueError(f"{name} = {value!r}: expected an integer in {lo}..={hi}")
    return int(value)


def _sizes(width, height, max_steps, n_actions, layout_seed) -> dict:
    return dict(
        width=_int("width", width, 7, 64),
        height=_int("height", height, 4, 64),
        max_steps=_int("max_steps", max_steps, 1, 2**32 - 1, optional=True),
        n_actions=_int("n_actions", n_actions, 6, 7),
        layout_seed=_int("layout_seed", layout_seed, 0, 2**64 - 1, optional=True),
    )


def _image_space() -> spaces.Box:
    return spaces.Box(low=0, high=255, shape=(VIEW, VIEW, 3), dtype=np.uint8)


def warehouse_task(p: float = 1.25, c: float = 0.75) -> TaskFile:
    """The warehouse's true ordered task as a task file whose vocabulary is every warehouse event
    (so off-task events are counted, not refused)."""
    return TaskFile.compile(list(WAREHOUSE_TASK), p=p, c=c, events=list(WAREHOUSE_EVENTS))


class WarehouseEnv(gymnasium.Env):
    """The warehouse case study on Rust, with Minigrid's observation and action spaces.

    Observation ``{"image": uint8 (7, 7, 3), "direction": 0..3}`` (plus ``"mission"`` with
    ``mission=True``), actions ``Discrete(6)`` (``n_actions=7`` adds Minigrid's no-op ``done``).
    ``reset(seed=s)`` draws the layout that the Python reference draws for ``reset(seed=s)``;
    a reset without a seed draws a layout seed from ``np_random``; ``layout_seed`` fixes the
    layout for every episode. ``info`` carries the step's warehouse ``event`` (or ``None``) and
    the hidden ground-truth ``stage`` (0..6).
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 10}

    def __init__(
        self,
        render_mode: Optional[str] = None,
        width: int = 11,
        height: int = 6,
        max_steps: Optional[int] = None,
        n_actions: int = 6,
        wrong_pickup: str = "terminate",
        layout_seed: Optional[int] = None,
        mission: bool = False,
        tile_size: int = 32,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}: expected one of {self.metadata['render_modes']} or None"
            )
        self._core = WarehouseCore(
            **_sizes(width, height, max_steps, n_actions, layout_seed),
            wrong_pickup=wrong_pickup,
            mission=bool(mission),
        )
        self.render_mode = render_mode
        self.tile_size = _int("tile_size", tile_size, 1, 256)
        self.action_space = spaces.Discrete(n_actions)
        obs = {"image": _image_space(), "direction": spaces.Discrete(4)}
        if mission:
            obs["mission"] = spaces.Text(max_length=len(MISSION), charset=_MISSION_CHARS)
        self.observation_space = spaces.Dict(obs)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        layout = seed if seed is not None else int(self.np_random.integers(_U63))
        return self._core.reset(layout)

    def step(self, action):
        return self._core.step(action)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render_rgb(self.tile_size)
        if self.render_mode == "ansi":
            return self._core.render_ansi()
        return None

    def state(self) -> dict:
        """The full (hidden) state: agent, dir, door, key, box, carrying, step_count, stage."""
        return self._core.state()

    def layout(self) -> dict:
        """The current layout: door row, key, box, agent start and heading."""
        return self._core.layout()

    @property
    def max_steps(self) -> int:
        return self._core.max_steps


def warehouse_labeler(obs, action, next_obs, info) -> Optional[str]:
    """The warehouse's labeling function L: the event Rust computed for the step."""
    return info.get("event")


_Shaping = Union[str, RewardShaper]


def _shaper(shaping: _Shaping, r_p: float, r_c: float, gamma: float, scale: float) -> RewardShaper:
    if isinstance(shaping, RewardShaper):
        return shaping
    if shaping == "paper":
        return RewardShaper.paper(r_p, r_c)
    if shaping == "potential":
        return RewardShaper.potential(gamma, scale)
    raise ValueError(f"shaping = {shaping!r}: expected 'paper', 'potential' or a RewardShaper")


def _task(task: Union[TaskFile, bytes, str, os.PathLike]) -> TaskFile:
    return task if isinstance(task, TaskFile) else TaskFile.load(task)


class TaskMonitor(gymnasium.Wrapper, RecordConstructorArgs):
    """Adds the monitor of sigma_max to any environment.

    ``label_fn(obs, action, next_obs, info)`` returns the step's event: a name of the task's
    vocabulary, an id, or ``None`` (ε). If it has a ``reset(obs, info)`` method, that is called
    at every reset (for labelers that compare with the previous state). For the warehouse the
    built-in labeler is used when ``label_fn`` is omitted.

    The observation gains the monitor's progress ``k`` (``Discrete(n + 1)``) under ``obs_key``:
    a Dict observation gets a new key, any other becomes ``{"obs": ..., obs_key: ...}``.
    The reward is the environment's plus the shaping term; ``info`` reports ``env_reward``,
    ``shaping``, ``wfa_event``, ``wfa_kind`` and ``wfa_progress``. ``terminate_on_done`` ends
    the episode when sigma_max is complete. An event name outside the task's vocabulary follows
    ``unknown`` (tp2p's one rule, ``tp2p_monitor::UnknownEvent``): ``"off-task"`` (the default)
    counts it as a deviation (the score falls by ``c``, Def. 4.7 charges ``r_c``), ``"ignore"``
    reads it as ε, ``"error"`` raises ``ValueError``. The step itself (monitor, shaping, episode
    end) is the Rust product step that the learner, the vector env and the daemon use;
    ``truncated`` steps keep ``γΦ(k')`` under the potential rule (a time-out is not a terminal
    state; bootstrap it in your learner). With ``counterfactual=True``,
    ``info["wfa_counterfactual"]`` lists ``(k, k', shaping)`` for every WFA state ``k``: what the
    same event would have done from there (counterfactual experiences for off-policy learners, as
    in reward machines' CRM).
    """

    def __init__(
        self,
        env: gymnasium.Env,
        task: Union[TaskFile, bytes, str, os.PathLike],
        label_fn: Optional[Callable[[Any, Any, Any, dict], Any]] = None,
        shaping: _Shaping = "paper",
        r_p: float = 1.0,
        r_c: float = 0.1,
        gamma: float = 0.99,
        scale: float = 1.0,
        terminate_on_done: bool = False,
        unknown: str = "off-task",
        obs_key: str = "wfa",
        counterfactual: bool = False,
    ):
        RecordConstructorArgs.__init__(
            self,
            task=task,
            label_fn=label_fn,
            shaping=shaping,
            r_p=r_p,
            r_c=r_c,
            gamma=gamma,
            scale=scale,
            terminate_on_done=terminate_on_done,
            unknown=unknown,
            obs_key=obs_key,
            counterfactual=counterfactual,
        )
        gymnasium.Wrapper.__init__(self, env)
        self.task = _task(task)
        self.shaper = _shaper(shaping, r_p, r_c, gamma, scale)
        if label_fn is None:
            if not isinstance(env.unwrapped, WarehouseEnv):
                raise ValueError(
                    "label_fn: required for environments other than tp2p's WarehouseEnv"
                )
            label_fn = warehouse_labeler
        self.label_fn = label_fn
        self.unknown = unknown
        self.terminate_on_done = bool(terminate_on_done)
        self.obs_key = obs_key
        self.monitor = TaskMonitorCore(self.task, self.shaper, unknown, self.terminate_on_done)
        self.counterfactual = bool(counterfactual)
        wfa_space = spaces.Discrete(self.task.n_states)
        inner = env.observation_space
        self._dict_obs = isinstance(inner, spaces.Dict)
        if self._dict_obs:
            if obs_key in inner.spaces:
                raise ValueError(f"obs_key = {obs_key!r}: the observation already has that key")
            self.observation_space = spaces.Dict({**inner.spaces, obs_key: wfa_space})
        else:
            self.observation_space = spaces.Dict({"obs": inner, obs_key: wfa_space})
        self._last_obs = None

    def _obs(self, obs, progress: int):
        if self._dict_obs:
            out = dict(obs)
            out[self.obs_key] = progress
            return out
        return {"obs": obs, self.obs_key: progress}

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.monitor.reset()
        reset = getattr(self.label_fn, "reset", None)
        if callable(reset):
            reset(obs, info)
        self._last_obs = obs
        info = dict(info)
        info["wfa_progress"] = 0
        return self._obs(obs, 0), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        event = self.label_fn(self._last_obs, action, obs, info)
        env_end = (bool(terminated), bool(truncated))
        kind, progress, shaping, terminated = self.monitor.step(event, float(reward), *env_end)
        self._last_obs = obs
        info = dict(info)
        info["env_reward"] = float(reward)
        info["shaping"] = shaping
        info["wfa_event"] = event
        info["wfa_kind"] = kind
        info["wfa_progress"] = progress
        if self.counterfactual:
            info["wfa_counterfactual"] = self.monitor.counterfactual(event, *env_end)
        return self._obs(obs, progress), float(reward) + shaping, terminated, truncated, info


class WarehouseVectorEnv(VectorEnv):
    """``num_envs`` warehouses stepped in one Rust call (GIL released), ``NEXT_STEP`` autoreset.

    With ``task``, each environment has its monitor in Rust, with the warehouse's labeler: the
    observation gains ``"wfa"`` (progress) and the reward the shaping term, as
    :class:`TaskMonitor` would give. ``reset(seed=s)`` gives environment ``i`` the layout of
    ``reset(seed=s + i)``. ``infos`` holds ``env_reward``, ``shaping``, ``stage`` and ``event``
    (an index into ``WAREHOUSE_EVENTS``, -1 for none) as arrays. ``num_threads`` (default 1)
    splits the environments over worker threads, 128 at least on each; the results do not
    depend on it. Threads are spawned per call, so they pay off only with thousands of
    environments on otherwise idle cores.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["ansi"]}

    def __init__(
        self,
        num_envs: int,
        task: Optional[Union[TaskFile, bytes, str, os.PathLike]] = None,
        shaping: _Shaping = "paper",
        r_p: float = 1.0,
        r_c: float = 0.1,
        gamma: float = 0.99,
        scale: float = 1.0,
        unknown: str = "off-task",
        terminate_on_done: bool = False,
        render_mode: Optional[str] = None,
        width: int = 11,
        height: int = 6,
        max_steps: Optional[int] = None,
        n_actions: int = 6,
        wrong_pickup: str = "terminate",
        layout_seed: Optional[int] = None,
        num_threads: Optional[int] = None,
    ):
        self.task = None if task is None else _task(task)
        self._core = VecWarehouseCore(
            _int("num_envs", num_envs, 1, 2**20),
            **_sizes(width, height, max_steps, n_actions, layout_seed),
            wrong_pickup=wrong_pickup,
            task=self.task,
            shaper=None if self.task is None else _shaper(shaping, r_p, r_c, gamma, scale),
            unknown=unknown,
            terminate_on_done=terminate_on_done,
            num_threads=_int("num_threads", num_threads, 1, 1024, optional=True),
        )
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        single = {"image": _image_space(), "direction": spaces.Discrete(4)}
        if self.task is not None:
            single["wfa"] = spaces.Discrete(self.task.n_states)
        self.single_observation_space = spaces.Dict(single)
        self.single_action_space = spaces.Discrete(n_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def _split(self, b: dict):
        obs = {"image": b["image"], "direction": b["direction"].astype(np.int64)}
        if self.task is not None:
            obs["wfa"] = b["progress"].astype(np.int64)
        infos = {k: b[k] for k in ("env_reward", "shaping", "stage", "event")}
        return obs, infos

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            seed = _int("seed", seed, 0, 2**63 - 1)  # environment i gets seed + i
        super().reset(seed=seed)
        start = int(seed) if seed is not None else int(self.np_random.integers(_U63))
        return self._split(self._core.reset(start))

    def step(self, actions):
        b = self._core.step(np.asarray(actions, dtype=np.int64).reshape(-1))
        obs, infos = self._split(b)
        return obs, b["reward"], b["terminated"], b["truncated"], infos

    def render(self):
        if self.render_mode == "ansi":
            return [self._core.render_ansi(i) for i in range(self.num_envs)]
        return None


def register_envs() -> None:
    """Registers ``tp2p/Warehouse-v0`` (also reachable with ``gymnasium.make_vec``)."""
    if "tp2p/Warehouse-v0" not in gymnasium.registry:
        gymnasium.register(
            id="tp2p/Warehouse-v0",
            entry_point="tp2p.gym:WarehouseEnv",
            vector_entry_point="tp2p.gym:WarehouseVectorEnv",
        )


register_envs()
