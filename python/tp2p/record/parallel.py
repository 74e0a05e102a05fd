"""Recording on several cores: worker processes run episodes, one process writes the file.

:func:`record_rollouts_parallel` gives exactly the rollouts (lines and videos) that
:func:`tp2p.record.record_rollouts` gives with the same seed, as long as the policy of episode
``i`` depends only on ``seed + i`` (``make_policy(env, seed + i)``; random actions already do).
Each worker makes its own environment and labeler once and records whole episodes, its video
closed and fsynced before it reports; the writer writes the lines in episode order, each flushed
and fsynced, so the file is always a prefix of the serial run's file.
"""

from __future__ import annotations

import copy
import multiprocessing as mp
import sys
import traceback
from pathlib import Path
from typing import Any, Callable, Optional, Union

from tp2p.record import ROLLOUTS, RecordRollouts, _episode, _policy_name
from tp2p.record._file import RolloutsFile
from tp2p.record._progress import Progress


class _Sink:
    """Stands in for the rollouts file inside a worker: hands each rollout to the writer."""

    def __init__(self, results, path: Path):
        self.results, self.path, self.next_id = results, path, 0

    def append(self, record: dict) -> int:
        self.results.put(("ok", self.next_id, record))
        return self.next_id

    def close(self) -> None:
        pass


def _worker(conf: dict, tasks, results) -> None:
    try:
        env = conf["make_env"]()
        sink = _Sink(results, Path(conf["out_dir"]) / ROLLOUTS)
        rec = RecordRollouts(env, conf["out_dir"], conf["make_labeler"](env), video=conf["video"],
                             score_fn=conf["score_fn"], fps=conf["fps"], policy=conf["policy_name"], _sink=sink)
        space = copy.deepcopy(env.action_space)
        while (i := tasks.get()) is not None:
            sink.next_id = conf["first_id"] + i
            seed = conf["seed"] + i
            policy = None if conf["make_policy"] is None else conf["make_policy"](env, seed)
            space.seed(seed)
            _episode(rec, policy, space, seed, conf["max_steps"])
        env.close()
    except BaseException:  # noqa: BLE001  (reported to the writer, which raises it)
        results.put(("error", None, traceback.format_exc()))


def record_rollouts_parallel(
    make_env: Callable[[], Any],
    out_dir: Union[str, Path],
    *,
    make_labeler: Callable[[Any], Any],
    episodes: int,
    make_policy: Optional[Callable[[Any, int], Any]] = None,
    workers: int = 2,
    seed: int = 0,
    video: bool = True,
    score_fn=None,
    fps: Optional[float] = None,
    max_steps: Optional[int] = None,
    progress: Optional[bool] = None,
    if_exists: str = "error",
) -> Path:
    """:func:`~tp2p.record.record_rollouts` on ``workers`` processes; returns the rollouts file.

    ``make_env()`` makes a worker's environment (``render_mode="rgb_array"`` for videos),
    ``make_labeler(env)`` its labeling function, ``make_policy(env, seed)`` the policy of the
    episode with that seed (``None``: seeded random actions). The factories and ``score_fn`` must
    be picklable where processes are spawned rather than forked (module-level functions).
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers = {workers!r}: expected an integer >= 1")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0:
        raise ValueError(f"episodes = {episodes!r}: expected an integer >= 0")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed = {seed!r}: expected an integer >= 0")
    out_dir = Path(out_dir)
    file = RolloutsFile(out_dir / ROLLOUTS, if_exists)
    policy_name = _policy_name(make_policy)
    conf = dict(make_env=make_env, make_labeler=make_labeler, make_policy=make_policy, out_dir=str(out_dir),
                video=video, score_fn=score_fn, fps=fps, max_steps=max_steps, seed=seed,
                first_id=file.next_id, policy_name=policy_name)
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    tasks, results = ctx.Queue(), ctx.Queue()
    for i in range(episodes):
        tasks.put(i)
    n = min(workers, max(episodes, 1))
    for _ in range(n):
        tasks.put(None)
    procs = [ctx.Process(target=_worker, args=(conf, tasks, results), daemon=True) for _ in range(n)]
    for p in procs:
        p.start()
    bar = Progress(episodes, f"recording ({n} workers)", progress)
    try:
        _write_in_order(file, results, episodes, bar, procs)
    finally:
        bar.close()
        file.close()
        for p in procs:
            if p.is_alive():
                p.terminate()
            p.join()
    return file.path


def _write_in_order(file: RolloutsFile, results, episodes: int, bar: Progress, procs) -> None:
    pending = {}
    first = file.next_id
    while file.next_id < first + episodes:
        try:
            kind, rid, payload = results.get(timeout=5)
        except Exception:  # noqa: BLE001  (queue.Empty: check that the workers are alive)
            if not any(p.is_alive() for p in procs):
                raise RuntimeError("tp2p.record: every worker exited before the recording was complete") from None
            continue
        if kind == "error":
            raise RuntimeError(f"tp2p.record: a worker failed:\n{payload}")
        pending[rid] = payload
        while file.next_id in pending:
            rec = pending.pop(file.next_id)
            file.append(rec)
            bar.update(rec.get("steps", 0))
