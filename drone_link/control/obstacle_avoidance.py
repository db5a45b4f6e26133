"""Obstacle avoidance of paper §3.1: repulsive velocity from the local minima of the depth image.

Input is only what the vehicle has on board: the depth image (uint16 mm), the camera intrinsics
and extrinsics (``R_CQ``, ``p_QC_Q``) and the roll/pitch estimate (to rotate into H). Per frame:

1. every ``stride_px``-th pixel is back-projected and its range ``r = |p_Q|`` from the body origin
   O_Q computed (``p_Q = R_CQ z K⁻¹(u, v, 1) + p_QC_Q``); 0 = no reading;
2. the image is cut into tiles of ``tile_px``; each tile's nearest pixel is a candidate, kept if
   no tile within ``nms_tiles`` × ``nms_tiles`` around it is nearer (non-minimum suppression);
   these are the local minima of the paper;
3. the minima are rotated into H (``p_H = R_QH p_Q``, ``R_QH = R_y(θ̂) R_x(φ̂)``) and stored in a
   short memory, one per direction bin (azimuth × elevation of ``bin_deg``): a fresh minimum
   replaces the bin's point, a bin not refreshed for ``memory_s`` is emptied, and so is a bin
   whose point the current frame sees (it projects onto a valid reading, within ``stride_px``,
   of the image the minima are taken from): the frame's own minima stand for that direction.
   Two points less than ``bin_deg`` apart in direction, fresh or remembered, are one minimum
   and the nearer is kept (the non-minimum suppression of step 2 carried across bin edges and
   past the image's border). The memory keeps an obstacle that has come closer than the
   sensor's 0.8 m minimum range (it then vanishes from the image just when it matters most) or
   has left the field of view, and it counts a surface once when its minimum moves across a
   bin edge;
4. each stored point at clearance ρ = |p_H| − ``body_radius_m`` < ρ₀ adds Khatib's repulsive
   velocity ``η (1/ρ − 1/ρ₀) / ρ²`` along ``−p_H / |p_H|`` (away from the point); the sum, its
   vertical part scaled by ``vertical_gain``, is saturated to ``v_max`` and is v_obs. The
   tracker then follows v_des = v*_des + v_obs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from drone_link.frames import R_QH_from_roll_pitch, rot_z
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import Obstacle


@dataclass(frozen=True)
class AvoidanceParams:
    """Parameters of the obstacle avoidance (defaults tuned in docs/obstacle_avoidance.md).

    ``eta`` Khatib gain [m⁴/s]; ``influence_m`` ρ₀, the clearance [m] beyond which a point has
    no effect; ``body_radius_m`` radius of the vehicle incl. propellers [m];
    ``min_clearance_m`` floor of ρ against the singularity [m]; ``v_max`` saturation of |v_obs|
    [m/s]; ``stride_px`` pixel subsampling; ``tile_px`` tile side [subsampled px];
    ``nms_tiles`` odd side of the suppression window [tiles]; ``memory_s`` how long a
    direction bin keeps its last point [s]; ``bin_deg`` side of a direction bin [deg];
    ``vertical_gain`` scales the z component of v_obs (the camera sees only below the horizon,
    so the face of an obstacle ahead would otherwise push the vehicle up into the unseen
    ceiling; see docs/obstacle_avoidance.md); ``floor_margin_m``: with a floor depth given to
    :meth:`ObstacleAvoidance.update`, pixels less than this above the floor are ignored [m].
    """

    eta: float = 0.5
    influence_m: float = 1.0
    body_radius_m: float = 0.3
    min_clearance_m: float = 0.05
    v_max: float = 3.0
    stride_px: int = 2
    tile_px: int = 16
    nms_tiles: int = 3
    memory_s: float = 0.5
    bin_deg: float = 15.0
    vertical_gain: float = 0.2
    floor_margin_m: float = 0.15


def khatib_velocity(points_H: np.ndarray, params: AvoidanceParams) -> np.ndarray:
    """Saturated sum of the repulsive velocities [m/s] in H of ``points_H`` (N, 3) [m],
    positions of obstacle points relative to O_Q."""
    if len(points_H) == 0:
        return np.zeros(3)
    r = np.linalg.norm(points_H, axis=1)
    rho = np.maximum(r - params.body_radius_m, params.min_clearance_m)
    magnitude = params.eta * np.maximum(1.0 / rho - 1.0 / params.influence_m, 0.0) / rho**2
    v = -(magnitude / np.maximum(r, 1e-9)) @ points_H
    v[2] *= params.vertical_gain
    speed = float(np.linalg.norm(v))
    if speed > params.v_max:
        v *= params.v_max / speed
    return v


class ObstacleAvoidance:
    """Stateful avoidance module: call :meth:`update` with every depth frame."""

    def __init__(
        self,
        intrinsics: PinholeIntrinsics,
        R_CQ: np.ndarray,
        p_QC_Q: np.ndarray,
        params: AvoidanceParams | None = None,
    ) -> None:
        self.params = params or AvoidanceParams()
        p = self.params
        if p.stride_px < 1 or p.tile_px < 1 or p.nms_tiles < 1 or p.nms_tiles % 2 == 0:
            raise ValueError("stride_px, tile_px >= 1 and an odd nms_tiles >= 1 are required")
        self.intrinsics = intrinsics
        self.R_CQ = np.asarray(R_CQ, dtype=float)
        self.p_QC_Q = np.asarray(p_QC_Q, dtype=float)
        block = p.stride_px * p.tile_px
        self._rows = (intrinsics.height // block) * p.tile_px
        self._cols = (intrinsics.width // block) * p.tile_px
        if self._rows == 0 or self._cols == 0:
            raise ValueError("the image is smaller than one tile")
        v, u = np.mgrid[0 : self._rows, 0 : self._cols].astype(np.float64) * p.stride_px
        rays = np.stack(
            [
                (u - intrinsics.cx) / intrinsics.fx,
                (v - intrinsics.cy) / intrinsics.fy,
                np.ones_like(u),
            ]
        )
        self._rays_C = rays.reshape(3, -1)
        self._rays_Q = (self.R_CQ @ self._rays_C).reshape(3, self._rows, self._cols)
        # |p_Q|² = z² |ray|² + 2 z ray·(R_CQᵀ p_QC_Q) + |p_QC_Q|² for p_C = z · ray.
        c_C = self.R_CQ.T @ self.p_QC_Q
        self._a = (rays**2).sum(0).astype(np.float32)
        self._b = (2.0 * np.tensordot(c_C, rays, axes=1)).astype(np.float32)
        self._k = np.float32(self.p_QC_Q @ self.p_QC_Q)
        self._n_az = math.ceil(360.0 / p.bin_deg)
        self._n_el = math.ceil(180.0 / p.bin_deg)
        self._kernel = np.ones((p.nms_tiles, p.nms_tiles), np.uint8)
        self.reset()

    def reset(self) -> None:
        """Forget every remembered point."""
        self._bin_points = np.zeros((self._n_az * self._n_el, 3))
        self._bin_time = np.full(self._n_az * self._n_el, -np.inf)
        self._t_last: float | None = None

    def depth_minima_Q(
        self,
        depth_mm: np.ndarray,
        R_QH: np.ndarray | None = None,
        floor_depth_m: float | None = None,
    ) -> np.ndarray:
        """Local range minima of the depth image as points (N, 3) in Q relative to O_Q [m].

        With ``floor_depth_m`` (how far the floor lies below O_Q [m], e.g. from the barometer)
        and the attitude ``R_QH``, pixels within ``floor_margin_m`` of the floor are ignored
        before the minima are taken: the camera looks down and always sees the floor, which
        the vehicle lands on and must not be pushed away from.
        """
        p = self.params
        if depth_mm.shape != (self.intrinsics.height, self.intrinsics.width):
            raise ValueError(f"depth image {depth_mm.shape} does not match the intrinsics")
        s, tile = p.stride_px, p.tile_px
        z = depth_mm[: self._rows * s : s, : self._cols * s : s].astype(np.float32)
        z *= np.float32(0.001)
        r2 = (self._a * z + self._b) * z + self._k
        r2[z == 0.0] = np.inf
        if floor_depth_m is not None and R_QH is not None:
            r3 = np.asarray(R_QH, dtype=np.float64)[2]
            down_H = z * np.tensordot(r3, self._rays_Q, axes=1).astype(np.float32)
            down_H += np.float32(r3 @ self.p_QC_Q)
            r2[down_H > floor_depth_m - p.floor_margin_m] = np.inf
        ty, tx = self._rows // tile, self._cols // tile
        tiles = r2.reshape(ty, tile, tx, tile).transpose(0, 2, 1, 3).reshape(ty, tx, tile * tile)
        arg = tiles.argmin(axis=2)
        tile_min = np.take_along_axis(tiles, arg[..., None], axis=2)[..., 0]
        neighbourhood = cv2.erode(
            tile_min, self._kernel, borderType=cv2.BORDER_CONSTANT, borderValue=np.inf
        )
        reach2 = (p.body_radius_m + p.influence_m) ** 2
        keep = np.isfinite(tile_min) & (tile_min <= neighbourhood) & (tile_min < reach2)
        iy, ix = np.nonzero(keep)
        a = arg[iy, ix]
        row = iy * tile + a // tile
        col = ix * tile + a % tile
        flat = row * self._cols + col
        p_C = self._rays_C[:, flat] * z[row, col].astype(np.float64)
        return (self.R_CQ @ p_C).T + self.p_QC_Q

    def update(
        self,
        t: float,
        depth_mm: np.ndarray,
        roll: float,
        pitch: float,
        v_H: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
        yaw_rate: float = 0.0,
        floor_depth_m: float | None = None,
    ) -> Obstacle:
        """Process the depth frame taken at ``t`` [s] with the roll/pitch estimate [rad].

        ``floor_depth_m``: depth of the floor below O_Q [m] (see :meth:`depth_minima_Q`);
        ``None`` treats the floor as an obstacle like any other surface.

        ``v_H`` [m/s] (the estimator's velocity of Q in H, clipped to ``v_max``) and
        ``yaw_rate`` [rad/s] (gyro) dead-reckon the remembered points since the previous frame;
        zero holds them still.
        Returns v_obs in H [m/s] and the remembered points in H relative to O_Q [m].
        """
        dt = t - self._t_last if self._t_last is not None else 0.0
        self._t_last = t
        if dt > 0.0:
            # A static point seen from H moves by −v_H dt and turns by −yaw_rate dt about z_H;
            # v_H is clipped to v_max so one wild estimate cannot fling the memory away.
            v = np.asarray(v_H, dtype=float)
            speed = float(np.linalg.norm(v))
            if speed > self.params.v_max:
                v = v * (self.params.v_max / speed)
            self._bin_points -= dt * v
            self._bin_points @= rot_z(-yaw_rate * dt).T
        R_QH = R_QH_from_roll_pitch(roll, pitch)
        points_H = self.depth_minima_Q(depth_mm, R_QH, floor_depth_m) @ R_QH.T
        remembered = np.flatnonzero(self._bin_time >= t - self.params.memory_s)
        seen = self._seen_now(self._bin_points[remembered], depth_mm, R_QH)
        self._bin_time[remembered[seen]] = -np.inf
        if len(points_H):
            bins = self._bin_index(points_H)
            order = np.argsort(-np.linalg.norm(points_H, axis=1))
            # Fancy assignment keeps the last write per bin: the nearest point, sorted last.
            self._bin_points[bins[order]] = points_H[order]
            self._bin_time[bins] = t
        self._suppress_neighbours(t)
        active = self._bin_time >= t - self.params.memory_s
        kept = self._bin_points[active]
        vx, vy, vz = khatib_velocity(kept, self.params)
        return Obstacle(
            t=t,
            v_obs=(float(vx), float(vy), float(vz)),
            points=tuple((float(x), float(y), float(z)) for x, y, z in kept),
        )

    def _suppress_neighbours(self, t: float) -> None:
        """Of two points held at ``t`` less than ``bin_deg`` apart in direction, empty the bin of
        the farther (nearest first, greedy)."""
        held = np.flatnonzero(self._bin_time >= t - self.params.memory_s)
        if len(held) < 2:
            return
        p = self._bin_points[held]
        r = np.linalg.norm(p, axis=1)
        order = np.argsort(r)
        unit = p[order] / r[order, None]
        close = unit @ unit.T > math.cos(math.radians(self.params.bin_deg))
        kept = np.ones(len(order), dtype=bool)
        for i in range(len(order)):
            if kept[i]:
                kept[i + 1 :] &= ~close[i, i + 1 :]
        self._bin_time[held[order[~kept]]] = -np.inf

    def _seen_now(self, points_H: np.ndarray, depth_mm: np.ndarray, R_QH: np.ndarray) -> np.ndarray:
        """Which of ``points_H`` (N, 3) [m, in H relative to O_Q] the frame covers: they project
        into the detector's (cropped) image with a depth reading within ``stride_px`` of their
        pixel (one dropout does not hide a surface)."""
        p_C = (points_H @ R_QH - self.p_QC_Q) @ self.R_CQ
        z = p_C[:, 2]
        k, s = self.intrinsics, self.params.stride_px
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.rint(k.fx * p_C[:, 0] / z + k.cx)
            v = np.rint(k.fy * p_C[:, 1] / z + k.cy)
        w, h = self._cols * s, self._rows * s
        inside = (z > 1e-6) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        seen = np.zeros(len(points_H), dtype=bool)
        step = np.array([-s, 0, s])
        rows = np.clip(v[inside, None, None].astype(int) + step[None, :, None], 0, h - 1)
        cols = np.clip(u[inside, None, None].astype(int) + step[None, None, :], 0, w - 1)
        seen[inside] = (depth_mm[rows, cols] > 0).any(axis=(1, 2))
        return seen

    def _bin_index(self, points_H: np.ndarray) -> np.ndarray:
        width = math.radians(self.params.bin_deg)
        azimuth = np.arctan2(points_H[:, 1], points_H[:, 0]) + math.pi
        elevation = np.arctan2(-points_H[:, 2], np.hypot(points_H[:, 0], points_H[:, 1]))
        ia = np.minimum((azimuth / width).astype(int), self._n_az - 1)
        ie = np.minimum(((elevation + 0.5 * math.pi) / width).astype(int), self._n_el - 1)
        return ia * self._n_el + ie
