"""The project's PPO (the learner of ``tp2p train``, in Rust) on any Gymnasium environment.

:func:`train` builds ``num_envs`` environments with ``make_env()``, gives each the labeler
``make_labeler(env)`` and the task's monitor, and trains one arm of the study with the same PPO
as ``tp2p train`` (torch-ac's defaults, an MLP 64-64, time-outs bootstrapped). It returns the
dict ``tp2p train --json`` prints. No torch: the network and the updates are Rust, which
releases the GIL while it computes; the environments are stepped from Python, all
``num_envs`` of them in one callback per step.

Observations are flattened into one float vector: a ``Box`` as its values (as they are: scale
large ones, e.g. pixels, in ``make_env``), a ``Discrete`` as a one-hot, a ``Dict`` as its
``Box`` and ``Discrete`` entries in key order (other entries, e.g. Minigrid's ``mission``
text, are ignored with one warning). The WFA arms add the one-hot of the monitor's progress.

Success (``success_rate``, ``frames_to_90``): an episode succeeds when its environment return
is > 0 or a step's ``info["success"]`` is true. Training resets use seeds drawn from the run's
seed (``>= 2**20``); the evaluation plays ``eval_episodes`` episodes reset with seeds
``0 .. eval_episodes - 1`` (never used in training), ``num_envs`` at a time, sampling actions
from the policy with a stream of the run's seed.
"""

from __future__ import annotations

import os
import warnings
from typing import Any, Callable, List, Optional, Tuple, Union

import gymnasium
import numpy as np
from gymnasium import spaces

from tp2p._tp2p import TaskFile, train_report

__all__ = ["ARMS", "train"]

#: The arms of the study, as ``tp2p train --arm`` names them.
ARMS = ("plain", "wfa-paper", "wfa-potential", "wfa-state", "shaping-only")

_Part = Tuple[Optional[str], str, int, int]  # (dict key or None, "box" | "discrete", offset, size)


class _Flattener:
    """An observation space as one float32 vector (see the module docs)."""

    def __init__(self, space: spaces.Space):
        self.parts: List[_Part] = []
        self.size = 0
        ignored: List[str] = []
        if isinstance(space, spaces.Dict):
            for key, sub in space.spaces.items():
                if not self._add(key, sub):
                    ignored.append(f"{key!r} ({type(sub).__name__})")
            if ignored:
                warnings.warn(
                    "tp2p.learn.train: observation entries " + ", ".join(ignored) + " are not Box or "
                    "Discrete and are ignored",
                    stacklevel=3,
                )
        elif not self._add(None, space):
            raise ValueError(
                f"observation space {space}: tp2p.learn.train needs a Box, a Discrete, or a Dict of them"
            )
        if self.size == 0:
            raise ValueError(f"observation space {space}: no Box or Discrete entries to learn from")

    def _add(self, key: Optional[str], sub: spaces.Space) -> bool:
        if isinstance(sub, spaces.Box):
            n = int(np.prod(sub.shape))
            self.parts.append((key, "box", self.size, n))
        elif isinstance(sub, spaces.Discrete):
            n = int(sub.n)
            self.parts.append((key, "discrete", self.size, n))
        else:
            return False
        self.size += n
        return True

    def writer(self, row: np.ndarray) -> Callable[[Any], None]:
        """A function that writes an observation into `row` (views into it made once)."""
        parts = []
        for key, kind, off, n in self.parts:
            view = row[off : off + n]
            parts.append((key, kind == "box", view))

        def write(obs: Any) -> None:
            for key, box, view in parts:
                x = obs if key is None else obs[key]
                if box:
                    view[:] = np.ravel(x)
                else:
                    view.fill(0.0)
                    view[int(x)] = 1.0

        return write


class _Batch:
    """The environments, their labelers and the columns Rust reads after each step."""

    def __init__(self, envs: list, labelers: list, flat: _Flattener):
        n = len(envs)
        self.envs, self.labelers, self.flat = envs, labelers, flat
        self.resets = [getattr(lab, "reset", None) for lab in labelers]
        self.obs = np.zeros((n, flat.size), dtype=np.float32)
        self.writers = [flat.writer(self.obs[i]) for i in range(n)]
        self.reward = [0.0] * n
        self.terminated = [False] * n
        self.truncated = [False] * n
        self.success = [False] * n
        self.events: list = [None] * n
        self.last: list = [None] * n
        self.returns = [0.0] * n

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def reset(self, i: int, seed: int) -> np.ndarray:
        obs, info = self.envs[i].reset(seed=int(seed))
        reset = self.resets[i]
        if callable(reset):
            reset(obs, info)
        self.last[i] = obs
        self.returns[i] = 0.0
        self.writers[i](obs)
        return self.obs[i]

    def step(self, actions: list):
        envs, labelers, writers = self.envs, self.labelers, self.writers
        reward, terminated, truncated, success = self.reward, self.terminated, self.truncated, self.success
        events, last, returns = self.events, self.last, self.returns
        for i, a in enumerate(actions):
            obs, r, te, tr, info = envs[i].step(a)
            events[i] = labelers[i](last[i], a, obs, info)
            last[i] = obs
            r = float(r)
            returns[i] += r
            reward[i] = r
            terminated[i] = bool(te)
            truncated[i] = bool(tr)
            success[i] = bool(info.get("success", False)) or ((te or tr) and returns[i] > 0.0)
            writers[i](obs)
        return self.obs, reward, terminated, truncated, events, success


def _make_batch(make_env: Callable[[], gymnasium.Env], make_labeler, num_envs: int) -> Tuple["_Batch", int]:
    """``num_envs`` environments from ``make_env()`` with their labelers, and their action count."""
    envs = [make_env() for _ in range(num_envs)]
    space = envs[0].action_space
    if not isinstance(space, spaces.Discrete) or int(space.start) != 0:
        for env in envs:
            env.close()
        raise ValueError(
            f"action space {space}: tp2p.learn.train needs a gymnasium.spaces.Discrete action space "
            "starting at 0 (wrap other spaces in make_env)"
        )
    flat = _Flattener(envs[0].observation_space)
    return _Batch(envs, [make_labeler(env) for env in envs], flat), int(space.n)


def _task(task: Union[TaskFile, bytes, str, os.PathLike]) -> TaskFile:
    return task if isinstance(task, TaskFile) else TaskFile.load(task)


def _int(name: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= int(value) <= hi:
        raise ValueError(f"{name} = {value!r}: expected an integer in {lo}..={hi}")
    return int(value)


def train(
    make_env: Callable[[], gymnasium.Env],
    *,
    task: Union[TaskFile, bytes, str, os.PathLike],
    make_labeler: Callable[[gymnasium.Env], Callable[[Any, Any, Any, dict], Any]],
    arm: str = "wfa-paper",
    frames: int = 1_000_000,
    seed: int = 0,
    num_envs: int = 4,
    r_p: float = 1.0,
    r_c: float = 0.1,
    eval_episodes: int = 100,
    unknown: str = "off-task",
) -> dict:
    """Trains ``arm`` with tp2p's PPO on ``num_envs`` environments from ``make_env()``.

    ``make_labeler(env)`` gives each environment its labeler, the ``TaskMonitor`` signature
    ``label_fn(obs, action, next_obs, info) -> event name | None`` (with an optional
    ``reset(obs, info)`` called at each episode start). Event names outside the task's
    vocabulary follow ``unknown`` (``"off-task"``: a deviation; ``"ignore"``: ε; ``"error"``:
    ``ValueError``). ``r_p`` and ``r_c`` are Def. 4.7's bonus and penalty. Returns the dict of
    ``tp2p train --json`` (``success_rate``, ``frames_to_90``, ``log``, ...). See the module docs
    for the observation, success and seeding rules.
    """
    if arm not in ARMS:
        raise ValueError(f"arm = {arm!r}: expected one of {', '.join(ARMS)}")
    frames = _int("frames", frames, 1, 2**63 - 1)
    seed = _int("seed", seed, 0, 2**63 - 1)
    num_envs = _int("num_envs", num_envs, 1, 4096)
    eval_episodes = _int("eval_episodes", eval_episodes, 1, 2**20)
    task = _task(task)
    batch, n_actions = _make_batch(make_env, make_labeler, num_envs)
    try:
        report = train_report(
            batch.step,
            batch.reset,
            num_envs=num_envs,
            obs_len=batch.flat.size,
            n_actions=n_actions,
            task=task,
            arm=arm,
            frames=frames,
            seed=seed,
            r_p=float(r_p),
            r_c=float(r_c),
            eval_episodes=eval_episodes,
            unknown=unknown,
        )
    finally:
        batch.close()
    return report
