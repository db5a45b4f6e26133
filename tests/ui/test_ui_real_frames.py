"""Real RGB-D frames (SUN3D, ../shared/data) through the window: the depth shown is the frame's,
and each obstacle minimum found by the onboard avoidance is drawn on a pixel whose measured
depth is that minimum's depth."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.frames import R_QH_from_roll_pitch
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import ColorImage, DepthImage, Estimate
from drone_link.vehicle.camera_model import CameraModel
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import camera_info
from station.window.camera_projection import CameraGeometry
from station.window.depth_colormap import depth_index_table
from ui.camera_view import depth_palette

pytestmark = [pytest.mark.gui, pytest.mark.dataset]


def _frames(folder: Path, n: int) -> list[tuple[float, np.ndarray, np.ndarray]]:
    def listing(name: str) -> list[tuple[float, str]]:
        rows = (line.split() for line in (folder / name).read_text().splitlines())
        return [(float(r[0]), r[1]) for r in rows if r and not r[0].startswith("#")]

    out = []
    for (t, depth_file), (_, rgb_file) in zip(
        listing("depth.txt")[:n], listing("rgb.txt")[:n], strict=True
    ):
        depth = cv2.imread(str(folder / depth_file), cv2.IMREAD_UNCHANGED)
        bgr = cv2.imread(str(folder / rgb_file), cv2.IMREAD_COLOR)
        assert depth is not None and depth.dtype == np.uint16, depth_file
        out.append((t, depth, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
    return out


def test_sun3d_frames_and_their_minima(make_window, feed, shared_data: Path) -> None:
    folder = shared_data / "sun3d_fragment1"
    frames = _frames(folder, 5)
    k = PinholeIntrinsics(fx=570.342, fy=570.342, cx=320.0, cy=240.0)
    mount = default_vehicle().mount
    geometry = CameraGeometry(k, mount.R_CQ, np.asarray(mount.p_QC_Q))
    avoid = ObstacleAvoidance(
        k, geometry.R_CQ, geometry.p_QC_Q, AvoidanceParams(memory_s=0.0, influence_m=4.0)
    )
    roll, pitch = 0.03, -0.05

    # The SUN3D camera described as a drone would (its depth colours follow this range).
    sun3d = CameraModel("sun3d", 640, 480, k.fx, k.fy, k.cx, k.cy, depth_min_m=0.8,
                        depth_max_m=3.5)  # fmt: skip
    window = make_window()
    window.camera.camera_geometry = geometry
    feed(window, [camera_info(frames[0][0], sun3d, mount)])
    for t, depth, rgb in frames:
        obstacle = avoid.update(t, depth, roll, pitch)
        items = [Estimate(t=t, roll=roll, pitch=pitch), obstacle]
        feed(window, [*items, DepthImage(t=t, depth_mm=depth), ColorImage(t=t, rgb=rgb)])

    depth = frames[-1][1]
    table = depth_palette()[depth_index_table(800.0, 3500.0)]
    np.testing.assert_array_equal(window.camera.image.buffer, table[depth])

    x, y = window.camera.minima.getData()
    assert len(x) >= 5  # an office at 1–4 m: several minima
    u = np.floor(x).astype(int)  # drawn at pixel centres (+0.5)
    v = np.floor(y).astype(int)
    np.testing.assert_allclose(x - u, 0.5, atol=1e-6)
    # Each minimum's depth z_C [mm] against the measured depth at its pixel.
    R_QH = R_QH_from_roll_pitch(roll, pitch)
    p_H = np.asarray(window.bridge.model.obstacle.points)
    p_C = (p_H @ R_QH - geometry.p_QC_Q) @ geometry.R_CQ
    z_mm = np.sort(p_C[:, 2] * 1000.0)
    np.testing.assert_allclose(np.sort(depth[v, u].astype(float)), z_mm, atol=1e-6)

    window.camera.colour_toggle.setChecked(True)
    window.bridge.tick()
    np.testing.assert_array_equal(window.camera.image.buffer, frames[-1][2])
