"""Type stubs of the Rust extension module tp2p._tp2p (python/src/py/)."""

from __future__ import annotations

import os
import pathlib
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

EventLike = Union[str, int, None]
"""An event: a vocabulary name (or "-", "eps", "ε" for the empty event), an id, or None (ε)."""

WAREHOUSE_EVENTS: List[str]
WAREHOUSE_TASK: List[str]
STAGE_NAMES: List[str]
MISSION: str
__version__: str

class TaskFile:
    """A compiled task: the vocabulary and the accepting WFA of sigma_max (Def. 4.3)."""

    @staticmethod
    def load(source: Union[bytes, str, os.PathLike[str]]) -> TaskFile: ...
    @staticmethod
    def compile(
        sequence: Union[Sequence[str], str],
        p: float = 1.25,
        c: float = 0.75,
        events: Optional[Union[Sequence[str], str]] = None,
    ) -> TaskFile: ...
    def to_bytes(self) -> bytes: ...
    def save(self, path: Union[str, os.PathLike[str]]) -> None: ...
    def monitor(self) -> Monitor: ...
    @property
    def vocabulary(self) -> List[str]: ...
    @property
    def sigma_max(self) -> List[str]: ...
    @property
    def p(self) -> float: ...
    @property
    def c(self) -> float: ...
    @property
    def n_states(self) -> int: ...
    @property
    def max_score(self) -> float: ...
    def event_id(self, name: str) -> Optional[int]: ...
    def score(self, word: Sequence[EventLike]) -> float: ...
    def summary_json(self) -> str: ...
    def dot(self) -> str: ...
    def __len__(self) -> int: ...

class Step:
    """What one event did: kind is "advanced", "deviated" or "epsilon"."""

    @property
    def kind(self) -> str: ...
    @property
    def progress(self) -> int: ...
    @property
    def previous(self) -> int: ...
    @property
    def length(self) -> int: ...
    @property
    def score(self) -> float: ...
    @property
    def log_score(self) -> float: ...
    @property
    def done(self) -> bool: ...

class Monitor:
    """The O(1) monitor of a task: progress k and off-task count m."""

    def step(self, event: EventLike) -> Step: ...
    def run(self, word: Sequence[EventLike]) -> List[str]: ...
    def reset(self) -> None: ...
    @property
    def progress(self) -> int: ...
    @property
    def deviations(self) -> int: ...
    @property
    def state(self) -> Tuple[int, int]: ...
    def set_state(self, state: Tuple[int, int]) -> None: ...
    @property
    def done(self) -> bool: ...
    @property
    def expected(self) -> Optional[str]: ...
    @property
    def score(self) -> float: ...
    @property
    def log_score(self) -> float: ...
    @property
    def task(self) -> TaskFile: ...
    def __len__(self) -> int: ...

class Reward:
    @property
    def env(self) -> float: ...
    @property
    def shaping(self) -> float: ...
    @property
    def total(self) -> float: ...

class RewardShaper:
    """Def. 4.7 (paper) or potential-based shaping from monitor steps."""

    @staticmethod
    def paper(r_p: float = 1.0, r_c: float = 0.1) -> RewardShaper: ...
    @staticmethod
    def potential(gamma: float = 0.99, scale: float = 1.0) -> RewardShaper: ...
    def reward(self, env_reward: float, step: Step, terminal: bool = False, truncated: bool = False) -> Reward: ...

class TaskMonitorCore:
    def __init__(self, task: TaskFile, shaper: RewardShaper, unknown: str = "off-task", terminate_on_done: bool = False) -> None: ...
    def reset(self) -> None: ...
    def step(self, event: Union[str, int, None], env_reward: float, terminated: bool, truncated: bool) -> Tuple[str, int, float, bool]: ...
    def counterfactual(self, event: Union[str, int, None], terminated: bool, truncated: bool) -> List[Tuple[int, int, float]]: ...
    @property
    def progress(self) -> int: ...
    @property
    def state(self) -> Tuple[int, int]: ...
    @property
    def score(self) -> float: ...

def train_report(
    step: Callable[[List[int]], Any],
    reset: Callable[[int, int], Any],
    *,
    num_envs: int,
    obs_len: int,
    n_actions: int,
    task: TaskFile,
    arm: str,
    frames: int,
    seed: int,
    r_p: float,
    r_c: float,
    eval_episodes: int,
    unknown: str,
) -> Dict[str, Any]: ...

class Inference:
    """A ranked dataset: the dataset and its Bradley–Terry ranking."""

    def report(self) -> Dict[str, Any]: ...
    def compile(
        self,
        p: float = 1.25,
        c: float = 0.75,
        events: Optional[Union[Sequence[str], str]] = None,
    ) -> TaskFile: ...

def infer_ranking(
    *,
    path: Optional[Union[str, os.PathLike[str]]] = None,
    text: Optional[str] = None,
    source: str = "<judgments>",
    format: Optional[str] = None,
    method: str = "map",
    alpha: Optional[float] = None,
    skip_invalid: bool = False,
    model: str = "bt",
    gold: Optional[Union[str, os.PathLike[str]]] = None,
    gold_min: Optional[float] = None,
    gold_policy: str = "drop",
) -> Inference: ...

class Learned:
    """What the answers say the task is (tp2p.pipeline.run)."""

    @property
    def asked(self) -> int: ...
    @property
    def answered(self) -> int: ...
    @property
    def skipped(self) -> int: ...
    @property
    def ties(self) -> int: ...
    @property
    def stop(self) -> Optional[str]: ...
    @property
    def answers(self) -> str: ...
    @property
    def inference(self) -> Optional[Inference]: ...
    @property
    def task(self) -> Optional[TaskFile]: ...

def learn_from_files(
    rollouts: Union[str, os.PathLike[str]],
    answers: Union[str, os.PathLike[str]],
    *,
    simulate: Optional[str] = None,
    strategy: str = "auto",
    budget: int = 15,
    stop_at: float = 0.9,
    seed: int = 0,
    p: float = 1.25,
    c: float = 0.75,
    method: str = "map",
    alpha: Optional[float] = None,
) -> Learned: ...

class WarehouseCore:
    def __init__(
        self,
        width: int = 11,
        height: int = 6,
        max_steps: Optional[int] = None,
        n_actions: int = 6,
        wrong_pickup: str = "terminate",
        layout_seed: Optional[int] = None,
        mission: bool = False,
    ) -> None: ...
    def reset(self, seed: int) -> Tuple[dict, dict]: ...
    def step(self, action: int) -> Tuple[dict, float, bool, bool, dict]: ...
    def render_ansi(self) -> str: ...
    def render_rgb(self, tile: int = 32) -> npt.NDArray[np.uint8]: ...
    def state(self) -> dict: ...
    def layout(self) -> dict: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def n_actions(self) -> int: ...

class VecWarehouseCore:
    def __init__(
        self,
        num_envs: int,
        width: int = 11,
        height: int = 6,
        max_steps: Optional[int] = None,
        n_actions: int = 6,
        wrong_pickup: str = "terminate",
        layout_seed: Optional[int] = None,
        task: Optional[TaskFile] = None,
        shaper: Optional[RewardShaper] = None,
        unknown: str = "off-task",
        terminate_on_done: bool = False,
        num_threads: Optional[int] = None,
    ) -> None: ...
    def reset(self, seed: int) -> dict[str, Any]: ...
    def step(self, actions: npt.NDArray[np.int64]) -> dict[str, Any]: ...
    def render_ansi(self, i: int) -> str: ...
    @property
    def n_states(self) -> Optional[int]: ...
    @staticmethod
    def no_event() -> int: ...
    def __len__(self) -> int: ...

class StudyPlan:
    """A study (tp2p study's jobs, settings and task) that pickles for Ray workers."""

    def __init__(
        self,
        task: TaskFile,
        *,
        arms: List[str],
        seeds: int,
        frames: int,
        threads: int,
        slip: Optional[float] = 0.0,
        learner: str = "ppo",
        r_p: float = ...,
        r_c: float = ...,
        potential_scale: float = ...,
        eval_layouts: int = 100,
        unknown: str = "off-task",
    ) -> None: ...
    @property
    def frames(self) -> int: ...
    @property
    def eval_layouts(self) -> int: ...
    def jobs(self) -> List[Tuple[str, int]]: ...
    def task(self) -> TaskFile: ...
    def run_warehouse_job(self, arm: str, seed: int) -> RunResult: ...
    def run_python_job(
        self,
        step: Callable[[List[int]], Any],
        reset: Callable[[int, int], Any],
        *,
        arm: str,
        seed: int,
        num_envs: int,
        obs_len: int,
        n_actions: int,
    ) -> RunResult: ...

class RunResult:
    """One (arm, seed) run's report (tp2p train --json's values)."""

    arm: str
    seed: int
    frames: int
    success_rate: float
    env_return: float
    shaped_return: float
    frames_to_90: Optional[int]
    frames_per_s: float
    wall_s: float

class StudyResult:
    """A written study: tp2p study's table, summary and files."""

    table: str
    summary: List[Dict[str, Any]]
    csv: pathlib.Path
    json: pathlib.Path
    svg: pathlib.Path
    wall_s: float
    sigma_max: List[str]

def write_study(plan: StudyPlan, results: List[RunResult], out: Union[str, os.PathLike[str]], wall_s: float) -> StudyResult: ...
def learning_task(pipeline_seed: int = 0, vocab: str = "rooms") -> TaskFile: ...
