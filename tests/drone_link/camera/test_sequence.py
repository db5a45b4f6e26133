"""``sequence:DIR``: real TUM and SUN3D frames replayed at their own timestamps."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from camera_test_helpers import FakeClock

from drone_link.camera.sequence import open_sequence
from drone_link.camera.source import CameraSourceEndedError, CameraSourceError
from drone_link.datasets.tum import (
    TUM_INTRINSICS,
    TumSequenceWriter,
    load_sequence,
    read_file_list,
)
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.vehicle.description import load_vehicle

pytestmark = pytest.mark.dataset

FR1 = "tum_fr1_xyz_first10"


def _associated_rgb_stamps(root):
    """Colour stamps [s] of the associated pairs, from the project's TUM reader (tested on
    its own in tests/drone_link/datasets/test_tum_reader.py)."""
    return load_sequence(root).t.copy()


def _open(root, clock, **kwargs):
    kwargs.setdefault("intrinsics", TUM_INTRINSICS["fr1"])
    return open_sequence(root, clock=clock.now, sleep=clock.sleep, **kwargs)


def test_frames_are_the_files_at_their_own_timestamps(shared_data):
    root = shared_data / FR1
    clock = FakeClock()
    source = _open(root, clock)
    rgb_list = dict(read_file_list(root / "rgb.txt"))
    depth_list = dict(read_file_list(root / "depth.txt"))
    t_rgb = sorted(rgb_list)
    frames = []
    while True:
        try:
            frame = source.read(1.0)
        except CameraSourceEndedError as exc:
            assert "ended after 9 frames" in str(exc)
            break
        assert frame is not None
        frames.append(frame)
    assert len(frames) == 9 and source.frames_dropped == 0
    depth0, color0 = frames[0]
    assert depth0.t == color0.t == 100.0
    # the stamps keep the sequence's spacing: colour stamps of the associated frames
    stamps = np.array([d.t for d, _ in frames]) - 100.0
    t_assoc = _associated_rgb_stamps(root)
    np.testing.assert_allclose(stamps, t_assoc - t_assoc[0], atol=1e-9)
    assert clock.t == pytest.approx(100.0 + stamps[-1])
    # pixel content against OpenCV's own decode of the files (TUM: 5000 units per metre)
    t_depth = min(depth_list, key=lambda t: abs(t - t_rgb[0]))
    raw = cv2.imread(str(root / depth_list[t_depth][0]), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(depth0.depth_mm, np.rint(raw / 5.0).astype(np.uint16))
    bgr = cv2.imread(str(root / rgb_list[t_rgb[0]][0]), cv2.IMREAD_COLOR)
    np.testing.assert_array_equal(color0.rgb, bgr[..., ::-1])
    camera = source.camera
    assert (camera.width, camera.height, camera.fx, camera.cy) == (640, 480, 517.3, 255.3)
    assert camera.depth_scale_m == 0.001
    assert camera.rate_hz == pytest.approx(1.0 / np.median(np.diff(t_assoc)))


def test_a_read_before_the_next_frame_is_due_waits_only_its_timeout(shared_data):
    clock = FakeClock()
    source = _open(shared_data / FR1, clock)
    assert source.read(0.0) is not None  # frame 0 is due at the first read
    period = 1.0 / source.camera.rate_hz
    assert source.read(0.25 * period) is None
    assert clock.sleeps == [pytest.approx(0.25 * period)]
    depth, _ = source.read(1.0)
    assert depth.t > 100.0 + 0.25 * period and clock.t == depth.t


def test_a_late_reader_gets_the_latest_due_frame_and_the_others_are_dropped(shared_data):
    clock = FakeClock()
    source = _open(shared_data / FR1, clock)
    source.read(0.0)
    clock.t += 0.2  # the estimator was busy for 200 ms (about six frame periods)
    depth, color = source.read(0.0)
    offsets = _associated_rgb_stamps(shared_data / FR1)
    offsets -= offsets[0]
    latest = int(np.flatnonzero(offsets <= 0.2)[-1])
    assert depth.t == color.t == pytest.approx(100.0 + offsets[latest])
    assert source.frames_dropped == latest - 1
    assert source.read(0.0) is None  # the next one is not due yet


def test_loop_starts_again_one_period_after_the_last_frame(shared_data):
    clock = FakeClock()
    source = _open(shared_data / FR1, clock, loop=True)
    stamps = [source.read(1.0)[0].t for _ in range(20)]
    assert np.all(np.diff(stamps) > 0.0)
    span = stamps[8] - stamps[0] + 1.0 / source.camera.rate_hz
    assert stamps[9] - stamps[0] == pytest.approx(span)
    assert stamps[18] - stamps[9] == pytest.approx(span)


def test_sun3d_millimetre_depth_with_its_depth_scale(shared_data):
    root = shared_data / "sun3d_fragment1"
    clock = FakeClock()
    sun3d = PinholeIntrinsics(570.342, 570.342, 320.0, 240.0)  # the folder's README
    source = _open(root, clock, intrinsics=sun3d, depth_scale=1000.0)
    depth, _ = source.read(1.0)
    first = read_file_list(root / "depth.txt")[0][1][0]
    raw = cv2.imread(str(root / first), cv2.IMREAD_UNCHANGED)
    raw[raw == 65535] = 0
    np.testing.assert_array_equal(depth.depth_mm, raw)
    assert source.camera.rate_hz == pytest.approx(30.0, rel=1e-3)


def test_the_vehicle_camera_fills_in_without_intrinsics(shared_data):
    vehicle = load_vehicle("mk_quadro")  # 320x240 Xtion: its optics at the sequence's 640x480
    source = _open(shared_data / FR1, FakeClock(), intrinsics=None, nominal=vehicle.camera)
    expected = vehicle.camera.resized(640, 480)
    assert (source.camera.fx, source.camera.cx) == (expected.fx, expected.cx)
    assert source.camera.depth_max_m == vehicle.camera.depth_max_m


def test_without_any_intrinsics_the_error_says_how_to_give_them(shared_data):
    with pytest.raises(CameraSourceError, match="--intrinsics FX,FY,CX,CY") as info:
        _open(shared_data / FR1, FakeClock(), intrinsics=None)
    assert "\n" not in str(info.value)


def test_a_folder_that_is_not_a_sequence_is_one_line(tmp_path):
    with pytest.raises(CameraSourceError, match=r"rgb\.txt: file not found"):
        _open(tmp_path, FakeClock())
    with pytest.raises(CameraSourceError, match="not a directory"):
        _open(tmp_path / "missing", FakeClock())


def test_a_frame_deleted_mid_replay_ends_the_source_with_one_line(tmp_path):
    writer = TumSequenceWriter(tmp_path)
    rgb = np.zeros((4, 6, 3), np.uint8)
    for k in range(3):
        writer.add(0.1 * k, rgb, np.full((4, 6), 1.5))
    writer.close()
    clock = FakeClock()
    source = _open(tmp_path, clock, intrinsics=TUM_INTRINSICS["fr1"])
    depth, _ = source.read(1.0)
    np.testing.assert_array_equal(depth.depth_mm, 1500)
    (tmp_path / "depth" / "0.100000.png").unlink()
    with pytest.raises(CameraSourceError, match="cannot read depth image"):
        source.read(1.0)
