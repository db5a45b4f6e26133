"""The vertically mounted Xtion (``mk_quadro_portrait``, paper §2): its camera_info, its field of
view in the world and the simulator's rendering agree, checked against a projection written
out here from the vehicle file's numbers (not the code's rotation helpers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.frames import R_QW_from_euler
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import RgbdCamera
from drone_link.sim.simulated_drone import SimConfig
from drone_link.vehicle.description import load_vehicle
from drone_link.vehicle.info import CameraGeometry, camera_info

NED_TO_NWU = np.diag([1.0, -1.0, -1.0])
"""A level body with its nose north: Q (NED) coordinates to W (NWU)."""


def _R_CQ_by_hand(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """C (x right, y down, z along the optical axis) in Q (NED), built from its axes: the optical
    axis turned ``yaw`` right and ``pitch`` down; unrolled, x_C is horizontal to the right of
    that axis and y_C completes the frame downward; ``roll`` turns x_C and y_C about z_C (from
    x toward y)."""
    z = np.array(
        [math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)]
    )
    x0 = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    y0 = np.cross(z, x0)
    x = math.cos(roll) * x0 + math.sin(roll) * y0
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _elevation_deg(ray_Q: np.ndarray) -> float:
    """Elevation above the horizon [deg] of a ray in a level body's Q (NED: z down)."""
    return math.degrees(math.asin(-ray_Q[2] / np.linalg.norm(ray_Q)))


def _box_entry(origin_W: np.ndarray, rays_W: np.ndarray) -> np.ndarray:
    """Ray parameter where each ray (3, H, W) enters the paper arena's box (0.6 × 0.6 × 1.5 m at
    the room's centre, assets/arenas/paper.json), inf when it misses (slab method)."""
    lo, hi = np.array([-0.3, -0.3, 0.0]), np.array([0.3, 0.3, 1.5])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo[:, None, None] - origin_W[:, None, None]) / rays_W
        t2 = (hi[:, None, None] - origin_W[:, None, None]) / rays_W
    near = np.nanmax(np.minimum(t1, t2), axis=0)
    far = np.nanmin(np.maximum(t1, t2), axis=0)
    return np.where((near <= far) & (far > 0.0), near, np.inf)


@pytest.mark.parametrize("size", [None, (640, 480)])
def test_portrait_camera_info_carries_the_turned_mount_and_58_degrees_vertically(size) -> None:
    vehicle = load_vehicle("mk_quadro_portrait")
    config = SimConfig(vehicle=vehicle, camera_size=size)
    info = camera_info(0.0, config.camera_model, vehicle.mount)
    geometry = CameraGeometry.from_camera_info(info)
    width, height = size or (320, 240)
    assert (info.width, info.height) == (width, height)
    np.testing.assert_allclose(
        geometry.R_CQ,
        _R_CQ_by_hand(math.radians(45), math.radians(30), math.radians(90)),
        atol=1e-12,
    )
    k = geometry.intrinsics
    # The image's x axis now points down: its ends, through the principal point's row, are the
    # top and bottom of the vertical field of view; its y axis is the horizontal one.
    ends = [np.array([(u - k.cx) / k.fx, 0.0, 1.0]) for u in (-0.5, width - 0.5)]
    low, high = sorted(_elevation_deg(geometry.R_CQ @ r) for r in ends)
    assert high - low == pytest.approx(58.0, abs=1e-6)
    assert 0.5 * (low + high) == pytest.approx(-30.0, abs=1e-6)  # the axis 30° down
    # Along y the rays fan out horizontally, 22.5° each side: a ray at β from the axis, in the
    # plane of the axis and the horizontal, sits at −asin(sin 30° cos β).
    for v in (-0.5, height - 0.5):
        beta = math.atan(abs(v - k.cy) / k.fy)
        assert math.degrees(beta) == pytest.approx(22.5, abs=1e-6)
        expected = -math.degrees(math.asin(0.5 * math.cos(beta)))
        ray = np.array([0.0, (v - k.cy) / k.fy, 1.0])
        assert _elevation_deg(geometry.R_CQ @ ray) == pytest.approx(expected, abs=1e-6)
    landscape = CameraGeometry.from_camera_info(
        camera_info(0.0, load_vehicle("mk_quadro").camera, load_vehicle("mk_quadro").mount)
    )
    lo, hi = sorted(_elevation_deg(landscape.R_CQ @ np.array([0.0, s, 1.0])) for s in (-1, 1))
    assert hi - lo == pytest.approx(2 * math.degrees(math.atan(1.0)), abs=1e-6)  # y = ±1 rays
    assert np.allclose(geometry.p_QC_Q, landscape.p_QC_Q)


def test_the_simulator_renders_the_floor_where_the_portrait_projection_puts_it() -> None:
    vehicle = load_vehicle("mk_quadro_portrait")
    config = SimConfig(vehicle=vehicle)
    camera = RgbdCamera(config.camera, load_arena("paper"))
    info = camera_info(0.0, config.camera_model, vehicle.mount)
    K = np.array(info.K).reshape(3, 3)
    R_CQ = _R_CQ_by_hand(math.radians(45), math.radians(30), math.radians(90))
    p_WQ_W = np.array([-2.3, 1.2, 0.5])  # low, in the north-west part, looking south-east...
    R_QW = R_QW_from_euler(0.0, 0.0, math.radians(-40.0))  # ...turned 40° left: toward the box side
    depth, _ = camera.render(R_QW, p_WQ_W)
    assert depth.shape == (info.height, info.width) == (240, 320)
    v, u = np.mgrid[0 : info.height, 0 : info.width]
    rays_C = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones(u.shape)])
    R_CW = R_QW @ R_CQ
    centre_W = p_WQ_W + R_QW @ np.asarray(info.p_QC_Q)
    rays_W = np.tensordot(R_CW, rays_C, axes=1)
    down = rays_W[2] < 0.0
    z_floor = np.where(down, -centre_W[2] / np.where(down, rays_W[2], -1.0), np.inf)
    hit = centre_W[:, None, None] + rays_W * z_floor
    inside = down & (np.abs(hit[0]) < 2.95) & (np.abs(hit[1]) < 1.95)
    floor = inside & (_box_entry(centre_W, rays_W) > z_floor + 0.05) & (z_floor < 3.4)
    # The portrait view reaches 1° below the horizon at its top: part of the image sees the
    # walls and the box, most of it the floor, and there the depth is the plane's.
    assert 0.5 < floor.mean() < 0.98
    assert np.max(np.abs(depth[floor] - z_floor[floor])) < 2e-5
    # Pixel rows run horizontally in the world: along a row the floor distance changes little,
    # down a column (toward the ground) it falls steeply.
    column = z_floor[:, 160][floor[:, 160]]
    row = z_floor[120, :][floor[120, :]]
    assert np.ptp(row) > 3.0 * np.ptp(column)
