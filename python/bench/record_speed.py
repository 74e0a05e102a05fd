"""Recorder speed: rollouts of 200 steps per minute, videos included (issue 17 target: >= 100).

    python python/bench/record_speed.py [--rollouts 30] [--repeat 3]   # needs minigrid and av

Records MiniGrid-DoorKey-8x8-v0 (256×256 frames, max_steps=200, uniformly random actions, so
every rollout is 200 steps) with tp2p.record.record_rollouts, --repeat times, and prints each
rate, the median and the split of one rollout's time: stepping the bare environment, its
env.render() calls, and the encoder, each measured alone right after. The machine is shared:
the load average is printed beside each run.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium
import minigrid  # noqa: F401  (registers the environments)
import numpy as np

import tp2p.record
from tp2p.record._video import VideoWriter

ENV = "MiniGrid-DoorKey-8x8-v0"
STEPS = 200


def make():
    return gymnasium.make(ENV, render_mode="rgb_array", max_steps=STEPS)


def doorkey_labeler(obs, action, next_obs, info):
    return None


def record_rate(n: int, out: Path, video: bool):
    """(rollouts per minute of wall time, of this process's CPU time)."""
    shutil.rmtree(out, ignore_errors=True)
    c0 = time.process_time()
    t0 = time.perf_counter()
    p = tp2p.record.record_rollouts(make(), out, label_fn=doorkey_labeler, episodes=n, seed=0,
                                    video=video, progress=False)
    dt = time.perf_counter() - t0
    cpu = time.process_time() - c0
    rows = p.read_text().splitlines()
    assert len(rows) == n and all('"steps": 200' in r for r in rows), "every rollout must be 200 steps"
    return n / dt * 60, n / cpu * 60


def split(n: int, out: Path) -> dict:
    """CPU seconds per rollout spent stepping, rendering and encoding, each alone."""
    env = make()
    rng = np.random.default_rng(0)
    acts = rng.integers(0, env.action_space.n, size=(n, STEPS))
    t0 = time.process_time()
    for i in range(n):
        env.reset(seed=i)
        for a in acts[i]:
            env.step(int(a))
    t_step = (time.process_time() - t0) / n
    frames = []
    t0 = time.process_time()
    for i in range(n):
        env.reset(seed=i)
        f = [env.render()]
        for a in acts[i]:
            env.step(int(a))
            f.append(env.render())
        frames.append(f)
    t_render = (time.process_time() - t0) / n - t_step
    t0 = time.process_time()
    for i, f in enumerate(frames):
        w = VideoWriter(out / f"{i}.mp4", 10)
        for x in f:
            w.add(x)
        w.close()
    t_encode = (time.process_time() - t0) / n
    return {"step": t_step, "render": t_render, "encode": t_encode}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="tp2p-record-bench-"))
    try:
        rates, cpu_rates = [], []
        for r in range(a.repeat):
            load = os.getloadavg()[0]
            rate, cpu_rate = record_rate(a.rollouts, tmp / "run", True)
            rates.append(rate)
            cpu_rates.append(cpu_rate)
            print(f"run {r + 1}: {rate:6.1f} rollouts/min ({a.rollouts} x {STEPS} steps, videos on; load {load:.1f}); "
                  f"per minute of CPU time {cpu_rate:.1f}")
        ev, _ = record_rate(a.rollouts, tmp / "events", False)
        (tmp / "split").mkdir()
        s = split(min(a.rollouts, 10), tmp / "split")
        total = sum(s.values())
        med = statistics.median(rates)
        print(f"median {med:.1f} rollouts/min with videos (target >= 100: {'met' if med >= 100 else 'NOT met'}); "
              f"events only (video=False) {ev:.1f}; per minute of one core's CPU time {statistics.median(cpu_rates):.1f} "
              f"(what one process on an idle core would reach)")
        print("one rollout alone: " + ", ".join(f"{k} {v * 1000:.0f} ms ({v / total:.0%})" for k, v in s.items())
              + f"; sum {total * 1000:.0f} ms = {60 / total:.0f} rollouts/min")
        print(f"load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (the machine is shared)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
