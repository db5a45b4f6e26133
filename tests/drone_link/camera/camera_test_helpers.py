"""Helpers of the camera-source tests: a clock whose ``sleep`` advances it (pacing tests run
in no wall time, deterministically) and RealSense recordings made by the SDK's own recorder
from a software device (the pipeline path without hardware)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class FakeClock:
    """``now()`` [s] starts at ``t0``; ``sleep(dt)`` advances it by ``dt`` and records it."""

    def __init__(self, t0: float = 100.0) -> None:
        self.t = t0
        self.sleeps: list[float] = []

    def now(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        assert dt >= 0.0
        self.sleeps.append(dt)
        self.t += dt


def pyrealsense2_or_skip():
    """``pyrealsense2``, or skip the test saying why it cannot load."""
    import pytest

    try:
        import pyrealsense2
    except ImportError as exc:  # not installed (optional extra), or libusb missing
        pytest.skip(f"pyrealsense2 not usable here ({exc}): pip install 'hapteleop[realsense]'")
    return pyrealsense2


@dataclass(frozen=True)
class SyntheticRealSense:
    """A RealSense as a software device records it: pinhole depth and colour cameras
    (fx = fy, principal point, shared size), colour ``baseline_m`` to the right of depth
    (x of the depth frame), depth units [m], frames of constant content at ``fps``."""

    width: int = 64
    height: int = 48
    depth_f_px: float = 40.0
    depth_c_px: tuple[float, float] = (31.5, 23.5)
    color_f_px: float = 50.0
    color_c_px: tuple[float, float] = (32.0, 24.0)
    baseline_m: float = 0.05
    depth_units_m: float = 0.001
    fps: int = 30
    domain: str = "hardware_clock"
    """The frames' ``pyrealsense2.timestamp_domain``."""
    t0_ms: float = 1000.0
    """The first frame's stamp [ms] in that domain."""
    name: str = "Synthetic D4xx"
    serial: str = "000111222333"


def write_realsense_recording(
    path: Path, cam: SyntheticRealSense, depth_raw: np.ndarray, rgb: np.ndarray, frames: int
) -> None:
    """Record ``frames`` pairs of ``depth_raw`` (uint16 in ``cam.depth_units_m``) and ``rgb``
    from a ``pyrealsense2`` software device to ``path`` (``.db3``, the SDK's recorder),
    stamps ``cam.t0_ms + k · 1000/fps`` in ``cam.domain``, pushed at that rate (takes
    ``frames / fps`` seconds)."""
    rs = pyrealsense2_or_skip()

    def intrinsics(f_px: float, c_px: tuple[float, float]):
        k = rs.intrinsics()
        k.width, k.height, k.fx, k.fy = cam.width, cam.height, f_px, f_px
        k.ppx, k.ppy = c_px
        k.model, k.coeffs = rs.distortion.brown_conrady, [0.0] * 5
        return k

    def stream(kind, uid: int, fmt, bpp: int, k):
        s = rs.video_stream()
        s.type, s.index, s.uid, s.fmt, s.bpp = kind, 0, uid, fmt, bpp
        s.width, s.height, s.fps, s.intrinsics = cam.width, cam.height, cam.fps, k
        return s

    device = rs.software_device()
    depth_sensor = device.add_sensor("Stereo Module")
    color_sensor = device.add_sensor("RGB Camera")
    depth_profile = depth_sensor.add_video_stream(
        stream(rs.stream.depth, 0, rs.format.z16, 2, intrinsics(cam.depth_f_px, cam.depth_c_px))
    )
    depth_sensor.add_read_only_option(rs.option.depth_units, cam.depth_units_m)
    color_profile = color_sensor.add_video_stream(
        stream(rs.stream.color, 1, rs.format.rgb8, 3, intrinsics(cam.color_f_px, cam.color_c_px))
    )
    extrinsics = rs.extrinsics()
    extrinsics.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    extrinsics.translation = [cam.baseline_m, 0.0, 0.0]
    depth_profile.register_extrinsics_to(color_profile, extrinsics)
    device.register_info(rs.camera_info.name, cam.name)
    device.register_info(rs.camera_info.serial_number, cam.serial)
    device.create_matcher(rs.matchers.default)
    recorder = rs.recorder(str(path), device)
    sensors = recorder.query_sensors()
    for sensor in sensors:
        sensor.open(sensor.get_stream_profiles())
    for sensor in sensors:
        sensor.start(lambda frame: None)
    depth_raw = np.ascontiguousarray(depth_raw, np.uint16)
    rgb = np.ascontiguousarray(rgb, np.uint8)
    for k in range(frames):
        for sensor, profile, pixels, bpp in (
            (depth_sensor, depth_profile, depth_raw, 2),
            (color_sensor, color_profile, rgb, 3),
        ):
            frame = rs.software_video_frame()
            frame.pixels, frame.bpp, frame.stride = pixels, bpp, cam.width * bpp
            frame.timestamp = cam.t0_ms + k * 1000.0 / cam.fps
            frame.domain = getattr(rs.timestamp_domain, cam.domain)
            frame.frame_number = k
            frame.profile = profile.as_video_stream_profile()
            frame.depth_units = cam.depth_units_m
            sensor.on_video_frame(frame)
        time.sleep(
            1.0 / cam.fps
        )  # the recorder drops a burst (docs/references.md [R-PYREALSENSE2])
    for sensor in sensors:
        sensor.stop()
    for sensor in sensors:
        sensor.close()
    recorder.pause()
