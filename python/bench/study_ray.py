"""tp2p.study's throughput on a local Ray instance with 1 and 2 workers against the same jobs
run one after another in this process (the single-worker baseline), measured in one run
(targets: >= 0.8*N x the baseline with N workers; <= 5 s fixed overhead).

Usage: python python/bench/study_ray.py [--frames N] [--jobs J]

The study is `--jobs` runs of wfa-paper (seeds 0..J) on the warehouse, `--frames` each.
Throughput is total frames / wall-clock seconds from submitting the first job to the files
written. The fixed overhead is Ray's: starting the local instance (`ray.init`) plus the study
on 1 worker minus the baseline (task submission, worker start-up, pickling, gathering).
Each configuration runs in a fresh process so that its instance's start-up is timed too.
"""

from __future__ import annotations

import argparse
import json
import os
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
    a = p.parse_args()
    base = measure(0, a.frames, a.jobs)
    rows = [("in process (baseline)", base)]
    for n in (1, 2):
        rows.append((f"Ray, {n} worker{'s' if n > 1 else ''}", measure(n, a.frames, a.jobs)))
    fps0 = base["frames"] / base["wall_s"]
    print(f"{a.jobs} jobs x {a.frames} frames (wfa-paper, warehouse); cores: {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print("| configuration | ray.init s | study wall s | frames/s | x baseline | target |")
    print("|---|---|---|---|---|---|")
    for i, (name, m) in enumerate(rows):
        fps = m["frames"] / m["wall_s"]
        target = "" if i == 0 else f">= {0.8 * i:.1f}x"
        print(f"| {name} | {m['init_s']:.1f} | {m['wall_s']:.1f} | {fps:,.0f} | {fps / fps0:.2f}x | {target} |")
    one = rows[1][1]
    overhead = one["init_s"] + one["wall_s"] - base["wall_s"]
    print(f"fixed overhead (ray.init + 1-worker study - baseline): {overhead:.1f} s (target <= 5 s)")


if __name__ == "__main__":
    main()
