"""The 3-D map's geometry (Qt-free): scene coordinates, wire frames, heights from the pose,
and the top-down map's shapes lifted to the vehicle."""

from __future__ import annotations

import itertools
import math

import numpy as np

from drone_link.messages import Estimate, GroundTruth, Obstacle
from drone_link.sim.arena import load_arena
from station.window.arena_map import ArenaMap, map_xy, vehicle_glyph
from station.window.arena_scene import (
    arena_edges,
    box_edges,
    path_scene,
    scene_xyz,
    segments,
    vehicle_scene,
)


def _edge_set(pairs: np.ndarray) -> set[frozenset[tuple[float, ...]]]:
    return {frozenset(map(tuple, pairs[i : i + 2])) for i in range(0, len(pairs), 2)}


def test_scene_coordinates_are_the_top_down_map_plus_height() -> None:
    p_W = np.array([[1.0, 2.0, 0.5], [-3.0, 0.25, 2.0]])
    np.testing.assert_array_equal(scene_xyz(p_W)[:, :2], map_xy(p_W))
    np.testing.assert_array_equal(scene_xyz(p_W)[:, 2], p_W[:, 2])
    e, n, u = scene_xyz(np.eye(3))  # x north, y west, z up in W
    assert np.cross(e, n) @ u == 1.0  # (east, north, up) is right-handed


def test_box_edges_are_the_twelve_edges_of_the_box() -> None:
    lo, hi = np.array([1.0, -2.0, 0.0]), np.array([1.5, -1.0, 2.0])
    corners_W = [np.array(c) for c in itertools.product(*zip(lo, hi, strict=True))]
    # brute force: every pair of corners that differ in exactly one coordinate
    expected = {
        frozenset(map(tuple, scene_xyz(np.array([a, b]))))
        for a, b in itertools.combinations(corners_W, 2)
        if np.count_nonzero(a != b) == 1
    }
    got = box_edges(lo, hi)
    assert got.shape == (24, 3)
    assert _edge_set(got) == expected and len(expected) == 12


def test_arena_edges_hold_the_room_and_every_box() -> None:
    arena = load_arena("paper")
    room, boxes = arena_edges(arena)
    np.testing.assert_array_equal(room, box_edges(arena.room.min_m, arena.room.max_m))
    assert len(boxes) == 24 * len(arena.boxes) > 0


def test_segments_skip_the_breaks_of_a_polyline() -> None:
    line = np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, np.nan], [2.0, 0.0], [3.0, 1.0]])
    np.testing.assert_array_equal(segments(line), [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 1.0]])
    assert segments(line[:1]).shape == (0, 2)


def test_the_vehicle_is_drawn_at_its_height_with_its_points_in_3d() -> None:
    m = ArenaMap()
    m.ingest(GroundTruth(t=0.0, position=(1.0, 2.0, 1.5), yaw=math.pi / 2))  # facing east
    # 2 m ahead and 0.5 m below (H is NED: z down), and a push back west
    m.ingest(Obstacle(t=0.0, v_obs=(-0.5, 0.0, 0.0), points=((2.0, 0.0, 0.5),)))
    scene = vehicle_scene(m, 0.25, (0.0, math.radians(60.0), 3.0), floor_up_m=0.0)
    assert scene is not None
    glyph_xy = vehicle_glyph(m.pose, 0.25)
    np.testing.assert_allclose(scene.glyph[:, :2], segments(glyph_xy))
    assert np.all(scene.glyph[:, 2] == 1.5) and np.all(scene.fov[:, 2] == 1.5)
    np.testing.assert_allclose(scene.drop, [[-2.0, 1.0, 1.5], [-2.0, 1.0, 0.0]])
    np.testing.assert_allclose(scene.points, [[0.0, 1.0, 1.0]], atol=1e-12)  # east 2 m, 1 m up
    shaft = scene.v_obs[:2]
    np.testing.assert_allclose(shaft, [[-2.0, 1.0, 1.5], [-2.5, 1.0, 1.5]], atol=1e-12)
    assert len(vehicle_scene(m, 0.25, None, 0.0).fov) == 0
    assert vehicle_scene(ArenaMap(), 0.25, None, 0.0) is None


def test_the_dead_reckoned_height_integrates_the_vertical_speed() -> None:
    m = ArenaMap()
    for i in range(11):  # 1 s climbing at 0.5 m/s (NED: v_z = −0.5) and 1 m/s north
        m.ingest(Estimate(t=0.1 * i, v=(1.0, 0.0, -0.5)))
    assert m.pose is not None
    assert math.isclose(m.pose.z_W, 0.5)
    np.testing.assert_allclose(path_scene(m)[-1], [0.0, 1.0, 0.5], atol=1e-12)
