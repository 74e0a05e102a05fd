"""tp2p.study on a local Ray instance: 1-worker and 2-worker throughput, their ratio, and Ray's
fixed overhead, in one run (issue 20's targets: >= 0.8*N x the 1-worker throughput with N workers,
<= 5 s of fixed overhead).

Usage: python python/bench/study_ray.py [--frames N] [--jobs J] [--rounds R]   (defaults: about
2 minutes on an idle 2-core machine)

The study is `--jobs` runs of wfa-paper (seeds 0..J) on the warehouse, `--frames` each, through
`tp2p.study.run` as a user runs it. Every measurement runs in a fresh process; a round measures
the fixed overhead, then 1 and 2 workers (the order alternates per round), so all see about the
same load, and the best round of each is reported (load only ever adds time).

- Throughput: total frames / wall clock from the first submission to the files written, on an
  instance that has started and run a tiny warm-up study (so the fixed overhead is not in it).
  The 1-worker process also runs the same study in process first (`ray=None`, the baseline).
- CPU-time accounting: the CPU seconds the Ray workers (or the in-process driver) spent, read
  from /proc. frames per CPU second says whether Ray costs work per frame; CPU / wall says how
  many cores the study got. On a shared machine the 2-worker wall clock may get less than 2
  cores; "with a core per worker" (2 x the 2-worker frames per CPU second / the 1-worker's) is
  what the ratio would be if it got them, and assumes nothing else.
- Fixed overhead: what `--ray local` adds to a study: importing ray, `ray.init`, the first tiny
  study (one 512-frame job: the worker imports tp2p, the plan is put, the result gathered) minus
  the same job in process, and `ray.shutdown` (a CLI run pays it at exit). A second tiny study on
  the running instance shows what a study costs on an instance that is already up (`--ray
  ADDRESS`).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from typing import Sequence

import tp2p.study

TINY = 512


def _study(ray, frames: int, jobs: int, task) -> tuple:
    """(wall s, frames trained) of one study through tp2p.study.run."""
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = tp2p.study.run(out, ray=ray, arms=["wfa-paper"], seeds=jobs, frames=frames, task=task, eval_layouts=20)
        wall = time.perf_counter() - t0
        with open(res.json) as f:
            runs = json.load(f)["runs"]
    return wall, sum(r["frames"] for r in runs)


def _ray_cpu(workers_only: bool = True) -> float:
    """CPU seconds of this process's Ray workers (descendants titled ``ray::``, not the agents),
    or of all its descendants (Ray's GCS, raylet, dashboard, agents, monitors and workers)."""
    tick = os.sysconf("SC_CLK_TCK")
    procs = {}
    for p in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{p}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            with open(f"/proc/{p}/cmdline", "rb") as f:
                title = f.read(64)
        except OSError:
            continue
        procs[int(p)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick, title)
    mine = {os.getpid()}
    for _ in range(6):  # driver -> raylet -> worker is two levels; a few more do no harm
        mine |= {pid for pid, (ppid, _, _) in procs.items() if ppid in mine}
    mine.discard(os.getpid())
    if workers_only:
        mine = {pid for pid in mine if procs[pid][2].startswith(b"ray::") and b"Agent" not in procs[pid][2]}
    return sum(procs[pid][1] for pid in mine)


def _child_overhead(task) -> dict:
    here = min(_study(None, TINY, 1, task)[0] for _ in range(2))
    t0 = time.perf_counter()
    ray = tp2p.study._ray(loopback=True)
    t1 = time.perf_counter()
    c1 = time.process_time()
    tp2p.study.start_local(1)
    t2 = time.perf_counter()
    init_cpu = time.process_time() - c1 + _ray_cpu(workers_only=False)  # every process Ray started
    first = _study("local", TINY, 1, task)[0]
    second = _study("local", TINY, 1, task)[0]
    t3 = time.perf_counter()
    ray.shutdown()
    t4 = time.perf_counter()
    return {"import": t1 - t0, "init": t2 - t1, "init_cpu": init_cpu, "first": first - here, "second": second - here,
            "shutdown": t4 - t3}


def _child_attached(task, address: str) -> dict:
    here = min(_study(None, TINY, 1, task)[0] for _ in range(2))
    t0 = time.perf_counter()
    ray = tp2p.study._ray()
    t1 = time.perf_counter()
    first = _study(address, TINY, 1, task)[0]  # joins the instance, then runs the study
    t2 = time.perf_counter()
    ray.shutdown()
    return {"import": t1 - t0, "first": first - here, "shutdown": time.perf_counter() - t2}


def _child_throughput(workers: int, frames: int, jobs: int, task) -> dict:
    m = {}
    if workers == 1:
        c0 = time.process_time()
        m["here_wall"], m["frames"] = _study(None, frames, jobs, task)
        m["here_cpu"] = time.process_time() - c0
    ray = tp2p.study.start_local(workers)
    _study("local", TINY, workers, task)  # warm-up: the workers import tp2p
    c0 = _ray_cpu()
    m["wall"], m["frames"] = _study("local", frames, jobs, task)
    m["cpu"] = _ray_cpu() - c0
    ray.shutdown()
    return m


def _child(argv: list) -> None:
    kind, frames, jobs = argv[0], int(argv[1]), int(argv[2])
    # The plan's task (the simulated pipeline) is built before any clock starts.
    task = tp2p.study.plan(arms=["wfa-paper"], seeds=1, frames=1).task()
    if kind == "overhead":
        m = _child_overhead(task)
    elif kind.isdigit():
        m = _child_throughput(int(kind), frames, jobs, task)
    else:
        m = _child_attached(task, kind)
    print(json.dumps(m))


def _measure(kind: str, frames: int, jobs: int) -> dict:
    cmd = [sys.executable, __file__, "--child", kind, str(frames), str(jobs)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _attached(rounds: int) -> list:
    """The fixed overhead of a study on an instance that is already up (`ray start --head`, then
    `--ray ADDRESS`): `rounds` fresh processes join it, run the tiny study and leave."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray_bin = os.path.join(os.path.dirname(sys.executable), "ray")
    with tempfile.TemporaryDirectory(prefix="ray-") as tmp:
        cmd = [ray_bin, "start", "--head", "--block", f"--port={port}", "--num-cpus=1", "--node-ip-address=127.0.0.1",
               "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}"]
        log = os.path.join(tmp, "start.log")
        with open(log, "w") as out:
            head = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 120
            while "block forever" not in _text(log):
                if head.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"ray start did not come up: {_text(log)[-2000:]}")
                time.sleep(0.2)
            _measure(f"127.0.0.1:{port}", TINY, 1)  # the instance's own first study (its worker starts)
            return [_measure(f"127.0.0.1:{port}", TINY, 1) for _ in range(rounds)]
        finally:
            head.terminate()  # ray start --block stops the instance's processes on SIGTERM
            head.wait(60)


def _text(path: str) -> str:
    with open(path) as f:
        return f.read()


def _load() -> str:
    return ", ".join(f"{x:.1f}" for x in os.getloadavg())


def _report_throughput(rounds: list) -> None:
    rows = [("in process (ray=None)", "1", "here_wall", "here_cpu"), ("Ray, 1 worker", "1", "wall", "cpu"),
            ("Ray, 2 workers", "2", "wall", "cpu")]
    print("| configuration | study wall s (each round) | frames/s (best) | CPU s (best) | CPU / wall (best) "
          "| frames per CPU s (all) |")
    print("|---|---|---|---|---|---|")
    best = []
    for name, kind, wall, cpu in rows:
        ms = [r[kind] for r in rounds]
        b = min(ms, key=lambda m: m[wall])
        # Frames per CPU second over all rounds: the CPU a run needs varies less than what it gets.
        best.append((b["frames"] / b[wall], sum(m["frames"] for m in ms) / sum(m[cpu] for m in ms)))
        walls = ", ".join(f"{m[wall]:.1f}" for m in ms)
        print(f"| {name} | {walls} | {best[-1][0]:,.0f} | {b[cpu]:.1f} | {b[cpu] / b[wall]:.2f} | {best[-1][1]:,.0f} |")
    (h, eh), (f1, e1), (f2, e2) = best
    per = ", ".join(f"{r['2']['frames'] / r['2']['wall'] / (r['1']['frames'] / r['1']['wall']):.2f}" for r in rounds)
    print(f"\n1 worker / in process: {f1 / h:.2f}x (target >= 0.8x); frames per CPU s {e1 / eh:.2f}x")
    print(f"2 workers / 1 worker: {f2 / f1:.2f}x wall clock, best rounds (each round: {per}; target >= 1.6x); "
          f"with a core per worker (CPU-time accounting): {2 * e2 / e1:.2f}x")


def _report_phases(title: str, ms: list, total: Sequence[str], phases: Sequence[tuple]) -> None:
    """The overhead's total over the ``total`` phases (best and each), then every phase."""
    sums = [sum(m[k] for k in total) for m in ms]
    print(f"{title}: {min(sums):.1f} s best (each: {', '.join(f'{t:.1f}' for t in sums)}; target <= 5 s), of which")
    for key, what in phases:
        print(f"  {what}: {', '.join(f'{m[key]:.2f}' for m in ms)} s")


def _report(a, rounds: list, attached: list, started: str, t_total: float) -> None:
    import ray

    print(f"Ray {ray.__version__}, Python {sys.version.split()[0]}, {os.cpu_count()} cores; "
          f"load average (1, 5, 15 min) {started} at the start, {_load()} at the end; {t_total:.0f} s")
    print(f"study: {a.jobs} jobs x {a.frames:,} frames (wfa-paper, warehouse), {a.rounds} rounds, best round shown\n")
    _report_throughput(rounds)
    local = ("import", "init", "first", "shutdown")
    _report_phases("fixed overhead of --ray local", [r["overhead"] for r in rounds], local, (
        ("import", "import ray"), ("init", "ray.init"), ("init_cpu", "(ray.init's CPU s, all of Ray's processes)"),
        ("first", "first tiny study - in process"),
        ("shutdown", "ray.shutdown"), ("second", "(a second tiny study on the running instance - in process)")))
    _report_phases("fixed overhead on a running instance (ray start --head, then --ray ADDRESS)", attached,
                   ("import", "first", "shutdown"),
                   (("import", "import ray"), ("first", "joining + tiny study - in process"), ("shutdown", "leaving")))


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(sys.argv[2:])
        return
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=60_000, help="training frames per job")
    p.add_argument("--jobs", type=int, default=4, help="jobs (seeds) per study")
    p.add_argument("--rounds", type=int, default=3, help="rounds; the best of each measurement is reported")
    a = p.parse_args()
    # Every instance here (and the processes joining one) on loopback, without usage statistics.
    os.environ.update(tp2p.study._LOOPBACK_ENV)
    started, t0 = _load(), time.perf_counter()
    rounds = []
    for i in range(a.rounds):
        r = {"overhead": _measure("overhead", a.frames, a.jobs)}
        for w in ("1", "2") if i % 2 == 0 else ("2", "1"):
            r[w] = _measure(w, a.frames, a.jobs)
        rounds.append(r)
        print(f"round {i + 1}/{a.rounds} done ({time.perf_counter() - t0:.0f} s, load {_load()})", file=sys.stderr)
    attached = _attached(a.rounds)
    _report(a, rounds, attached, started, time.perf_counter() - t0)


if __name__ == "__main__":
    main()
