"""TaskFile, Monitor and RewardShaper through Python, against the paper's Example 2 (values
computed by hand there) and against the CLI's own task file bytes."""

from __future__ import annotations

import math
import pickle
import random
import subprocess

import pytest

import tp2p

EX2 = ["pickup_box", "open_door"]


def test_example2_scores_and_kinds():
    task = tp2p.TaskFile.compile(EX2, p=1.25, c=0.75)
    assert task.sigma_max == EX2 and task.vocabulary == EX2
    assert (task.p, task.c, len(task), task.n_states) == (1.25, 0.75, 2, 3)
    assert task.max_score == 1.5625  # p^2
    m = task.monitor()
    steps = [m.step(e) for e in ["pickup_box", "pickup_box", None, "open_door"]]
    assert [s.kind for s in steps] == ["advanced", "deviated", "epsilon", "advanced"]
    assert [s.progress for s in steps] == [1, 1, 1, 2]
    assert [s.score for s in steps] == [1.25, 0.9375, 0.9375, 1.171875]  # p, pc, pc, pcp
    assert steps[-1].done and m.done and m.state == (2, 1)
    assert math.isclose(steps[-1].log_score, 2 * math.log(1.25) + math.log(0.75))
    assert task.score(EX2) == 1.5625
    assert task.score(["open_door", "pickup_box"]) == 0.75 * 1.25
    assert task.score([]) == 1.0


def test_ids_epsilon_tokens_and_state_restore():
    task = tp2p.TaskFile.compile("pickup_box, open_door", events=["pickup_ball"])
    assert task.vocabulary == EX2 + ["pickup_ball"]
    assert task.event_id("pickup_ball") == 2 and task.event_id("nope") is None
    m = task.monitor()
    assert m.step(0).kind == "advanced"
    assert m.step("eps").kind == "epsilon" and m.step("ε").kind == "epsilon"
    assert m.step(2).kind == "deviated"
    assert m.expected == "open_door"
    saved = m.state
    m.step("open_door")
    m.set_state(saved)
    assert (m.progress, m.deviations, m.expected) == (1, 1, "open_door")
    m.reset()
    assert m.state == (0, 0) and m.score == 1.0
    assert m.run(["pickup_box", "open_door"]) == ["advanced", "advanced"]


def test_paper_shaping_totals_the_lib_docs_example():
    # monitor/src/lib.rs: +1 -0.1 +0 +1 = 1.9
    task = tp2p.TaskFile.compile(EX2)
    sh = tp2p.RewardShaper.paper(1.0, 0.1)
    m = task.monitor()
    total = sum(sh.reward(0.0, m.step(e)).total for e in ["pickup_box", "pickup_box", None, "open_door"])
    assert math.isclose(total, 1.9)


def test_potential_shaping_telescopes():
    task = tp2p.TaskFile.compile(EX2)
    sh = tp2p.RewardShaper.potential(gamma=1.0, scale=2.0)
    m = task.monitor()
    word = ["open_door", "pickup_box", None, "open_door"]
    rs = [sh.reward(0.5, m.step(e), terminal=(i == len(word) - 1)) for i, e in enumerate(word)]
    assert [r.env for r in rs] == [0.5] * 4
    assert [r.shaping for r in rs] == [0.0, 1.0, 0.0, -1.0]  # Φ = 2k/n, Φ(terminal) = 0
    assert math.isclose(sum(r.shaping for r in rs), 0.0)


def test_bytes_round_trip_pickle_and_save(tmp_path):
    task = tp2p.TaskFile.compile(EX2)
    data = task.to_bytes()
    assert data[:4] == b"TP2P"
    assert tp2p.TaskFile.load(data) == task
    path = tmp_path / "t.wfa"
    task.save(path)
    assert path.read_bytes() == data
    assert tp2p.TaskFile.load(path) == task
    assert tp2p.TaskFile.load(str(path)) == task
    assert pickle.loads(pickle.dumps(task)) == task


def test_bytes_equal_the_cli_compiler(tp2p_bin, tmp_path):
    out = tmp_path / "cli.wfa"
    subprocess.run(
        [tp2p_bin, "compile", "--sequence", "pickup_key,open_door,close_door,drop_key,pickup_box",
         "--events", "enter_room2,leave_room2", "-o", str(out)],
        check=True, capture_output=True,
    )
    ours = tp2p.TaskFile.compile(
        ["pickup_key", "open_door", "close_door", "drop_key", "pickup_box"],
        events=["enter_room2", "leave_room2"],
    )
    assert ours.to_bytes() == out.read_bytes()


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: tp2p.TaskFile.compile(["a"], p=1.0), ["p = 1"]),
        (lambda: tp2p.TaskFile.compile(["a"], c=1.5), ["c = 1.5"]),
        (lambda: tp2p.TaskFile.compile([]), ["empty"]),
        (lambda: tp2p.TaskFile.compile(["a", ""]), ["sequence[1]"]),
        (lambda: tp2p.TaskFile.compile(["a"], events=[""]), ["events[0]"]),
        (lambda: tp2p.TaskFile.compile(42), ["sequence"]),
        (lambda: tp2p.TaskFile.load(b"NOPE"), ["<bytes>", "magic"]),
        (lambda: tp2p.TaskFile.load(b"TP2"), ["truncated"]),
        (lambda: tp2p.TaskFile.load(3.5), ["source"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().step("zz"), ['"zz"', "pickup_box, open_door"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().step(7), ["event id 7", "0..2"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().step(-1), ["event id -1"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().set_state((3, 0)), ["progress 3"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().set_state((-1, 0)), ["progress -1"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().set_state((0, -1)), ["deviations -1"]),
        (lambda: tp2p.TaskFile.compile(EX2).monitor().step(2.5), ["event 2.5"]),
        (lambda: tp2p.RewardShaper.paper(-1.0, 0.1), ["r_p = -1"]),
        (lambda: tp2p.RewardShaper.potential(0.0, 1.0), ["gamma = 0"]),
    ],
)
def test_bad_input_raises_value_error_naming_the_field(call, words):
    with pytest.raises(ValueError) as e:
        call()
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError, match="cannot read task file"):
        tp2p.TaskFile.load(tmp_path / "missing.wfa")


def test_arbitrary_bytes_never_crash():
    good = tp2p.TaskFile.compile(["a", "b", "c"], events=["d"]).to_bytes()
    rng = random.Random(0)
    cases = [good[:i] for i in range(len(good))]
    for _ in range(3000):
        b = bytearray(good)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        cases.append(bytes(b))
    cases += [bytes(rng.randrange(256) for _ in range(rng.randint(0, 64))) for _ in range(500)]
    loaded = 0
    for c in cases:
        try:
            t = tp2p.TaskFile.load(c)
        except ValueError:
            continue
        loaded += 1
        t.monitor().run(list(range(len(t.vocabulary))))
    assert loaded < len(cases)
