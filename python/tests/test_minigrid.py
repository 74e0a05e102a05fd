"""TaskMonitor on the real Minigrid 3.2 (the project's reference of the warehouse) with a labeler
written against Minigrid's objects, step by step against TaskMonitor on the Rust warehouse with
its built-in labeler: same seeds, same actions → same observations, rewards, episode ends,
events, monitor states and shaped rewards."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from tp2p.gym import TaskMonitor, WarehouseEnv, warehouse_task


class MinigridWarehouseLabeler:
    """The warehouse's events read from Minigrid's own objects (carrying, Door.is_open, the
    grid's contents, agent_pos): the state before the step is remembered and compared."""

    def __init__(self, env):
        self.env = env.unwrapped
        self.prev = None

    def snapshot(self):
        u = self.env
        box_carried = u.carrying is u.box
        pos = u.box.cur_pos
        box_on_floor = (
            not box_carried and pos is not None and pos[0] >= 0 and u.grid.get(int(pos[0]), int(pos[1])) is u.box
        )
        return dict(
            key_carried=u.carrying is u.key,
            door_open=bool(u.door.is_open),
            box_carried=box_carried,
            box_on_floor=box_on_floor,
            room2=int(u.agent_pos[0]) > u.split,
        )

    def reset(self, obs, info):
        self.prev = self.snapshot()

    def __call__(self, obs, action, next_obs, info):
        a, b = self.prev, self.snapshot()
        self.prev = b
        rules = [
            ("pickup_key", not a["key_carried"] and b["key_carried"]),
            ("open_door", not a["door_open"] and b["door_open"]),
            ("close_door", a["door_open"] and not b["door_open"]),
            ("drop_key", a["key_carried"] and not b["key_carried"]),
            ("pickup_box", not a["box_carried"] and b["box_carried"]),
            ("enter_room2", not a["room2"] and b["room2"]),
            ("leave_room2", a["room2"] and not b["room2"]),
            ("drop_box", a["box_carried"] and b["box_on_floor"]),
            ("destroy_box", a["box_on_floor"] and not b["box_on_floor"] and not b["box_carried"]),
        ]
        fired = [name for name, hit in rules if hit]
        assert len(fired) <= 1, fired
        return fired[0] if fired else None


def scripted_actions(ref, seed):
    """The reference's scripted solver's actions for `seed`, recorded."""
    env = ref.WarehouseEnv()
    actions = []
    step = ref._step

    def recording(e, a):
        actions.append(int(a))
        return step(e, a)

    ref._step = recording
    try:
        ref.scripted_episode(env, seed)
    finally:
        ref._step = step
    return actions


def traces(ref):
    rng = np.random.default_rng(7)
    out = []
    for seed in range(12):
        solved = scripted_actions(ref, seed)
        out.append((seed, solved, {}))
        noisy = list(solved)
        for _ in range(6):  # random detours inside the solution
            noisy.insert(int(rng.integers(len(noisy))), int(rng.integers(6)))
        out.append((seed, noisy, {}))
        out.append((1000 + seed, [int(a) for a in rng.integers(0, 6, 400)], {}))
    # wrong pickups kept going, and the potential rule
    for seed in range(6):
        solved = scripted_actions(ref, seed)
        for cut in (0.3, 0.6, 0.8):
            prefix = solved[: int(cut * len(solved))]
            walk = [int(a) for a in rng.integers(0, 6, 300)]
            out.append((seed, prefix + walk, {"wrong_pickup": "continue"}))
    return out


@pytest.mark.parametrize("shaping", ["paper", "potential"])
def test_wrapped_minigrid_matches_the_rust_warehouse_step_by_step(minigrid_reference, shaping):
    task = warehouse_task()
    events_seen, successes = set(), 0
    for seed, actions, kw in traces(minigrid_reference):
        mg_env = minigrid_reference.WarehouseEnv(**kw)
        mg = TaskMonitor(mg_env, task, label_fn=MinigridWarehouseLabeler(mg_env), shaping=shaping)
        rs = TaskMonitor(WarehouseEnv(**kw), task, shaping=shaping)
        o1, i1 = mg.reset(seed=seed)
        o2, i2 = rs.reset(seed=seed)
        assert np.array_equal(o1["image"], o2["image"]) and o1["direction"] == o2["direction"]
        for t, a in enumerate(actions):
            o1, r1, te1, tr1, i1 = mg.step(a)
            o2, r2, te2, tr2, i2 = rs.step(a)
            where = f"seed {seed} step {t} action {a}"
            assert np.array_equal(o1["image"], o2["image"]), where
            assert (o1["direction"], o1["wfa"]) == (o2["direction"], o2["wfa"]), where
            assert i1["wfa_event"] == i2["wfa_event"] == i2["event"], where
            assert (i1["wfa_kind"], i1["stage"]) == (i2["wfa_kind"], i2["stage"]), where
            assert (i1["env_reward"], i1["shaping"], r1) == (i2["env_reward"], i2["shaping"], r2), where
            assert (te1, tr1) == (te2, tr2), where
            if i1["wfa_event"]:
                events_seen.add(i1["wfa_event"])
            if te1 or tr1:
                successes += i1["env_reward"] > 0
                break
    # The traces reach the whole task and most off-task events.
    assert successes >= 12
    assert {"pickup_key", "open_door", "close_door", "drop_key", "pickup_box", "enter_room2", "leave_room2"} <= events_seen


def test_check_env_on_the_wrapped_minigrid(minigrid_reference):
    import gymnasium

    base = gymnasium.make("Warehouse-v0")
    env = TaskMonitor(base, warehouse_task(), label_fn=MinigridWarehouseLabeler(base))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minigrid's own render/spec warnings are not ours
        check_env(env, skip_render_check=True)
    assert "wfa" in env.observation_space.spaces and "mission" in env.observation_space.spaces
