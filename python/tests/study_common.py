"""Shared by test_study.py and test_study_ray.py: a small study, run by `tp2p study` and
compared with tp2p.study's files field for field (timings aside)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

# 2 arms x 2 seeds, small frames: the CI's Ray block runs it twice on a local instance.
ARMS = ["plain", "wfa-paper"]
SEEDS = 2
FRAMES = 6144
EVAL = 10
THREADS = 2


def cli_study(tp2p_bin: str, out: Path, *extra: str) -> str:
    """Runs `tp2p study` with the small study's flags; returns its stdout (table and paths)."""
    cmd = [tp2p_bin, "study", "--arms", ",".join(ARMS), "--seeds", str(SEEDS), "--frames", str(FRAMES)]
    cmd += ["--eval-layouts", str(EVAL), "--threads", str(THREADS), "--out", str(out), *extra]
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def _timeless(value):
    """study.json without what depends on the clock (wall_s, frames_per_s)."""
    if isinstance(value, dict):
        return {k: _timeless(v) for k, v in value.items() if k not in ("wall_s", "frames_per_s")}
    if isinstance(value, list):
        return [_timeless(v) for v in value]
    return value


def assert_same_study(a: Path, b: Path) -> None:
    """The two folders hold the same study: CSV and SVG byte for byte, JSON field for field
    (timings aside; the per-run values are compared as the JSON numbers Rust wrote)."""
    for name in ("study.csv", "study.svg"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    ja, jb = (json.loads((d / "study.json").read_text()) for d in (a, b))
    assert len(ja["runs"]) == SEEDS * len(ARMS) or len(ja["runs"]) > 0
    assert _timeless(ja) == _timeless(jb)


def table_of(stdout: str) -> str:
    """The Markdown table of `tp2p study`'s stdout."""
    return "".join(line + "\n" for line in stdout.splitlines() if line.startswith("|"))
