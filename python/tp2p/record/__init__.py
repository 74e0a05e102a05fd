"""Recording behaviours of any Gymnasium environment as ``tp2p-rollout/2`` (docs/rollouts.md).

Algorithm 1 starts from candidate behaviours that a person compares. This module records them:
:func:`record_rollouts` runs episodes with a policy (seeded random actions by default), turns each
step into an event with a labeling function L (the ``label_fn`` of :class:`tp2p.gym.TaskMonitor`),
and writes ``out_dir/rollouts.jsonl`` plus one video per rollout (H.264 MP4, which Chromium plays)
for ``tp2p label``. :class:`RecordRollouts` is the same recorder as a ``gymnasium.Wrapper``, so
any trainer's episodes can be recorded while it runs. :func:`tp2p.record.convert.from_log` turns a
real robot's log (a video and timestamped events) into the same format.

Videos need PyAV, the package extra ``record`` (``pip install "./python[record]"``); without it
``import tp2p.record`` still works and recording with ``video=True`` raises
:class:`MissingExtraError` saying so.

Each rollout is durable before the next one starts: its video is closed, fsynced and renamed into
place, then its line is written, flushed and fsynced. A crash loses at most the episode running.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Callable, List, Optional, Sequence, Union

import gymnasium
from gymnasium.utils import RecordConstructorArgs

from tp2p.record._file import FORMAT, IF_EXISTS, RolloutsFile, json_safe
from tp2p.record._progress import Progress
from tp2p.record._video import MissingExtraError, VideoWriter, require_av

__all__ = [
    "FORMAT",
    "STOP",
    "MissingExtraError",
    "RecordRollouts",
    "RolloutsFile",
    "record_rollouts",
    "require_av",
]

class _Stop:
    def __repr__(self) -> str:
        return "tp2p.record.STOP"


STOP = _Stop()
"""A policy of :func:`record_rollouts` returns this to end the behaviour before the environment
does (a scripted candidate that has finished): the rollout is written as truncated."""

ROLLOUTS = "rollouts.jsonl"
VIDEOS = "videos"
LabelFn = Callable[[Any, Any, Any, dict], Union[None, str, Sequence[str]]]
ScoreFn = Callable[[List[str], List[dict], float], Union[float, dict]]


def _call_reset(obj, obs, info) -> None:
    reset = getattr(obj, "reset", None)
    if callable(reset):
        reset(obs, info)


def _names(value, rid: int, t: int) -> List[str]:
    """The label function's result as a list of event names (None = ε)."""
    if value is None:
        return []
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, (list, tuple)) or not all(isinstance(e, str) and e for e in items):
        raise TypeError(
            f"label_fn returned {value!r} at step {t} of rollout {rid}: expected an event name "
            f"(a non-empty str), a list of them, or None"
        )
    return list(items)


def _policy_name(policy) -> str:
    if policy is None:
        return "random"
    name = getattr(policy, "name", None) or getattr(policy, "__name__", None)
    return str(name) if name else type(policy).__name__


def _env_metadata(env: gymnasium.Env, seed: Optional[int]) -> dict:
    meta: dict = {}
    spec = getattr(env, "spec", None)
    if spec is not None:
        meta["id"] = spec.id
        kwargs = {k: v for k, v in (spec.kwargs or {}).items() if json_safe(v) is not None}
        if kwargs:
            meta["kwargs"] = kwargs
        if spec.max_episode_steps is not None:
            meta["max_episode_steps"] = int(spec.max_episode_steps)
    else:
        meta["class"] = type(env.unwrapped).__name__
    if seed is not None:
        meta["seed"] = int(seed)
    return meta


def _hidden(score_fn: ScoreFn, word, infos, env_return: float, rid: int) -> dict:
    value = score_fn(list(word), infos, env_return)
    hidden = dict(value) if isinstance(value, dict) else {"return": value}
    r = hidden.get("return")
    try:
        ok = r is not None and not isinstance(r, bool) and math.isfinite(float(r))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(
            f"score_fn returned {value!r} for rollout {rid}: expected a finite number "
            f"(or a dict with a finite 'return')"
        )
    hidden["return"] = float(r)
    return hidden


class _Episode:
    """One rollout being recorded: events, word, return, infos and its video."""

    def __init__(self, rid: int, meta: dict, video: Optional[VideoWriter], rel_video: Optional[str],
                 keep_infos: bool):
        self.rid, self.meta, self.video, self.rel_video = rid, meta, video, rel_video
        self.events: List[dict] = []
        self.infos: Optional[List[dict]] = [] if keep_infos else None
        self.steps = 0
        self.env_return = 0.0

    def step(self, reward, info, names: List[str], frame) -> None:
        self.steps += 1
        self.env_return += float(reward)
        for e in names:
            ev = {"t": self.steps, "event": e}
            if self.video is not None:
                ev["time_s"] = round(self.steps / self.video.fps, 6)
            self.events.append(ev)
        if self.infos is not None:
            self.infos.append(dict(info))
        if self.video is not None:
            self.video.add(frame)

    def record(self, terminated: bool, truncated: bool, policy: str, source: str,
               score_fn: Optional[ScoreFn]) -> dict:
        word = [e["event"] for e in self.events]
        rec = {"events": self.events, "word": word, "steps": self.steps}
        if self.video is not None:
            self.video.close()
            rec["video"] = self.rel_video
            rec["fps"] = self.video.fps
        rec["env"] = self.meta
        rec["terminated"] = bool(terminated)
        rec["truncated"] = bool(truncated)
        rec["env_return"] = self.env_return
        rec["policy"] = policy
        rec["source"] = source
        if score_fn is not None:
            rec["hidden"] = _hidden(score_fn, word, self.infos, self.env_return, self.rid)
        return rec


class RecordRollouts(gymnasium.Wrapper, RecordConstructorArgs):
    """Records the episodes of ``env`` as rollouts while anything steps it (a trainer, a script).

    Writes ``out_dir/rollouts.jsonl`` (``tp2p-rollout/2``) and, with ``video=True``, one video per
    rollout in ``out_dir/videos/`` (``env`` must be made with ``render_mode="rgb_array"``; frame
    ``i`` is ``env.render()`` after ``i`` steps). ``label_fn(obs, action, next_obs, info)`` gives
    the step's event (a name, a list of names, or ``None``); its ``reset(obs, info)``, if any, is
    called at each recorded reset. Give the recorder its own labeler: a stateful labeler shared
    with a :class:`~tp2p.gym.TaskMonitor` inside would be called twice per step (outside a
    ``TaskMonitor``, ``label_fn=lambda o, a, n, info: info["wfa_event"]`` reuses its events).

    ``score_fn(word, infos, env_return)`` sets ``hidden.return`` (a number, or a dict with
    ``"return"``; the simulated ground truth). ``episode_trigger(i)`` picks which episodes
    (counted from 0) are recorded (default: all). An episode cut short by a reset is written with
    ``terminated`` and ``truncated`` both false; :meth:`close` writes the open one the same way.
    ``fps`` defaults to ``env.metadata["render_fps"]`` (else 30).
    """

    def __init__(
        self,
        env: gymnasium.Env,
        out_dir: Union[str, Path],
        label_fn: LabelFn,
        *,
        video: bool = True,
        score_fn: Optional[ScoreFn] = None,
        fps: Optional[float] = None,
        episode_trigger: Optional[Callable[[int], bool]] = None,
        policy: str = "unknown",
        source: str = "tp2p.record",
        if_exists: str = "error",
    ):
        RecordConstructorArgs.__init__(
            self, out_dir=out_dir, label_fn=label_fn, video=video, score_fn=score_fn, fps=fps,
            episode_trigger=episode_trigger, policy=policy, source=source, if_exists=if_exists,
        )
        gymnasium.Wrapper.__init__(self, env)
        if not callable(label_fn):
            raise TypeError("label_fn: expected a callable label_fn(obs, action, next_obs, info)")
        if if_exists not in IF_EXISTS:
            raise ValueError(f"if_exists = {if_exists!r}: expected one of {', '.join(IF_EXISTS)}")
        self.video = bool(video)
        if self.video:
            require_av()
            if env.render_mode != "rgb_array":
                raise ValueError(
                    f"video=True needs an environment made with render_mode='rgb_array' "
                    f"(this one has {env.render_mode!r}); or pass video=False"
                )
        fps = (env.metadata.get("render_fps") or 30) if fps is None else fps
        if not (isinstance(fps, (int, float)) and fps > 0 and math.isfinite(fps)):
            raise ValueError(f"fps = {fps!r}: expected a number > 0")
        self.fps = float(fps)
        self.out_dir = Path(out_dir)
        self.label_fn, self.score_fn = label_fn, score_fn
        self.episode_trigger = episode_trigger
        self.policy_name, self.source = policy, source
        self.file = RolloutsFile(self.out_dir / ROLLOUTS, if_exists)
        if self.video:
            (self.out_dir / VIDEOS).mkdir(exist_ok=True)
        self.episode_index = -1
        self._ep: Optional[_Episode] = None
        self._last_obs = None

    @property
    def path(self) -> Path:
        """The rollouts file."""
        return self.file.path

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        self._finish(False, False)
        obs, info = self.env.reset(seed=seed, options=options)
        self.episode_index += 1
        if self.episode_trigger is None or self.episode_trigger(self.episode_index):
            self._start(obs, info, seed)
        return obs, info

    def _start(self, obs, info, seed: Optional[int]) -> None:
        rid = self.file.next_id
        writer, rel = None, None
        if self.video:
            rel = f"{VIDEOS}/{rid:06d}.mp4"
            writer = VideoWriter(self.out_dir / rel, self.fps)
        self._ep = _Episode(rid, _env_metadata(self.env, seed), writer, rel, self.score_fn is not None)
        try:
            _call_reset(self.label_fn, obs, info)
            if writer is not None:
                writer.add(self.env.render())
        except BaseException:
            self._abort()
            raise
        self._last_obs = obs

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        ep = self._ep
        if ep is not None:
            try:
                names = _names(self.label_fn(self._last_obs, action, obs, info), ep.rid, ep.steps + 1)
                ep.step(reward, info, names, self.env.render() if ep.video is not None else None)
            except BaseException:
                self._abort()
                raise
            self._last_obs = obs
            if terminated or truncated:
                self._finish(bool(terminated), bool(truncated))
        return obs, reward, terminated, truncated, info

    def _finish(self, terminated: bool, truncated: bool) -> Optional[int]:
        """Writes the open rollout (video first, then its line); returns its id."""
        ep, self._ep = self._ep, None
        if ep is None:
            return None
        try:
            rec = ep.record(terminated, truncated, self.policy_name, self.source, self.score_fn)
        except BaseException:
            if ep.video is not None:
                ep.video.abort()
            raise
        return self.file.append(rec)

    def _abort(self) -> None:
        ep, self._ep = self._ep, None
        if ep is not None and ep.video is not None:
            ep.video.abort()

    def stop_recording(self) -> None:
        """Writes the open rollout (if it took a step) and closes the file; the env stays open."""
        if self._ep is not None and self._ep.steps == 0:
            self._abort()
        self._finish(False, False)
        self.file.close()

    def close(self):
        self.stop_recording()
        super().close()


def record_rollouts(
    env: gymnasium.Env,
    out_dir: Union[str, Path],
    *,
    label_fn: LabelFn,
    episodes: int,
    policy: Optional[Callable[[Any, dict], Any]] = None,
    seed: int = 0,
    video: bool = True,
    score_fn: Optional[ScoreFn] = None,
    fps: Optional[float] = None,
    max_steps: Optional[int] = None,
    progress: Optional[bool] = None,
    if_exists: str = "error",
) -> Path:
    """Runs ``episodes`` episodes of ``env`` and records them; returns ``out_dir/rollouts.jsonl``.

    Episode ``i`` starts with ``env.reset(seed=seed + i)``. ``policy(obs, info) -> action``
    chooses the actions (``None``: ``env.action_space`` sampled from a copy seeded with ``seed``),
    and ``policy.reset(obs, info)`` is called at each episode start when it exists, as is
    ``label_fn.reset``. An episode ends when the environment terminates or truncates it, after
    ``max_steps`` steps, or when the policy returns :data:`STOP` (then ``truncated`` is true). ``progress`` shows a bar on stderr (tqdm if
    installed; default: when stderr is a terminal). The rest is :class:`RecordRollouts`.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0:
        raise ValueError(f"episodes = {episodes!r}: expected an integer >= 0")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed = {seed!r}: expected an integer >= 0")
    if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
        raise ValueError(f"max_steps = {max_steps!r}: expected an integer >= 1 or None")
    rec = RecordRollouts(
        env, out_dir, label_fn, video=video, score_fn=score_fn, fps=fps,
        policy=_policy_name(policy), if_exists=if_exists,
    )
    space = None
    if policy is None:
        space = copy.deepcopy(env.action_space)
        space.seed(seed)
    bar = Progress(episodes, "recording", progress)
    try:
        for i in range(episodes):
            steps = _episode(rec, policy, space, seed + i, max_steps)
            bar.update(steps)
    finally:
        bar.close()
        rec.stop_recording()
    return rec.path


def _episode(rec: RecordRollouts, policy, space, seed: int, max_steps: Optional[int]) -> int:
    obs, info = rec.reset(seed=seed)
    if policy is not None:
        _call_reset(policy, obs, info)
    steps = 0
    while True:
        action = space.sample() if policy is None else policy(obs, info)
        if action is STOP:
            rec._finish(False, True)
            return steps
        obs, _, terminated, truncated, info = rec.step(action)
        steps += 1
        if terminated or truncated:
            return steps
        if max_steps is not None and steps >= max_steps:
            rec._finish(False, True)
            return steps
