"""Algorithm 1 on MiniGrid-DoorKey-8x8-v0, an environment the warehouse code never saw.

    python python/examples/doorkey.py --out doorkey-run                  # the whole example
    python python/examples/doorkey.py --out /tmp/dk --short              # what .ci/run runs

1. record candidate behaviours with a scripted DoorKey solver of this file that aims at a random
   ordering of sub-goals, with random slips (tp2p.record, one MP4 per rollout), each labelled
   by `DoorKeyLabeler` (events read from Minigrid's own objects) and given a simulated ground
   truth `hidden.return` (`doorkey_return`);
2. simulate 15 answers of an oracle (`tp2p label FILE --simulate oracle --budget 15` where the CLI
   reads v2 files; else this file's stand-in, `simulate_oracle`);
3. infer sigma_max (`tp2p.infer`) and compile it (`InferResult.compile`);
4. train `wfa-paper` and `plain` with the project's PPO (`tp2p.learn.train`), 5 seeds each, and
   write the curves (SVG), a CSV and a table (frames to 90%, final success).

Steps 2–3 are repeated for --pipeline-seeds seeds (events only, no videos) to count how often
sigma_max is the true task. Everything is seeded.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shutil
import subprocess
import sys
import time
from collections import deque
from pathlib import Path
from typing import List, Optional

import gymnasium
import minigrid  # noqa: F401  (registers MiniGrid-*)
import numpy as np
from minigrid.core.constants import DIR_TO_VEC
from minigrid.core.world_object import Door, Goal, Key

import tp2p
import tp2p.record

ENV_ID = "MiniGrid-DoorKey-8x8-v0"
EVENTS = ["pickup_key", "drop_key", "open_door", "close_door", "reach_goal"]
TRUE_TASK = ["pickup_key", "open_door", "reach_goal"]
LEFT, RIGHT, FORWARD, PICKUP, DROP, TOGGLE = range(6)


# --- the labeling function L ------------------------------------------------------------------


class DoorKeyLabeler:
    """L for DoorKey: the step's event from Minigrid's objects (what is carried, whether the
    door is open, where the agent is), by comparing with the state before the step."""

    def __init__(self, env: gymnasium.Env):
        self.env = env.unwrapped
        self.prev = None

    def _snapshot(self):
        u = self.env
        door = next(o for o in u.grid.grid if isinstance(o, Door))
        cell = u.grid.get(*u.agent_pos)
        return (isinstance(u.carrying, Key), bool(door.is_open), isinstance(cell, Goal))

    def reset(self, obs, info):
        self.prev = self._snapshot()

    def __call__(self, obs, action, next_obs, info) -> Optional[str]:
        (key0, open0, goal0), (key1, open1, goal1) = self.prev, self._snapshot()
        self.prev = (key1, open1, goal1)
        fired = [
            name
            for name, hit in (
                ("pickup_key", key1 and not key0),
                ("drop_key", key0 and not key1),
                ("open_door", open1 and not open0),
                ("close_door", open0 and not open1),
                ("reach_goal", goal1 and not goal0),
            )
            if hit
        ]
        assert len(fired) <= 1, fired  # one action changes one thing
        return fired[0] if fired else None


def doorkey_return(word: List[str], infos, env_return: float) -> float:
    """The simulated ground truth: sub-tasks of the true task done in order (0–3), minus 0.25 per
    other event (a person prefers the clean behaviour among those that finish)."""
    stage = 0
    for e in word:
        if stage < len(TRUE_TASK) and e == TRUE_TASK[stage]:
            stage += 1
    return stage - 0.25 * (len(word) - stage)


# --- the candidate generator ------------------------------------------------------------------


def _passable(cell) -> bool:
    return cell is None or isinstance(cell, Goal) or (isinstance(cell, Door) and cell.is_open)


def first_action(u, target, face: bool) -> Optional[int]:
    """BFS over (x, y, dir): the first action of a shortest way to stand on `target` (face=False)
    or to face it (face=True); None when unreachable or already there."""
    start = (int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir))

    def done(s):
        x, y, d = s
        if not face:
            return (x, y) == target
        dx, dy = DIR_TO_VEC[d]
        return (x + dx, y + dy) == target

    if done(start):
        return None
    seen = {start: None}
    todo = deque([start])
    while todo:
        s = todo.popleft()
        x, y, d = s
        dx, dy = DIR_TO_VEC[d]
        moves = [(LEFT, (x, y, (d - 1) % 4)), (RIGHT, (x, y, (d + 1) % 4))]
        if _passable(u.grid.get(x + dx, y + dy)):
            moves.append((FORWARD, (x + dx, y + dy, d)))
        for a, n in moves:
            if n in seen:
                continue
            seen[n] = (s, a)
            if done(n):
                while seen[n][0] != start:
                    n = seen[n][0]
                return seen[n][1]
            todo.append(n)
    return None


class CandidatePolicy:
    """A scripted DoorKey solver that aims at a random ordering of sub-goals: the true order
    `pickup_key open_door reach_goal` with probability `p_true`, else 1–4 of the five sub-goals
    in random order; with a per-rollout slip rate (0, 0.05 or 0.15) it takes a random action
    instead; when nothing of its ordering is left it wanders 2–8 random steps and stops."""

    name = "scripted-doorkey"

    def __init__(self, env: gymnasium.Env, seed: int, p_true: float = 0.35):
        self.u = env.unwrapped
        self.rng = np.random.default_rng(seed)
        self.p_true = p_true

    def reset(self, obs, info):
        r = self.rng
        if r.random() < self.p_true:
            self.todo = list(TRUE_TASK)
        else:
            self.todo = [EVENTS[i] for i in r.permutation(len(EVENTS))[: r.integers(1, 5)]]
        self.slip = float(r.choice([0.0, 0.05, 0.15]))
        self.wander = int(r.integers(2, 9))
        self.turns = 0

    def __call__(self, obs, info):
        if self.rng.random() < self.slip:
            return int(self.rng.integers(6))
        while self.todo:
            a = self._toward(self.todo[0])
            if a is not None:
                return a
            self.todo.pop(0)
            self.turns = 0
        if self.wander > 0:
            self.wander -= 1
            return int(self.rng.integers(6))
        return tp2p.record.STOP

    def _toward(self, goal: str) -> Optional[int]:
        """The next action for `goal`, or None when it is done or cannot be done from here."""
        u = self.u
        door = next(((x, y), o) for x, y in itertools.product(range(u.width), range(u.height))
                    if isinstance(o := u.grid.get(x, y), Door))
        carrying = isinstance(u.carrying, Key)
        if goal == "pickup_key":
            key = next(((x, y) for x, y in itertools.product(range(u.width), range(u.height))
                        if isinstance(u.grid.get(x, y), Key)), None)
            if carrying or key is None:
                return None
            return self._face_then(key, PICKUP)
        if goal in ("open_door", "close_door"):
            (pos, d) = door
            want_open = goal == "open_door"
            if d.is_open == want_open or (want_open and d.is_locked and not carrying):
                return None
            return self._face_then(pos, TOGGLE)
        if goal == "reach_goal":
            return first_action(u, (u.width - 2, u.height - 2), face=False)
        if goal == "drop_key":
            if not carrying or self.turns >= 4:
                return None
            if u.grid.get(*u.front_pos) is None:
                return DROP
            self.turns += 1
            return LEFT
        raise ValueError(goal)

    def _face_then(self, target, action) -> Optional[int]:
        dx, dy = DIR_TO_VEC[self.u.agent_dir]
        if (int(self.u.agent_pos[0]) + dx, int(self.u.agent_pos[1]) + dy) == tuple(target):
            return action
        return first_action(self.u, tuple(target), face=True)


# --- Algorithm 1, step by step ---------------------------------------------------------------


def record_candidates(out: Path, n: int, seed: int, video: bool) -> Path:
    """`n` candidate behaviours of DoorKey-8x8 (layout seeds seed·1000 + i) → out/rollouts.jsonl."""
    env = gymnasium.make(ENV_ID, render_mode="rgb_array" if video else None)
    return tp2p.record.record_rollouts(
        env, out, label_fn=DoorKeyLabeler(env), episodes=n, policy=CandidatePolicy(env, seed),
        seed=seed * 1000, video=video, score_fn=doorkey_return, progress=False, if_exists="overwrite",
    )


def cli_reads_v2(tp2p_bin: Optional[str], rollouts: Path) -> bool:
    if not tp2p_bin:
        return False
    probe = subprocess.run([tp2p_bin, "label", str(rollouts), "--simulate", "oracle", "--budget", "1",
                            "--out", os.devnull + ".tp2p-probe"], capture_output=True, text=True)
    return probe.returncode == 0


def simulate(tp2p_bin: Optional[str], rollouts: Path, prefs: Path, budget: int, seed: int) -> str:
    """15 (budget) simulated oracle answers → prefs; the CLI when it reads v2 files."""
    if prefs.exists():
        prefs.unlink()
    if tp2p_bin is not None:
        run = subprocess.run([tp2p_bin, "label", str(rollouts), "--simulate", "oracle", "--budget", str(budget),
                              "--seed", str(seed), "--out", str(prefs)], capture_output=True, text=True)
        if run.returncode == 0:
            return "tp2p label --simulate oracle"
        if prefs.exists():
            prefs.unlink()
    simulate_oracle(rollouts, prefs, budget, seed)
    return "simulate_oracle (stand-in)"


def simulate_oracle(rollouts: Path, prefs: Path, budget: int, seed: int) -> None:
    """Stand-in for `tp2p label --simulate oracle` until it reads v2 files: B-Pref's oracle
    (higher hidden.return wins, equal returns tie) on pairs of rollouts with distinct words,
    uniformly among such word pairs, each pair once, in the prefs format `tp2p infer` reads."""
    rows = [json.loads(x) for x in rollouts.read_text().splitlines()]
    by_word = {}
    for r in rows:
        by_word.setdefault(tuple(r["word"]), []).append(r)
    words = sorted(by_word)
    rng = np.random.default_rng(seed)
    pairs = [(a, b) for a, b in itertools.combinations(range(len(words)), 2)]
    order = rng.permutation(len(pairs))[:budget]
    with open(prefs, "w") as f:
        for q, k in enumerate(order):
            i, j = pairs[k]
            a = by_word[words[i]][rng.integers(len(by_word[words[i]]))]
            b = by_word[words[j]][rng.integers(len(by_word[words[j]]))]
            if rng.random() < 0.5:
                a, b = b, a
            ra, rb = a["hidden"]["return"], b["hidden"]["return"]
            win, lose = (a, b) if ra >= rb else (b, a)
            line = {"preferred": win["word"], "rejected": lose["word"], "annotator": "simulated-oracle",
                    "id": f"q{q}:r{win['id']}-r{lose['id']}"}
            if ra == rb:
                line["tie"] = True
            f.write(json.dumps(line) + "\n")


def pipeline(out: Path, seed: int, n: int, budget: int, video: bool, tp2p_bin: Optional[str]) -> dict:
    """Record → simulate → infer → compile for one seed; the task file is out/task.wfa."""
    t0 = time.perf_counter()
    rollouts = record_candidates(out, n, seed, video)
    t_rec = time.perf_counter() - t0
    how = simulate(tp2p_bin, rollouts, out / "prefs.jsonl", budget, seed)
    result = tp2p.infer(out / "prefs.jsonl")
    task = result.compile(events=EVENTS)
    task.save(str(out / "task.wfa"))
    words = {tuple(json.loads(x)["word"]) for x in rollouts.read_text().splitlines()}
    return {"seed": seed, "sigma_max": result.sigma_max, "correct": result.sigma_max == TRUE_TASK,
            "p_best": result.p_best, "distinct_words": len(words), "simulated_by": how,
            "record_s": round(t_rec, 2), "task": task}


# --- training with the project's PPO ---------------------------------------------------------


def make_env():
    return gymnasium.make(ENV_ID)


def train(task, arm: str, frames: int, seed: int, eval_episodes: int) -> dict:
    """tp2p.learn.train on DoorKey-8x8 wrapped with `task` and DoorKeyLabeler."""
    import tp2p.learn  # noqa: PLC0415  (the learn helper's module; see the README)

    return tp2p.learn.train(make_env, task=task, make_labeler=DoorKeyLabeler, arm=arm, frames=frames,
                            seed=seed, eval_episodes=eval_episodes)


def have_learner() -> bool:
    try:
        import tp2p.learn  # noqa: F401, PLC0415
    except ImportError:
        return False
    return hasattr(tp2p.learn, "train")


COLOURS = {"wfa-paper": "#1f77b4", "plain": "#d62728"}


def curves_svg(runs: List[dict], path: Path, frames: int) -> None:
    """Training success (last 100 episodes) against frames, one line per run."""
    w, h, m = 640, 360, 48
    xs = lambda f: m + (w - 2 * m) * f / max(frames, 1)  # noqa: E731
    ys = lambda s: h - m - (h - 2 * m) * s  # noqa: E731
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<line x1="{m}" y1="{h - m}" x2="{w - m}" y2="{h - m}" stroke="black"/>',
           f'<line x1="{m}" y1="{m}" x2="{m}" y2="{h - m}" stroke="black"/>',
           f'<line x1="{m}" y1="{ys(0.9):.1f}" x2="{w - m}" y2="{ys(0.9):.1f}" stroke="#999" stroke-dasharray="4 4"/>',
           f'<text x="{w / 2}" y="{h - 12}" text-anchor="middle">frames (max {frames:,})</text>',
           f'<text x="14" y="{h / 2}" transform="rotate(-90 14 {h / 2})" text-anchor="middle">training success, last 100 episodes</text>',
           f'<text x="{w / 2}" y="20" text-anchor="middle">{ENV_ID}: wfa-paper vs plain (tp2p.learn.train)</text>']
    for s in (0, 0.5, 0.9, 1):
        out.append(f'<text x="{m - 6}" y="{ys(s) + 4:.1f}" text-anchor="end">{s:g}</text>')
    for r in runs:
        pts = " ".join(f"{xs(p['frames']):.1f},{ys(p['success']):.1f}" for p in r["log"])
        out.append(f'<polyline fill="none" stroke="{COLOURS.get(r["arm"], "black")}" stroke-width="1.5" '
                   f'points="{pts}"><title>{r["arm"]} seed {r["seed"]}</title></polyline>')
    for i, (arm, c) in enumerate(COLOURS.items()):
        out.append(f'<text x="{w - m - 90}" y="{m + 16 * i + 10}" fill="{c}">— {arm}</text>')
    out.append("</svg>")
    path.write_text("\n".join(out) + "\n")


def table(runs: List[dict], horizon: int) -> str:
    """Markdown: per arm and seed, frames to 90% (training), final evaluation success."""
    lines = ["| arm | seed | sigma_max | frames to 90% (training) | final eval success | frames/s |",
             "|---|---|---|---|---|---|"]
    for r in runs:
        f90 = r.get("frames_to_90")
        lines.append(f"| {r['arm']} | {r['seed']} | {' '.join(r.get('sigma_max') or []) or '—'} | "
                     f"{'—' if f90 is None else f'{f90:,}'} | {r['success_rate']:.0%} | {r['frames_per_s']:,.0f} |")
    for arm in COLOURS:
        mine = [r for r in runs if r["arm"] == arm]
        if mine:
            ok = sum(1 for r in mine if r["success_rate"] >= 0.9 and r["frames"] <= horizon)
            lines.append(f"| **{arm}** | {len(mine)} seeds | | reached 90%: "
                         f"{sum(1 for r in mine if r.get('frames_to_90') is not None)} | "
                         f"≥ 90% eval at {horizon:,}: {ok} of {len(mine)} | |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("doorkey-run"))
    ap.add_argument("--candidates", type=int, default=40, help="rollouts recorded per seed")
    ap.add_argument("--budget", type=int, default=15, help="simulated answers")
    ap.add_argument("--pipeline-seeds", type=int, default=10, help="seeds of record → simulate → infer")
    ap.add_argument("--train-seeds", type=int, default=5)
    ap.add_argument("--frames", type=int, default=300_000)
    ap.add_argument("--eval-episodes", type=int, default=100)
    ap.add_argument("--arms", default="wfa-paper,plain")
    ap.add_argument("--short", action="store_true", help="CI: 12 candidates, 2 pipeline seeds, 1 train seed, 4,096 frames")
    ap.add_argument("--tp2p", default=os.environ.get("TP2P_BIN") or shutil.which("tp2p"), help="the tp2p CLI")
    a = ap.parse_args(argv)
    if a.short:
        a.candidates, a.pipeline_seeds, a.train_seeds, a.frames, a.eval_episodes = 12, 2, 1, 4096, 5
    a.out.mkdir(parents=True, exist_ok=True)
    summary = {"env": ENV_ID, "true_task": TRUE_TASK, "pipeline": [], "runs": []}
    for s in range(a.pipeline_seeds):  # seed 0 with videos: the candidates a person would label
        p = pipeline(a.out / f"seed{s}", s, a.candidates, a.budget, s == 0, a.tp2p)
        summary["pipeline"].append({k: v for k, v in p.items() if k != "task"})
        print(f"seed {s}: {p['distinct_words']} distinct words, sigma_max {' '.join(p['sigma_max'])} "
              f"({'right' if p['correct'] else 'WRONG'}; P(best) {p['p_best']}; answers by {p['simulated_by']}; "
              f"recorded in {p['record_s']} s)", flush=True)
    right = sum(p["correct"] for p in summary["pipeline"])
    print(f"sigma_max right in {right} of {a.pipeline_seeds} seeds")
    if not have_learner():
        print("tp2p.learn.train is not available in this build: training skipped (record → simulate → "
              "infer → compile done)")
        (a.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        return 0
    for arm in a.arms.split(","):
        for s in range(a.train_seeds):
            task = tp2p.TaskFile.load(str(a.out / f"seed{s % a.pipeline_seeds}" / "task.wfa"))
            r = train(task, arm, a.frames, s, a.eval_episodes)
            summary["runs"].append(r)
            print(f"{arm} seed {s}: eval success {r['success_rate']:.0%}, frames to 90% {r['frames_to_90']}, "
                  f"{r['frames_per_s']:,.0f} frames/s", flush=True)
    curves_svg(summary["runs"], a.out / "doorkey.svg", a.frames)
    (a.out / "doorkey.md").write_text(table(summary["runs"], a.frames))
    (a.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(table(summary["runs"], a.frames))
    return 0


if __name__ == "__main__":
    sys.exit(main())
