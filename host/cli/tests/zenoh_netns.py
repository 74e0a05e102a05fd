"""`tp2p bridge` across two network namespaces, with the official eclipse-zenoh Python client.

    sudo .venv-ipc/bin/python host/cli/tests/zenoh_netns.py target/release/tp2p [--events N] [--rounds N]
        [--rust-client target/release/examples/zenoh_rtt]

Needs root (ip netns), and a Python with the `tp2p` package, `iceoryx2==0.10.0` and
`eclipse-zenoh==1.10.2`. Traffic stays inside two namespaces this script creates, joined by a
veth pair with 10.231.0.1/24 (namespace A) and 10.231.0.2/24 (namespace B), and removes on every
exit. Zenoh's multicast scouting and gossip are off everywhere (tp2p.ipc.zenoh_config).

1. A: `tp2p monitor` and `tp2p bridge --zenoh-listen tcp/10.231.0.1:7447`; B: a
   ZenohProgressSubscriber connected to that endpoint.
2. A: a Python iceoryx2 emitter sends N events (10,000) in windows of 200 (the next window when
   B has the last one's progress, so no local buffer overflows on a loaded machine); the bridge
   is killed with SIGKILL in the middle of the stream (while a window flows) and restarted. B must see every progress in order (seq, event_seq and
   event id as sent), the restart flagged (BRIDGE_RESTARTED) from then on, and nothing lost
   after it, through to the last event's progress.
3. B drives the daemon: events published on Zenoh from B come back as their progress (the
   bridge's forward path), with the daemon's default wait and again with `--wait busy-poll`
   (the daemon restarted under the running bridge). Those round trips are timed against a plain
   TCP round trip between the same namespaces (24 bytes there, 48 back), once as the scheduler
   places its ends and once pinned to two CPUs. The ratios are printed, not asserted. With
   --rust-client, all of it is timed again from Rust clients (no Python on either path).
Prints "N passed, N failed"; exit 1 if any failed.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.abspath(__file__)
ADDR_A, ADDR_B, PORT, TCP_PORT = "10.231.0.1", "10.231.0.2", 7447, 7448
ENDPOINT = f"tcp/{ADDR_A}:{PORT}"
TASK = "zenoh_netns"
VOCAB = ["pickup_box", "open_door", "pickup_ball"]
TIMEOUT = 30


def event_id(seq: int) -> int:
    """The event the emitter sends as `seq` (all three ids, so progress, deviations, done)."""
    return (seq * 7 + seq // 5) % len(VOCAB)


# ---- roles run inside a namespace (this script, re-executed) ---------------------------------


def role_emitter(subscribers: int) -> None:
    """A: sends events over iceoryx2 in windows the orchestrator asks for ("emit N" on stdin),
    so no local buffer (the daemon's 1024 events, the bridge's 256 progress) can overflow on a
    loaded machine: whatever is lost is lost on the way over Zenoh."""
    import iceoryx2 as iox2
    from tp2p import ipc

    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    pub = ipc.EventPublisher(node, TASK)
    end = time.monotonic() + TIMEOUT
    while pub.subscribers() < subscribers and time.monotonic() < end:  # the daemon (and the bridge)
        time.sleep(0.01)
    print(f"subscribers {pub.subscribers()}", flush=True)
    for line in sys.stdin:
        for _ in range(int(line.split()[1])):
            pub.emit(event_id(pub.next_seq))
        print(f"emitted {pub.next_seq}", flush=True)


def role_subscriber(events: int, rounds: int) -> None:
    """B: records every progress from Zenoh, reports the peer coming and going, then (on
    "latency" from stdin) drives the daemon from B and times the round trips."""
    from tp2p import ipc

    os.environ.setdefault("ZENOH_RUNTIME", ipc.ZENOH_RUNTIME)  # as docs/zenoh.md recommends
    import zenoh

    session = zenoh.open(ipc.zenoh_config(connect=[ENDPOINT]))
    sub = ipc.ZenohProgressSubscriber(TASK, session=session)
    got: list = []
    mark = 0
    up = False
    commands: "queue.SimpleQueue[str]" = queue.SimpleQueue()
    threading.Thread(target=lambda: [commands.put(l.strip()) for l in sys.stdin], daemon=True).start()
    deadline = time.monotonic() + 4 * TIMEOUT
    while time.monotonic() < deadline:
        now_up = bool(list(session.info.peers_zid()))
        if now_up != up:
            up = now_up
            if up:
                time.sleep(0.3)  # the subscription reaches the bridge
            print("peer up" if up else "peer down", flush=True)
        p = sub.recv(timeout=0.01)
        while p is not None:
            got.append((p.seq, p.event_seq, p.event, p.flags))
            p = sub.try_recv()
        try:
            cmd = commands.get_nowait()
        except queue.Empty:
            continue
        if cmd == "report":
            print("samples " + json.dumps(got), flush=True)
        elif cmd == "mark":
            mark = len(got)
        elif cmd == "since":
            print("samples " + json.dumps(got[mark:]), flush=True)
        elif cmd == "last":
            print(f"last {got[-1][0] if got else -1}", flush=True)
        elif cmd == "latency":
            print("latency " + json.dumps(zenoh_round_trips(session, sub, rounds)), flush=True)
        elif cmd == "quit":
            break
    sub.close()
    session.close()


def zenoh_round_trips(session, sub, rounds: int) -> dict:
    """Events from B over Zenoh -> bridge -> daemon -> bridge -> B: µs per round trip, and
    whether every event came back as its progress."""
    from tp2p import ipc

    pub = ipc.ZenohEventPublisher(TASK, session=session)
    time.sleep(0.3)  # the publisher's declaration reaches the bridge
    while sub.try_recv() is not None:  # the stream's progress is not an answer
        pass
    times, missing = [], 0
    for i in range(rounds):
        t0 = time.perf_counter()
        e = pub.emit(event_id(i))
        while True:
            p = sub.recv(timeout=2.0)
            if p is None:
                missing += 1
                break
            if p.event_seq == e.seq and p.event == e.event:
                times.append((time.perf_counter() - t0) * 1e6)
                break
    pub.close()
    return {"times": times, "missing": missing}


def role_tcp_server(port: int) -> None:
    """A: the plain TCP baseline's server: reads 24 bytes, answers 48."""
    srv = socket.create_server((ADDR_A, port))
    print("listening", flush=True)
    conn, _ = srv.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    reply = bytes(48)
    while True:
        buf = b""
        while len(buf) < 24:
            chunk = conn.recv(24 - len(buf))
            if not chunk:
                return
            buf += chunk
        conn.sendall(reply)


def role_tcp_client(rounds: int, port: int) -> None:
    """B: the plain TCP round trips to A."""
    s = socket.create_connection((ADDR_A, port), timeout=TIMEOUT)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    msg, times = bytes(24), []
    for _ in range(rounds):
        t0 = time.perf_counter()
        s.sendall(msg)
        buf = b""
        while len(buf) < 48:
            buf += s.recv(48 - len(buf))
        times.append((time.perf_counter() - t0) * 1e6)
    print("latency " + json.dumps({"times": times}), flush=True)


# ---- the orchestrator (root namespace) --------------------------------------------------------

passed, failed = 0, 0


def check(name: str, cond: bool, detail: str = "") -> None:
    global passed, failed
    if cond:
        passed += 1
        print(f"ok   {name}")
    else:
        failed += 1
        print(f"FAIL {name} {detail}")


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True)


class Proc:
    """A child whose output lines are collected by a thread (so no pipe ever fills up)."""

    def __init__(self, name: str, cmd: list, cwd: str, stdin: bool = False, cpu: int | None = None):
        self.name = name
        self.p = subprocess.Popen(
            cmd,
            cwd=cwd,
            # Pinned to one CPU (inherited through `ip netns exec`), for the cross-CPU baseline.
            preexec_fn=None if cpu is None else (lambda: os.sched_setaffinity(0, {cpu})),
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            # Its own process group: `ip netns exec` forks, and a kill must reach the child.
            start_new_session=True,
        )
        self.lines: "queue.SimpleQueue[str]" = queue.SimpleQueue()
        self.log: list = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.p.stdout:
            self.log.append(line.rstrip("\n"))
            self.lines.put(line.rstrip("\n"))

    def expect(self, prefix: str, timeout: float = TIMEOUT) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                break
            if line.startswith(prefix):
                return line
        raise RuntimeError(f"{self.name}: no line starting {prefix!r} within {timeout} s; output:\n"
                           + "\n".join(self.log[-20:]))

    def send(self, line: str) -> None:
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()

    def kill(self, sig: int = signal.SIGKILL) -> None:
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self) -> None:
        self.kill(signal.SIGTERM)
        try:
            self.p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.kill()
            self.p.wait()


def percentile(v: list, q: int) -> float:
    v = sorted(v)
    return v[max(0, -(-q * len(v) // 100) - 1)]  # nearest rank


def check_stream(samples: list, events: int) -> None:
    """Every progress in order; before the restart consecutive from 0 and unflagged; from the
    first BRIDGE_RESTARTED sample on, all flagged and consecutive to the last event's."""
    from tp2p import ipc

    check("progress arrived over Zenoh", bool(samples), "no sample")
    if not samples:
        return
    ok_payload = all(e_seq == seq and ev == event_id(seq) for seq, e_seq, ev, _ in samples)
    check("every progress is the daemon's answer to the event sent (event_seq, event id)", ok_payload)
    first = next((i for i, s in enumerate(samples) if s[3] & ipc.BRIDGE_RESTARTED), None)
    check("the bridge restart is reported (BRIDGE_RESTARTED)", first is not None)
    if first is None:
        return
    before, after = samples[:first], samples[first:]
    seqs_before = [s[0] for s in before]
    check("before the restart: seq 0, 1, 2, ... with no gap and no restart flag",
          seqs_before == list(range(len(before))) and not any(s[3] & ipc.BRIDGE_RESTARTED for s in before),
          f"{len(before)} samples, first {seqs_before[:3]}, last {seqs_before[-3:]}")
    seqs_after = [s[0] for s in after]
    start = seqs_after[0]
    # The first sample of a new bridge is the daemon's history: it may repeat the last one seen.
    repeat_ok = not before or start >= seqs_before[-1]
    check("after the restart: every progress to the last event's, in order, all flagged",
          repeat_ok and seqs_after == list(range(start, events))
          and all(s[3] & ipc.BRIDGE_RESTARTED for s in after),
          f"{len(after)} samples from seq {start}, last {seqs_after[-3:]}")
    lost = start - (seqs_before[-1] + 1 if before else 0)
    print(f"     {len(before)} progress before the kill, {max(lost, 0)} published while the bridge was down "
          f"(not on Zenoh), {len(after)} after the restart (from seq {start})")


def p50_p99(times: list) -> str:
    return f"p50 {percentile(times, 50):7.1f} µs, p99 {percentile(times, 99):8.1f} µs"


def report(zenoh: dict, tcp: dict, rounds: int, clients: str) -> None:
    """Prints the Zenoh round trips (per path and monitor wait mode) and the TCP baselines, and
    the ratios of their medians (not asserted: a benchmark, docs/zenoh.md)."""
    print(f"     event -> progress across the namespaces, {rounds} round trips ({clients}):")
    label = {"bridge": "tp2p bridge + monitor", "served": "monitor --zenoh-listen"}
    zenoh = dict(sorted(zenoh.items()))  # bridge, served; adaptive, busy-poll
    for (kind, mode), z in zenoh.items():
        print(f"     Zenoh, {label[kind]:22} --wait {mode:9}  {p50_p99(z['times'])}")
    for name, t in tcp.items():
        print(f"     plain TCP, 24 B -> 48 B, {name:21}    {p50_p99(t['times'])}")
    for (kind, mode), z in zenoh.items():
        zp = percentile(z["times"], 50)
        ratios = ", ".join(f"{zp / percentile(t['times'], 50):.2f}x TCP {name}" for name, t in tcp.items())
        print(f"     {kind} --wait {mode}: p50 = {ratios} (target <= 2.00x)")


class Rig:
    """Side A as each timing needs it: `tp2p monitor` and `tp2p bridge` ("bridge"), or one
    `tp2p monitor --zenoh-listen` ("served"), the monitor with `--wait MODE`. B's Python
    subscriber (while it runs) sees the Zenoh peer go and come back when the listener changes."""

    def __init__(self, start, ns_a: str, tp2p: str, daemon, bridge, sub):
        self.start, self.ns_a, self.tp2p = start, ns_a, tp2p
        self.daemon, self.bridge, self.sub = daemon, bridge, sub
        self.kind, self.mode = "bridge", "adaptive"

    def use(self, kind: str, mode: str) -> None:
        if (kind, mode) == (self.kind, self.mode):
            return
        listener_changes = kind != self.kind or kind == "served"
        self.daemon.stop()
        if self.bridge and kind != "bridge":
            self.bridge.stop()
            check("the bridge stops cleanly on SIGTERM", self.bridge.p.returncode == 0,
                  f"exit {self.bridge.p.returncode}: {self.bridge.log[-3:]}")
            self.bridge = None
        if listener_changes and self.sub:
            self.sub.expect("peer down")
        args = [self.tp2p, "monitor", "--wfa", "task.wfa", "--task", TASK]
        args += [] if mode == "adaptive" else ["--wait", mode]
        args += ["--zenoh-listen", ENDPOINT] if kind == "served" else []
        self.daemon = self.start(f"monitor ({kind}, --wait {mode})", self.ns_a, args)
        self.daemon.expect("tp2p monitor: task")
        if kind == "bridge" and not self.bridge:
            self.bridge = self.start("bridge", self.ns_a, [self.tp2p, "bridge", "--task", TASK,
                                                           "--zenoh-listen", ENDPOINT])
            self.bridge.expect("tp2p bridge: task")
        if listener_changes and self.sub:
            self.sub.expect("peer up")
        self.kind, self.mode = kind, mode

    def stop(self) -> None:
        for p in (self.bridge, self.daemon):
            if p:
                p.stop()


def samples_since_mark(sub, n: int) -> list:
    """The subscriber's samples since its last "mark", once there are `n` (or the timeout)."""
    end, got = time.monotonic() + TIMEOUT, []
    while time.monotonic() < end and len(got) < n:
        time.sleep(0.05)
        sub.send("since")
        got = json.loads(sub.expect("samples ")[len("samples "):])
    return got


def served_stream(rig: Rig, me: list) -> None:
    """`tp2p monitor --zenoh-listen`: 200 local events (a new emitter) reach B over Zenoh as
    their progress, in order, unflagged."""
    rig.use("served", "adaptive")
    rig.sub.send("mark")
    emitter = rig.start("emitter (served)", rig.ns_a, [*me, "emitter", "--subscribers", "1"], True)
    emitter.expect("subscribers 1")
    emitter.send("emit 200")
    emitter.expect("emitted 200")
    got = samples_since_mark(rig.sub, 200)
    from tp2p import ipc

    bad = ipc.RESTARTED | ipc.GAP | ipc.BRIDGE_RESTARTED
    want = [(i, i, event_id(i)) for i in range(200)]
    check("monitor --zenoh-listen: 200 local events came to B over Zenoh as their progress, "
          "in order, unflagged", [tuple(g[:3]) for g in got] == want and not any(g[3] & bad for g in got),
          f"{len(got)} samples; first wrong: {next((g for g, w in zip(got, want) if tuple(g[:3]) != w or g[3] & bad), None)}")
    # Killed with SIGKILL and started again: its progress says so, on Zenoh as a bridge's would.
    rig.daemon.kill(signal.SIGKILL)
    rig.daemon.p.wait()
    rig.sub.expect("peer down")
    rig.sub.send("mark")
    rig.daemon = rig.start("monitor (served, restarted)", rig.ns_a, rig.daemon.p.args[4:])
    line = rig.daemon.expect("tp2p monitor: task")
    rig.sub.expect("peer up")
    emitter.send("emit 10")
    emitter.expect("emitted 210")
    got = samples_since_mark(rig.sub, 10)
    both = ipc.RESTARTED | ipc.BRIDGE_RESTARTED
    check("monitor --zenoh-listen killed -9 and restarted: it says so, and its next 10 progress "
          "are flagged restarted and bridge-restarted",
          "previous monitor of this task died" in line and "previous bridge of this task died" in line
          and [tuple(g[:3]) for g in got] == [(i, 200 + i, event_id(200 + i)) for i in range(10)]
          and all(g[3] & both == both for g in got), f"{line}; {got[:3]}")
    emitter.p.stdin.close()


def latencies(rig: Rig, ns_b: str, rounds: int, rust_client: str) -> None:
    """Times event -> progress from B, through the bridge and through a monitor serving Zenoh
    itself, each with the monitor's default wait and with --wait busy-poll, against the plain
    TCP round trip between the same namespaces: as the scheduler places its two ends, both
    pinned to one CPU, and pinned to two CPUs (as two hosts would run them)."""
    me = [sys.executable, HERE, "--role"]
    paths = [("bridge", "adaptive"), ("bridge", "busy-poll"), ("served", "adaptive"),
             ("served", "busy-poll")]
    zenoh = {"Python clients": {}, "Rust clients": {}}
    for i, (kind, mode) in enumerate(paths):
        rig.use(kind, mode)
        if (kind, mode) == ("served", "adaptive"):
            served_stream(rig, me)
        rig.sub.send("latency")
        zenoh["Python clients"][(kind, mode)] = json.loads(rig.sub.expect("latency ", timeout=4 * TIMEOUT)[8:])
    # The Rust client alone (the Python session gone, so that the progress goes to one
    # subscriber, as for the Python one), the paths in reverse to save restarts.
    rig.sub.send("quit")
    rig.sub = None
    for kind, mode in reversed(paths) if rust_client else []:
        rig.use(kind, mode)
        rz = rig.start("rust zenoh client", ns_b, [rust_client, "zenoh", ENDPOINT, TASK, str(rounds)])
        zenoh["Rust clients"][(kind, mode)] = json.loads(rz.expect("latency ", timeout=4 * TIMEOUT)[8:])
    for name, runs in zenoh.items():
        for (kind, mode), z in runs.items():
            check(f"{rounds} events from B over Zenoh ({name}, {kind}, monitor --wait {mode}) "
                  "each came back as their progress", z["missing"] == 0 and len(z["times"]) == rounds,
                  f"missing {z['missing']}")
    clients = {"Python clients": None, "Rust clients": rust_client}
    for name, binary in clients.items():
        if zenoh[name]:
            report(zenoh[name], tcp_baselines(rig, ns_b, name, binary, rounds), rounds, name)


def tcp_baselines(rig: Rig, ns_b: str, name: str, binary: str | None, rounds: int) -> dict:
    """Plain TCP round trips (24 B there, 48 back) from B to A, per CPU placement."""
    me = [sys.executable, HERE, "--role"]
    # Two hosts run the two ends on two CPUs; here the scheduler often puts both on one, where
    # a round trip needs no cross-CPU wake-up (about 20 µs against 55-135 µs on this VM).
    cpus = sorted(os.sched_getaffinity(0))
    pins = {"as scheduled": (None, None), "both ends on one CPU": (cpus[0], cpus[0])}
    if len(cpus) >= 2:
        pins["ends on two CPUs"] = (cpus[0], cpus[1])
    tcp = {}
    for pin, (cpu_a, cpu_b) in pins.items():
        port = TCP_PORT + 1 + len(tcp) + (10 if binary else 0)
        if binary:
            server = [binary, "tcp-server", f"{ADDR_A}:{port}"]
            client = [binary, "tcp-client", f"{ADDR_A}:{port}", str(rounds)]
        else:
            server = [*me, "tcp-server", "--port", str(port)]
            client = [*me, "tcp-client", "--rounds", str(rounds), "--port", str(port)]
        rig.start(f"tcp server ({name})", rig.ns_a, server, cpu=cpu_a).expect("listening")
        c = rig.start(f"tcp client ({name})", ns_b, client, cpu=cpu_b)
        tcp[pin] = json.loads(c.expect("latency ", timeout=4 * TIMEOUT)[8:])
    return tcp


def run(tp2p: str, events: int, rounds: int, rust_client: str = "") -> None:
    tag = str(os.getpid())
    ns_a, ns_b = f"tp2pz-a-{tag}", f"tp2pz-b-{tag}"
    veth_a, veth_b = f"vza{tag}"[:15], f"vzb{tag}"[:15]
    tmp = tempfile.mkdtemp(prefix="tp2p-zenoh-")
    procs: list = []

    def cleanup(*_):
        for p in procs:
            p.kill()
        for ns in (ns_a, ns_b):
            subprocess.run(["ip", "netns", "del", ns], stderr=subprocess.DEVNULL)
        shutil.rmtree(tmp, ignore_errors=True)

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: (cleanup(), sys.exit(1)))
    try:
        sh("ip", "netns", "add", ns_a)
        sh("ip", "netns", "add", ns_b)
        sh("ip", "link", "add", veth_a, "type", "veth", "peer", "name", veth_b)
        sh("ip", "link", "set", veth_a, "netns", ns_a)
        sh("ip", "link", "set", veth_b, "netns", ns_b)
        for ns, dev, addr in ((ns_a, veth_a, ADDR_A), (ns_b, veth_b, ADDR_B)):
            sh("ip", "-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up")
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        os.makedirs(os.path.join(tmp, "config"))
        with open(os.path.join(tmp, "config", "iceoryx2.toml"), "w") as f:
            f.write(f'[global]\nroot-path = "{tmp}/iox2/"\nprefix = "tp2p_zns{tag}_"\n')
        sh(tp2p, "compile", "--sequence", ",".join(VOCAB[:2]), "--events", VOCAB[2], "-o", f"{tmp}/task.wfa")

        def start(name, ns, args, stdin=False, cpu=None):
            p = Proc(name, ["ip", "netns", "exec", ns, *args], tmp, stdin, cpu)
            procs.append(p)
            return p

        me = [sys.executable, HERE, "--role"]
        daemon_cmd = [tp2p, "monitor", "--wfa", "task.wfa", "--task", TASK]
        daemon = start("monitor", ns_a, daemon_cmd)
        daemon.expect("tp2p monitor: task")
        bridge_cmd = [tp2p, "bridge", "--task", TASK, "--zenoh-listen", ENDPOINT]
        bridge = start("bridge", ns_a, bridge_cmd)
        bridge.expect("tp2p bridge: task")
        sub = start("subscriber", ns_b, [*me, "subscriber", "--events", str(events), "--rounds", str(rounds)], True)
        sub.expect("peer up")
        emitter = start("emitter", ns_a, [*me, "emitter"], True)
        emitter.expect("subscribers 2")
        window, kill_at, sent = 200, events // 2, 0

        def wait_last(seq: int) -> None:
            end = time.monotonic() + TIMEOUT
            while time.monotonic() < end:
                sub.send("last")
                if int(sub.expect("last ").split()[1]) >= seq:
                    return
                time.sleep(0.005)
            raise RuntimeError(f"the subscriber did not get progress seq {seq}")

        while sent < events:
            n = min(window, events - sent)
            emitter.send(f"emit {n}")
            if sent <= kill_at < sent + n:
                # Mid-stream: SIGKILL while this window's events flow, then restart.
                bridge.kill(signal.SIGKILL)
                bridge.p.wait()
                sub.expect("peer down")
                emitter.expect(f"emitted {sent + n}")
                bridge = start("bridge (restarted)", ns_a, bridge_cmd)
                line = bridge.expect("tp2p bridge: task")
                check("the restarted bridge says its predecessor died",
                      "previous bridge of this task died" in line, line)
                sub.expect("peer up")
            else:
                emitter.expect(f"emitted {sent + n}")
                wait_last(sent + n - 1)
            sent += n
        # The whole record.
        sub.send("report")
        samples = json.loads(sub.expect("samples ")[len("samples "):])
        check_stream(samples, events)

        # B drives the daemon over Zenoh, timed (each path and wait mode), against plain TCP.
        emitter.p.stdin.close()
        rig = Rig(start, ns_a, tp2p, daemon, bridge, sub)
        latencies(rig, ns_b, rounds, rust_client)
        rig.stop()
    finally:
        cleanup()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("tp2p", nargs="?")
    ap.add_argument("--role")
    ap.add_argument("--events", type=int, default=10_000)
    ap.add_argument("--rounds", type=int, default=2_000)
    ap.add_argument("--port", type=int, default=TCP_PORT)
    ap.add_argument("--subscribers", type=int, default=2)
    ap.add_argument("--rust-client", default="", help="bridge/examples/zenoh_rtt: also time Rust clients")
    a = ap.parse_args()
    if a.role == "emitter":
        role_emitter(a.subscribers)
    elif a.role == "subscriber":
        role_subscriber(a.events, a.rounds)
    elif a.role == "tcp-server":
        role_tcp_server(a.port)
    elif a.role == "tcp-client":
        role_tcp_client(a.rounds, a.port)
    else:
        if os.geteuid() != 0:
            print("needs root (ip netns)")
            return 1
        try:
            run(os.path.abspath(a.tp2p), a.events, a.rounds, a.rust_client and os.path.abspath(a.rust_client))
        except (RuntimeError, subprocess.CalledProcessError, json.JSONDecodeError) as e:
            check("the run completed", False, str(e))
        print(f"{passed} passed, {failed} failed")
        return 1 if failed else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
