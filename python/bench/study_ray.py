"""tp2p.study's throughput on a local Ray instance with 1 and 2 workers against the same jobs
run one after another in this process (the single-worker baseline), measured in one run
(targets: >= 0.8*N x with N workers; <= 5 s fixed overhead). The ratios are printed against
both the in-process loop and the 1-worker Ray study.

Usage: python python/bench/study_ray.py [--frames N] [--jobs J] [--rounds R]

The study is `--jobs` runs of wfa-paper (seeds 0..J) on the warehouse, `--frames` each.
Throughput is total frames / wall-clock seconds from submitting the first job to the files
written. The fixed overhead is Ray's alone: starting the local instance (`ray.init`) plus a
512-frame job on 1 worker, minus the same job in process (task submission, worker start-up,
pickling, gathering). Each measurement runs in a fresh process, so each instance's start-up is
timed; the configurations are interleaved per round and the ratios are taken per round.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

_CHILD = r"""
import json, os, sys, tempfile, time
os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
import tp2p.study
workers, frames, jobs = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
kw = dict(arms=["wfa-paper"], seeds=jobs, frames=frames, eval_layouts=20)
init_s = 0.0
if workers:
    import ray
    t0 = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    init_s = time.perf_counter() - t0
# The plan's task (the simulated pipeline) is built before the clock starts in every configuration.
task = tp2p.study.plan(arms=["wfa-paper"], seeds=1, frames=1).task()
with tempfile.TemporaryDirectory() as out:
    t0 = time.perf_counter()
    res = tp2p.study.run(out, ray="local" if workers else None, task=task, **kw)
    wall = time.perf_counter() - t0
    runs = json.load(open(res.json))["runs"]
print(json.dumps({"init_s": init_s, "wall_s": wall, "frames": sum(r["frames"] for r in runs)}))
"""


def measure(workers: int, frames: int, jobs: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(workers), str(frames), str(jobs)],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=100_000)
    p.add_argument("--jobs", type=int, default=4)
    p.add_argument("--rounds", type=int, default=2, help="interleaved repetitions (medians reported)")
    a = p.parse_args()
    names = ["in process (baseline)", "Ray, 1 worker", "Ray, 2 workers"]
    runs: dict = {n: [] for n in names}
    ratios: dict = {n: [] for n in names}
    overheads = []
    for _ in range(a.rounds):
        # One round: every configuration right after the other, so they see about the same load.
        ms = [measure(w, a.frames, a.jobs) for w in (0, 1, 2)]
        fps0 = ms[0]["frames"] / ms[0]["wall_s"]
        for n, m in zip(names, ms):
            runs[n].append(m)
            ratios[n].append(m["frames"] / m["wall_s"] / fps0)
        # Fixed costs alone: one 512-frame job on a fresh 1-worker instance against in process.
        tiny_ray, tiny_here = measure(1, 512, 1), measure(0, 512, 1)
        overheads.append((tiny_ray["init_s"], tiny_ray["wall_s"] - tiny_here["wall_s"]))
    print(f"{a.jobs} jobs x {a.frames} frames (wfa-paper, warehouse), {a.rounds} rounds; cores: {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print("| configuration | ray.init s | study wall s | frames/s | x baseline (per round) | x 1 Ray worker (per round) | target |")
    print("|---|---|---|---|---|---|---|")
    for i, n in enumerate(names):
        m = runs[n]
        fps = statistics.median(x["frames"] / x["wall_s"] for x in m)
        per = ", ".join(f"{r:.2f}x" for r in ratios[n])
        per1 = ", ".join(f"{r / r1:.2f}x" for r, r1 in zip(ratios[n], ratios[names[1]])) if i else ""
        target = "" if i == 0 else f">= {0.8 * i:.1f}x"
        print(f"| {n} | {statistics.median(x['init_s'] for x in m):.1f} | "
              f"{statistics.median(x['wall_s'] for x in m):.1f} | {fps:,.0f} | {per} | {per1} | {target} |")
    per = ", ".join(f"{i + r:.1f} (ray.init {i:.1f} + {r:.1f})" for i, r in overheads)
    print(f"fixed overhead (ray.init + a 512-frame job on 1 worker - the same job in process): {per} s (target <= 5 s)")


if __name__ == "__main__":
    main()
