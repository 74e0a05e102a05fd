"""Speed of tp2p's Python bindings against Python Minigrid 3.2, one run, ratios printed.

    python python/bench/speed.py           # needs minigrid (pip install -r python/requirements-test.txt)

Random actions, episodes reset when they end. Minigrid is the project's reference of the
warehouse (host/warehouse/tests/minigrid/warehouse_minigrid.py), stepped as a raw instance, like ours.
Each of our rows is measured right after a Minigrid run, --repeat times; the table shows medians
of the rates and of the paired ratios (the machine is shared). Targets (issue 13): WarehouseEnv.step >= 50x Minigrid's steps/s, the vector env >= 500x,
Monitor.step from Python <= 1 us.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import time
from pathlib import Path

import numpy as np

import tp2p
from tp2p.gym import TaskMonitor, WarehouseEnv, WarehouseVectorEnv, warehouse_task

REFERENCE = Path(__file__).resolve().parents[2] / "host" / "warehouse" / "tests" / "minigrid" / "warehouse_minigrid.py"


def steps_per_s(env, n: int, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    acts = [int(a) for a in rng.integers(0, 6, n)]
    env.reset(seed=seed)
    step, reset = env.step, env.reset
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = step(a)
        if term or trunc:
            reset()
    return n / (time.perf_counter() - t0)


def vector_steps_per_s(num_envs: int, steps: int, task=None, threads: int = 1) -> float:
    v = WarehouseVectorEnv(num_envs, task=task, num_threads=threads)
    v.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 6, size=(steps, num_envs), dtype=np.int64)
    t0 = time.perf_counter()
    for a in acts:
        v.step(a)
    return num_envs * steps / (time.perf_counter() - t0)


def monitor_ns(n: int, by_name: bool) -> float:
    task = warehouse_task()
    m = task.monitor()
    rng = np.random.default_rng(0)
    ids = rng.integers(0, len(task.vocabulary), n)
    events = [task.vocabulary[i] for i in ids] if by_name else [int(i) for i in ids]
    step = m.step
    t0 = time.perf_counter()
    for e in events:
        step(e)
    return (time.perf_counter() - t0) / n * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minigrid-steps", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=300_000)
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=3, help="pairs of runs per row")
    args = ap.parse_args()

    spec = importlib.util.spec_from_file_location("warehouse_minigrid", REFERENCE)
    ref = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ref)
    minigrid = ref.WarehouseEnv()
    mg_rates = []

    def paired(f, *a):
        """Median over `repeat` pairs (Minigrid, then ours right after) of rate and ratio: the
        machine is shared, and the two runs of a pair see about the same load."""
        rates, ratios = [], []
        for _ in range(args.repeat):
            mg = steps_per_s(minigrid, args.minigrid_steps)
            mg_rates.append(mg)
            rates.append(f(*a))
            ratios.append(rates[-1] / mg)
        return statistics.median(rates), statistics.median(ratios)

    vec_steps = max(1, args.steps // args.num_envs) * 4
    rows = [
        ("tp2p WarehouseEnv.step", paired(steps_per_s, WarehouseEnv(), args.steps), 50),
        ("tp2p TaskMonitor(WarehouseEnv).step", paired(steps_per_s, TaskMonitor(WarehouseEnv(), warehouse_task()), args.steps // 3), None),
        (f"tp2p WarehouseVectorEnv ({args.num_envs} envs)", paired(vector_steps_per_s, args.num_envs, vec_steps), 500),
        (f"tp2p WarehouseVectorEnv + monitors ({args.num_envs} envs)", paired(vector_steps_per_s, args.num_envs, vec_steps, warehouse_task()), 500),
        (f"tp2p WarehouseVectorEnv ({args.num_envs} envs, 2 threads)", paired(vector_steps_per_s, args.num_envs, vec_steps, None, 2), 500),
    ]
    m_id = min(monitor_ns(1_000_000, False) for _ in range(args.repeat))
    m_name = min(monitor_ns(1_000_000, True) for _ in range(args.repeat))

    print(f"tp2p {tp2p.__version__}; random actions, episodes reset when they end; medians of {args.repeat} pairs")
    print(f"{'Minigrid 3.2 reference warehouse (Python)':<52} {statistics.median(mg_rates):>12,.0f} steps/s  (all pairs: {min(mg_rates):,.0f}..{max(mg_rates):,.0f})")
    for name, (sps, ratio), target in rows:
        goal = "" if target is None else f"  (target >= {target}x: {'met' if ratio >= target else 'MISSED'})"
        print(f"{name:<52} {sps:>12,.0f} steps/s  {ratio:>7,.1f}x Minigrid{goal}")
    for name, ns in (("Monitor.step(id)", m_id), ("Monitor.step(name)", m_name)):
        verdict = "met" if ns <= 1000 else "MISSED"
        print(f"{'tp2p ' + name + ' from Python (best)':<52} {ns:>12,.0f} ns/step  (target <= 1000 ns: {verdict})")


if __name__ == "__main__":
    main()
