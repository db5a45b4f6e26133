"""``realsense``: the pyrealsense2 pipeline path, fed by recordings of a software device.

No RealSense is plugged in here: the SDK's recorder writes what a software device streams
(synthetic depth and colour with known intrinsics and extrinsics) and ``realsense:FILE.db3``
plays it through the same ``rs.pipeline``, ``rs.align`` and profile code as a camera.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from camera_test_helpers import (
    SyntheticRealSense,
    pyrealsense2_or_skip,
    write_realsense_recording,
)

from drone_link.camera.realsense import open_realsense
from drone_link.camera.source import CameraSourceEndedError, CameraSourceError
from drone_link.camera.watchdog import WatchedSource
from drone_link.vehicle.description import load_vehicle

NEAR_MM, FAR_MM = 1000, 2000
RECORDED_FRAMES = 30
"""1 s at 30 Hz: recordings play at their recorded rate, and the first frames may pass
while the pipeline starts, so the tests read a few of the many."""


def _step_scene(cam: SyntheticRealSense) -> tuple[np.ndarray, np.ndarray]:
    """Depth: a near left half and a far right half (in depth units); colour: a gradient."""
    depth_mm = np.full((cam.height, cam.width), FAR_MM, np.float64)
    depth_mm[:, : cam.width // 2] = NEAR_MM
    raw = np.rint(depth_mm * 1e-3 / cam.depth_units_m).astype(np.uint16)
    rgb = np.zeros((cam.height, cam.width, 3), np.uint8)
    rgb[..., 0] = np.arange(cam.width, dtype=np.uint8)[None, :] * 3
    rgb[..., 1] = np.arange(cam.height, dtype=np.uint8)[:, None] * 5
    rgb[..., 2] = 200
    return raw, rgb


def _read_frames(source, n: int):
    frames = []
    for _ in range(10 * n):
        frame = source.read(2.0)
        assert frame is not None, "the recording stopped early"
        frames.append(frame)
        if len(frames) == n:
            return frames
    raise AssertionError("unreachable")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    cam = SyntheticRealSense()
    raw, rgb = _step_scene(cam)
    path = tmp_path_factory.mktemp("realsense") / "synthetic.db3"
    write_realsense_recording(path, cam, raw, rgb, frames=RECORDED_FRAMES)
    return path, cam, rgb


def _projected_columns(cam: SyntheticRealSense, u_d: float, z_m: float) -> float:
    """Colour column of depth column ``u_d`` at depth ``z_m`` (pinholes, colour shifted by
    the baseline along x): the reference the aligned depth is checked against."""
    x_m = (u_d - cam.depth_c_px[0]) * z_m / cam.depth_f_px
    return cam.color_f_px * (x_m + cam.baseline_m) / z_m + cam.color_c_px[0]


def test_depth_is_aligned_to_colour_and_the_colour_intrinsics_are_published(recording):
    path, cam, rgb = recording
    source = open_realsense(str(path), nominal=load_vehicle("quad250_d435").camera)
    try:
        depth, color = _read_frames(source, 3)[-1]
    finally:
        source.close()
    k = source.camera
    assert (k.width, k.height, k.fx, k.fy, k.cx, k.cy) == (
        cam.width,
        cam.height,
        cam.color_f_px,
        cam.color_f_px,
        *cam.color_c_px,
    )
    assert k.model == f"{cam.name} {cam.serial}" and k.rate_hz == cam.fps
    assert k.distortion_model == "brown_conrady" and k.depth_scale_m == 0.001
    assert (k.depth_min_m, k.depth_max_m) == (0.2, 6.0)  # the D435 vehicle's range
    assert depth.t == color.t
    np.testing.assert_array_equal(color.rgb, rgb)
    # near half: depth columns -0.5 … w/2 − 0.5 at 1 m; far half: w/2 − 0.5 … w − 0.5 at 2 m;
    # the near surface hides the far one where they overlap.
    half = cam.width / 2 - 0.5
    near_end = _projected_columns(cam, half, NEAR_MM / 1e3)
    far_end = _projected_columns(cam, cam.width - 0.5, FAR_MM / 1e3)
    rows = slice(cam.height // 2 - 12, cam.height // 2 + 12)  # rows inside both images
    u = np.arange(cam.width)
    aligned = depth.depth_mm[rows]
    assert np.all(aligned[:, u < near_end - 1] == NEAR_MM)
    assert np.all(aligned[:, (u > near_end + 1) & (u < far_end - 1)] == FAR_MM)
    assert np.all(aligned[:, u > far_end + 1] == 0)
    assert int(near_end) != cam.width // 2  # the raw depth's edge is elsewhere


def test_stamps_keep_the_camera_intervals(recording):
    path, cam, _ = recording
    source = open_realsense(str(path))
    try:
        stamps = np.array([d.t for d, _ in _read_frames(source, 6)])
    finally:
        source.close()
    periods = np.diff(stamps) * cam.fps
    assert np.all(periods > 0.5)
    np.testing.assert_allclose(periods, np.rint(periods), atol=1e-6)


def test_a_recording_in_host_time_is_stamped_on_the_backend_clock_not_when_recorded(tmp_path):
    """A real D435 records ``global_time`` (host epoch time): played back hours later, its
    frames must not be stamped hours in the past."""
    cam = SyntheticRealSense(domain="global_time", t0_ms=1.0e12)  # September 2001
    raw, rgb = _step_scene(cam)
    path = tmp_path / "global_time.db3"
    write_realsense_recording(path, cam, raw, rgb, frames=RECORDED_FRAMES)
    clock = time.monotonic
    source = open_realsense(str(path), clock=clock)
    try:
        before = clock()
        stamps = np.array([d.t for d, _ in _read_frames(source, 3)])
        after = clock()
    finally:
        source.close()
    assert before <= stamps[0] <= after
    assert np.all(np.diff(stamps) > 0.0) and stamps[-1] <= after + 1.0


def test_tenth_of_a_millimetre_units_become_millimetres(tmp_path):
    cam = SyntheticRealSense(depth_units_m=0.0001)  # the D405's unit
    raw, rgb = _step_scene(cam)
    assert raw.max() == 20000
    path = tmp_path / "d405.db3"
    write_realsense_recording(path, cam, raw, rgb, frames=RECORDED_FRAMES)
    source = open_realsense(str(path))
    try:
        depth, _ = _read_frames(source, 2)[-1]
    finally:
        source.close()
    assert set(np.unique(depth.depth_mm)) <= {0, NEAR_MM, FAR_MM}
    assert np.count_nonzero(depth.depth_mm == FAR_MM) > 0


def test_a_recording_ends_with_one_line(recording):
    path, _, _ = recording
    source = WatchedSource(open_realsense(str(path)), silence_s=5.0)
    with pytest.raises(CameraSourceEndedError) as info:
        for _ in range(1000):
            source.read(0.2)
    source.close()
    assert str(info.value) == "the recording of Synthetic D4xx 000111222333 ended"


def test_no_camera_plugged_in_is_one_line():
    rs = pyrealsense2_or_skip()
    if len(rs.context().query_devices()) > 0:
        pytest.skip("a RealSense is plugged in")
    for serial in (None, "123456"):
        with pytest.raises(CameraSourceError, match="no RealSense camera found") as info:
            open_realsense(serial)
        assert "\n" not in str(info.value)


def test_a_missing_recording_is_one_line_with_or_without_the_driver(tmp_path):
    with pytest.raises(CameraSourceError, match="no such recording"):
        open_realsense(str(tmp_path / "nothing.db3"))
