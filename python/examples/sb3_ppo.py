"""Stable-Baselines3 PPO on the warehouse through TaskMonitor, for users who have PyTorch.

    pip install stable-baselines3   # pulls torch; not installed in CI (several GB of CUDA)
    python python/examples/sb3_ppo.py [--steps 800000]

Exits 0 with a message when torch or stable-baselines3 is not importable. The policy sees the
7x7 view, the heading and the WFA state (one-hot), as in the paper's PPO-with-WFA run, which
learned the warehouse in under 800k frames while plain PPO failed.
"""

from __future__ import annotations

import argparse
import sys

try:
    import torch  # noqa: F401
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
except ImportError as e:  # pragma: no cover - depends on the user's environment
    print(f"skipped: {e.name} is not importable (pip install stable-baselines3)")
    sys.exit(0)

import gymnasium
import numpy as np
from gymnasium import spaces

import tp2p
from tp2p.gym import TaskMonitor, WarehouseEnv

SIGMA_MAX = ["pickup_key", "open_door", "enter_room2", "close_door", "drop_key", "pickup_box"]


class Flatten(gymnasium.ObservationWrapper):
    """image / 10 (Minigrid's indices are small), one-hot heading and WFA state, as one vector."""

    def __init__(self, env):
        super().__init__(env)
        self.n_wfa = env.observation_space["wfa"].n
        self.observation_space = spaces.Box(0.0, 1.0, (7 * 7 * 3 + 4 + self.n_wfa,), np.float32)

    def observation(self, obs):
        out = np.zeros(self.observation_space.shape, np.float32)
        out[:147] = obs["image"].reshape(-1) / 10.0
        out[147 + int(obs["direction"])] = 1.0
        out[151 + int(obs["wfa"])] = 1.0
        return out


def make():
    task = tp2p.TaskFile.compile(SIGMA_MAX, events=list(tp2p.WAREHOUSE_EVENTS))
    return Flatten(TaskMonitor(WarehouseEnv(layout_seed=1), task, r_p=1.0, r_c=0.1))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=800_000)
    args = ap.parse_args()
    env = make_vec_env(make, n_envs=8, seed=0)
    model = PPO("MlpPolicy", env, n_steps=256, batch_size=512, ent_coef=0.01, verbose=1, seed=0)
    model.learn(total_timesteps=args.steps)
    test = make()
    wins = 0
    for ep in range(20):
        obs, _ = test.reset(seed=ep)
        done = False
        while not done:
            a, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = test.step(int(a))
            done = term or trunc
        wins += term and info["env_reward"] > 0
    print(f"greedy PPO policy: {wins}/20 episodes solved")


if __name__ == "__main__":
    main()
