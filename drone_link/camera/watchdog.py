"""A camera that stops delivering: silence turned into a one-line reason, never a hang.

:class:`WatchedSource` wraps any :class:`~drone_link.camera.source.CameraSource`. Its
:meth:`~WatchedSource.read` still returns ``None`` on a short gap (the caller's loop goes on),
but once no frame has arrived for ``silence_s`` seconds on ``clock`` (counted from the first
read) it raises :class:`~drone_link.camera.source.CameraSourceError` naming the camera and
how long it has been silent, which the backend shows as its status. Every read is bounded by
its ``timeout_s``, so a dead USB camera costs the caller at most that.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from drone_link.camera.source import CameraSource, CameraSourceError
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel

DEFAULT_SILENCE_S = 1.0
"""Silence after which a camera counts as gone [s] (30 frame periods of a 30 Hz camera)."""


class WatchedSource:
    """``source`` with a silence limit of ``silence_s`` [s] (module docstring)."""

    def __init__(
        self,
        source: CameraSource,
        silence_s: float = DEFAULT_SILENCE_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not silence_s > 0.0:
            raise ValueError(f"silence_s must be > 0, got {silence_s}")
        self._source = source
        self._silence_s = silence_s
        self._clock = clock
        self._last_s: float | None = None
        self._frames = 0

    @property
    def camera(self) -> CameraModel:
        return self._source.camera

    def silent_for_s(self) -> float:
        """Seconds since the last frame (since the first read before any frame)."""
        return 0.0 if self._last_s is None else self._clock() - self._last_s

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        if self._last_s is None:
            self._last_s = self._clock()
        frame = self._source.read(min(timeout_s, self._silence_s))
        now = self._clock()
        if frame is not None:
            self._last_s = now
            self._frames += 1
            return frame
        silent_s = now - self._last_s
        if silent_s >= self._silence_s:
            what = (
                f"no frame in its first {silent_s:.1f} s"
                if self._frames == 0
                else f"no frame for {silent_s:.1f} s after {self._frames} frames"
            )
            raise CameraSourceError(
                f"camera {self.camera.model!r} stopped delivering: {what} "
                "(unplugged, or its USB link dropped?)"
            )
        return None

    def close(self) -> None:
        self._source.close()
