"""A real robot's log as ``tp2p-rollout/2``: a video plus timestamped events become one rollout.

    python -m tp2p.record.convert --out rollouts.jsonl run1.mp4 run1.csv [run2.mp4 run2.csv ...]

Each events file is a CSV with a header and the columns ``time_s`` (seconds from the video's
first frame) and ``event`` (its name); other columns are ignored, blank ``event`` cells are
skipped. The video's frame rate and length are read with PyAV (the ``record`` extra) unless
``fps`` and ``steps`` are given. An event at ``time_s`` gets ``t = max(1, ceil(time_s · fps))``:
the first frame that can show its effect (frame ``i`` is the state after ``i`` steps, so a
robot's log has one "step" per video frame). Everything is checked before anything is written;
errors name the file and line.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, List, Optional, Sequence, Tuple, Union

from tp2p.record._file import RolloutsFile
from tp2p.record._video import INSTALL_HINT, MissingExtraError, require_av

PathLike = Union[str, os.PathLike]
EventRows = Union[PathLike, Iterable[Tuple[float, str]]]


@dataclass(frozen=True)
class VideoInfo:
    """What a rollout needs to know about its video."""

    fps: float
    frames: int


def probe(video: PathLike) -> VideoInfo:
    """The frame rate and number of frames of ``video`` (decoded with PyAV to count them)."""
    try:
        av = require_av()
    except MissingExtraError as e:
        raise MissingExtraError(
            f"{video}: reading a video's frame rate and length needs PyAV; {INSTALL_HINT}, "
            f"or give fps and steps"
        ) from e
    try:
        with av.open(os.fspath(video)) as c:
            if not c.streams.video:
                raise ValueError(f"{video}: no video stream")
            s = c.streams.video[0]
            rate = s.average_rate or s.guessed_rate
            n = sum(1 for _ in c.decode(s))
    except av.FFmpegError as e:
        raise ValueError(f"{video}: not a readable video ({e})") from None
    if not rate or n == 0:
        raise ValueError(f"{video}: cannot tell its frame rate or it has no frames")
    return VideoInfo(fps=float(rate), frames=n)


def read_events(events: EventRows) -> List[Tuple[float, str, str]]:
    """``(time_s, event, where)`` rows, in file order; ``where`` is ``file:line`` for messages."""
    if not isinstance(events, (str, os.PathLike)):
        return [(_time(t, f"<events>[{i}]"), str(e), f"<events>[{i}]") for i, (t, e) in enumerate(events)]
    rows = []
    with open(events, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        cols = reader.fieldnames or []
        for need in ("time_s", "event"):
            if need not in cols:
                raise ValueError(f"{events}:1: the header has no `{need}` column (columns: {cols})")
        for row in reader:
            where = f"{events}:{reader.line_num}"
            name = (row.get("event") or "").strip()
            if name:
                rows.append((_time(row.get("time_s"), where), name, where))
    return rows


def _time(value, where: str) -> float:
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: time_s = {value!r}: expected a number of seconds >= 0") from None
    if not (math.isfinite(t) and t >= 0):
        raise ValueError(f"{where}: time_s = {value!r}: expected a number of seconds >= 0")
    return t


def rollout_from_log(
    video: PathLike,
    events: EventRows,
    *,
    folder: Path,
    fps: Optional[float] = None,
    steps: Optional[int] = None,
    env: Optional[dict] = None,
    policy: Optional[str] = None,
    source: str = "robot-log",
    hidden_return: Optional[float] = None,
) -> dict:
    """One rollout (without ``format``/``id``) for a video and its events; ``folder`` is where the
    rollouts file lives (the video is named relative to it when inside it)."""
    video = Path(video)
    if not video.is_file():
        raise ValueError(f"{video}: no such video file")
    if fps is None or steps is None:
        info = probe(video)
        fps = info.fps if fps is None else fps
        steps = info.frames - 1 if steps is None else steps
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps = {fps!r}: expected a number > 0")
    evs = []
    last = -1.0
    for time_s, name, where in read_events(events):
        if time_s < last:
            raise ValueError(f"{where}: time_s = {time_s} is before the previous event's {last}")
        t = max(1, math.ceil(time_s * fps - 1e-9))
        if t > max(steps, 1):
            raise ValueError(
                f"{where}: time_s = {time_s} is after the video's end ({steps} frames after the first at {fps:g} fps)"
            )
        last = time_s
        evs.append({"t": t, "event": name, "time_s": time_s})
    rec = {
        "events": evs,
        "word": [e["event"] for e in evs],
        "steps": int(steps),
        "video": _relative(video, folder),
        "fps": float(fps),
        "env": dict(env or {}),
        "source": source,
    }
    if policy is not None:
        rec["policy"] = policy
    if hidden_return is not None:
        rec["hidden"] = {"return": float(hidden_return)}
    return rec


def _relative(video: Path, folder: Path) -> str:
    v, f = video.resolve(), folder.resolve()
    try:
        return v.relative_to(f).as_posix()
    except ValueError:
        return str(v)


def from_log(
    video: PathLike,
    events: EventRows,
    out: PathLike,
    *,
    fps: Optional[float] = None,
    steps: Optional[int] = None,
    env: Optional[dict] = None,
    policy: Optional[str] = None,
    source: str = "robot-log",
    hidden_return: Optional[float] = None,
    if_exists: str = "append",
) -> Path:
    """Appends the rollout of ``video`` + ``events`` (a CSV path or ``(time_s, event)`` pairs)
    to the rollouts file ``out`` (created if missing; ``if_exists`` as in
    :class:`~tp2p.record.RolloutsFile`). Returns ``out``."""
    out = Path(out)
    rec = rollout_from_log(video, events, folder=out.parent, fps=fps, steps=steps, env=env,
                           policy=policy, source=source, hidden_return=hidden_return)
    f = RolloutsFile(out, if_exists)
    try:
        f.append(rec)
    finally:
        f.close()
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m tp2p.record.convert",
        description="Turn robot logs (a video and a CSV of time_s,event per run) into a tp2p-rollout/2 file.",
    )
    p.add_argument("pairs", nargs="+", metavar="VIDEO EVENTS_CSV", help="a video and its events, per run")
    p.add_argument("--out", required=True, type=Path, help="the rollouts file to write (its folder holds or names the videos)")
    p.add_argument("--append", action="store_true", help="continue an existing file instead of refusing it")
    p.add_argument("--fps", type=float, help="the videos' frame rate (default: read from each video)")
    p.add_argument("--env-id", help="stored as env.id (e.g. the robot's name)")
    p.add_argument("--policy", help="stored as policy (who or what acted)")
    p.add_argument("--source", default="robot-log", help="stored as source (default: robot-log)")
    a = p.parse_args(argv)
    if len(a.pairs) % 2:
        p.error("expected VIDEO EVENTS_CSV pairs")
    env = {"id": a.env_id} if a.env_id else None
    try:
        recs = [
            rollout_from_log(v, e, folder=a.out.parent, fps=a.fps, env=env, policy=a.policy, source=a.source)
            for v, e in zip(a.pairs[::2], a.pairs[1::2])
        ]
        f = RolloutsFile(a.out, "append" if a.append else "error")
    except (ValueError, OSError, MissingExtraError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        for r in recs:
            f.append(r)
    finally:
        f.close()
    print(f"wrote {len(recs)} rollouts to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
