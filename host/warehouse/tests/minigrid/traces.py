"""Record action traces on the real Minigrid library (the reference `warehouse_minigrid.py`).

Each output line (JSON) is one episode: the configuration, the seed, the layout Minigrid drew
for `env.reset(seed=seed)`, the reset observation, the actions, and after every action the
observation (147 image bytes as hex + direction), reward (and its IEEE-754 bits), terminated,
truncated and the ground-truth stage. `host/warehouse/tests/warehouse_minigrid.rs` replays the actions in
the Rust environment and compares every field step by step.

Trace kinds: `rule:*` scripted situations that exercise one Minigrid rule each (locked door
without the key, drop onto a door, re-closing, toggling the box, walls, truncation, wrong box
pickup in both modes, `done`), `solve:*` the reference's scripted solver, `noisy-solve:*` that
solver with random actions between its phases, `random:*` uniformly random actions, and `walk:*`
random goal-directed walks (go to the key, the door, the box or a random cell with random turns, then
a random interaction), which reach every stage and every rule at random times.

    python traces.py --out traces.jsonl                 # the committed fixture (small)
    python traces.py --out big.jsonl --solve-seeds 100 --rule-seeds 30 \\
        --randoms 200 --walks 300 --size-seeds 20 --walk-len 660 --seed-base 10000   # CI's live run
"""
from __future__ import annotations

import argparse
import json
import struct
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from warehouse_minigrid import DIRS, WarehouseEnv, _bfs, _turn_to  # noqa: E402

L, R, F, PICK, DROP, TOG, DONE = range(7)
SIZES = [(7, 4), (9, 5), (13, 7), (16, 9)]


class Recorder:
    def __init__(self, name, seed, **cfg):
        self.cfg = dict(width=11, height=6, max_steps=None, wrong_pickup="terminate", n_actions=6)
        self.cfg.update(cfg)
        self.env = WarehouseEnv(**self.cfg)
        self.cfg["max_steps"] = self.env.max_steps
        obs, _ = self.env.reset(seed=seed)
        u = self.env
        self.rec = {
            "name": name,
            "seed": seed,
            "config": self.cfg,
            "layout": {
                "door_y": int(u.door_y),
                "key": [int(v) for v in u.key.cur_pos],
                "box": [int(v) for v in u.box.cur_pos],
                "agent": [int(v) for v in u.agent_pos],
                "dir": int(u.agent_dir),
            },
            "reset": self._obs(obs),
            "actions": [],
            "steps": [],
        }
        self.done = False

    @staticmethod
    def _obs(obs):
        img = obs["image"]
        assert img.shape == (7, 7, 3) and img.dtype == np.uint8
        return [img.tobytes().hex(), int(obs["direction"])]

    def act(self, a):
        if self.done:
            return
        obs, r, term, trunc, info = self.env.step(a)
        bits = struct.unpack("<Q", struct.pack("<d", float(r)))[0]
        self.rec["actions"].append(int(a))
        self.rec["steps"].append(self._obs(obs) + [bits, bool(term), bool(trunc), int(info["stage"])])
        self.done = term or trunc

    def acts(self, seq):
        for a in seq:
            self.act(a)

    # -- navigation on the live grid (BFS over passable cells, as the reference's solver)
    def turn_to(self, d):
        self.acts(_turn_to(self.env, d))

    def goto(self, cell):
        u = self.env
        path = _bfs(u, u.agent_pos, lambda c: c == tuple(cell))
        if path is None:
            return False
        for a, b in zip(path, path[1:]):
            if self.done:
                return False
            self.turn_to(DIRS.index((b[0] - a[0], b[1] - a[1])))
            self.act(F)
        return True

    def face(self, target):
        u = self.env
        tx, ty = target
        path = _bfs(u, u.agent_pos, lambda c: abs(c[0] - tx) + abs(c[1] - ty) == 1)
        if path is None:
            return False
        if not self.goto(path[-1]):
            return False
        c = path[-1]
        self.turn_to(DIRS.index((tx - c[0], ty - c[1])))
        return True

    def door(self):
        return (self.env.split, self.env.door_y)

    def key(self):
        return tuple(int(v) for v in self.env.key.cur_pos)

    def box(self):
        return tuple(int(v) for v in self.env.box.cur_pos)

    def free_dir(self, prefer=(1, 3, 0, 2)):
        """Turn to a direction whose front cell is empty; returns False if none."""
        for d in prefer:
            u = self.env
            dx, dy = DIRS[d]
            if u.grid.get(u.agent_pos[0] + dx, u.agent_pos[1] + dy) is None:
                self.turn_to(d)
                return True
        return False

    def into_room2(self):
        """Key in hand: open the door and stand at (split+1, door_y)."""
        self.face(self.key())
        self.act(PICK)
        self.face(self.door())
        self.act(TOG)
        self.goto((self.env.split + 1, self.env.door_y))


def solve(seed, **cfg):
    size = f"{cfg['width']}x{cfg['height']}:" if cfg else ""
    r = Recorder(f"solve:{size}{seed}", seed, **cfg)
    r.into_room2()
    r.turn_to(2)
    r.act(TOG)
    r.free_dir((1, 3, 0))
    r.act(DROP)
    r.face(r.box())
    r.act(PICK)
    assert r.rec["steps"][-1][2] != 0, "scripted solver failed"
    return r.rec


def rules(seed):
    out = []

    r = Recorder(f"rule:locked-door-without-key:{seed}", seed)
    r.face(r.door())
    r.acts([TOG, F, TOG, PICK, DROP, L, R])  # nothing opens, nothing moves
    r.face(r.key())
    r.act(PICK)
    r.face(r.door())
    r.acts([TOG, F, L, R, R, L])  # unlocked and open; stand in the doorway, look both ways
    out.append(r.rec)

    r = Recorder(f"rule:drop-onto-door:{seed}", seed)
    r.face(r.key())
    r.act(PICK)
    r.face(r.door())
    r.acts([DROP, TOG, DROP, TOG, DROP, TOG, F, DROP])  # locked, open, closed, open: never
    r.turn_to(0)
    r.acts([F, R, R, DROP])  # drop in front of the door from room 2
    out.append(r.rec)

    r = Recorder(f"rule:reclose-and-no-relock:{seed}", seed)
    r.face(r.key())
    r.act(PICK)
    r.face(r.door())
    r.acts([TOG, TOG, TOG, TOG])  # open, close, open, close
    r.free_dir()
    r.act(DROP)  # put the key down: the door must not lock again
    r.face(r.door())
    r.acts([TOG, TOG, TOG, F, F])
    out.append(r.rec)

    r = Recorder(f"rule:toggle-box:{seed}", seed)
    r.into_room2()
    r.face(r.box())
    r.acts([TOG, PICK, TOG, F, L, L, F])  # the box vanishes; its cell is floor
    out.append(r.rec)

    r = Recorder(f"rule:pickup-while-carrying:{seed}", seed)
    r.into_room2()
    r.face(r.box())
    r.act(PICK)  # hands full (the key): no pickup
    r.free_dir()
    r.act(DROP)
    r.face(r.box())
    r.act(PICK)  # wrong pickup (stage < 5) ends the episode with reward 0
    out.append(r.rec)

    r = Recorder(f"rule:wrong-pickup-continue:{seed}", seed, wrong_pickup="continue")
    r.into_room2()
    r.free_dir()
    r.act(DROP)
    r.face(r.box())
    r.acts([PICK, PICK, TOG])
    r.free_dir((3, 0, 1, 2))
    r.acts([DROP, PICK, DROP, R, R, DROP])
    r.face(r.key())
    r.acts([PICK, TOG])
    out.append(r.rec)

    r = Recorder(f"rule:walls:{seed}", seed)
    for d in range(4):
        r.turn_to(d)
        r.acts([F] * 6 + [PICK, TOG, DROP])
    out.append(r.rec)

    r = Recorder(f"rule:truncation:{seed}", seed, max_steps=25)
    r.acts([L, F, R, F, TOG, PICK] * 10)
    out.append(r.rec)

    r = Recorder(f"rule:done-until-truncation:{seed}", seed, n_actions=7, max_steps=40)
    r.acts([DONE, L, DONE, F] * 20)
    out.append(r.rec)

    r = Recorder(f"rule:regress:{seed}", seed)
    r.into_room2()
    r.turn_to(2)
    r.act(TOG)  # stage 4
    r.act(TOG)  # reopen: back to 3
    r.act(TOG)
    r.free_dir((1, 3, 0))
    r.act(DROP)  # stage 5
    r.acts([PICK, DROP, L, L])  # pick the key up again: regress
    r.face(r.door())
    r.acts([TOG, F, F])  # back to room 1
    out.append(r.rec)
    return out


def noisy_solve(seed, rng):
    """The scripted solver with random actions between its phases (different step counts)."""
    r = Recorder(f"noisy-solve:{seed}", seed)

    def noise():
        for _ in range(int(rng.integers(0, 6))):
            r.act(int(rng.choice([L, R, F, DROP, PICK], p=[0.3, 0.3, 0.3, 0.05, 0.05])))

    phases = [
        lambda: r.face(r.key()), lambda: r.act(PICK), lambda: r.face(r.door()), lambda: r.act(TOG),
        lambda: r.goto((r.env.split + 1, r.env.door_y)), lambda: r.turn_to(2), lambda: r.act(TOG),
        lambda: r.free_dir((1, 3, 0)), lambda: r.act(DROP), lambda: r.face(r.box()),
        lambda: r.act(PICK),
    ]
    for k, phase in enumerate(phases):
        if k in (0, 2, 4, 9):
            noise()
        phase()
    return r.rec


def uniform(seed, max_len, rng):
    """Uniformly random actions (the reference's throughput policy), until the episode ends."""
    r = Recorder(f"random:{seed}", seed)
    while not r.done and len(r.rec["actions"]) < max_len:
        r.act(int(rng.integers(0, 6)))
    return r.rec


def walk(seed, max_len, rng, **cfg):
    """Random goal-directed walk: repeatedly go to a random target and interact at random."""
    size = f"{cfg['width']}x{cfg['height']}:" if cfg else ""
    r = Recorder(f"walk:{size}{seed}", seed, n_actions=7 if seed % 5 == 0 else 6, **cfg)
    u = r.env
    while not r.done and len(r.rec["actions"]) < max_len:
        kind = rng.integers(0, 6)
        if kind == 0:
            if u.carrying is not u.key:
                r.face(r.key())
        elif kind == 1:
            r.face(r.door())
        elif kind == 2:
            if u.box.cur_pos is not None and u.grid.get(*u.box.cur_pos) is u.box:
                r.face(r.box())
        elif kind == 3:
            cell = (int(rng.integers(1, u.width - 1)), int(rng.integers(1, u.height - 1)))
            r.goto(cell)
        for _ in range(int(rng.integers(0, 3))):
            r.act(int(rng.integers(0, 3)))  # random turns/moves as noise
        p = np.array([0.05, 0.05, 0.1, 0.3, 0.2, 0.3])
        r.act(int(rng.choice(6, p=p)))
    return r.rec


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--solve-seeds", type=int, default=6)
    ap.add_argument("--rule-seeds", type=int, default=3)
    ap.add_argument("--walks", type=int, default=6)
    ap.add_argument("--randoms", type=int, default=3)
    ap.add_argument("--size-seeds", type=int, default=1)
    ap.add_argument("--walk-len", type=int, default=60)
    ap.add_argument("--seed-base", type=int, default=0)
    args = ap.parse_args()
    recs = []
    for s in range(args.solve_seeds):
        recs.append(solve(args.seed_base + s))
    for s in range(args.rule_seeds):
        recs.extend(rules(args.seed_base + 100 + s))
    rng = np.random.default_rng(args.seed_base + 7)
    for s in range(args.solve_seeds):
        recs.append(noisy_solve(args.seed_base + 500 + s, rng))
    for s in range(args.randoms):
        recs.append(uniform(args.seed_base + 2000 + s, args.walk_len, rng))
    for s in range(args.walks):
        recs.append(walk(args.seed_base + 1000 + s, args.walk_len, rng))
    # Other grid sizes (the reference's rules hold for any width >= 7, height >= 4).
    for w, h in SIZES:
        for s in range(args.size_seeds):
            recs.append(solve(args.seed_base + 3000 + s, width=w, height=h))
            recs.append(walk(args.seed_base + 3000 + s, args.walk_len, rng, width=w, height=h))
    with args.out.open("w") as f:
        for rec in recs:
            f.write(json.dumps(rec, separators=(",", ":")) + "\n")
    steps = sum(len(r["actions"]) for r in recs)
    print(f"{len(recs)} traces, {steps} steps -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
