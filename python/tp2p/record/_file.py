"""The rollouts file (``tp2p-rollout/2``, docs/rollouts.md): one JSON object per line, appended
durably (written, flushed and fsynced before the call returns)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Optional

from tp2p.record._video import fsync_dir

FORMAT = "tp2p-rollout/2"
IF_EXISTS = ("error", "append", "overwrite")


def _json_default(value: Any):
    """numpy scalars and arrays as JSON numbers and lists."""
    item = getattr(value, "item", None)
    tolist = getattr(value, "tolist", None)
    if callable(tolist) and getattr(value, "ndim", 0) > 0:
        return tolist()
    if callable(item):
        return item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def json_safe(value: Any) -> Any:
    """``value`` if it survives ``json.dumps`` (numpy scalars allowed), else None."""
    try:
        json.dumps(value, default=_json_default, allow_nan=False)
    except (TypeError, ValueError):
        return None
    return value


def dumps(record: dict) -> str:
    """One line of the file; NaN and infinities are refused (they are not JSON)."""
    for key in ("env_return",):
        v = record.get(key)
        if v is not None and not math.isfinite(v):
            raise ValueError(f"rollout {record.get('id')}: {key} = {v!r} is not a finite number")
    return json.dumps(record, default=_json_default, allow_nan=False, ensure_ascii=False)


class RolloutsFile:
    """Appends rollouts to ``path``; ids are 0, 1, 2, … in order (after the last id with
    ``if_exists="append"``). ``if_exists``: ``"error"`` (default) refuses an existing file,
    ``"overwrite"`` truncates it, ``"append"`` continues it."""

    def __init__(self, path: Path, if_exists: str = "error"):
        if if_exists not in IF_EXISTS:
            raise ValueError(f"if_exists = {if_exists!r}: expected one of {', '.join(IF_EXISTS)}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.next_id = 0
        exists = self.path.exists()
        if exists and if_exists == "error":
            raise FileExistsError(
                f"{self.path}: already exists (pass if_exists='append' to continue it or "
                f"'overwrite' to replace it)"
            )
        if exists and if_exists == "append":
            self.next_id = _next_id(self.path)
        self._f = open(self.path, "a" if if_exists == "append" else "w", encoding="utf-8")
        self._f.flush()
        os.fsync(self._f.fileno())
        fsync_dir(self.path.parent)

    def append(self, record: dict) -> int:
        """Writes ``record`` with the next id; returns that id once the line is on disk."""
        rid = self.next_id
        line = dumps({"format": FORMAT, "id": rid, **record}) + "\n"
        self._f.write(line)
        self._f.flush()
        os.fsync(self._f.fileno())
        self.next_id += 1
        return rid

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    @property
    def closed(self) -> bool:
        return self._f.closed


def _next_id(path: Path) -> int:
    """1 + the largest id of an existing rollouts file (errors name the line)."""
    top: Optional[int] = None
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rid = json.loads(line)["id"]
            except (ValueError, KeyError, TypeError) as e:
                raise ValueError(f"{path}:{n}: not a rollout line with an integer `id` ({e})") from None
            if not isinstance(rid, int) or isinstance(rid, bool) or rid < 0:
                raise ValueError(f"{path}:{n}: id = {rid!r}: expected an integer >= 0")
            top = rid if top is None else max(top, rid)
    return 0 if top is None else top + 1
