"""The warehouse as a Gymnasium env, its vector version and TaskMonitor: gymnasium's own
check_env, the registry, rendering, and the vector env against single envs step by step."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import tp2p
from tp2p.gym import TaskMonitor, WarehouseEnv, WarehouseVectorEnv, warehouse_task


def checked(env):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env's warnings are failures here
        # ...except the notice that a wrapper is being checked, which is the point here.
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")
        check_env(env, skip_render_check=False)


@pytest.mark.parametrize("render_mode", ["rgb_array", "ansi"])
@pytest.mark.parametrize("kw", [{}, {"mission": True, "n_actions": 7}, {"layout_seed": 3, "width": 13, "height": 8}])
def test_check_env_warehouse(render_mode, kw):
    checked(gymnasium.make("tp2p/Warehouse-v0", render_mode=render_mode, **kw).unwrapped)


def test_check_env_through_the_registry():
    env = gymnasium.make("tp2p/Warehouse-v0", render_mode="rgb_array")
    checked(env.unwrapped)
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (6 * 32, 11 * 32, 3) and img.dtype == np.uint8


def test_check_env_task_monitor_on_the_warehouse():
    env = gymnasium.make("tp2p/Warehouse-v0", render_mode="ansi")
    checked(TaskMonitor(env, warehouse_task()))
    env = gymnasium.make("tp2p/Warehouse-v0", render_mode="rgb_array", layout_seed=1)
    checked(TaskMonitor(env, warehouse_task(), shaping="potential", terminate_on_done=True))


class Corridor(gymnasium.Env):
    """A non-Dict env: walk right along 5 cells; reaching the end is the event "end"."""

    metadata = {"render_modes": []}

    def __init__(self):
        self.observation_space = spaces.Box(0.0, 4.0, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = int(self.np_random.integers(0, 2))
        return np.array([self.x], dtype=np.float32), {}

    def step(self, a):
        self.x = max(0, min(4, self.x + (1 if a == 1 else -1)))
        return np.array([self.x], dtype=np.float32), 0.0, self.x == 4, False, {}


def corridor_label(obs, action, next_obs, info):
    if next_obs[0] == 4:
        return "end"
    return "left" if action == 0 else None


def test_check_env_task_monitor_on_a_box_env():
    task = tp2p.TaskFile.compile(["end"], events=["left"])
    env = TaskMonitor(Corridor(), task, label_fn=corridor_label)
    assert set(env.observation_space.spaces) == {"obs", "wfa"}
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*render")  # Corridor has no render modes
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    obs, r, term, _, info = env.step(0)
    assert (obs["wfa"], info["wfa_kind"], r, info["shaping"], info["env_reward"]) == (0, "deviated", -0.1, -0.1, 0.0)


def test_task_monitor_needs_a_labeler_and_known_events():
    with pytest.raises(ValueError, match="label_fn"):
        TaskMonitor(Corridor(), tp2p.TaskFile.compile(["end"]))
    small = tp2p.TaskFile.compile(list(tp2p.WAREHOUSE_TASK))  # no enter_room2 etc.
    env = TaskMonitor(WarehouseEnv(), small, label_fn=lambda o, a, n, i: "enter_room2", unknown="error")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="enter_room2"):
        env.step(0)
    env = TaskMonitor(WarehouseEnv(), small, label_fn=lambda o, a, n, i: "enter_room2", unknown="ignore")
    env.reset(seed=0)
    assert env.step(0)[4]["wfa_kind"] == "epsilon"
    # The default, off-task: a name outside the vocabulary is a deviation, charged r_c.
    env = TaskMonitor(WarehouseEnv(), small, label_fn=lambda o, a, n, i: "enter_room2")
    env.reset(seed=0)
    info = env.step(0)[4]
    assert (info["wfa_kind"], info["shaping"]) == ("deviated", -0.1)
    with pytest.raises(ValueError, match="unknown"):
        TaskMonitor(WarehouseEnv(), small, label_fn=lambda o, a, n, i: None, unknown="drop")
    with pytest.raises(ValueError, match="shaping"):
        TaskMonitor(WarehouseEnv(), small, shaping="sparse")


def test_bad_actions_and_arguments_raise_value_error():
    env = WarehouseEnv()
    env.reset(seed=0)
    for a in (6, -1, 2**40):
        with pytest.raises(ValueError, match=f"action = {a}"):
            env.step(a)
    with pytest.raises(ValueError, match="wrong_pickup"):
        WarehouseEnv(wrong_pickup="explode")
    with pytest.raises(ValueError, match="n_actions"):
        WarehouseEnv(n_actions=5)
    for kw, field in [
        ({"width": 3}, "width = 3"),
        ({"width": 300}, "width = 300"),
        ({"height": "x"}, "height = 'x'"),
        ({"max_steps": -1}, "max_steps = -1"),
        ({"layout_seed": -1}, "layout_seed = -1"),
        ({"tile_size": 0}, "tile_size = 0"),
    ]:
        with pytest.raises(ValueError, match=field):
            WarehouseEnv(**kw)
    for kw, field in [({"num_envs": -2}, "num_envs = -2"), ({"num_envs": 2, "num_threads": 0}, "num_threads = 0")]:
        with pytest.raises(ValueError, match=field):
            WarehouseVectorEnv(**kw)
    with pytest.raises(ValueError, match="seed = -3"):
        WarehouseVectorEnv(2).reset(seed=-3)
    with pytest.raises(ValueError, match="render_mode"):
        WarehouseEnv(render_mode="human")
    v = WarehouseVectorEnv(3)
    v.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[2\] = 9"):
        v.step([0, 1, 9])
    with pytest.raises(ValueError, match="expected 3 values"):
        v.step([0, 1])


def test_seeded_layouts_are_reproducible_and_varied():
    env = WarehouseEnv()
    a = env.reset(seed=5)[0]["image"]
    b = env.reset(seed=5)[0]["image"]
    assert np.array_equal(a, b)
    layouts = {tuple(sorted(_layout(s))) for s in range(20)}
    assert len(layouts) > 10


def _layout(seed):
    env = WarehouseEnv()
    env.reset(seed=seed)
    return env.layout().items()


def _single_rollout(seed, actions, task=None):
    env = WarehouseEnv()
    if task is not None:
        env = TaskMonitor(env, task)
    obs, _ = env.reset(seed=seed)
    rows = [(obs["image"].copy(), obs["direction"], obs.get("wfa", 0), 0.0, False, False)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        rows.append((obs["image"].copy(), obs["direction"], obs.get("wfa", 0), r, term, trunc))
        if term or trunc:
            break
    return rows


@pytest.mark.parametrize("with_task", [False, True])
def test_vector_env_equals_single_envs(with_task):
    n, steps = 8, 400
    task = warehouse_task() if with_task else None
    v = WarehouseVectorEnv(n, task=task)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 6, size=(steps, n))
    obs, _ = v.reset(seed=100)
    rows = [[(obs["image"][i].copy(), obs["direction"][i], obs.get("wfa", np.zeros(n))[i], 0.0, False, False)] for i in range(n)]
    alive = np.ones(n, bool)
    for t in range(steps):
        obs, r, term, trunc, info = v.step(acts[t])
        for i in range(n):
            if alive[i]:
                rows[i].append((obs["image"][i].copy(), obs["direction"][i], obs.get("wfa", np.zeros(n))[i], r[i], term[i], trunc[i]))
                alive[i] = not (term[i] or trunc[i])
    for i in range(n):
        ref = _single_rollout(100 + i, acts[:, i], task)
        assert len(ref) == len(rows[i])
        for k, (x, y) in enumerate(zip(ref, rows[i])):
            assert np.array_equal(x[0], y[0]), (i, k)
            assert tuple(x[1:]) == pytest.approx(tuple(y[1:])), (i, k)


def test_vector_env_spaces_and_make_vec():
    v = gymnasium.make_vec("tp2p/Warehouse-v0", num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = v.reset(seed=0)
    assert v.observation_space.contains(obs)
    obs, r, term, trunc, info = v.step(v.action_space.sample())
    assert v.observation_space.contains(obs)
    assert r.shape == term.shape == trunc.shape == (4,)
    t = WarehouseVectorEnv(2, task=warehouse_task(), render_mode="ansi")
    obs, _ = t.reset(seed=0)
    assert t.observation_space.contains(obs) and "wfa" in obs
    assert len(t.render()) == 2


def test_render_modes():
    env = WarehouseEnv(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert text.count("\n") == 6 and "carrying: nothing" in text
    env = WarehouseEnv(render_mode="rgb_array", tile_size=8)
    env.reset(seed=0)
    assert env.render().shape == (48, 88, 3)
    assert WarehouseEnv().render() is None


def test_counterfactual_experiences_cover_every_wfa_state():
    task = tp2p.TaskFile.compile(["end"], events=["left"])
    env = TaskMonitor(Corridor(), task, label_fn=corridor_label, counterfactual=True)
    env.reset(seed=0)
    _, _, _, _, info = env.step(0)  # "left": off-task from both states
    assert info["wfa_counterfactual"] == [(0, 0, -0.1), (1, 1, -0.1)]
    for _ in range(5):
        _, _, term, _, info = env.step(1)
        if term:
            break
    # "end": advances from 0, off-task once done; the real step is the k = 0 entry
    assert info["wfa_counterfactual"] == [(0, 1, 1.0), (1, 1, -0.1)]
    assert info["wfa_kind"] == "advanced" and info["shaping"] == 1.0


def test_the_core_refuses_a_huge_picture():
    from tp2p._tp2p import WarehouseCore

    with pytest.raises(ValueError, match="tile = 100000"):
        WarehouseCore().render_rgb(100_000)
