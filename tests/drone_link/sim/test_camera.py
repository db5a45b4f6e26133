"""The simulated RGB-D camera: intrinsics, mount, exact depth, registered and consistent colour,
and the depth noise model of docs/references.md [R-DEPTH-NOISE] (Nguyen et al. 2012 axial σ,
quantisation, dropouts)."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from drone_link.frames import R_QW_from_euler, camera_heading, camera_R_CQ
from drone_link.messages import ColorImage, DepthImage
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import (
    NOISELESS,
    CameraConfig,
    DepthNoise,
    Quantisation,
    RgbdCamera,
    intrinsics_from_fov,
    measure_depth_mm,
)
from drone_link.vehicle.camera_model import CameraMount
from drone_link.vehicle.description import default_vehicle

LEVEL_NORTH = R_QW_from_euler(0.0, 0.0, 0.0)
"""Level vehicle with its nose north (+x_W)."""
FORWARD = CameraMount(
    yaw_right_rad=0.0, pitch_down_rad=0.0, roll_optical_rad=0.0, p_QC_Q=(0.0, 0.0, 0.0)
)
"""A camera looking straight along the nose, at O_Q."""


@pytest.fixture(scope="module")
def arena():
    return load_arena("paper")


def _wall_camera(arena, noise: DepthNoise) -> RgbdCamera:
    return RgbdCamera(CameraConfig(width=320, height=240, mount=FORWARD, noise=noise), arena)


def test_intrinsics_from_the_xtion_field_of_view() -> None:
    vga = CameraConfig().intrinsics
    assert (vga.width, vga.height) == (640, 480)
    assert vga.fx == pytest.approx(320.0 / math.tan(math.radians(29.0)))  # 577.3 px
    # f ≈ 570–577 px: docs/references.md [R-XTION]
    assert 570.0 < vga.fx < 578.0 and 570.0 < vga.fy < 580.0
    assert (vga.cx, vga.cy) == (319.5, 239.5)
    qvga = intrinsics_from_fov(320, 240, math.radians(58.0), math.radians(45.0))
    assert qvga.fx == pytest.approx(vga.fx / 2) and qvga.cx == 159.5


def test_camera_pose_follows_the_mount() -> None:
    arena = load_arena("paper")
    camera = RgbdCamera(CameraConfig(width=64, height=48), arena)
    R_CW, p_WC_W = camera.camera_pose_W(LEVEL_NORTH, np.array([1.0, 2.0, 1.0]))
    axis_W = R_CW @ np.array([0.0, 0.0, 1.0])
    c30, s30, c45 = math.cos(math.pi / 6), 0.5, math.sqrt(0.5)
    # 45° right of north is north-east: −y in NWU; 30° below the horizon: −z.
    np.testing.assert_allclose(axis_W, [c30 * c45, -c30 * c45, -s30], atol=1e-12)
    # The NED offset (0.026, −0.011, 0.021) is (0.026, +0.011, −0.021) in NWU.
    np.testing.assert_allclose(p_WC_W, [1.026, 2.011, 0.979], atol=1e-12)
    assert camera_heading(camera.R_CQ) == pytest.approx(math.pi / 4)
    rolled = dataclasses.replace(default_vehicle().mount, roll_optical_rad=math.pi / 2).R_CQ
    np.testing.assert_allclose(rolled[:, 2], camera.R_CQ[:, 2], atol=1e-12)  # same axis
    np.testing.assert_allclose(rolled[:, 0], camera.R_CQ[:, 1], atol=1e-12)  # x_C' = y_C


def test_depth_of_a_fronto_parallel_wall_is_constant(arena) -> None:
    camera = _wall_camera(arena, NOISELESS)
    depth, rgb = camera.render(LEVEL_NORTH, np.array([0.8, 0.0, 1.5]))
    assert depth.shape == (240, 320) and rgb.shape == (240, 320, 3)
    np.testing.assert_allclose(depth, 2.2, atol=2e-6)  # the north wall is at x = 3 m


def test_depth_of_the_floor_matches_the_plane_formula(arena) -> None:
    mount = dataclasses.replace(default_vehicle().mount, pitch_down_rad=math.radians(80.0))
    camera = RgbdCamera(CameraConfig(width=320, height=240, mount=mount), arena)
    R_QW = R_QW_from_euler(0.1, -0.05, 0.7)
    p_W = np.array([-1.5, -1.0, 1.0])
    depth, _ = camera.render(R_QW, p_W)
    k = camera.intrinsics
    v, u = np.mgrid[0 : k.height, 0 : k.width]
    rays_C = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)])
    R_CW = R_QW @ camera_R_CQ(math.radians(45.0), math.radians(80.0))
    centre_W = p_W + R_QW @ np.asarray(mount.p_QC_Q)
    d_z = np.tensordot(R_CW[2], rays_C, axes=1)
    expected = -centre_W[2] / d_z  # z_C along rays with z_C = 1 hits z_W = 0
    assert np.all(expected > 0)
    assert np.max(np.abs(depth - expected)) < 2e-6


def _warp_into(camera: RgbdCamera, depth_a, pose_a, pose_b):
    """Pixel coordinates in frame b of every pixel of frame a, and its predicted depth in b."""
    k = camera.intrinsics
    v, u = np.mgrid[0 : k.height, 0 : k.width]
    p_C = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)]) * depth_a
    R_a, c_a = pose_a
    R_b, c_b = pose_b
    p_W = np.tensordot(R_a, p_C, axes=1) + c_a[:, None, None]
    p_B = np.tensordot(R_b.T, p_W - c_b[:, None, None], axes=1)
    x = (k.fx * p_B[0] / p_B[2] + k.cx).astype(np.float32)
    y = (k.fy * p_B[1] / p_B[2] + k.cy).astype(np.float32)
    return x, y, p_B[2]


def test_colour_is_registered_to_depth_and_consistent_between_frames(arena) -> None:
    """Warp frame a into frame b through a's depth and the true relative pose: the colours
    agree, so the texture is fixed in the world and colour pixel (u, v) sees depth (u, v)."""
    camera = RgbdCamera(CameraConfig(width=320, height=240), arena)
    yaw = math.radians(-45.0)
    R_a, p_a = R_QW_from_euler(0.0, 0.0, yaw), np.array([-2.0, 0.1, 1.0])
    R_b, p_b = R_QW_from_euler(0.02, -0.01, yaw + 0.03), np.array([-1.95, 0.12, 1.01])
    depth_a, rgb_a = camera.render(R_a, p_a)
    depth_b, rgb_b = camera.render(R_b, p_b)
    pose_a = camera.camera_pose_W(R_a, p_a)
    pose_b = camera.camera_pose_W(R_b, p_b)
    x, y, z_b = _warp_into(camera, depth_a, pose_a, pose_b)
    depth_seen = cv2.remap(depth_b, x, y, cv2.INTER_NEAREST, borderValue=0.0)
    visible = (depth_a > 0) & (np.abs(depth_seen - z_b) < 0.01)
    assert visible.mean() > 0.8
    warped = cv2.remap(rgb_b, x, y, cv2.INTER_LINEAR)
    error = np.abs(warped.astype(float) - rgb_a.astype(float))[visible]
    assert error.mean() < 3.0  # grey levels of 255; a wrong texture differs by tens
    shuffled = np.abs(np.roll(rgb_a, 7, axis=1).astype(float) - rgb_a.astype(float))[visible]
    assert shuffled.mean() > 5.0 * error.mean()


def test_colour_has_gradients_for_photometric_odometry(arena) -> None:
    camera = RgbdCamera(CameraConfig(width=320, height=240), arena)
    _, rgb = camera.render(R_QW_from_euler(0.0, 0.0, math.radians(-45.0)), [-2.0, 0.1, 1.0])
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    gradient = np.hypot(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1))
    assert np.mean(gradient > 20.0) > 0.3  # Sobel units: 8× grey levels per pixel


def test_depth_noise_follows_the_axial_model(arena) -> None:
    noise = dataclasses.replace(DepthNoise(), dropout=0.0, quantisation=Quantisation.MILLIMETRE)
    camera = _wall_camera(arena, noise)
    frame = camera.capture(0.5, LEVEL_NORTH, np.array([1.0, 0.0, 1.5]), np.random.default_rng(3))
    error_m = frame.depth.depth_mm.astype(float) / 1000.0 - frame.depth_true_m
    sigma_2m = 0.0012 + 0.0019 * (2.0 - 0.4) ** 2  # 6.06 mm (docs/references.md [R-DEPTH-NOISE])
    assert np.all(frame.depth.depth_mm > 0)
    assert np.std(error_m) == pytest.approx(math.hypot(sigma_2m, 0.001 / math.sqrt(12)), rel=0.03)
    assert abs(np.mean(error_m)) < 2e-4
    assert noise.sigma_m(1.0) == pytest.approx(0.001884)
    assert noise.sigma_m(3.5) == pytest.approx(0.019459)


def test_disparity_quantisation_steps_grow_with_depth_squared() -> None:
    noise = dataclasses.replace(NOISELESS, quantisation=Quantisation.DISPARITY)
    true = np.linspace(1.0, 3.0, 200001, dtype=np.float32).reshape(1, -1)
    measured = measure_depth_mm(true, noise, np.random.default_rng(0))
    fb = noise.disparity_focal_px * noise.baseline_m * noise.disparity_subpixel
    for z in (1.0, 2.0, 3.0):
        levels = np.unique(measured[np.abs(true - z) < 0.06]).astype(float) / 1000.0
        assert np.median(np.diff(levels)) == pytest.approx(z**2 / fb, rel=0.1, abs=0.0011)
    assert np.max(np.abs(measured / 1000.0 - true)) < 3.0**2 / fb  # within one step


def test_dropouts_and_the_valid_range() -> None:
    empty = dataclasses.replace(load_arena("paper"), boxes=())
    camera = _wall_camera(empty, DepthNoise())
    rng = np.random.default_rng(4)
    mid = camera.capture(0.0, LEVEL_NORTH, np.array([1.0, 0.0, 1.5]), rng).depth.depth_mm
    assert np.mean(mid == 0) == pytest.approx(0.015, abs=0.002)
    far = camera.capture(0.0, LEVEL_NORTH, np.array([-0.8, 0.0, 1.5]), rng)  # wall 3.8 m
    assert np.all(far.depth.depth_mm == 0) and np.all(far.depth_true_m > 3.6)
    near = camera.capture(0.0, LEVEL_NORTH, np.array([2.3, 0.0, 1.5]), rng)  # wall 0.7 m
    assert np.all(near.depth.depth_mm == 0) and np.all(near.depth_true_m == pytest.approx(0.7))


def test_capture_outputs_typed_messages_and_is_reproducible(arena) -> None:
    camera = RgbdCamera(CameraConfig(), arena)
    pose = (R_QW_from_euler(0.0, 0.0, math.radians(-45.0)), np.array([-2.0, 0.0, 1.0]))
    a = camera.capture(1.25, *pose, np.random.default_rng(5))
    b = camera.capture(1.25, *pose, np.random.default_rng(5))
    c = camera.capture(1.25, *pose, np.random.default_rng(6))
    assert isinstance(a.depth, DepthImage) and isinstance(a.color, ColorImage)
    assert a.depth.t == a.color.t == 1.25
    assert a.depth.depth_mm.dtype == np.uint16 and a.depth.depth_mm.shape == (480, 640)
    assert a.color.rgb.dtype == np.uint8 and a.color.rgb.shape == (480, 640, 3)
    np.testing.assert_array_equal(a.depth.depth_mm, b.depth.depth_mm)
    assert np.any(a.depth.depth_mm != c.depth.depth_mm)
    np.testing.assert_array_equal(a.color.rgb, c.color.rgb)  # colour is noiseless
