"""A progress bar for the recorder: tqdm when it is installed, else one stderr line."""

from __future__ import annotations

import sys
import time
from typing import Optional


class Progress:
    """``total`` rollouts; ``enabled=None`` shows it only when stderr is a terminal."""

    def __init__(self, total: int, desc: str, enabled: Optional[bool] = None):
        self.enabled = sys.stderr.isatty() if enabled is None else bool(enabled)
        self.total, self.desc, self.n = total, desc, 0
        self._t0 = time.perf_counter()
        self._tqdm = None
        if not self.enabled:
            return
        try:
            from tqdm import tqdm  # noqa: PLC0415  (optional)
        except ImportError:
            self._draw()
            return
        self._tqdm = tqdm(total=total, desc=desc, unit="rollout", file=sys.stderr)

    def update(self, steps: int) -> None:
        """One more rollout of ``steps`` steps."""
        self.n += 1
        if not self.enabled:
            return
        if self._tqdm is not None:
            self._tqdm.update(1)
            self._tqdm.set_postfix(steps=steps, refresh=False)
        else:
            self._draw()

    def _draw(self) -> None:
        dt = time.perf_counter() - self._t0
        rate = self.n / dt * 60 if dt > 0 and self.n else 0.0
        width = 24
        fill = width * self.n // self.total if self.total else width
        sys.stderr.write(
            f"\r{self.desc} [{'#' * fill}{'.' * (width - fill)}] {self.n}/{self.total} "
            f"({rate:.0f} rollouts/min)"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if not self.enabled:
            return
        if self._tqdm is not None:
            self._tqdm.close()
        else:
            sys.stderr.write("\n")
            sys.stderr.flush()
