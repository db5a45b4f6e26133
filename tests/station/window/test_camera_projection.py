"""Projection of obstacle points in H onto the depth image, against two independent references:
OpenCV's ``projectPoints`` and the onboard avoidance's own back-projection of a depth pixel."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.frames import R_QH_from_roll_pitch
from drone_link.sim.camera import CameraConfig
from station.window.camera_projection import CameraGeometry, project_points_H


@pytest.fixture
def geometry() -> CameraGeometry:
    return CameraConfig().geometry


def test_matches_opencv_project_points(geometry: CameraGeometry) -> None:
    rng = np.random.default_rng(5)
    roll, pitch = 0.12, -0.08
    # Points in front of the camera: sample in C, express them in H (the function's input).
    p_C = np.column_stack(
        [rng.uniform(-1, 1, 50), rng.uniform(-0.7, 0.7, 50), rng.uniform(0.5, 4, 50)]
    )
    R_QH = R_QH_from_roll_pitch(roll, pitch)
    p_H = (p_C @ geometry.R_CQ.T + geometry.p_QC_Q) @ R_QH.T
    uv, visible = project_points_H(p_H, roll, pitch, geometry)

    R_HC = geometry.R_CQ.T @ R_QH.T  # H → C
    t_C = -geometry.R_CQ.T @ geometry.p_QC_Q
    rvec, _ = cv2.Rodrigues(R_HC)
    ref, _ = cv2.projectPoints(p_H, rvec, t_C, geometry.intrinsics.K(), None)
    ref = ref.reshape(-1, 2)
    np.testing.assert_allclose(uv, ref, atol=1e-9)
    k = geometry.intrinsics
    inside = (ref[:, 0] >= -0.5) & (ref[:, 0] < k.width - 0.5)
    inside &= (ref[:, 1] >= -0.5) & (ref[:, 1] < k.height - 0.5)
    np.testing.assert_array_equal(visible, inside)
    assert 0 < visible.sum() < len(visible)


@pytest.mark.parametrize(
    ("u0", "v0", "roll_deg", "pitch_deg"), [(200, 150, 0, 0), (420, 310, 8, -6)]
)
def test_inverts_the_onboard_back_projection(
    geometry: CameraGeometry, u0: int, v0: int, roll_deg: float, pitch_deg: float
) -> None:
    # One valid depth pixel: the avoidance reports it as its only minimum, in H.
    k = geometry.intrinsics
    depth = np.zeros((k.height, k.width), np.uint16)
    depth[v0, u0] = 900
    avoid = ObstacleAvoidance(k, geometry.R_CQ, geometry.p_QC_Q, AvoidanceParams(stride_px=2))
    roll, pitch = math.radians(roll_deg), math.radians(pitch_deg)
    obstacle = avoid.update(0.0, depth, roll, pitch)
    assert len(obstacle.points) == 1
    uv, visible = project_points_H(np.asarray(obstacle.points), roll, pitch, geometry)
    assert visible.all()
    np.testing.assert_allclose(uv[0], (u0, v0), atol=1e-6)


def test_points_behind_the_camera_are_not_visible(geometry: CameraGeometry) -> None:
    # Straight behind the optical axis, 2 m: z_C < 0.
    axis_Q = geometry.R_CQ[:, 2]
    p_H = (geometry.p_QC_Q - 2.0 * axis_Q)[None, :]
    uv, visible = project_points_H(p_H, 0.0, 0.0, geometry)
    assert not visible[0] and np.isnan(uv[0]).all()
    uv_empty, vis_empty = project_points_H(np.zeros((0, 3)), 0.0, 0.0, geometry)
    assert uv_empty.shape == (0, 2) and vis_empty.shape == (0,)
