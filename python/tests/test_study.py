"""tp2p.study without Ray: the missing extra is named, and the study cut into jobs (run one
after another in this process) equals `tp2p study` and tp2p.learn.train.

The Ray runs (a local instance, and a worker killed -9) are in test_study_ray.py, which the
CI's Ray block runs in its own venv (`pip install "./python[ray]"`)."""

from __future__ import annotations

import pickle
import subprocess
import sys

import pytest

import tp2p
import tp2p.learn
import tp2p.study
from study_common import ARMS, EVAL, FRAMES, SEEDS, THREADS, assert_same_study, cli_study, table_of
from test_learn import TASK, Corridor, corridor_labeler


def test_without_ray_the_module_names_the_extra(tmp_path):
    # Ray hidden from the import system, as in an environment without the extra.
    code = (
        "import runpy, sys; sys.modules['ray'] = None; "
        f"sys.argv = ['tp2p.study', '--ray', 'local', '--out', {str(tmp_path)!r}]; "
        "runpy.run_module('tp2p.study', run_name='__main__')"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 2, r
    assert 'pip install "./python[ray]"' in r.stderr and "extra `ray`" in r.stderr, r.stderr
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    "address, loopback",
    [
        ("local", True),
        ("127.0.0.1:6379", True),
        ("localhost:6379", True),
        ("ray://127.0.0.2:10001", True),
        ("[::1]:6379", True),
        ("auto", False),
        ("192.0.2.2:6379", False),
        ("ray://head:10001", False),
        ("[2001:db8::1]:6379", False),
    ],
)
def test_a_driver_joins_in_loopback_mode_exactly_for_loopback_addresses(address, loopback):
    assert tp2p.study._loopback(address) is loopback


def test_jobs_in_this_process_equal_tp2p_study(tp2p_bin, tmp_path):
    stdout = cli_study(tp2p_bin, tmp_path / "cli")
    res = tp2p.study.run(
        tmp_path / "py", ray=None, arms=ARMS, seeds=SEEDS, frames=FRAMES, eval_layouts=EVAL, threads=THREADS
    )
    assert_same_study(tmp_path / "cli", tmp_path / "py")
    assert res.table == table_of(stdout)
    assert [s["arm"] for s in res.summary] == ARMS and all(s["seeds"] == SEEDS for s in res.summary)


def test_plans_and_results_pickle_bit_for_bit():
    plan = tp2p.study.plan(arms=["wfa-paper"], seeds=1, frames=1024, eval_layouts=2)
    back = pickle.loads(pickle.dumps(plan))
    assert back.jobs() == plan.jobs() == [("wfa-paper", 0)]
    assert back.task() == plan.task()
    r = plan.run_warehouse_job("wfa-paper", 0)
    r2 = pickle.loads(pickle.dumps(r))
    assert r2 == r and r2.frames_per_s == r.frames_per_s and r2.success_rate == r.success_rate


def test_bad_input_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="arm \"best\": expected one of plain"):
        tp2p.study.plan(arms=["best"], seeds=1, frames=10)
    with pytest.raises(ValueError, match="frames = 0"):
        tp2p.study.plan(arms=["plain"], seeds=1, frames=0)
    with pytest.raises(ValueError, match='vocab = "words": expected one of rooms, objects'):
        tp2p.study.plan(arms=["plain"], seeds=1, frames=10, vocab="words")
    with pytest.raises(ValueError, match="make_env needs task and make_labeler"):
        tp2p.study.run(tmp_path, ray=None, make_env=Corridor)


def test_a_python_environment_study_equals_tp2p_learn_train(tmp_path):
    res = tp2p.study.run(
        tmp_path, ray=None, arms=["wfa-paper"], seeds=2, frames=2048, task=TASK, make_env=Corridor,
        make_labeler=corridor_labeler, eval_layouts=5, r_p=1.0, r_c=0.1,
    )
    import json

    runs = json.loads(res.json.read_text())["runs"]
    for seed, run in enumerate(runs):
        ref = tp2p.learn.train(
            Corridor, task=TASK, make_labeler=corridor_labeler, frames=2048, seed=seed, eval_episodes=5,
            r_p=1.0, r_c=0.1,
        )
        for k in ("arm", "seed", "frames", "success_rate", "env_return", "shaped_return", "frames_to_90", "log", "eval"):
            assert run[k] == ref[k], (seed, k)
