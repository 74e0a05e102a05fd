"""python/examples/doorkey.py's parts on the real Minigrid: the labeler against hand-played
action sequences (events checked against Minigrid's reward and objects), the scripted solver
completes the true task on many layouts, the ground truth, and the oracle stand-in."""

from __future__ import annotations

import importlib.util
import json

import gymnasium
import pytest

from conftest import ROOT, need

need_minigrid = importlib.util.find_spec("minigrid") is not None


@pytest.fixture(scope="module")
def dk():
    need(need_minigrid, "minigrid is not installed")
    spec = importlib.util.spec_from_file_location("doorkey", ROOT / "python" / "examples" / "doorkey.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_labeler_on_a_scripted_true_order_run(dk):
    """The solver's true-order run: Minigrid's own reward says the goal was reached, and the
    labeler saw exactly the true task."""
    env = gymnasium.make(dk.ENV_ID)
    solved = 0
    for seed in range(30):
        obs, info = env.reset(seed=seed)
        pol = dk.CandidatePolicy(env, seed)
        lab = dk.DoorKeyLabeler(env)
        lab.reset(obs, info)
        pol.reset(obs, info)
        pol.todo, pol.slip, pol.wander = list(dk.TRUE_TASK), 0.0, 0
        word, reward, term = [], 0.0, False
        for _ in range(200):
            a = pol(obs, info)
            if a is dk.tp2p.record.STOP:
                break
            nxt, reward, term, trunc, info = env.step(a)
            e = lab(obs, a, nxt, info)
            obs = nxt
            word += [e] if e else []
            if term or trunc:
                break
        assert term and reward > 0, seed
        assert word == dk.TRUE_TASK, (seed, word)
        solved += 1
    assert solved == 30


def test_labeler_drop_and_close(dk):
    env = gymnasium.make(dk.ENV_ID)
    u = env.unwrapped
    obs, info = env.reset(seed=5)
    lab = dk.DoorKeyLabeler(env)
    lab.reset(obs, info)
    pol = dk.CandidatePolicy(env, 0)
    pol.reset(obs, info)
    pol.todo, pol.slip, pol.wander = ["pickup_key", "open_door", "close_door", "drop_key"], 0.0, 0
    word = []
    while (a := pol(obs, info)) is not dk.tp2p.record.STOP:
        nxt, _, _, _, info = env.step(a)
        e = lab(obs, a, nxt, info)
        obs = nxt
        word += [e] if e else []
    assert word == ["pickup_key", "open_door", "close_door", "drop_key"]
    assert u.carrying is None and any(type(o).__name__ == "Key" for o in u.grid.grid)


def test_ground_truth(dk):
    r = dk.doorkey_return
    assert r(["pickup_key", "open_door", "reach_goal"], [], 0.9) == 3
    assert r(["pickup_key", "drop_key", "pickup_key", "open_door", "reach_goal"], [], 0.9) == 2.5
    assert r(["open_door"], [], 0) == -0.25
    assert r([], [], 0) == 0


def test_pipeline_short(dk, tmp_path):
    """Record (events only) → the oracle stand-in → infer → compile, on one seed."""
    p = dk.pipeline(tmp_path, 1, 30, 15, False, None)
    prefs = [json.loads(x) for x in (tmp_path / "prefs.jsonl").read_text().splitlines()]
    rows = {r["id"]: r for r in map(json.loads, (tmp_path / "rollouts.jsonl").read_text().splitlines())}
    assert len(prefs) == 15
    for q in prefs:  # the oracle: the preferred side never has the lower hidden return
        a, b = (int(x[1:]) for x in q["id"].split(":")[1].split("-"))
        assert rows[a]["hidden"]["return"] >= rows[b]["hidden"]["return"]
        assert q.get("tie", False) == (rows[a]["hidden"]["return"] == rows[b]["hidden"]["return"])
        assert q["preferred"] == rows[a]["word"] != q["rejected"] == rows[b]["word"]
    assert p["sigma_max"] and (tmp_path / "task.wfa").stat().st_size > 0
    assert set(p["task"].vocabulary) >= set(dk.EVENTS)
