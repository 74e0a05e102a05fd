"""The examples run: the preference-fitting script, the Q-learner (learns through TaskMonitor,
not without it; shortened), and the SB3 script's skip without torch."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

import tp2p
from conftest import ROOT
from tp2p.gym import TaskMonitor, WarehouseEnv

EXAMPLES = ROOT / "python" / "examples"


def run(script, *args):
    return subprocess.run([sys.executable, str(EXAMPLES / script), *args], capture_output=True, text=True, timeout=300)


def test_fit_preferences_prints_sigma_max():
    out = run("fit_preferences.py")
    assert out.returncode == 0, out.stderr
    assert "sigma_max = pickup_key open_door close_door drop_key pickup_box" in out.stdout


def test_q_learner_learns_with_the_monitor_and_not_without():
    spec = importlib.util.spec_from_file_location("q_learning", EXAMPLES / "q_learning.py")
    ql = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ql)
    task = tp2p.TaskFile.compile(ql.THROUGH_THE_DOOR, events=list(tp2p.WAREHOUSE_EVENTS))
    env = TaskMonitor(WarehouseEnv(layout_seed=1), task, r_p=1.0, r_c=0.1)
    _, succ, _ = ql.learn(env, 600, 0, True, 1.0)
    assert succ[-200:].mean() >= 0.9  # the greedy phase
    _, succ, _ = ql.learn(WarehouseEnv(layout_seed=1), 300, 0, False, 1.0)
    assert succ[-200:].mean() <= 0.1


def test_sb3_script_skips_without_torch():
    if importlib.util.find_spec("torch") is not None:
        pytest.skip("torch is installed; the PPO run itself takes minutes")
    out = run("sb3_ppo.py")
    assert out.returncode == 0 and out.stdout.startswith("skipped:"), (out.stdout, out.stderr)
