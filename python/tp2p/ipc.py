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
"""

from __future__ import annotations

import ctypes
import time
from typing import Optional

import iceoryx2 as iox2

DEFAULT_TASK = "default"

#: Bits of Progress.flags.
DONE = 1 << 0
DEVIATED = 1 << 1
GAP = 1 << 2
RESTARTED = 1 << 3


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
