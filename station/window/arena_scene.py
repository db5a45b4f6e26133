"""The arena map in 3-D, without Qt (``ui.map_view_3d`` draws it): the same
:class:`~station.window.arena_map.ArenaMap` with heights.

Scene coordinates extend the top-down map's ``(east, north)`` by height:
``(east, north, up) = (−y_W, x_W, z_W)`` [m] (:func:`scene_xyz`), right-handed, so the 3-D
view seen from straight above is the top-down map. The room and the boxes are wire frames
(their 12 edges); the vehicle glyph, the camera's field-of-view wedge and the v_obs arrow are
the top-down map's own shapes (:mod:`station.window.arena_map`) lifted to the vehicle's height,
with a drop line from the vehicle to the floor; the path and the avoidance's points are 3-D.
Line geometry comes as segment pairs (2 n, 3): rows 2k and 2k + 1 are one segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from station.window.arena_map import ArenaMap, ArenaShape, fov_wedge, vehicle_glyph

_EDGES = np.array(
    [[0, 1], [1, 3], [3, 2], [2, 0], [4, 5], [5, 7], [7, 6], [6, 4], [0, 4], [1, 5], [2, 6],
     [3, 7]]
)  # fmt: skip
"""The 12 edges of a box between its 8 corners, corner ``i`` taking bit 0 → x, 1 → y, 2 → z
of the upper corner."""


def scene_xyz(p_W: np.ndarray) -> np.ndarray:
    """W points (…, 3) in scene coordinates (…, 3): ``(−y_W, x_W, z_W)`` [m]."""
    p = np.asarray(p_W, dtype=float)
    return np.stack([-p[..., 1], p[..., 0], p[..., 2]], axis=-1)


def lift(xy: np.ndarray, up_m: float) -> np.ndarray:
    """Map points (n, 2) at height ``up_m`` [m], in scene coordinates (n, 3)."""
    xy = np.asarray(xy, dtype=float)
    return np.column_stack([xy, np.full(len(xy), up_m)])


def box_edges(min_W: np.ndarray, max_W: np.ndarray) -> np.ndarray:
    """The 12 edges of the axis-aligned W box ``[min_W, max_W]`` (3,) as segment pairs
    (24, 3) in scene coordinates."""
    lo, hi = np.asarray(min_W, dtype=float), np.asarray(max_W, dtype=float)
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1
    corners_W = np.where(bits == 1, hi, lo)
    return scene_xyz(corners_W[_EDGES.reshape(-1)])


def arena_edges(arena: ArenaShape) -> tuple[np.ndarray, np.ndarray]:
    """The room's and the boxes' wire frames as segment pairs in scene coordinates."""
    room = box_edges(np.asarray(arena.room.min_m), np.asarray(arena.room.max_m))
    boxes = [box_edges(b.min_m, b.max_m) for b in arena.boxes]
    return room, np.concatenate(boxes) if boxes else np.empty((0, 3))


def segments(polyline: np.ndarray) -> np.ndarray:
    """Segment pairs (2 m, k) of a polyline (n, k) whose NaN rows break it."""
    p = np.asarray(polyline, dtype=float)
    if len(p) < 2:
        return np.empty((0, p.shape[-1]))
    keep = np.isfinite(p[:-1]).all(-1) & np.isfinite(p[1:]).all(-1)
    return np.stack([p[:-1][keep], p[1:][keep]], axis=1).reshape(-1, p.shape[-1])


@dataclass(frozen=True)
class VehicleScene:
    """What the 3-D view draws of the vehicle at one pose, in scene coordinates.

    glyph, fov, v_obs : segment pairs (fov empty without a camera, v_obs without a push).
    drop              : the vertical from the vehicle down to the floor (2, 3).
    points            : the avoidance's depth minima (n, 3).
    """

    glyph: np.ndarray
    fov: np.ndarray
    v_obs: np.ndarray
    drop: np.ndarray
    points: np.ndarray


def vehicle_scene(
    m: ArenaMap,
    radius_m: float,
    camera: tuple[float, float, float] | None,
    floor_up_m: float,
) -> VehicleScene | None:
    """The vehicle of ``m`` at its newest pose (None without a pose): the glyph of radius
    ``radius_m`` [m], the camera wedge for ``camera`` = (heading α [rad], horizontal field of
    view [rad], range [m]) or none, the v_obs arrow (1 s of v_obs), the drop line to the floor
    at height ``floor_up_m`` [m] and the avoidance's points."""
    pose = m.pose
    if pose is None:
        return None
    up = pose.z_W
    fov = np.empty((0, 3))
    if camera is not None:
        fov = segments(lift(fov_wedge(pose, *camera), up))
    top = scene_xyz(np.array([pose.x_W, pose.y_W, up]))
    return VehicleScene(
        glyph=segments(lift(vehicle_glyph(pose, radius_m), up)),
        fov=fov,
        v_obs=segments(lift(m.v_obs_arrow_xy(), up)),
        drop=np.array([top, [top[0], top[1], floor_up_m]]),
        points=scene_xyz(m.obstacle_points_W()),
    )


def path_scene(m: ArenaMap) -> np.ndarray:
    """The recent path in scene coordinates (n, 3), oldest first (a line strip)."""
    return scene_xyz(m.path_W())
