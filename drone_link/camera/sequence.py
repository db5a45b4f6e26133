"""``--camera sequence:DIR``: a recorded TUM-format RGB-D folder replayed as a live camera.

The folder's colour/depth pairs (:func:`drone_link.datasets.tum.load_sequence`, associated by
timestamp) are delivered at the sequence's own timestamps, paced to the backend's clock: the
first :meth:`SequenceSource.read` starts the replay, frame ``k`` is due ``t[k] − t[0]``
seconds later and carries that due time as its stamp. Like a camera with a one-frame queue,
a reader that falls behind gets the latest due frame and the older ones are dropped
(counted in :attr:`SequenceSource.frames_dropped`). With ``loop`` the sequence starts again
one frame period after its last frame; without, the source ends (``CameraSourceEndedError``).

Depth PNG units (``depth_scale`` per metre, TUM 5000) become the millimetres of
:class:`~drone_link.messages.DepthImage`, rounded; 0 and 65535 mean "no reading".
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from drone_link.camera.source import CameraSourceEndedError, CameraSourceError, with_depth_range
from drone_link.datasets.tum import TUM_DEPTH_SCALE, TumSequence, load_sequence
from drone_link.errors import DroneLinkError
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel

MAX_DEPTH_MM = 65535
"""The largest depth a :class:`DepthImage` holds [mm]; farther readings become 0 (none)."""


def depth_mm_from_m(depth_m: np.ndarray) -> np.ndarray:
    """Depth [m] (H×W, 0 = no reading) as uint16 millimetres, rounded; beyond 65.535 m: 0."""
    mm = np.rint(depth_m * np.float32(1000.0))
    mm[mm > MAX_DEPTH_MM] = 0.0
    return mm.astype(np.uint16)


def sequence_camera(
    sequence: TumSequence,
    width: int,
    height: int,
    intrinsics: PinholeIntrinsics | None,
    nominal: CameraModel | None,
) -> CameraModel:
    """The camera of a sequence with ``width`` × ``height`` images: ``intrinsics`` (fx, fy,
    cx, cy at that size) or else ``nominal``'s (resized to the images); depth range and
    distortion from ``nominal`` when given; frame rate from the median frame interval."""
    if len(sequence) < 2:
        raise CameraSourceError(f"sequence {sequence.root}: needs at least 2 frames")
    period_s = float(np.median(np.diff(sequence.t)))
    if not period_s > 0.0:
        raise CameraSourceError(f"sequence {sequence.root}: frames have no time between them")
    scaled = nominal.resized(width, height) if nominal is not None else None
    if intrinsics is not None:
        k = intrinsics
    elif scaled is not None:
        k = scaled.intrinsics
    else:
        raise CameraSourceError(
            f"sequence {sequence.root}: give its intrinsics (--intrinsics FX,FY,CX,CY or a "
            "TUM preset fr1, fr2, fr3)"
        )
    camera = CameraModel(
        model=f"TUM RGB-D sequence {sequence.root.name}",
        width=width,
        height=height,
        fx=k.fx,
        fy=k.fy,
        cx=k.cx,
        cy=k.cy,
        depth_scale_m=0.001,
        rate_hz=1.0 / period_s,
    )
    camera = with_depth_range(camera, nominal)
    if scaled is None or intrinsics is not None:
        return camera  # the vehicle's distortion belongs to the vehicle's intrinsics only
    return replace(camera, distortion_model=scaled.distortion_model, distortion=scaled.distortion)


class SequenceSource:
    """A :class:`~drone_link.camera.source.CameraSource` over a loaded TUM sequence
    (module docstring). ``clock`` [s] is the backend's; ``sleep`` waits on it."""

    def __init__(
        self,
        sequence: TumSequence,
        camera: CameraModel,
        *,
        loop: bool = False,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self._sequence = sequence
        self._camera = camera
        self._loop = loop
        self._clock = clock
        self._sleep = sleep
        self._offsets_s = sequence.t - sequence.t[0]
        self._span_s = float(self._offsets_s[-1]) + 1.0 / camera.rate_hz
        self._origin_s: float | None = None
        self._next = 0
        self.frames_dropped = 0
        """Frames that came due while the reader was late and were skipped."""

    @property
    def camera(self) -> CameraModel:
        return self._camera

    def _due_s(self, n: int) -> float:
        """Backend time [s] at which frame number ``n`` (counting over loops) is due."""
        assert self._origin_s is not None
        laps, k = divmod(n, len(self._sequence))
        return self._origin_s + laps * self._span_s + float(self._offsets_s[k])

    def _latest_due(self, now_s: float) -> int:
        """The last frame number due at ``now_s`` (at least the next one, which is due)."""
        assert self._origin_s is not None
        elapsed = now_s - self._origin_s
        laps = math.floor(elapsed / self._span_s) if self._loop else 0
        k = int(np.searchsorted(self._offsets_s, elapsed - laps * self._span_s, "right")) - 1
        n = laps * len(self._sequence) + k
        if not self._loop:
            n = min(n, len(self._sequence) - 1)
        return max(n, self._next)

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        if not self._loop and self._next >= len(self._sequence):
            raise CameraSourceEndedError(
                f"sequence {self._sequence.root} ended after {len(self._sequence)} frames"
            )
        now = self._clock()
        if self._origin_s is None:
            self._origin_s = now
        wait_s = self._due_s(self._next) - now
        if wait_s > timeout_s:
            self._sleep(max(timeout_s, 0.0))
            return None
        if wait_s > 0.0:
            self._sleep(wait_s)
            now = max(self._clock(), self._due_s(self._next))
        n = self._latest_due(now)
        self.frames_dropped += n - self._next
        self._next = n + 1
        k = n % len(self._sequence)
        t = self._due_s(n)
        try:
            depth_mm = depth_mm_from_m(self._sequence.read_depth(k))
            rgb = self._sequence.read_rgb(k)
        except DroneLinkError as exc:
            raise CameraSourceError(str(exc)) from exc
        return DepthImage(t=t, depth_mm=depth_mm), ColorImage(t=t, rgb=rgb)

    def close(self) -> None:
        """Nothing to release (the images are read per frame)."""


def open_sequence(
    root: Path,
    *,
    intrinsics: PinholeIntrinsics | None = None,
    nominal: CameraModel | None = None,
    depth_scale: float = TUM_DEPTH_SCALE,
    loop: bool = False,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> SequenceSource:
    """Load the TUM folder ``root`` (depth PNG ``depth_scale`` units per metre) and replay it
    with the camera of :func:`sequence_camera`."""
    try:
        sequence = load_sequence(root, depth_scale=depth_scale)
        height, width = sequence.read_depth(0).shape
    except DroneLinkError as exc:
        raise CameraSourceError(str(exc)) from exc
    camera = sequence_camera(sequence, width, height, intrinsics, nominal)
    if (sequence.read_rgb(0).shape[:2]) != (height, width):
        raise CameraSourceError(
            f"sequence {root}: colour and depth images differ in size (not registered)"
        )
    return SequenceSource(sequence, camera, loop=loop, clock=clock, sleep=sleep)
