"""tp2p.learn.train's frames per second on MiniGrid-DoorKey-8x8-v0 against the bare Minigrid
environment stepped from Python, measured in one run (target: >= 0.8x).

Usage: python python/bench/learn_speed.py [--frames N] [--pairs P] [--num-envs E]

Each pair runs the floor (4 environments stepped in turn with uniformly random actions, reset
when an episode ends: what any Python learner pays for the environment alone) and then
tp2p.learn.train (wfa-paper, sigma_max = pickup_key open_door reach_goal, with the labeler of
python/tests/test_learn.py) right after, so both see about the same load; the ratio is per pair.
The train figure is its `frames_per_s` (training only: environment, labeler, flattening, the
callback, PPO's forward passes and updates; the evaluation is excluded).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import gymnasium
import minigrid  # noqa: F401  (registers the environments)
import numpy as np

import tp2p
import tp2p.learn

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from test_learn import DoorKeyLabeler  # noqa: E402

ENV = "MiniGrid-DoorKey-8x8-v0"


def bare(frames: int, num_envs: int) -> float:
    envs = [gymnasium.make(ENV) for _ in range(num_envs)]
    rng = np.random.default_rng(0)
    actions = rng.integers(0, envs[0].action_space.n, size=frames).tolist()
    for i, e in enumerate(envs):
        e.reset(seed=i)
    t0 = time.perf_counter()
    for t in range(0, frames, num_envs):
        for i, e in enumerate(envs):
            _, _, te, tr, _ = e.step(actions[t + i] if t + i < frames else 0)
            if te or tr:
                e.reset()
    return frames / (time.perf_counter() - t0)


def learn(frames: int, num_envs: int) -> float:
    task = tp2p.TaskFile.compile(["pickup_key", "open_door", "reach_goal"], events=["drop_key", "close_door"])
    r = tp2p.learn.train(
        lambda: gymnasium.make(ENV), task=task, make_labeler=DoorKeyLabeler, frames=frames, num_envs=num_envs, eval_episodes=1
    )
    return r["frames_per_s"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=40_960)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--num-envs", type=int, default=4)
    a = ap.parse_args()
    rows = []
    for p in range(a.pairs):
        f, t = bare(a.frames, a.num_envs), learn(a.frames, a.num_envs)
        rows.append((f, t, t / f))
        print(f"pair {p + 1}: bare Minigrid {f:,.0f} steps/s, tp2p.learn.train {t:,.0f} frames/s, ratio {t / f:.2f}")
    rows.sort(key=lambda r: r[2])
    f, t, ratio = rows[len(rows) // 2]
    print(f"median pair: bare {f:,.0f} steps/s, train {t:,.0f} frames/s, ratio {ratio:.2f} (target >= 0.8)")


if __name__ == "__main__":
    main()
