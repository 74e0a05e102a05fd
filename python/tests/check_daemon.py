"""Python client against the real Rust daemon, with the official iceoryx2 wheel.

    python python/tests/check_daemon.py target/release/tp2p

1. Python publishes the paper's Example 2 word (pickup_box pickup_box open_door) -> `tp2p
   monitor` -> Python reads progress with f = 1.25, 1.25*0.75, 1.25*0.75*1.25.
2. Rust `tp2p emit` -> daemon -> the Python example subscriber.
3. The Python example publisher -> daemon -> Rust `tp2p watch --json`.
Runs in a temporary directory with its own config/iceoryx2.toml (root-path and prefix), so it
cannot meet other runs. Prints "N passed, N failed".
"""

import json
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

import iceoryx2 as iox2  # noqa: E402

from tp2p import ipc as tp2p_ipc  # noqa: E402

EXAMPLES = os.path.join(HERE, "..", "examples")
TIMEOUT = 20
passed, failed = 0, 0


def check(name, cond, detail=""):
    global passed, failed
    if cond:
        passed += 1
        print(f"ok   {name}")
    else:
        failed += 1
        print(f"FAIL {name} {detail}")


def wait_for(pred, what):
    end = time.monotonic() + TIMEOUT
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.01)
    print(f"timed out waiting for {what}")
    return False


def main() -> int:
    tp2p = os.path.abspath(sys.argv[1])
    tmp = tempfile.mkdtemp(prefix="tp2p-py-")
    os.makedirs(os.path.join(tmp, "config"))
    with open(os.path.join(tmp, "config", "iceoryx2.toml"), "w") as f:
        f.write(f'[global]\nroot-path = "{tmp}/iox2/"\nprefix = "tp2p_pycheck_"\n')
    os.chdir(tmp)  # iceoryx2 (Rust and Python) reads ./config/iceoryx2.toml first
    subprocess.run(
        [tp2p, "compile", "--sequence", "pickup_box,open_door", "--events", "pickup_ball", "-o", "task.wfa"],
        check=True, stdout=subprocess.DEVNULL,
    )
    task = "pycheck"
    log = open("daemon.log", "w")
    daemon = subprocess.Popen([tp2p, "monitor", "--wfa", "task.wfa", "--task", task], stderr=log)
    try:
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
        pub = tp2p_ipc.EventPublisher(node, task)
        sub = tp2p_ipc.ProgressSubscriber(node, task)
        check("daemon subscribed", wait_for(lambda: pub.subscribers() >= 1, "the daemon"))

        # 1. Python -> daemon -> Python: Example 2.
        p, c = 1.25, 0.75
        want = [
            (0, 1, math.log(p), 1.0, 0),
            (0, 1, math.log(p) + math.log(c), -1.0, tp2p_ipc.DEVIATED),
            (1, 2, 2 * math.log(p) + math.log(c), 1.0, tp2p_ipc.DONE),
        ]
        for i, (ev, k, logf, reward, flags) in enumerate(want):
            e = pub.emit(ev, stamp_ns=4242 + i)
            got = sub.recv(timeout=TIMEOUT)
            ok = (
                got is not None
                and (got.seq, got.event_seq, got.stamp_ns, got.event) == (i, e.seq, 4242 + i, ev)
                and (got.progress, got.length, got.flags) == (k, 2, flags)
                and abs(got.log_score - logf) < 1e-12
                and abs(got.reward - reward) < 1e-12
            )
            check(f"example 2 step {i + 1}: progress {k}/2, log f = {logf:.6f}", ok, repr(got))
        check("score of the whole word is 1.171875", got is not None and abs(math.exp(got.log_score) - 1.171875) < 1e-12)

        # 2. Rust emit -> daemon -> Python example subscriber.
        py_sub = subprocess.Popen(
            [sys.executable, os.path.join(EXAMPLES, "subscriber.py"), "--task", task, "--count", "3", "--timeout", str(TIMEOUT)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        # Once subscribed it gets the history (the latest progress, the done one above) first.
        check("Python subscriber started", "subscribed" in py_sub.stderr.readline())
        emit = subprocess.run(
            [tp2p, "emit", "--wfa", "task.wfa", "--task", task, "--interval-ms", "300", "pickup_ball", "open_door"],
            capture_output=True, text=True, timeout=TIMEOUT,
        )
        check("tp2p emit exits 0", emit.returncode == 0, emit.stderr)
        out, _ = py_sub.communicate(timeout=TIMEOUT)
        lines = [json.loads(l) for l in out.splitlines()]
        tail = [(l["event"], l["progress"], l["flags"]) for l in lines[-2:]]
        # After completion every event is off-task: the score falls by ln c each time.
        check(
            "Rust emit -> daemon -> Python subscriber",
            py_sub.returncode == 0 and tail == [(2, 2, tp2p_ipc.DONE | tp2p_ipc.DEVIATED), (1, 2, tp2p_ipc.DONE | tp2p_ipc.DEVIATED)],
            f"{py_sub.returncode} {lines}",
        )

        # 3. Python example publisher -> daemon -> Rust watch.
        watch = subprocess.Popen(
            [tp2p, "watch", "--task", task, "--wfa", "task.wfa", "--json", "--count", "3"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        # watch says so on stderr once subscribed; it then gets the history first.
        check("tp2p watch started", "waiting for progress" in watch.stderr.readline())
        r = subprocess.run(
            [sys.executable, os.path.join(EXAMPLES, "publisher.py"), "--task", task, "--interval", "0.2", "0", "2"],
            capture_output=True, text=True, timeout=TIMEOUT,
        )
        check("Python publisher exits 0", r.returncode == 0, r.stderr)
        out, _ = watch.communicate(timeout=TIMEOUT)
        lines = [json.loads(l) for l in out.splitlines()]
        names = [(l["event_name"], l["progress"]) for l in lines[-2:]]
        check("Python publisher -> daemon -> Rust watch", names == [("pickup_box", 2), ("pickup_ball", 2)], str(lines))
        check("the daemon is still running", daemon.poll() is None)
    finally:
        daemon.terminate()
        try:
            code = daemon.wait(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            daemon.kill()
            code = None
        log.close()
    check("SIGTERM stops the daemon cleanly (exit 0)", code == 0, open("daemon.log").read())
    print(open("daemon.log").read(), end="")
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
