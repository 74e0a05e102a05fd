"""Shared fixtures. Set TP2P_PYTEST_STRICT=1 (CI does) to turn every "dependency missing" skip
into a failure, so a green run means every test ran; only the torch example may still skip."""

from __future__ import annotations

import importlib.util
import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "examples" / "data"
# The project's reference of the warehouse on the real Minigrid 3.2.
MINIGRID_REFERENCE = ROOT / "host" / "warehouse" / "tests" / "minigrid" / "warehouse_minigrid.py"
STRICT = os.environ.get("TP2P_PYTEST_STRICT") == "1"


def need(ok: bool, reason: str) -> None:
    """Skip (or, in strict mode, fail) unless `ok`."""
    if not ok:
        if STRICT:
            pytest.fail(f"{reason} (TP2P_PYTEST_STRICT=1)")
        pytest.skip(reason)


@pytest.fixture(scope="session")
def tp2p_bin() -> str:
    """The `tp2p` CLI: $TP2P_BIN, else target/release or target/debug, else PATH."""
    candidates = [os.environ.get("TP2P_BIN")]
    candidates += [str(ROOT / "target" / p / "tp2p") for p in ("release", "debug")]
    candidates.append(shutil.which("tp2p"))
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return c
    need(False, "the tp2p CLI is not built (cargo build -p tp2p-cli)")
    return ""


@pytest.fixture(scope="session")
def minigrid_reference():
    """The reference module (importing it registers its Warehouse-v0)."""
    need(importlib.util.find_spec("minigrid") is not None, "minigrid is not installed")
    spec = importlib.util.spec_from_file_location("warehouse_minigrid", MINIGRID_REFERENCE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
