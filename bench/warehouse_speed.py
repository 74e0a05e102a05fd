#!/usr/bin/env python3
"""Steps per second: the Rust warehouse vs the same task on the real Minigrid library (not a test).

Python side: the reference env `host/warehouse/tests/minigrid/warehouse_minigrid.py` (minigrid 3.2.0),
uniformly random actions over its six, `reset()` at every episode end (a fresh random layout),
once through `gym.make("Warehouse-v0")` (the reference's own `throughput`, with gymnasium's
wrappers) and once on the bare `WarehouseEnv`; best of --repeat. Rust side: the release example
`host/warehouse/examples/warehouse_speed.rs`, same policy and resets, with the observation computed every
step (Minigrid's work per `step`) and without it (what a planner pays); best of --repeat.

    python3 -m venv .venv-minigrid && .venv-minigrid/bin/pip install -r host/warehouse/tests/minigrid/requirements.txt
    .venv-minigrid/bin/python bench/warehouse_speed.py [--py-steps 50000] [--rust-steps 5000000]
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "host", "tests", "minigrid"))
from warehouse_minigrid import WarehouseEnv, throughput  # noqa: E402


def bare(n, seed):
    env = WarehouseEnv()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    acts = rng.integers(0, 6, size=n)
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset()
    return n / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--py-steps", type=int, default=50_000)
    ap.add_argument("--rust-steps", type=int, default=5_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "-p", "tp2p-warehouse", "--example", "warehouse_speed"],
        cwd=ROOT, check=True,
    )
    exe = os.path.join(ROOT, "target", "release", "examples", "warehouse_speed")
    out = subprocess.run(
        [exe, str(args.rust_steps), str(args.seed), str(args.repeat)],
        check=True, capture_output=True, text=True,
    )
    rust = json.loads(out.stdout)
    py_make = max(throughput(n=args.py_steps, seed=args.seed + r)[0] for r in range(args.repeat))
    py_bare = max(bare(args.py_steps, args.seed + r) for r in range(args.repeat))

    import gymnasium
    import minigrid

    print(f"minigrid {minigrid.__version__}, gymnasium {gymnasium.__version__}, numpy {np.__version__}; "
          f"uniformly random actions, best of {args.repeat}")
    print()
    print("| env | steps | steps/s | vs Minigrid (gym.make) |")
    print("|---|---|---|---|")
    rows = [
        ("Minigrid, gym.make(\"Warehouse-v0\")", args.py_steps, py_make),
        ("Minigrid, bare WarehouseEnv", args.py_steps, py_bare),
        ("tp2p, step + observe", args.rust_steps, rust["step_observe_per_s"]),
        ("tp2p, step only", args.rust_steps, rust["step_only_per_s"]),
    ]
    for name, n, sps in rows:
        print(f"| {name} | {n:,} | {sps:,.0f} | {sps / py_make:,.1f}x |")


if __name__ == "__main__":
    main()
