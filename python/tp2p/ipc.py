"""Python client of tp2p's IPC contract (docs/ipc.md), over the official iceoryx2 wheel.

Mirrors of the two payloads, with the iceoryx2 type names the Rust side uses, and helpers that
open the services with the same quality of service as `tp2p-ipc` (iceoryx2 refuses an opener
that asks for different settings than the creator's)::

    import iceoryx2 as iox2
    from tp2p import ipc
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    pub = ipc.EventPublisher(node, "kitchen")
    pub.emit(0)                                   # vocabulary id 0
    sub = ipc.ProgressSubscriber(node, "kitchen")
    p = sub.recv(timeout=1.0)                     # a tp2p.ipc.Progress or None

Requires `iceoryx2==0.10.0` (the same version as the Rust crate; `pip install ./python[ipc]`).
This module was `python/tp2p_ipc.py` before it joined the `tp2p` package.

Across hosts, :class:`ZenohProgressSubscriber` and :class:`ZenohEventPublisher` talk to a
`tp2p bridge` over Zenoh with the official `eclipse-zenoh` wheel (`pip install ./python[zenoh]`;
iceoryx2 is then not needed), with explicit endpoints and scouting off (docs/zenoh.md)::

    from tp2p import ipc
    sub = ipc.ZenohProgressSubscriber("kitchen", connect=["tcp/192.168.1.20:7447"])
    p = sub.recv(timeout=1.0)                     # a tp2p.ipc.Progress or None
"""

from __future__ import annotations

import ctypes
import json
import queue
import time
from typing import Iterable, Optional

try:
    import iceoryx2 as iox2
except ImportError:  # the Zenoh classes below do not need it
    iox2 = None

DEFAULT_TASK = "default"

#: Bits of Progress.flags.
DONE = 1 << 0
DEVIATED = 1 << 1
GAP = 1 << 2
RESTARTED = 1 << 3
#: Set by `tp2p bridge` on the progress it forwards after a previous bridge died.
BRIDGE_RESTARTED = 1 << 4


class Event(ctypes.Structure):
    """`tp2p.Event`: 24 bytes, align 8 (docs/ipc.md)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("event", ctypes.c_uint16),
        ("reserved", ctypes.c_uint16 * 3),
    ]

    @staticmethod
    def type_name() -> str:
        return "tp2p.Event"

    def __repr__(self) -> str:
        return f"Event(seq={self.seq}, stamp_ns={self.stamp_ns}, event={self.event})"


class Progress(ctypes.Structure):
    """`tp2p.Progress`: 48 bytes, align 8 (docs/ipc.md)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("event_seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("log_score", ctypes.c_double),
        ("reward", ctypes.c_double),
        ("event", ctypes.c_uint16),
        ("progress", ctypes.c_uint16),
        ("length", ctypes.c_uint16),
        ("flags", ctypes.c_uint16),
    ]

    @staticmethod
    def type_name() -> str:
        return "tp2p.Progress"

    @property
    def done(self) -> bool:
        return bool(self.flags & DONE)

    @property
    def deviated(self) -> bool:
        return bool(self.flags & DEVIATED)

    @property
    def gap(self) -> bool:
        return bool(self.flags & GAP)

    @property
    def restarted(self) -> bool:
        return bool(self.flags & RESTARTED)

    @property
    def bridge_restarted(self) -> bool:
        return bool(self.flags & BRIDGE_RESTARTED)

    def as_dict(self) -> dict:
        return {name: getattr(self, name) for name, _ in self._fields_}

    def __repr__(self) -> str:
        return (
            f"Progress(seq={self.seq}, event_seq={self.event_seq}, event={self.event}, "
            f"progress={self.progress}/{self.length}, log_score={self.log_score}, "
            f"reward={self.reward}, flags={self.flags})"
        )


assert ctypes.sizeof(Event) == 24 and ctypes.alignment(Event) == 8
assert ctypes.sizeof(Progress) == 48 and ctypes.alignment(Progress) == 8
assert Progress.flags.offset == 46 and Event.event.offset == 16

# Quality of service: must equal tp2p-ipc's `Payload::QOS` (ipc/src/lib.rs).
_QOS = {
    Event: dict(buffer=1024, history=0, publishers=16, subscribers=4, nodes=32),
    Progress: dict(buffer=256, history=1, publishers=2, subscribers=16, nodes=32),
}
_SUFFIX = {Event: "events", Progress: "progress"}


def service_name(task: str, payload: type) -> str:
    """`tp2p/<task>/events` or `tp2p/<task>/progress`."""
    return f"tp2p/{task}/{_SUFFIX[payload]}"


def open_services(node, task: str, payload: type):
    """Opens (or creates) the publish-subscribe service of `payload` and its wake-up event
    service, with the contract's settings."""
    if iox2 is None:
        raise ImportError("tp2p.ipc's iceoryx2 classes need the iceoryx2 wheel: pip install 'tp2p[ipc]'")
    q = _QOS[payload]
    name = iox2.ServiceName.new(service_name(task, payload))
    pubsub = (
        node.service_builder(name)
        .publish_subscribe(payload)
        .enable_safe_overflow(True)
        .subscriber_max_buffer_size(q["buffer"])
        .history_size(q["history"])
        .max_publishers(q["publishers"])
        .max_subscribers(q["subscribers"])
        .max_nodes(q["nodes"])
        .open_or_create()
    )
    event = node.service_builder(name).event().open_or_create()
    return pubsub, event


class EventPublisher:
    """Publishes `tp2p.Event`s with seq 0, 1, 2, ... and wakes the monitor."""

    def __init__(self, node, task: str = DEFAULT_TASK):
        self._pubsub, self._event = open_services(node, task, Event)
        self._pub = (
            self._pubsub.publisher_builder()
            .backpressure_strategy(iox2.BackpressureStrategy.DiscardData)
            .create()
        )
        self._notifier = self._event.notifier_builder().create()
        self.next_seq = 0

    def subscribers(self) -> int:
        """Connected subscribers (1 when a monitor runs)."""
        return self._pubsub.dynamic_config.number_of_subscribers

    def emit(self, event: int, stamp_ns: Optional[int] = None) -> Event:
        e = Event(seq=self.next_seq, stamp_ns=time.time_ns() if stamp_ns is None else stamp_ns, event=event)
        self.send(e)
        self.next_seq += 1
        return e

    def wait_for_progress(self, progress: "ProgressSubscriber", seq: int, timeout: float) -> bool:
        """Waits until `progress` shows the monitor stepped on event `seq` (samples of a
        publisher that exits before the monitor read them can be lost: call this before exiting)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            p = progress.recv(timeout=max(0.0, deadline - time.monotonic()))
            if p is not None and p.event_seq == seq:
                return True
        return False

    def send(self, e: Event) -> None:
        """Sends `e` as is (the caller owns seq) and notifies."""
        self._pub.send_copy(e)
        self._notifier.notify()


class ProgressSubscriber:
    """Receives `tp2p.Progress`; sleeps on the event service while waiting."""

    def __init__(self, node, task: str = DEFAULT_TASK):
        self._pubsub, self._event = open_services(node, task, Progress)
        self._sub = self._pubsub.subscriber_builder().create()
        self._listener = self._event.listener_builder().create()

    def try_recv(self) -> Optional[Progress]:
        sample = self._sub.receive()
        if sample is None:
            return None
        # Copy out of shared memory before the sample is released.
        p = Progress.from_buffer_copy(sample.payload().contents)
        sample.delete()
        return p

    def recv(self, timeout: float = 1.0) -> Optional[Progress]:
        """The next progress, waiting up to `timeout` seconds; None on timeout."""
        deadline = time.monotonic() + timeout
        while True:
            p = self.try_recv()
            if p is not None:
                return p
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self._listener.timed_wait(iox2.Duration.from_secs_f64(min(left, 0.1)))

    def latest(self, timeout: float = 1.0) -> Optional[Progress]:
        """The newest queued progress (a new subscriber gets the monitor's latest one)."""
        last = self.recv(timeout)
        while last is not None:
            p = self.try_recv()
            if p is None:
                break
            last = p
        return last


#: Zenoh's thread layout as `tp2p bridge` runs it (the same string as Rust's
#: `tp2p_bridge::ZENOH_RUNTIME`): receive, accept and network work on the one application
#: worker, so a sample is not handed between Zenoh threads on different cores. Zenoh reads it
#: from the environment variable ``ZENOH_RUNTIME`` when the process opens its first session;
#: set it before that, e.g. ``os.environ.setdefault("ZENOH_RUNTIME", ipc.ZENOH_RUNTIME)``, or
#: ``ZENOH_RUNTIME=... python ...``. tp2p does not set it for you (it is process-wide).
ZENOH_RUNTIME = "(rx: (handover: app), acc: (handover: app), net: (handover: app))"


def zenoh_config(connect: Iterable[str] = (), listen: Iterable[str] = ()):
    """A `zenoh.Config` that talks only to the endpoints given: multicast scouting and gossip
    off (docs/zenoh.md). A peer that listens on `listen` (nothing by default) and connects to
    `connect`, retrying until the bridge is up, on Zenoh's low-latency transport (QoS off)."""
    try:
        import zenoh
    except ImportError as e:
        raise ImportError("tp2p.ipc's Zenoh classes need eclipse-zenoh: pip install 'tp2p[zenoh]'") from e
    connect, listen = list(connect), list(listen)
    if not connect and not listen:
        raise ValueError("no Zenoh endpoint: give connect=[...] or listen=[...], e.g. tcp/192.168.1.20:7447")
    conf = zenoh.Config()
    for key, value in [
        ("mode", "peer"),
        ("listen/endpoints", listen),
        ("connect/endpoints", connect),
        ("connect/exit_on_failure", False),
        ("connect/timeout_ms", 0),
        ("scouting/multicast/enabled", False),
        ("scouting/gossip/enabled", False),
        # Zenoh's low-latency transport (as `tp2p bridge`): a put is written to the socket by
        # the caller, not queued for a transmit thread. It needs QoS off.
        ("transport/unicast/lowlatency", True),
        ("transport/unicast/qos/enabled", False),
    ]:
        conf.insert_json5(key, json.dumps(value))
    return conf


class ZenohProgressSubscriber:
    """Receives the `tp2p.Progress` bytes that `tp2p bridge` publishes on `tp2p/<task>/progress`.

    Every sample is queued in order (nothing is dropped on this side; the transport is
    reliable). A bridge that restarted after a crash flags its progress `bridge_restarted`; the
    first sample after such a restart may repeat the last one seen before it."""

    def __init__(self, task: str = DEFAULT_TASK, connect: Iterable[str] = (), listen: Iterable[str] = (),
                 session=None):
        import zenoh

        self._own = session is None
        self.session = zenoh.open(zenoh_config(connect, listen)) if session is None else session
        self._queue: "queue.SimpleQueue[Progress]" = queue.SimpleQueue()
        self.malformed = 0
        self._sub = self.session.declare_subscriber(service_name(task, Progress), self._on_sample)

    def _on_sample(self, sample) -> None:
        b = sample.payload.to_bytes()
        if len(b) == ctypes.sizeof(Progress):
            self._queue.put(Progress.from_buffer_copy(b))
        else:
            self.malformed += 1

    def try_recv(self) -> Optional[Progress]:
        try:
            return self._queue.get_nowait()
        except queue.Empty:
            return None

    def recv(self, timeout: float = 1.0) -> Optional[Progress]:
        """The next progress, waiting up to `timeout` seconds; None on timeout."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def close(self) -> None:
        self._sub.undeclare()
        if self._own:
            self.session.close()

    def __enter__(self) -> "ZenohProgressSubscriber":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ZenohEventPublisher:
    """Publishes `tp2p.Event`s (seq 0, 1, 2, ...) on `tp2p/<task>/events`, which `tp2p bridge`
    forwards to the monitor. Reliable, and blocking rather than dropping when the network is slow."""

    def __init__(self, task: str = DEFAULT_TASK, connect: Iterable[str] = (), listen: Iterable[str] = (),
                 session=None):
        import zenoh

        self._own = session is None
        self.session = zenoh.open(zenoh_config(connect, listen)) if session is None else session
        self._pub = self.session.declare_publisher(
            service_name(task, Event), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self.next_seq = 0

    def emit(self, event: int, stamp_ns: Optional[int] = None) -> Event:
        e = Event(seq=self.next_seq, stamp_ns=time.time_ns() if stamp_ns is None else stamp_ns, event=event)
        self._pub.put(bytes(e))
        self.next_seq += 1
        return e

    def close(self) -> None:
        self._pub.undeclare()
        if self._own:
            self.session.close()
