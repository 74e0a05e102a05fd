"""One video per rollout, encoded in-process with PyAV (the ``record`` extra).

H.264 in MP4 (``libx264``, ``preset=ultrafast``, ``tune=zerolatency``, one thread, ``yuv420p``,
``+faststart``): Chromium plays it, and
it was the fastest of the encoders tried here (docs/bring-your-own-env.md, "Encoder"). Frame ``i``
is the state after ``i`` steps, so a rollout of ``n`` steps has ``n + 1`` frames. H.264 with
``yuv420p`` needs even sides: an odd width or height is padded by one edge-replicated pixel.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import numpy as np

EXTRA = "record"
INSTALL_HINT = (
    "pip install 'tp2p[record]' (from a clone: pip install './python[record]'), "
    "or pass video=False to record events only"
)


class MissingExtraError(ImportError):
    """An optional dependency of ``tp2p.record`` is not installed; the message names the extra."""


def require_av():
    """The ``av`` module, or :class:`MissingExtraError` saying which extra to install."""
    try:
        import av  # noqa: PLC0415  (optional dependency)
    except ImportError as e:
        raise MissingExtraError(
            f"tp2p.record needs PyAV (the 'av' package) to write videos; it is the '{EXTRA}' "
            f"extra: {INSTALL_HINT}"
        ) from e
    return av


def fsync_dir(path: Path) -> None:
    """Makes a rename or a new file in ``path`` durable (no-op where directories cannot be opened)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class VideoWriter:
    """Writes RGB frames (``uint8``, ``H×W×3``) to ``path`` (MP4, H.264) at ``fps``.

    The file is written as ``path`` + ``.partial`` and renamed when :meth:`close` has flushed
    the encoder and fsynced it, so a video that exists under its name is complete.
    """

    def __init__(self, path: Path, fps: float, *, crf: Optional[int] = None):
        av = require_av()
        if not fps > 0:
            raise ValueError(f"fps = {fps!r}: expected a number > 0")
        self.path = Path(path)
        self.fps = float(fps)
        self._partial = self.path.with_name(self.path.name + ".partial")
        self._av = av
        self._container = av.open(
            str(self._partial), "w", format="mp4", options={"movflags": "+faststart"}
        )
        rate = _rate(self.fps)
        options = {"preset": "ultrafast", "tune": "zerolatency"}
        if crf is not None:
            options["crf"] = str(int(crf))
        self._stream = self._container.add_stream("libx264", rate=rate, options=options)
        self._stream.pix_fmt = "yuv420p"
        # One encoder thread: the least CPU per video here (small frames, a shared machine), and
        # the process's other core stays free for the environment.
        self._stream.codec_context.thread_count = 1
        self._shape = None
        self.frames = 0

    def add(self, frame) -> None:
        """Appends one frame; every frame must have the first frame's shape."""
        img = np.asarray(frame)
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4):
            raise ValueError(
                f"video frame {self.frames}: expected a uint8 array H×W×3 (env.render() with "
                f"render_mode='rgb_array'), got dtype {img.dtype} shape {img.shape}"
            )
        if img.shape[2] == 4:
            img = img[:, :, :3]
        if self._shape is None:
            self._shape = img.shape
            h, w = img.shape[0] + img.shape[0] % 2, img.shape[1] + img.shape[1] % 2
            self._stream.width, self._stream.height = w, h
        elif img.shape != self._shape:
            raise ValueError(
                f"video frame {self.frames}: shape {img.shape} differs from the first frame's {self._shape}"
            )
        if img.shape[0] % 2 or img.shape[1] % 2:
            img = np.pad(img, ((0, img.shape[0] % 2), (0, img.shape[1] % 2), (0, 0)), mode="edge")
        vf = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
        for packet in self._stream.encode(vf):
            self._container.mux(packet)
        self.frames += 1

    @property
    def size(self):
        """(width, height) of the encoded video, or None before the first frame."""
        return None if self._shape is None else (self._stream.width, self._stream.height)

    def close(self) -> None:
        """Flushes the encoder, closes and fsyncs the file, renames it to ``path``."""
        if self.frames == 0:
            self.abort()
            raise ValueError(f"{self.path}: a video needs at least one frame")
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        with open(self._partial, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(self._partial, self.path)
        fsync_dir(self.path.parent)

    def abort(self) -> None:
        """Closes without keeping the file (an episode that was not finished)."""
        try:
            self._container.close()
        except Exception:  # noqa: BLE001  (already failing; drop the partial file regardless)
            pass
        try:
            os.unlink(self._partial)
        except FileNotFoundError:
            pass


def _rate(fps: float):
    """fps as a Fraction PyAV accepts (10 → 10, 29.97 → 2997/100)."""
    from fractions import Fraction  # noqa: PLC0415

    return Fraction(fps).limit_denominator(1001)
