"""``--camera openni2[:URI]``: an OpenNI2 camera, the paper's Asus Xtion PRO Live.

Through the ``openni`` package (optional extra ``openni``) over the OpenNI2 runtime: the
unversioned ``libOpenNI2.so`` that package loads, with its PS1080 driver (Debian's
``libopenni2-dev``), or the directory in ``OPENNI2_REDIST`` (docs/references.md
[R-OPENNI2]). Depth (1 mm units) and colour (RGB888) stream in the vehicle camera's mode
(320 × 240 at 30 Hz for the paper's QVGA), the device registers depth to colour
(``IMAGE_REGISTRATION_DEPTH_TO_COLOR``) and synchronises the two. OpenNI2 gives no
calibration, only the colour stream's fields of view, so the published intrinsics are the
pinhole of those: ``fx = (w/2) / tan(hfov/2)``, centre at the image centre. A pair is
stamped by its colour frame's device time, offset to the backend's clock at the first pair.
``URI`` is a device URI or an ``.oni`` recording (``Dummy`` is the runtime's own virtual
device, which cannot register).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import replace
from types import ModuleType
from typing import Any

import numpy as np

from drone_link.camera.source import CameraSourceError, requested_mode, with_depth_range
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel

RUNTIME_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib")
"""Where the OpenNI2 runtime is looked for after ``OPENNI2_REDIST`` (Debian's multiarch
directories first: the ``openni`` package's own list misses them)."""

US_PER_S = 1e6

STOP_GRACE_FRAMES = 2
"""Frame periods waited between stopping the streams and destroying them (:meth:`close`)."""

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
    """Started depth and colour streams of one device (module docstring). A device that
    cannot register depth to colour is refused unless ``require_registration`` is False."""

    def __init__(
        self,
        openni2: ModuleType,
        device: Any,
        nominal: CameraModel | None,
        clock: Callable[[], float] = time.monotonic,
        *,
        require_registration: bool = True,
    ) -> None:
        self._openni2 = openni2
        self._device = device
        self._clock = clock
        mode = requested_mode(nominal, DEFAULT_MODE)
        info = device.get_device_info()
        name = " ".join(_text(part) for part in (info.vendor, info.name) if _text(part))
        registration = openni2.IMAGE_REGISTRATION_DEPTH_TO_COLOR
        can_register = device.is_image_registration_mode_supported(registration)
        if require_registration and not can_register:
            raise CameraSourceError(f"openni2: {name} cannot register depth to colour")
        self._depth = device.create_depth_stream()
        self._color = device.create_color_stream()
        try:
            _set_mode(self._depth, mode, openni2.PIXEL_FORMAT_DEPTH_1_MM)
            _set_mode(self._color, mode, openni2.PIXEL_FORMAT_RGB888)
            if can_register:
                device.set_image_registration_mode(registration)
            device.set_depth_color_sync_enabled(True)
            self._camera = with_depth_range(self._describe(name, mode, nominal), nominal)
            self._depth.start()
            self._color.start()
        except BaseException:
            self._depth.close()  # streams go before their device (the runtime crashes otherwise)
            self._color.close()
            raise
        self._pending: dict[str, tuple[int, np.ndarray]] = {}
        self._offset_s: float | None = None
        self._last_t = -math.inf
        self._running = True

    def _describe(
        self, name: str, mode: tuple[int, int, int], nominal: CameraModel | None
    ) -> CameraModel:
        """The pinhole of the colour stream's fields of view, or, from a driver that reports
        none, the vehicle camera's intrinsics."""
        try:
            fov_rad = (self._color.get_horizontal_fov(), self._color.get_vertical_fov())
        except self._openni2.OpenNIError:
            if nominal is None:
                raise CameraSourceError(
                    f"openni2: {name} reports no fields of view; give the vehicle whose "
                    "camera it is (its intrinsics are used)"
                ) from None
            return replace(nominal.resized(mode[0], mode[1]), model=name, rate_hz=float(mode[2]))
        return _camera_model(name, *fov_rad, mode)

    @property
    def camera(self) -> CameraModel:
        return self._camera

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        deadline = self._clock() + timeout_s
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
            try:
                self._keep(ready is self._depth, frame)
            finally:
                frame.close()  # back to the runtime now, not at garbage collection
        (_, depth_mm), (t_us, rgb) = self._pending.pop("depth"), self._pending.pop("rgb")
        t_frame_s = t_us / US_PER_S
        if self._offset_s is None:
            self._offset_s = self._clock() - t_frame_s
        t = self._offset_s + t_frame_s
        if not t > self._last_t:
            return None  # a repeated frame
        self._last_t = t
        return DepthImage(t=t, depth_mm=depth_mm), ColorImage(t=t, rgb=rgb)

    def _keep(self, is_depth: bool, frame: Any) -> None:
        """Copy ``frame`` out of the runtime's buffer as the pending depth or colour image."""
        if (frame.width, frame.height) != (self._camera.width, self._camera.height):
            raise CameraSourceError(
                f"openni2 {self._camera.model}: a {frame.width}x{frame.height} frame in a "
                f"{self._camera.width}x{self._camera.height} stream"
            )
        if is_depth:
            data = np.frombuffer(frame.get_buffer_as_uint16(), np.uint16)
            self._pending["depth"] = (frame.timestamp, data.reshape(frame.height, -1).copy())
        else:
            data = np.frombuffer(frame.get_buffer_as_uint8(), np.uint8)
            self._pending["rgb"] = (frame.timestamp, data.reshape(frame.height, -1, 3).copy())

    def close(self) -> None:
        if self._running:
            self._running = False
            self._depth.stop()
            self._color.stop()
            # A driver's frame thread may deliver one more frame after stop (the runtime's
            # Dummy device does, and destroying its stream then crashes the process:
            # docs/references.md [R-OPENNI2]).
            time.sleep(STOP_GRACE_FRAMES / self._camera.rate_hz)
            self._depth.close()
            self._color.close()
            self._device.close()


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _set_mode(stream: Any, mode: tuple[int, int, int], pixel_format: Any) -> None:
    """Put ``stream`` in ``mode`` (width, height, rate) with ``pixel_format``, unless it is in
    it already (some drivers cannot set a mode at all)."""
    width, height, fps = mode
    now = stream.get_video_mode()
    if (now.resolutionX, now.resolutionY, now.fps, now.pixelFormat) != (*mode, pixel_format):
        stream.configure_mode(width, height, fps, pixel_format)


def _camera_model(
    name: str, hfov_rad: float, vfov_rad: float, mode: tuple[int, int, int]
) -> CameraModel:
    """The pinhole of the colour stream's fields of view [rad] in ``mode`` (width, height
    [px], rate [Hz])."""
    width, height, fps = mode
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
    require_registration: bool = True,
) -> OpenNI2Source:
    """Open the device (or ``.oni`` recording) ``argument``, None: the first device
    (``runtime_dirs``: :func:`load_openni2`; ``require_registration``: OpenNI2Source)."""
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
        return OpenNI2Source(
            openni2, device, nominal, clock, require_registration=require_registration
        )
    except CameraSourceError:
        device.close()
        raise
    except openni2.OpenNIError as exc:
        device.close()
        detail = exc.args[1].decode().strip() if len(exc.args) > 1 and exc.args[1] else exc
        raise CameraSourceError(f"openni2: the camera will not stream: {detail}") from None
