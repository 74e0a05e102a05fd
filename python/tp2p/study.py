"""``tp2p study`` as Ray tasks: one task per (arm, seed), the same files, the same numbers.

:func:`run` cuts the study into its jobs (``StudyPlan.jobs()``, arm-major) and runs each as a
Ray task named ``tp2p-train`` (a busy worker's process title is ``ray::tp2p-train``). Each task
runs the Rust learner in its worker with the GIL released, and returns the run's report as a
``RunResult`` (a Rust value, pickled bit for bit). The driver gathers them and writes
``study.csv``, ``study.json``, ``study.svg`` and the table with the same Rust code as
``tp2p study`` (``tp2p_learn::study``), so a seeded study on Ray equals ``tp2p study`` with the
same flags, field for field, except the timings (``wall_s``, ``frames_per_s``) and
``spec.threads`` (here: the cluster's CPUs).

A worker that dies (a node lost, ``kill -9``) costs a retry of its task (``max_retries``), not
the study: a run is a pure function of (plan, arm, seed), so the retry returns the same result.

The warehouse (``tp2p study``'s environment) is the default. ``make_env`` and ``make_labeler``
train on any Gymnasium environment instead, as :func:`tp2p.learn.train` does; Ray pickles them
with cloudpickle, so lambdas and closures work, and each worker builds its own environments.

From the shell (``pip install "./python[ray]"``)::

    python -m tp2p.study --ray local --arms plain,wfa-paper --seeds 2 --frames 40000 --out out
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import sys
import time
import warnings
from typing import Any, Callable, List, Optional, Sequence, Union

from tp2p._tp2p import RunResult, StudyPlan, StudyResult, TaskFile, learning_task, write_study

__all__ = ["DEFAULT_ARMS", "TASK_NAME", "RayMissing", "plan", "run", "start_local"]

#: ``tp2p study``'s default arms.
DEFAULT_ARMS = ("plain", "wfa-paper", "wfa-potential")
#: The Ray task's name (a worker's process title is ``ray::tp2p-train`` while it trains).
TASK_NAME = "tp2p-train"

_EXTRA = 'tp2p.study needs Ray: install the package extra `ray` (pip install "tp2p[ray]", from source: pip install "./python[ray]")'


class RayMissing(ImportError):
    """Ray is not installed; the message says which extra to install."""


#: Read by Ray when it is imported (its ``ray_constants``): ``0`` is the single-node mode Ray uses on
#: macOS and Windows, where the GCS, the raylet and the workers listen on and advertise 127.0.0.1
#: (without it, Linux Ray 2.61 turns ``_node_ip_address="127.0.0.1"`` into the host's address and
#: listens on all interfaces). Such an instance refuses other nodes, which a local one has none of.
#: Ray's usage statistics would go online: off.
_LOOPBACK_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_USAGE_STATS_ENABLED": "0"}


def _loopback(address: str) -> bool:
    """Whether ``address`` is ``"local"`` or names this host's loopback (``127.0.0.1:6379``): a
    driver joining an instance on loopback must be in the same mode, or it looks for the instance
    at the host's address and waits for it."""
    if address == "local":
        return True
    host = address.split("://")[-1].rsplit(":", 1)[0].strip("[]")
    try:
        return host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _ray(loopback: bool = False):
    """Imports Ray; for an instance on loopback, first sets :data:`_LOOPBACK_ENV` (unless the
    caller set them)."""
    if loopback:
        for k, v in _LOOPBACK_ENV.items():
            os.environ.setdefault(k, v)
    try:
        import ray
    except ImportError as e:
        raise RayMissing(_EXTRA) from e
    return ray


def plan(
    *,
    arms: Sequence[str] = DEFAULT_ARMS,
    seeds: int = 3,
    frames: int = 1_000_000,
    task: Union[TaskFile, bytes, str, os.PathLike, None] = None,
    pipeline_seed: int = 0,
    vocab: str = "rooms",
    slip: Optional[float] = 0.0,
    learner: str = "ppo",
    r_p: Optional[float] = None,
    r_c: Optional[float] = None,
    potential_scale: Optional[float] = None,
    eval_layouts: int = 100,
    unknown: str = "off-task",
    threads: int = 1,
) -> StudyPlan:
    """The study ``tp2p study`` runs with the same flags (``task``: ``--wfa``; ``None``: the
    simulated pipeline's sigma_max for ``pipeline_seed`` and ``vocab``). ``slip=None``: Python
    environments (:func:`run`'s ``make_env``). Shaping constants default to ``tp2p study``'s."""
    if task is None:
        task = learning_task(pipeline_seed=pipeline_seed, vocab=vocab)
    elif not isinstance(task, TaskFile):
        task = TaskFile.load(task)
    shaping = {
        k: float(v) for k, v in (("r_p", r_p), ("r_c", r_c), ("potential_scale", potential_scale)) if v is not None
    }
    return StudyPlan(
        task,
        arms=list(arms),
        seeds=seeds,
        frames=frames,
        threads=threads,
        slip=slip,
        learner=learner,
        eval_layouts=eval_layouts,
        unknown=unknown,
        **shaping,
    )


def _job(
    study: StudyPlan,
    arm: str,
    seed: int,
    make_env: Optional[Callable[[], Any]],
    make_labeler: Optional[Callable[[Any], Any]],
    num_envs: int,
) -> RunResult:
    """One (arm, seed) of ``study``: what a Ray task runs (and the in-process loop)."""
    if make_env is None:
        return study.run_warehouse_job(arm, seed)
    from tp2p.learn import _make_batch

    batch, n_actions = _make_batch(make_env, make_labeler, num_envs)
    try:
        return study.run_python_job(
            batch.step,
            batch.reset,
            arm=arm,
            seed=seed,
            num_envs=num_envs,
            obs_len=batch.flat.size,
            n_actions=n_actions,
        )
    finally:
        batch.close()


def start_local(num_cpus: Optional[int] = None):
    """Starts the local Ray instance ``--ray local`` starts (``num_cpus`` CPUs, default all) and
    returns the ``ray`` module; an instance this process already joined is used as it is.

    The instance listens on 127.0.0.1 only, has no dashboard, sends no usage statistics and
    forwards no worker output. Loopback needs :data:`_LOOPBACK_ENV` set before Ray is imported:
    this function sets it, so a process that imports ``ray`` before must set it itself (otherwise
    this warns)."""
    ray_mod = _ray(loopback=True)
    if ray_mod.is_initialized():
        return ray_mod
    # "local": a new instance even when RAY_ADDRESS or a `ray start` on this host names another.
    ray_mod.init(
        address="local",
        num_cpus=num_cpus,
        include_dashboard=False,
        _node_ip_address="127.0.0.1",
        log_to_driver=False,
    )
    if ray_mod.util.get_node_ip_address() != "127.0.0.1":
        warnings.warn(
            "the local Ray instance listens on all interfaces: ray was imported before "
            "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 was set (set it before importing ray)",
            stacklevel=2,
        )
    return ray_mod


def _connect(address: str, num_cpus: Optional[int]):
    """Joins the cluster at ``address``, or starts a local instance for ``"local"``
    (:func:`start_local`); an instance this process already joined is used as it is."""
    if address == "local":
        return start_local(num_cpus)
    ray_mod = _ray(loopback=_loopback(address))
    if not ray_mod.is_initialized():
        ray_mod.init(address=address, log_to_driver=False)
    return ray_mod


def _gather_ray(
    ray_mod, study: StudyPlan, env: tuple, max_retries: int, on_done: Callable[[RunResult], None]
) -> List[RunResult]:
    task = ray_mod.remote(num_cpus=1, max_retries=max_retries)(_job)
    study_ref = ray_mod.put(study)
    pending = [task.options(name=TASK_NAME).remote(study_ref, arm, seed, *env) for arm, seed in study.jobs()]
    results = []
    while pending:
        done, pending = ray_mod.wait(pending, num_returns=1)
        for r in ray_mod.get(done):
            results.append(r)
            on_done(r)
    return results


def run(
    out: Union[str, os.PathLike],
    *,
    ray: Optional[str] = "local",
    arms: Sequence[str] = DEFAULT_ARMS,
    seeds: int = 3,
    frames: int = 1_000_000,
    task: Union[TaskFile, bytes, str, os.PathLike, None] = None,
    make_env: Optional[Callable[[], Any]] = None,
    make_labeler: Optional[Callable[[Any], Any]] = None,
    num_envs: int = 4,
    max_retries: int = 3,
    num_cpus: Optional[int] = None,
    on_done: Optional[Callable[[RunResult], None]] = None,
    **settings: Any,
) -> StudyResult:
    """Runs the study on Ray and writes its files into ``out``; returns its table, summary and
    paths.

    ``ray``: ``"local"`` (a new local instance with ``num_cpus`` CPUs on 127.0.0.1 only, see
    :func:`start_local`, or the one this process already joined), a cluster address
    (``"ray://host:10001"``, ``"127.0.0.1:6379"``, ``"auto"``), or ``None`` to run the jobs one
    after another in this process (no Ray needed). ``settings`` are :func:`plan`'s
    (``pipeline_seed``, ``vocab``, ``slip``, ``learner``, ``r_p``, ``r_c``,
    ``potential_scale``, ``eval_layouts``, ``unknown``, ``threads``). With ``make_env`` (and
    ``make_labeler``, as for :func:`tp2p.learn.train`) the runs train on those environments
    (``num_envs`` per run) instead of the warehouse; ``task`` is then required.
    """
    if make_env is not None:
        if task is None or make_labeler is None:
            raise ValueError("make_env needs task and make_labeler (as tp2p.learn.train does)")
        settings["slip"] = None
    env = (make_env, make_labeler, num_envs)
    on_done = on_done or (lambda r: None)
    start = time.perf_counter()
    if ray is None:
        study = plan(arms=arms, seeds=seeds, frames=frames, task=task, **settings)
        results = []
        for arm, seed in study.jobs():
            results.append(_job(study, arm, seed, *env))
            on_done(results[-1])
    else:
        _ray(loopback=_loopback(ray))
        # Bad settings are refused before any Ray instance starts; the plan is then made again
        # (its task kept) with the cluster's CPUs as `threads`.
        study = plan(arms=arms, seeds=seeds, frames=frames, task=task, **settings)
        ray_mod = _connect(ray, num_cpus)
        if "threads" not in settings:
            cpus = max(1, int(ray_mod.cluster_resources().get("CPU", 1)))
            study = plan(arms=arms, seeds=seeds, frames=frames, task=study.task(), threads=cpus, **settings)
        results = _gather_ray(ray_mod, study, env, max_retries, on_done)
    return write_study(study, results, os.fspath(out), time.perf_counter() - start)


def _args(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m tp2p.study",
        description="tp2p study on Ray: one task per (arm, seed); writes study.csv, study.json, study.svg.",
    )
    p.add_argument("--ray", required=True, metavar="ADDRESS|local", help="cluster address, or local")
    p.add_argument("--arms", default=",".join(DEFAULT_ARMS), help="arms, comma-separated")
    p.add_argument("--seeds", type=int, default=3, metavar="N", help="seeds per arm (0..N)")
    p.add_argument("--frames", type=int, default=1_000_000, metavar="N", help="training frames per run")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for study.csv, study.json, study.svg")
    p.add_argument("--wfa", metavar="FILE", help="train on this task file instead of the pipeline's sigma_max")
    p.add_argument("--vocab", default="rooms", choices=("rooms", "objects"))
    p.add_argument("--pipeline-seed", type=int, default=0, metavar="S")
    p.add_argument("--slip", type=float, default=0.0, metavar="P")
    p.add_argument("--r-p", type=float, metavar="R")
    p.add_argument("--r-c", type=float, metavar="R")
    p.add_argument("--potential-scale", type=float, metavar="X")
    p.add_argument("--learner", default="ppo", choices=("ppo", "q", "q-crm"))
    p.add_argument("--eval-layouts", type=int, default=100, metavar="N")
    p.add_argument("--unknown", default="off-task", choices=("off-task", "ignore", "error"))
    p.add_argument("--threads", type=int, metavar="N", help="recorded in study.json (default: the cluster's CPUs)")
    p.add_argument("--num-cpus", type=int, metavar="N", help="CPUs of a local instance (default: all)")
    p.add_argument("--max-retries", type=int, default=3, metavar="N", help="retries of a task whose worker died")
    return p.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> int:
    a = _args(argv)
    try:
        _ray(loopback=_loopback(a.ray))
    except RayMissing as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    settings = {
        "pipeline_seed": a.pipeline_seed,
        "vocab": a.vocab,
        "slip": a.slip,
        "learner": a.learner,
        "r_p": a.r_p,
        "r_c": a.r_c,
        "potential_scale": a.potential_scale,
        "eval_layouts": a.eval_layouts,
        "unknown": a.unknown,
    }
    if a.threads is not None:
        settings["threads"] = a.threads
    arms = [x for x in a.arms.split(",") if x]

    def done(r: RunResult) -> None:
        print(f"{r.arm} seed {r.seed}: {r.frames} frames, success {r.success_rate:.2f}", file=sys.stderr)

    try:
        result = run(
            a.out,
            ray=a.ray,
            arms=arms,
            seeds=a.seeds,
            frames=a.frames,
            task=a.wfa,
            max_retries=a.max_retries,
            num_cpus=a.num_cpus,
            on_done=done,
            **settings,
        )
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except _ray().exceptions.RayError as e:
        # A task that failed after its retries, or a cluster that went away.
        print(f"error: the study failed on Ray: {e}", file=sys.stderr)
        return 1
    print(f"sigma_max = {' '.join(result.sigma_max)}", file=sys.stderr)
    sys.stdout.write(result.table)
    print(f"wrote {result.csv}, {result.json}, {result.svg} ({result.wall_s:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
