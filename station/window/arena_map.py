"""The arena map's model: what the top-down map shows, without Qt (``ui.map_panel`` observes it).

Coordinates: the map is drawn in W (NWU, metres) seen from above, with east to the right and
north up; a W point ``(x_W, y_W)`` is drawn at ``(east, north) = (-y_W, x_W)``
(:func:`map_xy`). Horizontal vectors in H (NED, the vehicle's yaw ψ) reach W through
:math:`R_H^W = R_x(π) R_z(ψ)` (:func:`drone_link.frames.R_HW_from_yaw`): a heading ψ points
along ``(cos ψ, −sin ψ)`` in W.

Pose: in simulated flights (live training and their replays) the true pose of
``/drone/ground_truth``; in real flights, which have no ground truth, the pose dead-reckoned
from ``/drone/estimate``: the yaw integrated from the body rates (ZYX Euler kinematics,
``ψ̇ = (q sin φ + r cos φ) / cos θ``) and the position from v̂ in H turned into W with the
mid-step yaw. The dead-reckoned pose starts at the origin of W heading north and drifts
without bound (:attr:`ArenaMap.source` says which one is shown).

Also kept: the recent path (a bounded ring, one point per :attr:`MapConfig.path_step_s`),
the obstacle points the avoidance uses (``Obstacle.points``, relative to O_Q in H) and its
v_obs arrow (also in H), both turned into W at the newest pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple, Protocol

import numpy as np

from drone_link.frames import R_HW_from_yaw
from drone_link.messages import Estimate, GroundTruth, Message, Obstacle
from drone_link.vehicle.info import CameraGeometry


class RoomShape(Protocol):
    """The room as the map reads it: its corners ``min_m``, ``max_m`` in W [m]."""

    @property
    def min_m(self) -> Sequence[float]: ...
    @property
    def max_m(self) -> Sequence[float]: ...


class BoxShape(Protocol):
    """A box as the map reads it: its corners ``min_m``, ``max_m`` in W [m] (3,)."""

    @property
    def min_m(self) -> np.ndarray: ...
    @property
    def max_m(self) -> np.ndarray: ...


class ArenaShape(Protocol):
    """What the map reads of an arena (:class:`drone_link.sim.arena.Arena`, which the station
    loads through :mod:`station.training_sim`): the room and the boxes' corners in W [m]."""

    @property
    def room(self) -> RoomShape: ...
    @property
    def boxes(self) -> Sequence[BoxShape]: ...


class PoseSource(StrEnum):
    """Where the vehicle's pose on the map comes from."""

    NONE = "none"
    """Nothing received yet."""
    TRUTH = "truth"
    """The simulator's ground truth."""
    DEAD_RECKONED = "dead_reckoned"
    """Integrated from the onboard estimate: drifts."""


@dataclass(frozen=True)
class MapConfig:
    """Sizes of :class:`ArenaMap`.

    path_points  : points of the recent path kept (the ring's capacity).
    path_step_s  : one path point per this much drone time [s].
    max_dt_s     : longer gaps between estimates are not integrated (a stall, a restart) [s].
    """

    path_points: int = 1200
    path_step_s: float = 0.05
    max_dt_s: float = 0.5

    def __post_init__(self) -> None:
        if self.path_points < 2:
            raise ValueError(f"MapConfig.path_points must be >= 2, got {self.path_points}")
        if not (self.path_step_s > 0.0 and self.max_dt_s > 0.0):
            raise ValueError("MapConfig.path_step_s and max_dt_s must be positive")


class MapPose(NamedTuple):
    """Position of O_Q in W [m] and yaw ψ of H [rad] at drone time ``t`` [s] (a named tuple,
    cheaper to make than a frozen dataclass: one per ground-truth message); ``z_W`` the height
    (up, W is NWU) for the 3-D view (:mod:`station.window.arena_scene`)."""

    t: float
    x_W: float
    y_W: float
    yaw: float
    z_W: float = 0.0


def map_xy(p_W: np.ndarray) -> np.ndarray:
    """W points (…, ≥2) as map coordinates (…, 2): ``(east, north) = (−y_W, x_W)`` [m]."""
    p = np.asarray(p_W, dtype=float)
    return np.stack([-p[..., 1], p[..., 0]], axis=-1)


def h_to_w(yaw: float, v_H: np.ndarray) -> np.ndarray:
    """Vectors ``v_H`` (…, 3) given in H at yaw ψ [rad], in W (…, 3)."""
    return np.asarray(v_H, dtype=float) @ R_HW_from_yaw(yaw).T


def h_to_w_xy(yaw: float, v_H: np.ndarray) -> np.ndarray:
    """Horizontal part in W (…, 2) of vectors ``v_H`` (…, 3) given in H at yaw ψ [rad]."""
    return h_to_w(yaw, v_H)[..., :2]


def rectangle_outlines(rects: list[tuple[float, float, float, float]]) -> np.ndarray:
    """Closed outlines of W rectangles ``(x_min, y_min, x_max, y_max)`` in map coordinates,
    joined into one (5 n + n − 1, 2) polyline with NaN rows between them (one item to draw)."""
    rows: list[np.ndarray] = []
    for x0, y0, x1, y1 in rects:
        if rows:
            rows.append(np.full((1, 2), np.nan))
        corners_W = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
        rows.append(map_xy(corners_W))
    return np.concatenate(rows) if rows else np.empty((0, 2))


def arena_outlines(arena: ArenaShape) -> tuple[np.ndarray, np.ndarray]:
    """The room's walls and the boxes' footprints seen from above, as map polylines
    (see :func:`rectangle_outlines`)."""
    room = arena.room
    walls = rectangle_outlines([(room.min_m[0], room.min_m[1], room.max_m[0], room.max_m[1])])
    boxes = rectangle_outlines(
        [(b.min_m[0], b.min_m[1], b.max_m[0], b.max_m[1]) for b in arena.boxes]
    )
    return walls, boxes


def horizontal_fov_rad(geometry: CameraGeometry) -> float:
    """Horizontal field of view [rad] of a pinhole camera: ``2 atan(width / (2 fx))``."""
    k = geometry.intrinsics
    return 2.0 * math.atan(k.width / (2.0 * k.fx))


def fov_wedge(
    pose: MapPose, heading_rad: float, fov_rad: float, range_m: float, n_arc: int = 12
) -> np.ndarray:
    """The camera's field of view seen from above, as a closed map polyline (n_arc + 3, 2):
    from O_Q out to ``range_m`` [m] along the left edge, an arc, the right edge, back.

    ``heading_rad`` is α of eq. 9 (camera heading in Q, positive to the right, i.e. added to
    the NED yaw ψ); ``fov_rad`` the horizontal field of view.
    """
    angles = pose.yaw + heading_rad + np.linspace(-0.5 * fov_rad, 0.5 * fov_rad, n_arc + 1)
    tip_W = np.array([pose.x_W, pose.y_W])
    arc_W = tip_W + range_m * np.stack([np.cos(angles), -np.sin(angles)], axis=-1)
    return map_xy(np.vstack([tip_W, arc_W, tip_W]))


def vehicle_glyph(pose: MapPose, radius_m: float) -> np.ndarray:
    """A closed arrowhead (5, 2) in map coordinates at the vehicle, nose along its heading."""
    nose, back = radius_m, -0.6 * radius_m
    local_H = np.array(
        [[nose, 0.0, 0.0], [back, 0.7 * radius_m, 0.0], [-0.3 * radius_m, 0.0, 0.0],
         [back, -0.7 * radius_m, 0.0], [nose, 0.0, 0.0]]
    )  # fmt: skip
    return map_xy(np.array([pose.x_W, pose.y_W]) + h_to_w_xy(pose.yaw, local_H))


def arrow(start_xy: np.ndarray, end_xy: np.ndarray, head_frac: float = 0.25) -> np.ndarray:
    """A line with an open arrowhead from ``start_xy`` to ``end_xy`` (map coordinates), as a
    (6, 2) polyline: shaft, then a NaN row, then the head's two strokes."""
    d = np.asarray(end_xy, dtype=float) - np.asarray(start_xy, dtype=float)
    length = float(np.hypot(d[0], d[1]))
    if length == 0.0:
        return np.full((6, 2), np.nan)
    u = d / length
    n = np.array([-u[1], u[0]])
    h = head_frac * length
    base = end_xy - h * u
    return np.array(
        [start_xy, end_xy, [np.nan, np.nan], base + 0.5 * h * n, end_xy, base - 0.5 * h * n]
    )


class ArenaMap:
    """The newest pose, the recent path and the avoidance's points and arrow (see the module
    docstring). Fed message by message (:meth:`ingest`) by
    :class:`station.window.telemetry_model.TelemetryModel`; ``revision`` increases on every
    change."""

    def __init__(self, config: MapConfig | None = None) -> None:
        self.config = config or MapConfig()
        self.arena: ArenaShape | None = None
        self._path_W = np.full((self.config.path_points, 3), np.nan)
        self.revision = 0
        self.reset()

    def set_arena(self, arena: ArenaShape | None) -> None:
        """The arena the vehicle flies in (None: unknown, e.g. a real flight)."""
        self.arena = arena
        self.revision += 1

    def reset(self) -> None:
        """Forget the pose, the path and the obstacle (a new flight or a seek); the arena stays."""
        self.source = PoseSource.NONE
        self.pose: MapPose | None = None
        self.obstacle: Obstacle | None = None
        self._path_n = 0
        self._path_next = 0
        self._path_t = -math.inf
        self._dr_t = math.nan
        self.revision += 1

    # --- input -----------------------------------------------------------------------------
    def ingest(self, message: Message) -> None:
        """Use a ground truth, an estimate or an obstacle message; others are ignored."""
        if isinstance(message, GroundTruth):
            self._on_truth(message)
        elif isinstance(message, Estimate):
            if self.source is not PoseSource.TRUTH:
                self._dead_reckon(message)
        elif isinstance(message, Obstacle):
            self.obstacle = message
            self.revision += 1

    def _on_truth(self, m: GroundTruth) -> None:
        if self.source is PoseSource.DEAD_RECKONED:  # truth wins: drop the drifting path
            self._path_n = self._path_next = 0
            self._path_t = -math.inf
        self.source = PoseSource.TRUTH
        self._set_pose(MapPose(m.t, m.position[0], m.position[1], m.yaw, m.position[2]))

    def _dead_reckon(self, m: Estimate) -> None:
        previous = self.pose
        dt = m.t - self._dr_t
        self._dr_t = m.t
        if previous is None:
            self.source = PoseSource.DEAD_RECKONED
            self._set_pose(MapPose(m.t, 0.0, 0.0, 0.0))
            return
        if not (0.0 < dt <= self.config.max_dt_s):
            self._set_pose(previous._replace(t=m.t))
            return
        _, q, r = m.omega
        yaw_rate = (q * math.sin(m.roll) + r * math.cos(m.roll)) / math.cos(m.pitch)
        yaw = previous.yaw + yaw_rate * dt
        dx, dy, dz = h_to_w(previous.yaw + 0.5 * yaw_rate * dt, np.asarray(m.v)) * dt
        p = previous
        self._set_pose(MapPose(m.t, p.x_W + dx, p.y_W + dy, yaw, p.z_W + dz))

    def _set_pose(self, pose: MapPose) -> None:
        if self.pose is not None and pose.t < self.pose.t:  # the clock went back: a new flight
            source = self.source
            self.reset()
            self.source = source
        self.pose = pose
        if pose.t >= self._path_t + self.config.path_step_s:
            self._path_t = pose.t
            self._path_W[self._path_next] = (pose.x_W, pose.y_W, pose.z_W)
            self._path_next = (self._path_next + 1) % self.config.path_points
            self._path_n = min(self._path_n + 1, self.config.path_points)
        self.revision += 1

    # --- output ----------------------------------------------------------------------------
    def path_W(self) -> np.ndarray:
        """The recent path, oldest first: positions of O_Q in W (n, 3) [m]."""
        n, cap = self._path_n, self.config.path_points
        if n < cap:
            return self._path_W[:n]
        return np.roll(self._path_W, -self._path_next, axis=0)

    def path_xy(self) -> np.ndarray:
        """The recent path, oldest first, in map coordinates (n, 2)."""
        return map_xy(self.path_W())

    def obstacle_points_W(self) -> np.ndarray:
        """The avoidance's depth minima in W (n, 3) [m], at the newest pose."""
        if self.pose is None or self.obstacle is None or not self.obstacle.points:
            return np.empty((0, 3))
        p = self.pose
        return np.array([p.x_W, p.y_W, p.z_W]) + h_to_w(p.yaw, np.asarray(self.obstacle.points))

    def obstacle_points_xy(self) -> np.ndarray:
        """The avoidance's depth minima in map coordinates (n, 2), at the newest pose."""
        return map_xy(self.obstacle_points_W())

    def v_obs_arrow_xy(self, seconds: float = 1.0) -> np.ndarray:
        """The v_obs arrow (see :func:`arrow`) from the vehicle to where v_obs would carry it
        in ``seconds`` [s]; all NaN without a pose, an obstacle or a push."""
        if self.pose is None or self.obstacle is None:
            return np.full((6, 2), np.nan)
        p = self.pose
        start_W = np.array([p.x_W, p.y_W])
        end_W = start_W + seconds * h_to_w_xy(p.yaw, np.asarray(self.obstacle.v_obs))
        return arrow(map_xy(start_W), map_xy(end_W))
