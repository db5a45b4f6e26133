"""Reference-side precomputation of the inverse-compositional Gauss–Newton (Kerl et al. 2013).

For one pyramid level of the reference frame this selects the pixels that carry information
(valid depth, intensity gradient above a threshold, not on a depth discontinuity where colour
and depth disagree), back-projects them to 3-D points ``P_R`` in the reference camera frame
and builds their constant Jacobians: the photometric Jacobian
``J = ∇I_R · ∂π/∂P · [I | −[P]×]`` (rows (N, 6), twist order ``(v, ω)``), extended by the two
columns ``(I_R, 1)`` of an affine brightness model ``I_K ≈ (1 + a) I_R + b``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from drone_link.estimation.dvo.pyramid import central_gradients
from drone_link.intrinsics import PinholeIntrinsics


@dataclass(frozen=True)
class SelectionParams:
    """Pixel selection of one reference level.

    ``min_gradient``: minimum |∇I| [intensity in 0..1 per px]; ``max_pixels``: keep at most
    this many, the strongest gradients first; ``depth_min_m``/``depth_max_m``: valid depth
    range [m]; ``max_depth_step``: reject pixels whose neighbourhood spans a relative depth
    change larger than this (depth edges, where depth is unregistered or mixed);
    ``depth_edge_margin_rad``: half-width of that neighbourhood as an angle [rad], so that it
    covers the same part of the scene at every pyramid level and input resolution: a square
    of half-width ``max(1, round(margin · f))`` px at a level of focal length ``f`` [px]. The
    default 0.007 rad is 4 px at 640×480 (f ≈ 570), 2 px at 320×240, 1 px below: depth edges
    of a structured-light sensor are misplaced by a few pixels at 640×480 (freiburg1 depth is
    not even registered to colour), whatever level the tracker works on.
    """

    min_gradient: float = 0.01
    max_pixels: int = 6000
    depth_min_m: float = 0.3
    depth_max_m: float = 6.0
    max_depth_step: float = 0.05
    depth_edge_margin_rad: float = 0.007


@dataclass(frozen=True)
class ReferenceLevel:
    """Constant data of one reference level: ``P_R`` (N, 3) float32 points [m] in the
    reference camera frame, ``I_R`` (N,) their intensities, ``J`` (N, 8) float32 Jacobian
    columns ``(v, ω, a, b)`` of the residual sign convention ``r = I_K(w(x)) − I_R(x)``.
    """

    intrinsics: PinholeIntrinsics
    P_R: np.ndarray
    I_R: np.ndarray
    J: np.ndarray

    @property
    def count(self) -> int:
        return int(self.I_R.size)


def edge_radius_px(params: SelectionParams, intrinsics: PinholeIntrinsics) -> int:
    """Half-width [px, ≥ 1] of the depth-edge window of a level with these intrinsics."""
    focal = 0.5 * (intrinsics.fx + intrinsics.fy)
    return max(1, round(params.depth_edge_margin_rad * focal))


def select_pixels(
    gray: np.ndarray, depth_m: np.ndarray, params: SelectionParams, radius_px: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(flat indices, gx, gy)`` of the selected pixels of one level."""
    gx, gy = central_gradients(gray)
    mag2 = gx * gx + gy * gy
    valid = (depth_m > params.depth_min_m) & (depth_m < params.depth_max_m)
    valid &= mag2 > np.float32(params.min_gradient**2)
    kernel = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    far = np.where(depth_m > 0.0, depth_m, np.float32(0.0))
    near = np.where(depth_m > 0.0, depth_m, np.float32(1e6))
    d_max = cv2.dilate(far, kernel)
    d_min = cv2.erode(near, kernel)
    valid &= d_max - d_min < np.float32(params.max_depth_step) * depth_m
    valid[0, :] = valid[-1, :] = False
    valid[:, 0] = valid[:, -1] = False
    idx = np.flatnonzero(valid)
    if idx.size > params.max_pixels:
        keep = np.argpartition(mag2.ravel()[idx], idx.size - params.max_pixels)
        idx = np.sort(idx[keep[idx.size - params.max_pixels :]])
    return idx, gx.ravel()[idx], gy.ravel()[idx]


def prepare_level(
    gray: np.ndarray, depth_m: np.ndarray, intrinsics: PinholeIntrinsics, params: SelectionParams
) -> ReferenceLevel:
    """Select pixels and build points and Jacobians of one reference level."""
    idx, gx, gy = select_pixels(gray, depth_m, params, edge_radius_px(params, intrinsics))
    w = gray.shape[1]
    u = (idx % w).astype(np.float32)
    v = (idx // w).astype(np.float32)
    z = depth_m.ravel()[idx]
    x = (u - np.float32(intrinsics.cx)) * np.float32(1.0 / intrinsics.fx) * z
    y = (v - np.float32(intrinsics.cy)) * np.float32(1.0 / intrinsics.fy) * z
    P_R = np.stack([x, y, z], axis=1)
    I_R = gray.ravel()[idx]
    fgx = gx * np.float32(intrinsics.fx)
    fgy = gy * np.float32(intrinsics.fy)
    iz = np.float32(1.0) / z
    xz = x * iz
    yz = y * iz
    J = np.empty((idx.size, 8), np.float32)
    J[:, 0] = fgx * iz
    J[:, 1] = fgy * iz
    J[:, 2] = -(fgx * xz + fgy * yz) * iz
    J[:, 3] = -fgx * xz * yz - fgy * (1.0 + yz * yz)
    J[:, 4] = fgx * (1.0 + xz * xz) + fgy * xz * yz
    J[:, 5] = -fgx * yz + fgy * xz
    J[:, 6] = I_R
    J[:, 7] = 1.0
    return ReferenceLevel(intrinsics=intrinsics, P_R=P_R, I_R=I_R, J=J)
