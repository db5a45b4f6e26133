"""The bridge's camera thread up to the estimator: frames read from the camera source, its
silence and failure as reasons of the status, and, for a camera on the companion's clock
(every real source), the frames restamped onto the board's clock
(:class:`~.board_clock.BoardClock`) before the estimator sees them. fc-sim's camera
(``sim:``) stamps board time itself."""

from __future__ import annotations

import threading
from collections.abc import Callable

from drone_link.camera.source import CameraSource, CameraSourceError
from drone_link.mavlink.board_clock import BoardClock
from drone_link.mavlink.silence import Silence, SilenceWatch
from drone_link.messages import ColorImage, DepthImage

READ_TIMEOUT_S = 0.1
"""Longest wait for one frame [s] (the stop is checked between reads)."""


class CameraFeed:
    """Reads ``camera`` (called ``name`` in the reasons) until stopped. ``board_clock``:
    restamp the frames onto the board's clock (None: they are on it already); ``lock``: the
    bridge's, held to read the clock map and to give a reason (``report``);
    ``on_frame(depth, color)``: each frame, called without the lock; ``clock``: the
    companion's [s]; ``timeout_s`` [s]: silence that is reported."""

    def __init__(
        self,
        camera: CameraSource,
        name: str,
        *,
        timeout_s: float,
        board_clock: BoardClock | None,
        lock: threading.Lock,
        report: Callable[[str], None],
        on_frame: Callable[[DepthImage, ColorImage], None],
        clock: Callable[[], float],
    ) -> None:
        self.camera = camera
        self.name = name
        self.board_clock = board_clock
        self._lock = lock
        self._report = report
        self._on_frame = on_frame
        self._clock = clock
        self._silence = SilenceWatch(timeout_s)

    def run(self, stop: threading.Event) -> None:
        """Read until ``stop`` is set or the camera fails (a reason, then return)."""
        while not stop.is_set():
            try:
                frame = self.camera.read(READ_TIMEOUT_S)
            except CameraSourceError as exc:
                with self._lock:
                    self._report(f"camera failed: {exc}")
                return
            now = self._clock()
            if frame is not None:
                self._silence.heard_at(now)
            change = self._silence.change(now)
            if change is not None:
                with self._lock:
                    self._report(self._reason(change, now))
            if frame is not None and self.board_clock is not None:
                with self._lock:
                    clock_map = self.board_clock.sync.map
                frame = self.board_clock.restamp(*frame, clock_map)
            if frame is not None:
                self._on_frame(*frame)

    def _reason(self, change: Silence, now: float) -> str:
        if change is Silence.BACK:
            return f"camera back: {self.name}"
        return (
            f"camera silent: no frame from {self.name} for "
            f"{self._silence.silent_s(now):.1f} s (flying on the IMU alone)"
        )
