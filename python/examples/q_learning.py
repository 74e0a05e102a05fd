"""A NumPy tabular Q-learner that learns the warehouse through TaskMonitor, and fails without it.

    python python/examples/q_learning.py [--episodes 2000] [--seed 0] [--layout-seed 1]

One fixed layout, Minigrid's sparse reward (1 - 0.9 step/max_steps on success, 0 otherwise), the
paper's six actions. The learner's state is what the agent sees (the 7x7 view and its heading),
plus, with the monitor, the WFA state of sigma_max (the product state of the paper's RL branch);
its reward gets Def. 4.7's shaping (+r_p on progress, -r_c off task). Optimistic initial values
explore, epsilon 0.1 until the last 200 episodes, which are greedy. Success is judged by the
environment (the hidden ground truth), never by the monitor.

Three runs: the monitor of a sigma_max that passes through the door learns the task; the plain
environment does not; and the 5-event WAREHOUSE_TASK (no event for passing the door) is a trap:
closing the door from room 1 also completes it, so the learner completes sigma_max, then picks the
box up at the wrong stage, which ends the episode with reward 0.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import tp2p
from tp2p.gym import TaskMonitor, WarehouseEnv, warehouse_task


def learn(env, episodes: int, seed: int, use_wfa: bool, optimism: float):
    rng = np.random.default_rng(seed)
    q: dict = {}
    n_actions = env.action_space.n
    alpha, gamma = 0.5, 0.99

    def key(obs):
        k = (obs["image"].tobytes(), int(obs["direction"]))
        return k + (int(obs["wfa"]),) if use_wfa else k

    def values(k):
        v = q.get(k)
        if v is None:
            # Optimistic values make the learner try every action once per state: the monitor's
            # sigma_max can also be completed without the true task (closing the door from room 1),
            # and only exploration finds that the environment pays for the real one.
            v = q[k] = np.full(n_actions, optimism)
        return v

    successes, steps = [], 0
    for ep in range(episodes):
        eps = 0.1 if ep < episodes - 200 else 0.0  # optimism explores; the last 200 episodes are greedy
        obs, _ = env.reset(seed=seed + ep)
        k = key(obs)
        done, success = False, False
        while not done:
            v = values(k)
            a = int(rng.integers(n_actions)) if rng.random() < eps else int(rng.choice(np.flatnonzero(v == v.max())))
            obs, r, term, trunc, info = env.step(a)
            steps += 1
            k2 = key(obs)
            target = r if term else r + gamma * values(k2).max()
            v[a] += alpha * (target - v[a])
            k, done = k2, term or trunc
            success = success or info.get("env_reward", r) > 0 and term
        successes.append(success)
    return q, np.array(successes), steps


THROUGH_THE_DOOR = ["pickup_key", "open_door", "enter_room2", "close_door", "drop_key", "pickup_box"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--layout-seed", type=int, default=1)
    ap.add_argument("--optimism", type=float, default=1.0, help="initial Q-value")
    ap.add_argument("--r-p", type=float, default=1.0, help="progress bonus")
    ap.add_argument("--r-c", type=float, default=0.1, help="off-task penalty")
    args = ap.parse_args()
    through = tp2p.TaskFile.compile(THROUGH_THE_DOOR, events=list(tp2p.WAREHOUSE_EVENTS))
    runs = [
        ("TaskMonitor, sigma_max with enter_room2", through),
        ("plain env (view only, sparse reward)", None),
        ("TaskMonitor, the 5-event WAREHOUSE_TASK", warehouse_task()),
    ]
    for name, task in runs:
        base = WarehouseEnv(layout_seed=args.layout_seed)
        use_wfa = task is not None
        env = TaskMonitor(base, task, r_p=args.r_p, r_c=args.r_c) if use_wfa else base
        t0 = time.perf_counter()
        q, succ, steps = learn(env, args.episodes, args.seed, use_wfa, args.optimism)
        dt = time.perf_counter() - t0
        first = int(np.argmax(succ)) if succ.any() else "never"
        print(
            f"{name:<42} {steps:>9,} steps {dt:>4.0f} s: successes {int(succ.sum()):>4}/{args.episodes}, "
            f"greedy (last 200) {succ[-200:].mean():>4.0%}, first in episode {first}"
        )


if __name__ == "__main__":
    main()
