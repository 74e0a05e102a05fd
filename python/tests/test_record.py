"""tp2p.record: the rollouts file against the v2 spec (docs/rollout.schema.json when present, and an
independent check of PLAN's rules the schema cannot state), videos decoded with PyAV frame by
frame, seeded runs reproduce, the wrapper under a trainer-style loop, durability between
rollouts, the missing-extra error, and the robot-log converter."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from conftest import ROOT, need

import tp2p.record as rec
from tp2p.record import MissingExtraError, RecordRollouts, record_rollouts
from tp2p.record.convert import from_log

SCHEMA = ROOT / "docs" / "rollout.schema.json"
HAVE_AV = importlib.util.find_spec("av") is not None


def need_av():
    need(HAVE_AV, "PyAV (the record extra) is not installed")


class Walk(gymnasium.Env):
    """A 1-D walk on 0..9 from 0 (actions: 0 left, 1 right, 2 press); ends at 9 (terminated) or
    after `limit` steps (truncated). Each frame is a solid colour that encodes the position and
    the step count, so a decoded video can be checked frame by frame. The size is odd on purpose
    (the encoder pads to even sides)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}
    H, W = 13, 17

    def __init__(self, render_mode=None, limit=30):
        self.render_mode = render_mode
        self.limit = limit
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Box(0, 9, shape=(1,), dtype=np.int64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.pos, self.t = 0, 0
        self.offset = int(self.np_random.integers(3))  # the seed moves the start colour
        return np.array([self.pos]), {"pos": self.pos}

    def step(self, action):
        a = int(action)
        self.t += 1
        if a == 1:
            self.pos = min(9, self.pos + 1)
        elif a == 0:
            self.pos = max(0, self.pos - 1)
        done = self.pos == 9
        return np.array([self.pos]), float(done), done, (not done and self.t >= self.limit), {"pos": self.pos, "a": a}

    def colour(self):
        return np.array([20 * self.pos + 30, (8 * self.t) % 200 + 40, 60 * self.offset + 40], dtype=np.uint8)

    def render(self):
        return np.broadcast_to(self.colour(), (self.H, self.W, 3)).copy()


class Labeler:
    """Events: `right` at each step right, `press` on action 2, `goal` on reaching 9 (two events
    in one step then); counts its resets."""

    def __init__(self):
        self.resets = []

    def reset(self, obs, info):
        self.resets.append(int(obs[0]))

    def __call__(self, obs, action, next_obs, info):
        out = []
        if int(next_obs[0]) > int(obs[0]):
            out.append("right")
        if int(action) == 2:
            out.append("press")
        if int(next_obs[0]) == 9:
            out.append("goal")
        return out or None


def lines(path: Path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def check_v2(path: Path, logged: bool = False):
    """Every line against PLAN.md's tp2p-rollout/2 rules (an independent reference), and against
    docs/rollout.schema.json with jsonschema where it is present."""
    rows = lines(path)
    validator = None
    if SCHEMA.exists():
        need(importlib.util.find_spec("jsonschema") is not None, "jsonschema is not installed")
        import jsonschema

        validator = jsonschema.Draft202012Validator(json.loads(SCHEMA.read_text()))
    for i, r in enumerate(rows):
        if validator is not None:
            errors = list(validator.iter_errors(r))
            assert not errors, (i, [e.message for e in errors])
        assert r["format"] == "tp2p-rollout/2"
        assert r["id"] == i
        assert r["word"] == [e["event"] for e in r["events"]]
        ts = [e["t"] for e in r["events"]]
        assert ts == sorted(ts) and all(isinstance(t, int) and 1 <= t <= r["steps"] for t in ts)
        assert all(isinstance(e["event"], str) and e["event"] for e in r["events"])
        if "video" in r:
            assert r["fps"] > 0 and (path.parent / r["video"]).is_file()
            for e in r["events"]:
                if logged:  # a log's own time: t is the first frame at or after it
                    assert e["t"] - 1 < e["time_s"] * r["fps"] + 1e-9 and e["time_s"] * r["fps"] <= e["t"] + 1e-9
                else:
                    assert math.isclose(e["time_s"], e["t"] / r["fps"], abs_tol=1e-6)
        assert isinstance(r["source"], str)
        if not logged:  # the recorder writes the episode's end, return and policy too
            assert isinstance(r["terminated"], bool) and isinstance(r["truncated"], bool)
            assert isinstance(r["env_return"], float) and isinstance(r["policy"], str)
    return rows


def decode(path: Path):
    import av

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        fps = float(s.average_rate)
        return fps, [f.to_ndarray(format="rgb24") for f in c.decode(s)]


def test_file_matches_spec_and_videos_decode_frame_by_frame(tmp_path):
    need_av()
    env = Walk(render_mode="rgb_array")
    lab = Labeler()
    seen = []

    def policy(obs, info):
        seen.append(env.colour())  # the frame before this step's action
        return int(env.np_random.integers(3)) if env.t % 4 else 1

    path = record_rollouts(env, tmp_path / "out", label_fn=lab, episodes=4, policy=policy, seed=5,
                           score_fn=lambda word, infos, ret: word.count("right") + 10 * ret)
    assert path == tmp_path / "out" / "rollouts.jsonl"
    rows = check_v2(path)
    assert len(rows) == 4 and lab.resets == [0, 0, 0, 0]
    starts = 0
    for r in rows:
        assert r["env"] == {"class": "Walk", "seed": 5 + r["id"]}
        assert r["policy"] == "policy" and r["fps"] == 8.0
        assert r["hidden"]["return"] == r["word"].count("right") + 10 * r["env_return"]
        assert r["terminated"] != r["truncated"]
        fps, frames = decode(path.parent / r["video"])
        assert fps == 8.0 and len(frames) == r["steps"] + 1
        assert frames[0].shape == (14, 18, 3)  # 13×17 padded to even sides
        # frame i is the state after i steps: the colours the policy saw, then the last state
        expected = seen[starts:starts + r["steps"]]
        starts += r["steps"]
        for i, want in enumerate(expected):
            got = frames[i][:13, :17].reshape(-1, 3).mean(axis=0)
            assert np.abs(got - want).max() < 6, (r["id"], i, got, want)
    # a goal step emits two events with one t
    goal = [r for r in rows if r["terminated"]]
    assert goal, "no episode reached the goal; pick another seed"
    assert goal[0]["events"][-1]["event"] == "goal"
    assert goal[0]["events"][-2]["t"] == goal[0]["events"][-1]["t"] == goal[0]["steps"]


def test_seeded_runs_reproduce_and_seeds_matter(tmp_path):
    need_av()

    def run(name, seed):
        p = record_rollouts(Walk(render_mode="rgb_array"), tmp_path / name, label_fn=Labeler(),
                            episodes=3, seed=seed)
        rows = lines(p)
        return rows, [decode(p.parent / r["video"])[1] for r in rows]

    a, va = run("a", 1)
    b, vb = run("b", 1)
    c, _ = run("c", 2)
    assert a == b
    assert all(len(x) == len(y) and all(np.array_equal(f, g) for f, g in zip(x, y)) for x, y in zip(va, vb))
    assert [r["events"] for r in a] != [r["events"] for r in c]
    assert all(r["policy"] == "random" for r in a)


def test_policy_and_labeler_reset_at_each_episode_start(tmp_path):
    calls = []

    class Policy:
        name = "scripted"

        def reset(self, obs, info):
            calls.append(("policy", int(obs[0]), info["pos"]))

        def __call__(self, obs, info):
            return 1

    lab = Labeler()
    p = record_rollouts(Walk(), tmp_path, label_fn=lab, episodes=3, policy=Policy(), video=False)
    rows = check_v2(p)
    assert calls == [("policy", 0, 0)] * 3 and lab.resets == [0, 0, 0]
    assert [r["word"] for r in rows] == [["right"] * 8 + ["right", "goal"]] * 3
    assert all(r["policy"] == "scripted" and "video" not in r and r["terminated"] for r in rows)
    assert all("time_s" not in e for r in rows for e in r["events"])


def test_score_fn_sees_word_infos_and_return(tmp_path):
    got = []

    def score(word, infos, ret):
        got.append((list(word), [i["a"] for i in infos], ret))
        return {"return": len(infos), "note": "x"}

    p = record_rollouts(Walk(limit=5), tmp_path, label_fn=Labeler(), episodes=2, seed=3, video=False,
                        score_fn=score)
    rows = check_v2(p)
    for r, (word, actions, ret) in zip(rows, got):
        assert word == r["word"] and len(actions) == r["steps"] and ret == r["env_return"]
        assert r["hidden"] == {"return": float(r["steps"]), "note": "x"}
    with pytest.raises(ValueError, match="score_fn returned"):
        record_rollouts(Walk(limit=5), tmp_path / "bad", label_fn=Labeler(), episodes=1, video=False,
                        score_fn=lambda w, i, r: float("nan"))


def test_each_rollout_is_on_disk_before_the_next_starts(tmp_path):
    need_av()
    out = tmp_path / "out"
    checked = []

    class Policy:
        def reset(self, obs, info):
            # episode k starts: rollouts 0..k-1 must be complete on disk (line and playable video)
            rows = lines(out / "rollouts.jsonl")
            assert [r["id"] for r in rows] == list(range(len(rows)))
            for r in rows:
                _, frames = decode(out / r["video"])
                assert len(frames) == r["steps"] + 1
            # only this episode's video is still being written
            assert [v.name for v in (out / "videos").glob("*.partial")] == [f"{len(rows):06d}.mp4.partial"]
            checked.append(len(rows))

        def __call__(self, obs, info):
            return 1

    record_rollouts(Walk(render_mode="rgb_array"), out, label_fn=Labeler(), episodes=3, policy=Policy())
    assert checked == [0, 1, 2]


def test_wrapper_records_while_a_trainer_steps(tmp_path):
    need_av()
    env = RecordRollouts(Walk(render_mode="rgb_array", limit=6), tmp_path, Labeler(), policy="ppo",
                         episode_trigger=lambda i: i % 2 == 0,
                         score_fn=lambda w, i, r: float(len(w)))
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=10)
    episodes = 0
    while episodes < 4:  # a trainer's loop: step, reset when done
        obs, r, term, trunc, info = env.step(int(rng.integers(3)))
        if term or trunc:
            episodes += 1
            obs, info = env.reset()
    env.step(1)
    env.step(1)
    env.reset()  # episode 4 cut short by a reset: written, neither terminated nor truncated
    env.step(1)
    env.reset()  # episode 5 is not recorded
    env.step(2)
    env.close()  # episode 6 is open: written the same way
    rows = check_v2(env.path)
    assert len(rows) == 4  # episodes 0, 2, 4, 6
    assert rows[0]["env"]["seed"] == 10 and all("seed" not in r["env"] for r in rows[1:])
    assert all(r["policy"] == "ppo" for r in rows)
    assert all(r["terminated"] or r["truncated"] for r in rows[:2])
    assert [(r["steps"], r["terminated"], r["truncated"]) for r in rows[2:]] == [(2, False, False), (1, False, False)]
    assert rows[2]["word"] == ["right", "right"] and rows[3]["word"] == ["press"]
    assert rows[3]["hidden"] == {"return": 1.0}
    for r in rows:
        assert len(decode(tmp_path / r["video"])[1]) == r["steps"] + 1


def test_if_exists(tmp_path):
    kw = dict(label_fn=Labeler(), episodes=2, video=False, seed=0)
    p = record_rollouts(Walk(limit=4), tmp_path, **kw)
    with pytest.raises(FileExistsError, match="if_exists='append'"):
        record_rollouts(Walk(limit=4), tmp_path, **kw)
    record_rollouts(Walk(limit=4), tmp_path, if_exists="append", **kw)
    assert [r["id"] for r in check_v2(p)] == [0, 1, 2, 3]
    record_rollouts(Walk(limit=4), tmp_path, if_exists="overwrite", **kw)
    assert [r["id"] for r in check_v2(p)] == [0, 1]


def test_bad_input_is_named(tmp_path):
    if HAVE_AV:
        with pytest.raises(ValueError, match="render_mode='rgb_array'"):
            record_rollouts(Walk(), tmp_path / "a", label_fn=Labeler(), episodes=1)
    with pytest.raises(TypeError, match="label_fn returned 3 at step 1 of rollout 0"):
        record_rollouts(Walk(), tmp_path / "b", label_fn=lambda *a: 3, episodes=1, video=False)
    with pytest.raises(ValueError, match="episodes"):
        record_rollouts(Walk(), tmp_path / "c", label_fn=Labeler(), episodes=-1, video=False)


def test_missing_extra_is_a_clear_error(tmp_path):
    """Without PyAV: `import tp2p` and `tp2p.record` work, events-only recording works, and
    video=True says which extra to install."""
    code = f"""
import sys
sys.modules["av"] = None  # as if PyAV were not installed
sys.path.insert(0, {str(Path(__file__).parent)!r})
import tp2p, tp2p.record
from test_record import Walk, Labeler
p = tp2p.record.record_rollouts(Walk(), {str(tmp_path)!r}, label_fn=Labeler(), episodes=1, video=False)
assert p.exists()
try:
    tp2p.record.record_rollouts(Walk(render_mode="rgb_array"), {str(tmp_path / "v")!r}, label_fn=Labeler(), episodes=1)
except tp2p.record.MissingExtraError as e:
    print(e)
else:
    raise SystemExit("no error")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "'record' extra" in out.stdout and "pip install './python[record]'" in out.stdout
    assert issubclass(MissingExtraError, ImportError)


def test_robot_log_converter(tmp_path):
    need_av()
    # a "robot" video: 21 frames at 5 fps, made by the recorder's own writer
    from tp2p.record._video import VideoWriter

    w = VideoWriter(tmp_path / "run.mp4", 5)
    for i in range(21):
        w.add(np.full((16, 16, 3), 10 * i, dtype=np.uint8))
    w.close()
    csv_path = tmp_path / "run.csv"
    csv_path.write_text("time_s,event,note\n0.0,start,\n1.25,pickup_key,x\n1.3,,blank\n4.0,reach_goal,\n")
    out = tmp_path / "rollouts.jsonl"
    from_log(tmp_path / "run.mp4", csv_path, out, env={"id": "my-robot"})
    from_log(tmp_path / "run.mp4", [(0.5, "a")], out, fps=5, steps=20)
    rows = check_v2(out, logged=True)
    assert rows[0]["events"] == [
        {"t": 1, "event": "start", "time_s": 0.0},
        {"t": 7, "event": "pickup_key", "time_s": 1.25},
        {"t": 20, "event": "reach_goal", "time_s": 4.0},
    ]
    assert rows[0]["steps"] == 20 and rows[0]["fps"] == 5.0 and rows[0]["video"] == "run.mp4"
    assert rows[0]["source"] == "robot-log" and rows[0]["env"] == {"id": "my-robot"}
    assert rows[1]["events"] == [{"t": 3, "event": "a", "time_s": 0.5}]
    # bad rows are named by file and line; nothing is written
    csv_path.write_text("time_s,event\n1.0,a\n0.5,b\n")
    with pytest.raises(ValueError, match=r"run.csv:3: time_s = 0.5 is before"):
        from_log(tmp_path / "run.mp4", csv_path, out)
    csv_path.write_text("time_s,event\n9.0,late\n")
    with pytest.raises(ValueError, match=r"run.csv:2: .*after the video's end"):
        from_log(tmp_path / "run.mp4", csv_path, out)
    assert len(lines(out)) == 2
    # the command line: exit 2 with the message, and a good run
    cli = [sys.executable, "-m", "tp2p.record.convert"]
    bad = subprocess.run(cli + ["--out", str(tmp_path / "o.jsonl"), str(tmp_path / "run.mp4"), str(csv_path)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "after the video's end" in bad.stderr
    assert not (tmp_path / "o.jsonl").exists()
    csv_path.write_text("time_s,event\n2.0,x\n")
    ok = subprocess.run(cli + ["--out", str(tmp_path / "o.jsonl"), str(tmp_path / "run.mp4"), str(csv_path)],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert check_v2(tmp_path / "o.jsonl", logged=True)[0]["events"] == [{"t": 10, "event": "x", "time_s": 2.0}]


def test_minigrid_doorkey_videos(tmp_path):
    """The real Minigrid: DoorKey-5x5 rendered (160×160) and recorded with random actions."""
    need(importlib.util.find_spec("minigrid") is not None, "minigrid is not installed")
    need_av()
    import minigrid  # noqa: F401  (registers the environments)

    env = gymnasium.make("MiniGrid-DoorKey-5x5-v0", render_mode="rgb_array", max_steps=30)
    p = record_rollouts(env, tmp_path, label_fn=lambda o, a, n, i: None, episodes=2, seed=0)
    rows = check_v2(p)
    for r in rows:
        assert r["env"]["id"] == "MiniGrid-DoorKey-5x5-v0" and r["fps"] == 10.0
        fps, frames = decode(tmp_path / r["video"])
        assert len(frames) == r["steps"] + 1 and frames[0].shape == (160, 160, 3)
