"""``--camera openni2[:URI]``: an OpenNI2 camera, the paper's Asus Xtion PRO Live.

Through the ``openni`` package (optional extra ``openni``) over the OpenNI2 runtime: the
unversioned ``libOpenNI2.so`` that package loads, with its PS1080 driver (Debian's
``libopenni2-dev``), or the directory in ``OPENNI2_REDIST`` (docs/references.md
[R-OPENNI2]). Depth (1 mm units) and colour (RGB888) stream in the vehicle camera's mode
(320 × 240 at 30 Hz for the paper's QVGA), the device registers depth to colour
(``IMAGE_REGISTRATION_DEPTH_TO_COLOR``) and synchronises the two. OpenNI2 gives no
calibration, only the colour stream's fields of view, so the published intrinsics are the
pinhole of those: ``fx = (w/2) / tan(hfov/2)``, centre at the image centre. Frames are
stamped with their arrival on the backend's clock. ``URI`` is a device URI or an ``.oni``
recording.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np

from drone_link.camera.source import CameraSourceError, requested_mode, with_depth_range
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel

RUNTIME_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib")
"""Where the OpenNI2 runtime is looked for after ``OPENNI2_REDIST`` (Debian's multiarch
directories first: the ``openni`` package's own list misses them)."""

DEFAULT_MODE = (320, 240, 30)
"""Width, height [px] and rate [Hz] asked without a vehicle camera (the paper's QVGA)."""


def load_openni2(runtime_dirs: tuple[str, ...] | None = None) -> ModuleType:
    """``openni.openni2``, initialised, or CameraSourceError saying what is missing.
    ``runtime_dirs`` (None: ``OPENNI2_REDIST``, then :data:`RUNTIME_DIRS`)."""
    try:
        from openni import openni2, utils
    except ModuleNotFoundError:
        raise CameraSourceError(
            "openni2: the openni package is not installed (pip install 'hapteleop[openni]')"
        ) from None
    if runtime_dirs is None:
        redist = os.environ.get("OPENNI2_REDIST")
        runtime_dirs = ((redist,) if redist else ()) + RUNTIME_DIRS
    try:
        openni2.initialize(list(runtime_dirs))
    except utils.InitializationError:
        raise CameraSourceError(
            "openni2: the OpenNI2 runtime (libOpenNI2.so) is not installed: apt install "
            "libopenni2-dev, or set OPENNI2_REDIST to its directory; looked in "
            + ", ".join(runtime_dirs)
        ) from None
    return openni2


class OpenNI2Source:
    """Started depth and colour streams of one device (module docstring)."""

    def __init__(
        self,
        openni2: ModuleType,
        device: Any,
        nominal: CameraModel | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._openni2 = openni2
        self._device = device
        self._clock = clock
        width, height, fps = requested_mode(nominal, DEFAULT_MODE)
        self._depth = device.create_depth_stream()
        self._color = device.create_color_stream()
        for stream, fmt in (
            (self._depth, openni2.PIXEL_FORMAT_DEPTH_1_MM),
            (self._color, openni2.PIXEL_FORMAT_RGB888),
        ):
            stream.configure_mode(width, height, fps, fmt)
        device.set_image_registration_mode(openni2.IMAGE_REGISTRATION_DEPTH_TO_COLOR)
        device.set_depth_color_sync_enabled(True)
        self._depth.start()
        self._color.start()
        self._camera = with_depth_range(
            _camera_model(
                device.get_device_info(),
                self._color.get_horizontal_fov(),
                self._color.get_vertical_fov(),
                (width, height, fps),
            ),
            nominal,
        )
        self._pending: dict[str, np.ndarray] = {}
        self._last_t = -math.inf
        self._running = True

    @property
    def camera(self) -> CameraModel:
        return self._camera

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        deadline = self._clock() + timeout_s
        h, w = self._camera.height, self._camera.width
        while len(self._pending) < 2:
            remaining = deadline - self._clock()
            if remaining <= 0.0:
                return None
            try:
                ready = self._openni2.wait_for_any_stream([self._depth, self._color], remaining)
                if ready is None:
                    return None
                frame = ready.read_frame()
            except self._openni2.OpenNIError as exc:
                raise CameraSourceError(f"openni2 {self._camera.model}: {exc}") from None
            if ready is self._depth:
                data = np.frombuffer(frame.get_buffer_as_uint16(), np.uint16)
                self._pending["depth"] = data.reshape(h, w).copy()
            else:
                data = np.frombuffer(frame.get_buffer_as_uint8(), np.uint8)
                self._pending["rgb"] = data.reshape(h, w, 3).copy()
        t = max(self._clock(), self._last_t + 1e-6)
        self._last_t = t
        depth_mm, rgb = self._pending.pop("depth"), self._pending.pop("rgb")
        return DepthImage(t=t, depth_mm=depth_mm), ColorImage(t=t, rgb=rgb)

    def close(self) -> None:
        if self._running:
            self._running = False
            self._depth.stop()
            self._color.stop()
            self._device.close()


def _camera_model(
    info: Any, hfov_rad: float, vfov_rad: float, mode: tuple[int, int, int]
) -> CameraModel:
    """The pinhole of the colour stream's fields of view [rad] in ``mode`` (width, height
    [px], rate [Hz])."""
    width, height, fps = mode
    name = " ".join(
        part.decode() if isinstance(part, bytes) else str(part) for part in (info.vendor, info.name)
    )
    return CameraModel(
        model=name,
        width=width,
        height=height,
        fx=0.5 * width / math.tan(0.5 * hfov_rad),
        fy=0.5 * height / math.tan(0.5 * vfov_rad),
        cx=0.5 * (width - 1),
        cy=0.5 * (height - 1),
        depth_scale_m=0.001,
        rate_hz=float(fps),
    )


def open_openni2(
    argument: str | None,
    *,
    nominal: CameraModel | None = None,
    clock: Callable[[], float] = time.monotonic,
    runtime_dirs: tuple[str, ...] | None = None,
) -> OpenNI2Source:
    """Open the device (or ``.oni`` recording) ``argument``, None: the first device."""
    openni2 = load_openni2(runtime_dirs)
    try:
        device = (
            openni2.Device.open_any() if argument is None else openni2.Device(argument.encode())
        )
    except openni2.OpenNIError as exc:
        detail = exc.args[1].decode() if len(exc.args) > 1 and exc.args[1] else str(exc)
        what = (
            "no OpenNI2 camera found, plugged in?"
            if argument is None
            else f"cannot open {argument}"
        )
        raise CameraSourceError(f"openni2: {what} ({detail})") from None
    try:
        return OpenNI2Source(openni2, device, nominal, clock)
    except openni2.OpenNIError as exc:
        device.close()
        raise CameraSourceError(f"openni2: the camera will not stream: {exc}") from None
