#!/usr/bin/env python3
"""Benchmark tp2p's Bradley-Terry fit against choix (not a test).

For each size (n_items / n_comparisons) it draws BT data with a fixed seed (true strengths
N(0, 1), uniformly random distinct pairs), writes it to a temporary file, times choix in-process
(ilsr_pairwise, mm_pairwise, opt_pairwise, each with the same alpha and choix's default tol) and
the Rust fit through the release example `bt_bench` (which times only `fit`, best of --repeat),
and prints a table of times, the ratio choix/Rust and the largest score difference.

    .venv/bin/python bench/bt_vs_choix.py [--alpha 0.5] [--seed 0] [--skip-slow] [--repeat 3]
    .venv/bin/python bench/bt_vs_choix.py --infer [--items 1000] [--comparisons 100000] [--repeat 3]

--skip-slow skips choix's ilsr_pairwise and opt_pairwise at 10,000 items / 1,000,000 comparisons
(both build dense 10,000 x 10,000 matrices and take many minutes); mm_pairwise (pure-Python loop,
about a second per iteration there) still runs.

--infer times the whole `tp2p infer DATASET` command instead (release binary, a fresh process:
reading the JSONL dataset, identifiability, the fit at the CLI's default tol, standard errors,
P(best) from 10,000 draws, the alpha-sensitivity refits, printing the table) against choix's
opt_pairwise fit alone on the same judgments, and prints the ratio. Each side: best wall time
of --repeat runs, run alternately so both see the same machine load.
"""

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

import choix
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SIZES = [(20, 15), (1_000, 100_000), (10_000, 1_000_000)]
MM_TOL = 1e-8  # choix.mm_pairwise default (mean |change|)
OPT_TOL = 1e-5  # choix.opt_pairwise default (scipy Newton-CG xtol, mean |update|)


def make_data(n, m, seed):
    rng = np.random.default_rng(seed)
    theta = rng.normal(size=n)
    i = rng.integers(0, n, size=m)
    j = (i + rng.integers(1, n, size=m)) % n  # distinct from i, uniform over the others
    p = 1.0 / (1.0 + np.exp(theta[j] - theta[i]))
    win = rng.random(m) < p
    w = np.where(win, i, j)
    l = np.where(win, j, i)
    return [(int(a), int(b)) for a, b in zip(w, l)]


def centred(x):
    x = np.asarray(x, dtype=float)
    return x - x.mean()


def rust(binary, path, method, alpha, tol, repeat):
    out = subprocess.run(
        [binary, path, method, str(alpha), str(tol), str(repeat)],
        check=True, capture_output=True, text=True,
    ).stdout
    doc = json.loads(out)
    return doc["seconds"], centred(doc["scores"]), doc["iterations"]


def timed(fun):
    start = time.perf_counter()
    res = fun()
    return time.perf_counter() - start, centred(res)


def write_dataset(path, data):
    """One JSONL judgment per comparison; behaviour i is the one-event word `e<i>`."""
    with open(path, "w") as f:
        f.writelines(json.dumps({"preferred": [f"e{w}"], "rejected": [f"e{l}"]}) + "\n" for w, l in data)


def infer_scores(binary, path, n):
    """Centred scores of `tp2p infer --json`, by item index of the generator (word e<i>)."""
    doc = json.loads(subprocess.run([binary, "infer", path, "--json"], check=True,
                                    capture_output=True, text=True).stdout)
    scores = np.zeros(n)
    for word, score in zip(doc["words"], doc["fit"]["scores"]):
        scores[int(word[0][1:])] = score
    return centred(scores), doc["summary"]["top"]


def children_cpu():
    """User + system CPU seconds of finished child processes (all their threads)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def infer_mode(args):
    binary = args.tp2p or os.path.join(ROOT, "target", "release", "tp2p")
    if not args.tp2p:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "tp2p-cli"], check=True, cwd=ROOT)
    n, m, a = args.items, args.comparisons, args.alpha
    data = make_data(n, m, args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, f"prefs_{n}_{m}.jsonl")
        write_dataset(path, data)
        ours, top = infer_scores(binary, path, n)
        t_rust, t_choix, theirs = [], [], None
        for _ in range(max(1, args.repeat)):
            cpu0, start = children_cpu(), time.perf_counter()
            subprocess.run([binary, "infer", path], check=True, stdout=subprocess.DEVNULL)
            t_rust.append((time.perf_counter() - start, children_cpu() - cpu0))
            cpu0, start = time.process_time(), time.perf_counter()
            theirs = centred(choix.opt_pairwise(n, data, alpha=a, tol=OPT_TOL))
            t_choix.append((time.perf_counter() - start, time.process_time() - cpu0))
            print(f"tp2p infer {t_rust[-1][0]:.3f} s (CPU {t_rust[-1][1]:.3f} s), choix opt_pairwise "
                  f"{t_choix[-1][0]:.2f} s (CPU {t_choix[-1][1]:.2f} s)", file=sys.stderr, flush=True)
    (rust_s, rust_cpu), (choix_s, choix_cpu) = min(t_rust), min(t_choix)
    from importlib.metadata import version
    print(f"{n} items / {m} judgments, alpha = {a}, seed = {args.seed}, best of {args.repeat} (wall; CPU of that run), "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    print(f"tp2p infer (whole command, {binary}): {rust_s:.4f} s (CPU {rust_cpu:.4f} s)")
    print(f"choix {version('choix')} opt_pairwise fit alone (tol {OPT_TOL}): {choix_s:.2f} s (CPU {choix_cpu:.2f} s)")
    print(f"P(best) = {top['p_best']} ({top['p_best_candidates']} candidates); "
          f"max abs score diff vs choix: {float(np.max(np.abs(ours - theirs))):.1e}")
    print(f"ratio choix opt_pairwise / tp2p infer: {choix_s / rust_s:.0f}x wall, {choix_cpu / rust_cpu:.0f}x CPU")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--infer", action="store_true", help="time the whole `tp2p infer` against choix.opt_pairwise")
    ap.add_argument("--items", type=int, default=1_000, help="--infer: number of behaviours")
    ap.add_argument("--comparisons", type=int, default=100_000, help="--infer: number of judgments")
    ap.add_argument("--tp2p", help="--infer: tp2p binary to time [default: build target/release/tp2p]")
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="Rust runs per case (best time)")
    ap.add_argument("--skip-slow", action="store_true", help="skip choix ilsr/opt at 10k items / 1M comparisons")
    args = ap.parse_args()
    if args.infer:
        infer_mode(args)
        return

    subprocess.run(["cargo", "build", "--release", "-q", "-p", "tp2p-bt", "--example", "bt_bench"],
                   check=True, cwd=ROOT)
    binary = os.path.join(ROOT, "target", "release", "examples", "bt_bench")
    a = args.alpha
    rows = []
    for n, m in SIZES:
        data = make_data(n, m, args.seed)
        with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
            f.write(f"{n}\n")
            f.writelines(f"{w} {l}\n" for w, l in data)
            path = f.name
        slow = args.skip_slow and n >= 10_000
        try:
            r_mm_t, r_mm, r_mm_it = rust(binary, path, "mm", a, MM_TOL, args.repeat)
            r_map_t, r_map, r_map_it = rust(binary, path, "map", a, OPT_TOL, args.repeat)
        finally:
            os.unlink(path)
        cases = [
            ("ilsr_pairwise", lambda: choix.ilsr_pairwise(n, data, alpha=a), None, None, None),
            ("mm_pairwise", lambda: choix.mm_pairwise(n, data, alpha=a, tol=MM_TOL), r_mm_t, r_mm, f"mm ({r_mm_it} it)"),
            ("opt_pairwise", lambda: choix.opt_pairwise(n, data, alpha=a, tol=OPT_TOL), r_map_t, r_map, f"map ({r_map_it} it)"),
        ]
        for name, fun, rt, rs, rname in cases:
            if slow and name != "mm_pairwise":
                ct, diff = None, None
            else:
                ct, cs = timed(fun)
                diff = float(np.max(np.abs(cs - rs))) if rs is not None else None
            rows.append((f"{n}/{m}", name, ct, rname, rt, diff))
            print(rows[-1], file=sys.stderr, flush=True)

    def fmt(x, spec):
        return "—" if x is None else format(x, spec)

    from importlib.metadata import version
    print(f"alpha = {a}, seed = {args.seed}, choix {version('choix')}, numpy {version('numpy')}, "
          f"scipy {version('scipy')}; Rust: best of {args.repeat}")
    print()
    print("| items/comparisons | choix function | choix (s) | tp2p method | tp2p (s) | choix / tp2p | max abs score diff |")
    print("|---|---|---|---|---|---|---|")
    for size, name, ct, rname, rt, diff in rows:
        ratio = ct / rt if (ct is not None and rt) else None
        print(f"| {size} | {name} | {fmt(ct, '.3g')} | {rname or '—'} | {fmt(rt, '.3g')} | "
              f"{fmt(ratio, '.0f')} | {fmt(diff, '.1e')} |")


if __name__ == "__main__":
    main()
