"""Obstacle avoidance (§3.1): Khatib's potential, the depth minima and their memory, and closed
loops of a point vehicle whose depth is rendered by the simulated camera each 1/30 s."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drone_link.control.obstacle_avoidance import (
    AvoidanceParams,
    ObstacleAvoidance,
    khatib_velocity,
)
from drone_link.evaluation.avoidance_check import fly_point_vehicle, push_profile
from drone_link.frames import camera_R_CQ
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import CameraConfig, intrinsics_from_fov

START_W = (-2.3, 0.0, 1.0)
BODY_RADIUS_M = 0.3
QVGA = (320, 240)
VGA = intrinsics_from_fov(640, 480, math.radians(58.0), math.radians(45.0))


def test_khatib_velocity_of_one_point() -> None:
    params = AvoidanceParams(vertical_gain=1.0)
    point = np.array([[0.6, 0.8, 0.0]])  # 1 m away, clearance ρ = 0.7 m
    rho = 1.0 - params.body_radius_m
    magnitude = params.eta * (1.0 / rho - 1.0 / params.influence_m) / rho**2
    np.testing.assert_allclose(khatib_velocity(point, params), -magnitude * point[0])
    far = np.array([[0.0, 0.0, params.body_radius_m + params.influence_m + 0.01]])
    np.testing.assert_array_equal(khatib_velocity(far, params), np.zeros(3))
    touching = np.array([[0.3, 0.0, 0.0]])  # at the body surface: saturated
    np.testing.assert_allclose(khatib_velocity(touching, params), [-params.v_max, 0.0, 0.0])
    below = np.array([[0.0, 0.0, 0.8]])
    scaled = khatib_velocity(below, AvoidanceParams(vertical_gain=0.25))
    np.testing.assert_allclose(scaled, 0.25 * khatib_velocity(below, params))
    assert np.all(khatib_velocity(np.zeros((0, 3)), params) == 0.0)


def _plane_with_patch(patch_m: float) -> np.ndarray:
    depth = np.full((480, 640), 2500, np.uint16)
    depth[200:280, 280:360] = round(patch_m * 1000)
    depth[::7, ::5] = 0  # dropouts are ignored
    return depth


def test_depth_minima_back_project_through_the_extrinsics() -> None:
    R_CQ = camera_R_CQ(0.0, 0.0)  # optical axis along the nose
    p_QC_Q = np.array([0.1, 0.0, 0.05])
    avoidance = ObstacleAvoidance(VGA, R_CQ, p_QC_Q)
    points = avoidance.depth_minima_Q(_plane_with_patch(1.0))
    assert points.shape == (1, 3)  # the 2.5 m wall is out of reach; one minimum on the patch
    # The patch pixel nearest O_Q: straight ahead of the body origin, i.e. 5 cm above the
    # optical axis in the image; its range from O_Q is within a pixel of 1.1 m.
    np.testing.assert_allclose(points[0], [1.1, 0.0, 0.0], atol=0.005)


def test_minima_are_rotated_into_H_with_the_roll_pitch_estimate() -> None:
    avoidance = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3))
    pitch = 0.2  # nose up: a point straight ahead of the nose is above the horizon in H
    obstacle = avoidance.update(0.0, _plane_with_patch(1.0), roll=0.0, pitch=pitch)
    (point,) = obstacle.points
    np.testing.assert_allclose(point, [math.cos(pitch), 0.0, -math.sin(pitch)], atol=0.005)
    assert obstacle.v_obs[0] < 0.0 and obstacle.v_obs[2] > 0.0  # pushed back and down


def test_memory_holds_points_that_leave_the_image_and_dead_reckons_them() -> None:
    params = AvoidanceParams(memory_s=1.0)
    avoidance = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3), params)
    first = avoidance.update(1.0, _plane_with_patch(1.0), 0.0, 0.0)
    blind = np.zeros((480, 640), np.uint16)  # e.g. the obstacle is now nearer than 0.8 m
    v_H = np.array([0.4, 0.0, 0.0])
    held = avoidance.update(1.25, blind, 0.0, 0.0, v_H=v_H)
    np.testing.assert_allclose(held.points[0], np.array(first.points[0]) - 0.25 * v_H)
    assert held.v_obs[0] < first.v_obs[0] < 0.0  # nearer now: pushed back harder
    turned = avoidance.update(1.5, blind, 0.0, 0.0, yaw_rate=1.0)
    before = math.atan2(held.points[0][1], held.points[0][0])
    angle = math.atan2(turned.points[0][1], turned.points[0][0])
    assert angle - before == pytest.approx(-0.25)  # turning right: a point ahead swings left
    wild = avoidance.update(1.5 + 1 / 30, blind, 0.0, 0.0, v_H=(100.0, 0.0, 0.0))
    moved = np.subtract(turned.points[0], wild.points[0])
    np.testing.assert_allclose(moved, [params.v_max / 30, 0.0, 0.0])  # clipped to v_max
    assert len(avoidance.update(2.0, blind, 0.0, 0.0).points) == 1
    assert avoidance.update(2.01, blind, 0.0, 0.0).points == ()  # 1.01 s since last seen
    avoidance.reset()
    assert avoidance.update(2.0, blind, 0.0, 0.0).points == ()


def test_a_minimum_that_crosses_a_bin_edge_counts_once() -> None:
    """The patch's minimum at +1.1° and then −1.1° of elevation (either side of the 0° bin edge,
    where the face ahead of a level vehicle lies): the first frame's point, seen again on the
    patch in the second frame, must not be remembered next to the second's (docs/estimation.md,
    "The rebound after a push")."""
    params = AvoidanceParams(vertical_gain=1.0)
    avoidance = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3), params)
    avoidance.update(1.0, _plane_with_patch(1.0), roll=0.0, pitch=0.02)
    second = avoidance.update(1.0 + 1 / 30, _plane_with_patch(1.0), roll=0.0, pitch=-0.02)
    (point,) = second.points
    np.testing.assert_allclose(point, [math.cos(0.02), 0.0, math.sin(0.02)], atol=0.005)
    rho = 1.0 - params.body_radius_m  # Khatib's potential of the one point, by hand
    magnitude = params.eta * (1.0 / rho - 1.0 / params.influence_m) / rho**2
    np.testing.assert_allclose(np.linalg.norm(second.v_obs), magnitude, rtol=0.02)


def test_a_remembered_point_out_of_view_and_a_fresh_one_beside_it_count_once() -> None:
    """The camera pitches down past the remembered minimum (at +1.1° in H, 25° above the nose,
    out of the 22.5° half field of view) and sees the same surface 6° lower: the nearer of the
    two is kept, the farther (fresh, 1.06 m) is suppressed."""
    avoidance = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3))
    (remembered,) = avoidance.update(1.0, _plane_with_patch(1.0), 0.0, 0.02).points
    top = np.full((480, 640), 2500, np.uint16)
    top[:40, 280:360] = 1000  # nearest at its bottom row, 19° above the optical axis
    alone = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3))
    (fresh,) = alone.update(1.1, top, 0.0, -0.42).points
    assert np.linalg.norm(fresh) == pytest.approx(1.0 / math.cos(math.radians(19.1)), abs=0.01)
    assert avoidance.update(1.1, top, 0.0, -0.42).points == (remembered,)


def test_two_minima_of_one_frame_either_side_of_a_bin_edge_count_once() -> None:
    """Two image minima 9.8° apart (two tiles beyond each other's suppression window), either
    side of the 0° azimuth edge: one surface seen through noise; the nearer is kept."""
    depth = np.full((480, 640), 2500, np.uint16)
    depth[230:250, 250:271] = 1000  # nearest pixel at column 270: 4.9° left
    depth[230:250, 370:391] = 1020  # nearest at column 370: 4.9° right
    avoidance = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3))
    assert len(avoidance.depth_minima_Q(depth)) == 2
    (point,) = avoidance.update(1.0, depth, 0.0, 0.0).points
    assert np.linalg.norm(point) == pytest.approx(1.0 / math.cos(math.radians(4.9)), abs=0.003)
    assert point[1] < 0.0


def test_memory_drops_a_point_the_camera_sees_through_and_keeps_one_out_of_view() -> None:
    wall = np.full((480, 640), 2500, np.uint16)  # the patch is gone: the view reaches 2.5 m
    avoidance = ObstacleAvoidance(VGA, camera_R_CQ(0.0, 0.0), np.zeros(3))
    avoidance.update(1.0, _plane_with_patch(1.0), 0.0, 0.0)
    assert avoidance.update(1.1, wall, 0.0, 0.0).points == ()
    avoidance.reset()
    first = avoidance.update(1.0, _plane_with_patch(1.0), 0.0, 0.0)
    nose_up = 0.5  # 29° > the 22.5° half field of view: the point ahead is below the image
    held = avoidance.update(1.1, wall, 0.0, nose_up)
    assert held.points == first.points


def test_bad_parameters_are_rejected() -> None:
    with pytest.raises(ValueError, match="odd nms_tiles"):
        ObstacleAvoidance(VGA, np.eye(3), np.zeros(3), AvoidanceParams(nms_tiles=2))


@pytest.fixture(scope="module")
def arena():
    return load_arena("paper")


def _box_clearance(arena, p_W: np.ndarray) -> float:
    box = arena.boxes[0]
    q = np.abs(p_W - box.center_m) - 0.5 * np.asarray(box.size_m)
    return float(np.linalg.norm(np.maximum(q, 0.0))) - BODY_RADIUS_M


def _fly(arena, speeds, size=QVGA, **kwargs):
    """From 2 m south of the box (0.4 m from the south wall), camera heading north, at it."""
    config = CameraConfig(width=size[0], height=size[1])
    rng = np.random.default_rng(11)
    return fly_point_vehicle(arena, START_W, 0.0, speeds, rng, config, **kwargs)


def test_driven_straight_at_the_box_the_vehicle_stops_short(arena) -> None:
    """Target: 0.5 m/s straight at the box from 2 m; stops ≥ 0.3 m from its surface."""
    flight = _fly(arena, [0.5] * 240)
    assert flight.min_clearance_m >= 0.3
    assert np.linalg.norm(flight.v_H[-1]) < 0.05  # it stopped, it did not bounce away
    assert 0.3 < _box_clearance(arena, flight.p_W[-1]) < 0.9  # short of it, not absurdly early


def test_pushed_repeatedly_through_a_lagging_tracker_it_never_touches(arena) -> None:
    flight = _fly(arena, push_profile(0.5, 1.0), lag_gain=7.5)
    assert flight.min_clearance_m >= 0.3
    pushing = np.linalg.norm(flight.v_obs_H[150:, :2], axis=1)
    assert pushing.max() > 0.9  # each push is met by a spike of v_obs (paper Fig. 7)
    hard = _fly(arena, push_profile(0.5, 2.0), lag_gain=7.5)
    assert hard.min_clearance_m > 0.1


def test_memory_is_what_stops_a_hard_push(arena) -> None:
    """Without memory a hard push brings the box inside 0.8 m, where the camera goes blind."""
    forgetful = AvoidanceParams(memory_s=0.0)
    flight = _fly(arena, push_profile(0.5, 2.0), lag_gain=7.5, params=forgetful)
    assert flight.min_clearance_m < 0.0


def test_a_wall_is_avoided_too(arena) -> None:
    empty = dataclasses.replace(arena, boxes=())
    rng = np.random.default_rng(12)
    config = CameraConfig(width=320, height=240)
    flight = fly_point_vehicle(empty, [-1.0, -0.5, 1.0], math.pi / 2, [0.5] * 240, rng, config)
    assert flight.min_clearance_m >= 0.3
    assert flight.p_W[-1, 1] > 0.5  # drove west, toward the wall at y = 2 m


@pytest.mark.slow
def test_full_resolution_straight_at_the_box(arena) -> None:
    flight = _fly(arena, push_profile(0.5, 1.0), size=(640, 480), lag_gain=7.5)
    assert flight.min_clearance_m >= 0.3


@pytest.mark.parametrize("height_m", [0.7, 0.9])
def test_floor_is_ignored_when_its_depth_is_known_but_the_box_is_not(height_m: float) -> None:
    """The camera looks 30° down and always sees the floor: with the floor's depth below O_Q
    given, floor pixels make no minima (no push away from the ground), box pixels still do."""
    from drone_link.frames import R_QW_from_euler
    from drone_link.sim.camera import NOISELESS, RgbdCamera

    camera = RgbdCamera(
        CameraConfig(width=QVGA[0], height=QVGA[1], noise=NOISELESS), load_arena("paper")
    )
    avoidance = ObstacleAvoidance(camera.intrinsics, camera.R_CQ, camera.p_QC_Q)
    floor_depth = height_m
    # Camera heading α = 45° right of the nose: nose at −45° looks north, away from the box.
    away = camera.capture(
        0.0,
        R_QW_from_euler(0.0, 0.0, math.radians(-45.0)),
        np.array([-1.2, 1.0, height_m]),
        np.random.default_rng(0),
    )
    seen = avoidance.update(0.0, away.depth.depth_mm, 0.0, 0.0)
    assert len(seen.points) > 0 and seen.v_obs[2] < 0.0  # the floor pushes up without the hint
    avoidance.reset()
    ignored = avoidance.update(0.0, away.depth.depth_mm, 0.0, 0.0, floor_depth_m=floor_depth)
    assert all(p[2] < floor_depth - 0.1 for p in ignored.points)
    assert np.linalg.norm(ignored.v_obs) < 0.05
    # Facing the box from 0.9 m: its face still repels.
    avoidance.reset()
    box = camera.capture(
        0.0,
        R_QW_from_euler(0.0, 0.0, math.radians(-45.0)),
        np.array([-1.2, 0.0, max(height_m, 0.6)]),
        np.random.default_rng(0),
    )
    facing = avoidance.update(0.0, box.depth.depth_mm, 0.0, 0.0, floor_depth_m=max(height_m, 0.6))
    assert facing.v_obs[0] < -0.05
