"""tp2p.study on Ray (2 CPUs, no dashboard, loopback only): a study on a local instance equals
`tp2p study` with the same flags, also when a worker is killed -9 mid-study, on a Python
environment, and on an instance started once with `ray start` and joined by address; the local
instance listens on loopback only. The CI's Ray block runs this file in .venv-ray
(`pip install "./python[ray]"`)."""

from __future__ import annotations

import ipaddress
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import pytest

import tp2p.study
from conftest import need
from study_common import ARMS, EVAL, FRAMES, SEEDS, THREADS, assert_same_study, cli_study, table_of

# What tp2p.study.start_local sets before it imports Ray (loopback only, no usage statistics); this
# module imports Ray first, so it sets them itself.
os.environ.update(tp2p.study._LOOPBACK_ENV)
try:
    import ray
except ImportError:
    ray = None


@pytest.fixture(scope="module")
def local_ray():
    need(ray is not None, 'ray is not installed (pip install "./python[ray]")')
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the warning that the instance is not on loopback
        tp2p.study.start_local(THREADS)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def reference(tp2p_bin, tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "study"
    return out, cli_study(tp2p_bin, out)


def _study(out: Path) -> "tp2p.study.StudyResult":
    return tp2p.study.run(out, ray="local", arms=ARMS, seeds=SEEDS, frames=FRAMES, eval_layouts=EVAL)


def test_a_study_on_ray_equals_tp2p_study(local_ray, reference, tmp_path):
    res = _study(tmp_path)
    assert_same_study(reference[0], tmp_path)
    assert res.table == table_of(reference[1])


def _descendants(root: int) -> set:
    """``root`` and every process below it (Ray's GCS, raylet, agents and workers are)."""
    children: dict = {}
    for p in Path("/proc").iterdir():
        try:
            if p.name.isdigit():
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
                children.setdefault(ppid, []).append(int(p.name))
        except OSError:
            pass
    found, todo = set(), [root]
    while todo:
        pid = todo.pop()
        found.add(pid)
        todo.extend(children.get(pid, []))
    return found


def _listening(pids: set) -> list:
    """(address, port) of every TCP socket in LISTEN state that one of ``pids`` holds, read from
    the kernel's tables (/proc/net/tcp, tcp6), not from Ray."""
    inodes = set()
    for pid in pids:
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                link = os.readlink(fd)
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            pass
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            addr, port = f[1].split(":")
            # Each 32-bit word of the address is in host (little-endian) order.
            raw = b"".join(bytes.fromhex(addr[i : i + 8])[::-1] for i in range(0, len(addr), 8))
            found.append((ipaddress.ip_address(raw), int(port, 16)))
    return found


def test_a_local_instance_listens_on_loopback_only(local_ray):
    sockets = _listening(_descendants(os.getpid()))
    # At least the GCS, the raylet's two servers, this driver and one worker.
    assert len(sockets) >= 5, sockets
    mapped = lambda a: a.version == 6 and a.ipv4_mapped is not None and a.ipv4_mapped.is_loopback  # noqa: E731
    off = [(a, p) for a, p in sockets if not (a.is_loopback or mapped(a))]
    assert not off, f"listening beyond loopback: {off}"
    assert ray.util.get_node_ip_address() == "127.0.0.1"


def _training_workers() -> list:
    """Pids whose process title is Ray's for a busy tp2p-train task."""
    pids = []
    for p in Path("/proc").iterdir():
        try:
            if p.name.isdigit() and (p / "cmdline").read_bytes().startswith(b"ray::" + tp2p.study.TASK_NAME.encode()):
                pids.append(int(p.name))
        except OSError:
            pass
    return pids


def _study_killing_a_worker(out: Path, **kw) -> tuple:
    """Runs the study in a thread and kills -9 the first busy ray::tp2p-train worker seen;
    returns (the pid killed, the result or the exception)."""
    box = {}

    def go():
        try:
            box["result"] = tp2p.study.run(out, ray="local", arms=ARMS, seeds=SEEDS, frames=FRAMES, eval_layouts=EVAL, **kw)
        except Exception as e:  # noqa: BLE001  (handed to the test)
            box["error"] = e

    t = threading.Thread(target=go)
    t.start()
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and t.is_alive() and time.monotonic() < deadline:
        pids = _training_workers()
        if pids:
            killed = pids[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    t.join(300)
    assert killed is not None, "no ray::tp2p-train worker seen"
    return killed, box.get("result", box.get("error"))


def test_a_worker_killed_mid_study_costs_a_retry_not_the_study(local_ray, reference, tmp_path):
    _, result = _study_killing_a_worker(tmp_path)
    assert isinstance(result, tp2p.study.StudyResult), result
    assert_same_study(reference[0], tmp_path)


def test_without_retries_the_same_kill_fails_the_study(local_ray, tmp_path):
    # The kill above does hit a running task: with no retries left, the study fails.
    _, result = _study_killing_a_worker(tmp_path, max_retries=0)
    assert isinstance(result, ray.exceptions.WorkerCrashedError), result
    assert not (tmp_path / "study.json").exists()


def test_the_module_on_its_own_local_instance_equals_tp2p_study(reference, tmp_path):
    need(ray is not None, 'ray is not installed (pip install "./python[ray]")')
    cmd = [sys.executable, "-m", "tp2p.study", "--ray", "local", "--num-cpus", str(THREADS)]
    cmd += ["--arms", ",".join(ARMS), "--seeds", str(SEEDS), "--frames", str(FRAMES), "--eval-layouts", str(EVAL)]
    r = subprocess.run([*cmd, "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert_same_study(reference[0], tmp_path)
    assert table_of(r.stdout) == table_of(reference[1])


def test_a_study_joining_a_running_loopback_instance_equals_tp2p_study(reference, tmp_path):
    # docs/ray.md's "paying the start-up once": `ray start` on loopback, then --ray 127.0.0.1:PORT
    # from a shell without the variable (tp2p.study sets it for a loopback address).
    need(ray is not None, 'ray is not installed (pip install "./python[ray]")')
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray_bin = str(Path(sys.executable).parent / "ray")
    bare = {k: v for k, v in os.environ.items() if k != "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"}
    temp = tempfile.mkdtemp(prefix="ray-")  # short: Ray's socket paths live in it
    cmd = [ray_bin, "start", "--head", "--block", f"--port={port}", f"--num-cpus={THREADS}", f"--temp-dir={temp}",
           "--node-ip-address=127.0.0.1", "--include-dashboard=false", "--disable-usage-stats"]
    log = Path(temp) / "start.log"
    with open(log, "w") as out:
        head = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env={**bare, **tp2p.study._LOOPBACK_ENV})
    try:
        deadline = time.monotonic() + 120
        while "block forever" not in log.read_text():
            assert head.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.2)
        cmd = [sys.executable, "-m", "tp2p.study", "--ray", f"127.0.0.1:{port}", "--arms", ",".join(ARMS)]
        cmd += ["--seeds", str(SEEDS), "--frames", str(FRAMES), "--eval-layouts", str(EVAL), "--out", str(tmp_path)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=bare)  # without the mode: a hang
    finally:
        head.terminate()  # ray start --block stops the instance's processes on SIGTERM
        head.wait(60)
        shutil.rmtree(temp, ignore_errors=True)
    assert r.returncode == 0, r.stderr
    assert_same_study(reference[0], tmp_path)
    assert table_of(r.stdout) == table_of(reference[1])


def test_a_python_environment_on_ray_equals_the_same_jobs_in_process(local_ray, tmp_path):
    import test_learn

    # The test module is not importable in Ray's workers: pickle its environment by value.
    ray.cloudpickle.register_pickle_by_value(test_learn)
    kw = dict(
        arms=["wfa-paper", "plain"], seeds=2, frames=2048, task=test_learn.TASK, make_env=test_learn.Corridor,
        make_labeler=test_learn.corridor_labeler, eval_layouts=5, threads=THREADS,
    )
    tp2p.study.run(tmp_path / "ray", ray="local", **kw)
    tp2p.study.run(tmp_path / "here", ray=None, **kw)
    for name in ("study.csv", "study.svg"):
        assert (tmp_path / "ray" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()
    ja, jb = (json.loads((tmp_path / d / "study.json").read_text()) for d in ("ray", "here"))
    strip = lambda runs: [{k: v for k, v in r.items() if k not in ("wall_s", "frames_per_s")} for r in runs]  # noqa: E731
    assert strip(ja["runs"]) == strip(jb["runs"])


def test_bad_flags_exit_2_before_any_instance_starts(tmp_path):
    need(ray is not None, 'ray is not installed (pip install "./python[ray]")')
    cmd = [sys.executable, "-m", "tp2p.study", "--ray", "local", "--arms", "best", "--out", str(tmp_path)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r
    assert r.stderr.strip().splitlines()[-1] == (
        'error: arm "best": expected one of plain, wfa-paper, wfa-potential, wfa-state, shaping-only'
    )
    assert "Started a local Ray instance" not in r.stderr and not any(tmp_path.iterdir())
