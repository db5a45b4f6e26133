"""The arena map's geometry against independent computations (rotations built from the paper's
R_Q^W, pixel rays through K and R_CQ, the analytic circle of a constant-rate turn)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.frames import R_QW_from_euler, camera_R_CQ, euler_from_R_QW, so3_exp
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import Estimate, GroundTruth, Obstacle
from drone_link.sim.arena import load_arena
from drone_link.vehicle.info import CameraGeometry
from station.window.arena_map import (
    ArenaMap,
    MapConfig,
    MapPose,
    PoseSource,
    arena_outlines,
    fov_wedge,
    h_to_w_xy,
    horizontal_fov_rad,
    map_xy,
)


def test_h_to_w_matches_the_body_rotation_of_a_level_vehicle() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        yaw = rng.uniform(-math.pi, math.pi)
        v_H = rng.normal(size=3)
        expected = (R_QW_from_euler(0.0, 0.0, yaw) @ v_H)[:2]  # level: Q coincides with H
        np.testing.assert_allclose(h_to_w_xy(yaw, v_H), expected, atol=1e-12)


def test_map_is_east_right_north_up() -> None:
    # Heading east (NED yaw +90°): forward in H is east, drawn to the right of the map.
    east = map_xy(h_to_w_xy(math.pi / 2, np.array([1.0, 0.0, 0.0])))
    np.testing.assert_allclose(east, [1.0, 0.0], atol=1e-12)
    north = map_xy(np.array([1.0, 0.0, 0.0]))  # +x_W is north, drawn up
    np.testing.assert_allclose(north, [0.0, 1.0], atol=1e-12)


def _edge_heading_from_pixels(geometry: CameraGeometry, u_px: float) -> float:
    """Heading in Q (NED yaw, right positive) of the pixel ray at column ``u_px``."""
    k = geometry.intrinsics
    d_C = np.array([(u_px - k.cx) / k.fx, 0.0, 1.0])
    d_Q = geometry.R_CQ @ d_C
    return math.atan2(d_Q[1], d_Q[0])


@pytest.mark.parametrize("yaw_deg, cam_deg", [(0.0, 0.0), (30.0, 25.0), (-120.0, -40.0)])
def test_fov_wedge_edges_are_the_image_edge_rays(yaw_deg: float, cam_deg: float) -> None:
    intrinsics = PinholeIntrinsics(fx=320.0, fy=320.0, cx=320.0, cy=240.0, width=640, height=480)
    geometry = CameraGeometry(intrinsics, camera_R_CQ(math.radians(cam_deg), 0.0), np.zeros(3))
    pose = MapPose(0.0, 1.0, -2.0, math.radians(yaw_deg))
    wedge = fov_wedge(pose, geometry.heading_rad, horizontal_fov_rad(geometry), 3.0)
    apex = map_xy(np.array([pose.x_W, pose.y_W]))
    np.testing.assert_allclose(wedge[0], apex)
    np.testing.assert_allclose(wedge[-1], apex)
    for edge, u_px in ((wedge[1], 0.0), (wedge[-2], 640.0)):  # left then right image edge
        heading_H = pose.yaw + _edge_heading_from_pixels(geometry, u_px)
        expected = apex + 3.0 * map_xy(h_to_w_xy(heading_H, np.array([1.0, 0.0, 0.0])))
        np.testing.assert_allclose(edge, expected, atol=1e-9)


def test_dead_reckoning_of_a_constant_rate_turn_follows_the_circle() -> None:
    speed, rate, dt = 0.5, 0.4, 0.01  # right turn (NED yaw rate > 0) of radius 1.25 m
    m = ArenaMap(MapConfig(path_points=4000, path_step_s=dt / 2))
    n = round(2 * math.pi / rate / dt)
    for i in range(n + 1):
        m.ingest(Estimate(t=i * dt, v=(speed, 0.0, 0.0), omega=(0.0, 0.0, rate)))
    assert m.source is PoseSource.DEAD_RECKONED
    t = np.arange(n + 1) * dt
    radius = speed / rate
    x_W, y_W = radius * np.sin(rate * t), -radius * (1.0 - np.cos(rate * t))
    np.testing.assert_allclose(m.path_xy(), map_xy(np.stack([x_W, y_W], -1)), atol=1e-4)
    assert m.pose is not None
    assert m.pose.yaw == pytest.approx(rate * t[-1], abs=1e-9)


def test_dead_reckoned_yaw_follows_the_attitude_of_a_tilted_vehicle() -> None:
    roll, pitch = 0.3, -0.2
    omega_Q = np.array([0.0, 0.5, 0.8])
    R_QW = R_QW_from_euler(roll, pitch, 0.0)
    dt = 1e-4
    m = ArenaMap()
    for i in range(2):  # the body rates are the same; roll/pitch of the first step
        m.ingest(Estimate(t=i * dt, roll=roll, pitch=pitch, omega=tuple(omega_Q)))
    _, _, yaw_after = euler_from_R_QW(R_QW @ so3_exp(omega_Q * dt))
    assert m.pose is not None
    assert m.pose.yaw == pytest.approx(yaw_after, rel=1e-3)


def test_truth_replaces_the_dead_reckoned_pose_and_path() -> None:
    m = ArenaMap()
    for i in range(10):
        m.ingest(Estimate(t=i * 0.1, v=(1.0, 0.0, 0.0)))
    m.ingest(GroundTruth(t=1.0, position=(2.0, 3.0, 1.0), yaw=0.5))
    m.ingest(Estimate(t=1.05, v=(9.0, 0.0, 0.0)))  # ignored while the truth is known
    assert m.source is PoseSource.TRUTH
    assert m.pose == MapPose(1.0, 2.0, 3.0, 0.5, 1.0)
    np.testing.assert_allclose(m.path_xy(), [[-3.0, 2.0]])


def test_path_ring_keeps_the_newest_points_in_order_and_clears_when_time_goes_back() -> None:
    m = ArenaMap(MapConfig(path_points=5, path_step_s=0.1))
    for i in range(12):
        m.ingest(GroundTruth(t=i * 0.1 + 1e-9, position=(float(i), 0.0, 1.0)))
    np.testing.assert_allclose(m.path_xy()[:, 1], [7.0, 8.0, 9.0, 10.0, 11.0])
    m.ingest(GroundTruth(t=0.0, position=(-1.0, 0.0, 1.0)))
    np.testing.assert_allclose(m.path_xy(), [[0.0, -1.0]])


def test_obstacle_points_and_v_obs_turn_from_h_into_w_at_the_pose() -> None:
    m = ArenaMap()
    m.ingest(GroundTruth(t=0.0, position=(1.0, 1.0, 1.0), yaw=math.pi / 2))  # facing east
    m.ingest(Obstacle(t=0.0, v_obs=(-0.5, 0.0, 0.0), points=((2.0, 0.0, 0.0), (0.0, 1.0, 0.0))))
    # 2 m ahead = 2 m east of the vehicle; 1 m to its right = 1 m south.
    np.testing.assert_allclose(
        m.obstacle_points_xy(), map_xy(np.array([[1.0, -1.0], [0.0, 1.0]])), atol=1e-12
    )
    shaft = m.v_obs_arrow_xy(seconds=2.0)[:2]  # pushed back west by 0.5 m/s for 2 s
    np.testing.assert_allclose(shaft, map_xy(np.array([[1.0, 1.0], [1.0, 2.0]])), atol=1e-12)


def test_arena_outlines_of_the_paper_arena_enclose_its_box() -> None:
    arena = load_arena("paper")
    walls, boxes = arena_outlines(arena)
    assert walls.shape == (5, 2)
    assert boxes.shape == (6 * len(arena.boxes) - 1, 2)
    box = arena.boxes[0]
    corners = boxes[:4]
    centre = map_xy(np.asarray(box.center_m))
    np.testing.assert_allclose(corners.mean(axis=0), centre)
    east, north = walls[:, 0], walls[:, 1]
    assert east.min() < corners[:, 0].min() and corners[:, 0].max() < east.max()
    assert north.min() < corners[:, 1].min() and corners[:, 1].max() < north.max()
