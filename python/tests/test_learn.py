"""tp2p.learn.train: the Rust PPO on Python-stepped Gymnasium environments.

The learning tests use bars an untrained or broken learner misses (a random policy's success is
measured beside them), on a tiny custom environment and on the real Minigrid DoorKey-5x5."""

from __future__ import annotations

import json
import subprocess
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

import tp2p
import tp2p.learn
from conftest import need


class Corridor(gymnasium.Env):
    """Cells 0..len-1, start in the middle; actions 0 left, 1 right, 2 stay. The reward 1 (and
    the end) comes on entering the right end after having visited the left end; the observation
    is the position only (a Box one-hot, or a Dict with a Discrete), so the order needs memory."""

    def __init__(self, length: int = 11, max_steps: int = 30, dict_obs: bool = False):
        self.length, self.max_steps, self.dict_obs = length, max_steps, dict_obs
        self.action_space = spaces.Discrete(3)
        box = spaces.Box(0.0, 1.0, shape=(length,), dtype=np.float32)
        if dict_obs:
            self.observation_space = spaces.Dict(
                {"pos": spaces.Discrete(length), "bias": spaces.Box(0.0, 1.0, (1,)), "note": spaces.Text(8)}
            )
        else:
            self.observation_space = box

    def _obs(self):
        if self.dict_obs:
            return {"pos": self.pos, "bias": np.ones(1, np.float32), "note": "hi"}
        o = np.zeros(self.length, np.float32)
        o[self.pos] = 1.0
        return o

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos, self.left, self.t = self.length // 2, False, 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        self.pos = min(max(self.pos + {0: -1, 1: 1}.get(int(action), 0), 0), self.length - 1)
        self.left |= self.pos == 0
        done = self.left and self.pos == self.length - 1
        return self._obs(), float(done), done, self.t >= self.max_steps and not done, {"pos": self.pos}


def corridor_labeler(env):
    def label(obs, action, next_obs, info):
        return {0: "left_end", env.unwrapped.length - 1: "right_end"}.get(info["pos"])

    return label


TASK = tp2p.TaskFile.compile(["left_end", "right_end"])


def test_wfa_paper_learns_the_corridor_that_needs_memory():
    r = tp2p.learn.train(Corridor, task=TASK, make_labeler=corridor_labeler, frames=30_000, seed=1, eval_episodes=40)
    rnd = tp2p.learn.train(Corridor, task=TASK, make_labeler=corridor_labeler, frames=1, seed=1, eval_episodes=40)
    plain = tp2p.learn.train(Corridor, task=TASK, make_labeler=corridor_labeler, arm="plain", frames=30_000, seed=1, eval_episodes=40)
    # Measured: 1.00, and 0.00 for both the untrained policy and plain PPO (which cannot tell
    # whether it has been to the left end): the bar is not free.
    assert r["success_rate"] >= 0.9, r["success_rate"]
    assert rnd["success_rate"] <= 0.2, rnd["success_rate"]
    assert plain["success_rate"] <= 0.2, plain["success_rate"]
    assert r["sigma_max"] == ["left_end", "right_end"] and r["arm"] == "wfa-paper" and r["learner"] == "ppo"
    assert r["frames"] >= 30_000 and r["eval"]["episodes"] == 40
    assert r["eval"]["progress"] > 1.8  # the monitor's progress at the end, out of 2


def test_every_arm_runs_and_dict_observations_are_flattened():
    make = lambda: Corridor(dict_obs=True)  # noqa: E731
    for arm in tp2p.learn.ARMS:
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            r = tp2p.learn.train(make, task=TASK, make_labeler=corridor_labeler, arm=arm, frames=512, eval_episodes=3)
        assert r["arm"] == arm
        assert [str(x.message) for x in w if "ignored" in str(x.message)] == [
            "tp2p.learn.train: observation entries 'note' (Text) are not Box or Discrete and are ignored"
        ]
        assert r["shaped_return"] == r["env_return"] or arm not in ("plain", "wfa-state"), r


def test_bad_spaces_and_arguments_are_clear_errors():
    class Continuous(Corridor):
        def __init__(self):
            super().__init__()
            self.action_space = spaces.Box(-1.0, 1.0, (1,))

    with pytest.raises(ValueError, match="Discrete action space"):
        tp2p.learn.train(Continuous, task=TASK, make_labeler=corridor_labeler, frames=512)
    with pytest.raises(ValueError, match="arm = 'best'"):
        tp2p.learn.train(Corridor, task=TASK, make_labeler=corridor_labeler, arm="best")
    with pytest.raises(ValueError, match="frames = 0"):
        tp2p.learn.train(Corridor, task=TASK, make_labeler=corridor_labeler, frames=0)
    # A name outside the vocabulary: refused under unknown="error", the labeler's name quoted.
    bad = lambda env: (lambda o, a, n, i: "fly")  # noqa: E731
    with pytest.raises(ValueError, match='"fly"'):
        tp2p.learn.train(Corridor, task=TASK, make_labeler=bad, frames=512, unknown="error")
    # ... and a deviation (charged r_c on every step) by default.
    r = tp2p.learn.train(Corridor, task=TASK, make_labeler=bad, arm="shaping-only", frames=512, eval_episodes=2)
    assert r["shaped_return"] < r["env_return"] - 1.0
    # An exception in the labeler comes back as itself.
    def boom(env):
        def label(o, a, n, i):
            raise KeyError("boom")

        return label

    with pytest.raises(KeyError, match="boom"):
        tp2p.learn.train(Corridor, task=TASK, make_labeler=boom, frames=512)


def test_dict_keys_are_those_of_tp2p_train_json(tp2p_bin, tmp_path):
    wfa = tmp_path / "task.wfa"
    tp2p.TaskFile.compile(list(tp2p.WAREHOUSE_TASK), events=list(tp2p.WAREHOUSE_EVENTS)).save(wfa)
    out = subprocess.run(
        [tp2p_bin, "train", "--wfa", str(wfa), "--frames", "512", "--eval-layouts", "1", "--json"],
        capture_output=True, text=True, check=True,
    )
    cli = json.loads(out.stdout)
    r = tp2p.learn.train(Corridor, task=TASK, make_labeler=corridor_labeler, frames=512, eval_episodes=2)
    assert sorted(r) == sorted(cli)
    assert sorted(r["eval"]) == sorted(cli["eval"]) and sorted(r["log"][0]) == sorted(cli["log"][0])


class DoorKeyLabeler:
    """pickup_key / open_door / reach_goal on Minigrid's DoorKey, from the unwrapped env's objects."""

    def __init__(self, env):
        self.env = env.unwrapped

    def reset(self, obs, info):
        u = self.env
        self.door = next(
            c for c in (u.grid.get(x, y) for x in range(u.width) for y in range(u.height)) if c is not None and c.type == "door"
        )
        self.carrying, self.open = False, False

    def __call__(self, obs, action, next_obs, info):
        u = self.env
        carrying = u.carrying is not None and u.carrying.type == "key"
        event = None
        if carrying != self.carrying:
            event = "pickup_key" if carrying else "drop_key"
        elif self.door.is_open != self.open:
            event = "open_door" if self.door.is_open else "close_door"
        else:
            cell = u.grid.get(*u.agent_pos)
            if cell is not None and cell.type == "goal":
                event = "reach_goal"
        self.carrying, self.open = carrying, self.door.is_open
        return event


@pytest.mark.filterwarnings("ignore:tp2p.learn.train. observation entries")
def test_wfa_paper_learns_minigrid_doorkey_5x5():
    need(__import__("importlib").util.find_spec("minigrid") is not None, "minigrid is not installed")
    import minigrid  # noqa: F401  (registers the environments)

    task = tp2p.TaskFile.compile(["pickup_key", "open_door", "reach_goal"], events=["drop_key", "close_door"])
    make = lambda: gymnasium.make("MiniGrid-DoorKey-5x5-v0")  # noqa: E731
    r = tp2p.learn.train(make, task=task, make_labeler=DoorKeyLabeler, frames=60_000, seed=0, eval_episodes=50)
    rnd = tp2p.learn.train(make, task=task, make_labeler=DoorKeyLabeler, frames=1, seed=0, eval_episodes=50)
    assert r["success_rate"] >= 0.8, r["success_rate"]
    assert rnd["success_rate"] <= 0.5, rnd["success_rate"]
