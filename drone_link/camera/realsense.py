"""``--camera realsense[:SERIAL]``: an Intel RealSense depth camera through ``pyrealsense2``.

The pipeline streams depth (Z16) and colour (RGB8) in the vehicle camera's mode (size and
rate; 640 × 480 at 30 Hz without one) and ``rs.align`` maps depth onto the colour image, so
the frames are registered and the published intrinsics are the colour stream's, read from
the running stream profile (the unit's factory calibration). Depth units (1 mm on the
D415/D435, 0.1 mm on the D405: docs/references.md [R-REALSENSE-D400]) become millimetres.
``realsense:FILE.db3`` (or ``.bag``) plays a RealSense recording through the same pipeline,
at its recorded rate ([R-PYREALSENSE2]), and ends (``CameraSourceEndedError``) after its last
frame.

Frame stamps: a live frame in the ``global_time`` or ``system_time`` domain (host time of
capture) is stamped capture time on the backend's clock; a ``hardware_clock`` frame and every
frame of a recording are stamped by their offset from the first frame read, so the intervals
are the camera's. ``pyrealsense2`` is optional (extra ``realsense``) and imported when opened.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from drone_link.camera.source import (
    CameraSourceEndedError,
    CameraSourceError,
    requested_mode,
    with_depth_range,
)
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel

RECORDING_SUFFIXES = (".db3", ".bag")
"""File names that ``realsense:`` opens as recordings instead of serial numbers."""

DEFAULT_MODE = (640, 480, 30)
"""Width, height [px] and rate [Hz] asked without a vehicle camera."""

MM_PER_M = 1000.0
MS_PER_S = 1000.0


def load_pyrealsense2() -> ModuleType:
    """``pyrealsense2``, or CameraSourceError saying how to get it."""
    try:
        import pyrealsense2
    except ModuleNotFoundError:
        raise CameraSourceError(
            "realsense: pyrealsense2 is not installed (pip install 'hapteleop[realsense]')"
        ) from None
    except ImportError as exc:
        raise CameraSourceError(
            f"realsense: pyrealsense2 does not load ({exc}); on Debian/Ubuntu install libusb-1.0-0"
        ) from None
    return pyrealsense2


def _mm_per_unit(depth_scale_m: float) -> float | None:
    """Millimetres per depth unit, None when the units are millimetres already (the SDK
    reports 1 mm as the float32 0.0010000000474974513)."""
    mm = depth_scale_m * MM_PER_M
    return None if abs(mm - 1.0) < 1e-6 else mm


class RealSenseSource:
    """A started pipeline with its profile (module docstring); built by :func:`open_realsense`."""

    def __init__(
        self,
        rs: ModuleType,
        pipeline: Any,
        profile: Any,
        nominal: CameraModel | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._rs = rs
        self._pipeline = pipeline
        self._align = rs.align(rs.stream.color)
        self._clock = clock
        device = profile.get_device()
        color = profile.get_stream(rs.stream.color).as_video_stream_profile()
        if color.format() not in (rs.format.rgb8, rs.format.bgr8):
            raise ValueError(f"colour stream is {color.format()}, not RGB8 or BGR8")
        self._color_bgr = color.format() == rs.format.bgr8
        self._mm_per_unit = _mm_per_unit(device.first_depth_sensor().get_depth_scale())
        self._camera = _camera_model(rs, device, color, nominal)
        self._playback = device.as_playback() if device.is_playback() else None
        self._host_stamps = self._playback is None
        """Live frames in a host-time domain carry their capture time; a recording's do not
        (they are hours old), so those keep only their intervals."""
        self._offset_s: float | None = None
        self._last_t = -np.inf
        self._running = True

    @property
    def camera(self) -> CameraModel:
        return self._camera

    def _stamp(self, frame: Any) -> float:
        """Capture time of ``frame`` on the backend's clock [s] (module docstring)."""
        t_frame_s = frame.get_timestamp() / MS_PER_S
        host_time = (self._rs.timestamp_domain.global_time, self._rs.timestamp_domain.system_time)
        if self._host_stamps and frame.get_frame_timestamp_domain() in host_time:
            return self._clock() - max(time.time() - t_frame_s, 0.0)
        if self._offset_s is None:
            self._offset_s = self._clock() - t_frame_s
        return self._offset_s + t_frame_s

    def read(self, timeout_s: float) -> tuple[DepthImage, ColorImage] | None:
        deadline = self._clock() + timeout_s
        while True:
            wait_ms = max(int(1e3 * (deadline - self._clock())), 0)
            try:
                ok, frames = self._pipeline.try_wait_for_frames(wait_ms)
            except RuntimeError as exc:
                raise CameraSourceError(f"realsense {self._camera.model}: {exc}") from None
            if not ok:
                if self._playback is not None and self._ended():
                    raise CameraSourceEndedError(f"the recording of {self._camera.model} ended")
                return None
            aligned = self._align.process(frames)
            depth, color = aligned.get_depth_frame(), aligned.get_color_frame()
            if depth and color:
                t = self._stamp(color)
                if t > self._last_t:
                    self._last_t = t
                    return self._images(t, depth, color)
            if self._clock() >= deadline:
                return None

    def _ended(self) -> bool:
        """True when the recording played has reached its end."""
        assert self._playback is not None
        return bool(self._playback.current_status() == self._rs.playback_status.stopped)

    def _images(self, t: float, depth: Any, color: Any) -> tuple[DepthImage, ColorImage]:
        raw = np.asanyarray(depth.get_data())
        if self._mm_per_unit is None:
            depth_mm = raw.copy()
        else:
            mm = np.rint(raw * self._mm_per_unit)
            mm[mm > np.iinfo(np.uint16).max] = 0.0
            depth_mm = mm.astype(np.uint16)
        rgb = np.asanyarray(color.get_data())
        rgb = np.ascontiguousarray(rgb[..., ::-1]) if self._color_bgr else rgb.copy()
        return DepthImage(t=t, depth_mm=depth_mm), ColorImage(t=t, rgb=rgb)

    def close(self) -> None:
        if self._running:
            self._running = False
            self._pipeline.stop()


def _camera_model(
    rs: ModuleType, device: Any, color: Any, nominal: CameraModel | None
) -> CameraModel:
    """The colour stream's intrinsics (depth is aligned to it) as a CameraModel; the depth
    range from ``nominal`` (the vehicle's description of this sensor) when given."""
    k = color.get_intrinsics()
    name = device.get_info(rs.camera_info.name)
    serial = (
        device.get_info(rs.camera_info.serial_number)
        if device.supports(rs.camera_info.serial_number)
        else "?"
    )
    model = CameraModel(
        model=f"{name} {serial}",
        width=k.width,
        height=k.height,
        fx=k.fx,
        fy=k.fy,
        cx=k.ppx,
        cy=k.ppy,
        distortion_model=str(k.model).rpartition(".")[2],
        distortion=tuple(float(c) for c in k.coeffs),
        depth_scale_m=0.001,
        rate_hz=float(color.fps()),
    )
    return with_depth_range(model, nominal)


def open_realsense(
    argument: str | None,
    *,
    nominal: CameraModel | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> RealSenseSource:
    """Start the camera with serial ``argument`` (None: the only or first one), or play the
    recording ``argument`` (a ``.db3`` or ``.bag`` file) at its recorded rate (frames the
    reader is too slow for are dropped, as a camera drops them)."""
    recording = argument is not None and argument.lower().endswith(RECORDING_SUFFIXES)
    if recording and not Path(str(argument)).is_file():
        raise CameraSourceError(f"realsense: no such recording: {argument}")
    rs = load_pyrealsense2()
    config = rs.config()
    if recording:
        assert argument is not None
        config.enable_device_from_file(argument, repeat_playback=False)
        config.enable_stream(rs.stream.depth)
        config.enable_stream(rs.stream.color)
        what = f"recording {argument}"
    else:
        serial = _pick_serial(rs, argument)
        config.enable_device(serial)
        width, height, fps = requested_mode(nominal, DEFAULT_MODE)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        what = f"camera {serial} at {width}x{height}, {fps} Hz"
    pipeline = rs.pipeline()
    try:
        profile = pipeline.start(config)
    except RuntimeError as exc:
        raise CameraSourceError(f"realsense: cannot start the {what}: {exc}") from None
    try:
        return RealSenseSource(rs, pipeline, profile, nominal, clock)
    except (RuntimeError, ValueError) as exc:
        pipeline.stop()
        raise CameraSourceError(f"realsense: the {what} does not describe itself: {exc}") from None


def _pick_serial(rs: ModuleType, wanted: str | None) -> str:
    """The serial number of the camera to open (CameraSourceError if none is plugged in)."""
    serials = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
    if not serials:
        raise CameraSourceError(
            "realsense: no RealSense camera found (plugged in, on a USB 3 port, udev rules "
            "installed?)"
        )
    if wanted is None:
        return str(serials[0])
    if wanted not in serials:
        raise CameraSourceError(
            f"realsense: no camera with serial {wanted} (found: {', '.join(serials)})"
        )
    return wanted
