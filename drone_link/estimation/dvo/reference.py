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
import numba
import numpy as np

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
    """``(flat indices, gx, gy)`` of the selected pixels of one level (float32 ``gray`` and
    ``depth_m``, (H, W)): valid depth in range, squared gradient ``gx² + gy²`` (central
    differences [intensity / px]) above ``min_gradient²``, the depth spread of the
    ``(2 radius_px + 1)²`` window around the pixel (clipped to the image, pixels without a
    reading left out) below ``max_depth_step`` × its depth, not on the image border; when
    more than ``max_pixels`` qualify, the largest gradients, ties at the threshold in index
    order. Indices ascending. Compiled (:func:`_window_inputs`, :func:`_select_kernel`) but
    for the window's extremes (``cv2.dilate`` / ``cv2.erode``)."""
    gray = np.ascontiguousarray(gray, np.float32)
    depth = np.ascontiguousarray(depth_m, np.float32)
    d_min, d_max = np.float32(params.depth_min_m), np.float32(params.depth_max_m)
    far = np.empty_like(depth)
    near = np.empty_like(depth)
    if not _window_inputs(depth, d_min, d_max, far, near):
        return np.empty(0, np.int64), np.empty(0, np.float32), np.empty(0, np.float32)
    kernel = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    return _select_kernel(
        gray,
        depth,
        cv2.dilate(far, kernel),
        cv2.erode(near, kernel),
        d_min,
        d_max,
        np.float32(params.min_gradient**2),
        np.float32(params.max_depth_step),
        int(params.max_pixels),
    )


@numba.njit(cache=True)
def _window_inputs(
    depth: np.ndarray,
    depth_min: np.float32,
    depth_max: np.float32,
    far: np.ndarray,
    near: np.ndarray,
) -> bool:
    """Fill ``far`` (the reading, 0 where none) and ``near`` (the reading, 1e6 where none);
    whether any reading lies in ``(depth_min, depth_max)``."""
    zero = np.float32(0.0)
    big = np.float32(1e6)
    any_in_range = False
    for i in range(depth.shape[0]):
        for j in range(depth.shape[1]):
            z = depth[i, j]
            far[i, j] = z if z > zero else zero
            near[i, j] = z if z > zero else big
            any_in_range |= z > depth_min and z < depth_max
    return any_in_range


@numba.njit(cache=True)
def _select_kernel(
    gray: np.ndarray,
    depth: np.ndarray,
    window_max: np.ndarray,
    window_min: np.ndarray,
    depth_min: np.float32,
    depth_max: np.float32,
    min_grad2: np.float32,
    max_step: np.float32,
    max_pixels: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    h, w = gray.shape
    half = np.float32(0.5)
    n_all = h * w
    idx = np.empty(n_all, np.int64)
    gxs = np.empty(n_all, np.float32)
    gys = np.empty(n_all, np.float32)
    mag = np.empty(n_all, np.float32)
    count = 0
    for i in range(1, h - 1):
        for j in range(1, w - 1):
            z = depth[i, j]
            if not (z > depth_min and z < depth_max):
                continue
            gx = (gray[i, j + 1] - gray[i, j - 1]) * half
            gy = (gray[i + 1, j] - gray[i - 1, j]) * half
            m2 = gx * gx + gy * gy
            if not (m2 > min_grad2 and window_max[i, j] - window_min[i, j] < max_step * z):
                continue
            idx[count] = i * w + j
            gxs[count] = gx
            gys[count] = gy
            mag[count] = m2
            count += 1
    if count <= max_pixels:
        return idx[:count].copy(), gxs[:count].copy(), gys[:count].copy()
    threshold = _kth_largest(mag[:count], max_pixels)
    above = 0
    for k in range(count):
        if mag[k] > threshold:
            above += 1
    ties = max_pixels - above
    out = 0
    for k in range(count):
        keep = mag[k] > threshold
        if not keep and mag[k] == threshold and ties > 0:
            keep = True
            ties -= 1
        if keep:
            idx[out] = idx[k]
            gxs[out] = gxs[k]
            gys[out] = gys[k]
            out += 1
    return idx[:out].copy(), gxs[:out].copy(), gys[:out].copy()


@numba.njit(cache=True)
def _kth_largest(values: np.ndarray, k: int) -> np.float32:
    """The ``k``-th largest (1-based) of the non-negative float32 ``values``: radix
    selection on their bit patterns (ordered as the numbers for non-negative floats), 11,
    11 and 10 bits at a time."""
    bits = values.view(np.uint32)
    prefix = np.uint32(0)
    mask = np.uint32(0)
    for shift, width in ((21, 11), (10, 11), (0, 10)):
        top = (1 << width) - 1
        hist = np.zeros(top + 1, np.int64)
        for b in bits:
            if b & mask == prefix:
                hist[(b >> shift) & top] += 1
        seen = 0
        chosen = top
        while seen + hist[chosen] < k:
            seen += hist[chosen]
            chosen -= 1
        k -= seen
        prefix |= np.uint32(chosen) << shift
        mask |= np.uint32(top) << shift
    return np.array([prefix], np.uint32).view(np.float32)[0]


def prepare_level(
    gray: np.ndarray, depth_m: np.ndarray, intrinsics: PinholeIntrinsics, params: SelectionParams
) -> ReferenceLevel:
    """Select pixels and build points and Jacobians of one reference level (float32, as the
    module docstring; compiled: :func:`_points_and_jacobians`)."""
    idx, gx, gy = select_pixels(gray, depth_m, params, edge_radius_px(params, intrinsics))
    K = intrinsics
    P_R, I_R, J = _points_and_jacobians(
        np.ascontiguousarray(gray, np.float32),
        np.ascontiguousarray(depth_m, np.float32),
        idx,
        gx,
        gy,
        np.float32(K.cx),
        np.float32(K.cy),
        np.float32(1.0 / K.fx),
        np.float32(1.0 / K.fy),
        np.float32(K.fx),
        np.float32(K.fy),
    )
    return ReferenceLevel(intrinsics=intrinsics, P_R=P_R, I_R=I_R, J=J)


@numba.njit(cache=True)
def _points_and_jacobians(
    gray: np.ndarray,
    depth: np.ndarray,
    idx: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    cx: np.float32,
    cy: np.float32,
    inv_fx: np.float32,
    inv_fy: np.float32,
    fx: np.float32,
    fy: np.float32,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = gray.shape[1]
    n = idx.shape[0]
    one = np.float32(1.0)
    P_R = np.empty((n, 3), np.float32)
    I_R = np.empty(n, np.float32)
    J = np.empty((n, 8), np.float32)
    for k in range(n):
        row, col = idx[k] // w, idx[k] % w
        u = np.float32(col)
        v = np.float32(row)
        z = depth[row, col]
        x = (u - cx) * inv_fx * z
        y = (v - cy) * inv_fy * z
        P_R[k, 0], P_R[k, 1], P_R[k, 2] = x, y, z
        I_R[k] = gray[row, col]
        fgx = gx[k] * fx
        fgy = gy[k] * fy
        iz = one / z
        xz = x * iz
        yz = y * iz
        J[k, 0] = fgx * iz
        J[k, 1] = fgy * iz
        J[k, 2] = -(fgx * xz + fgy * yz) * iz
        J[k, 3] = -fgx * xz * yz - fgy * (one + yz * yz)
        J[k, 4] = fgx * (one + xz * xz) + fgy * xz * yz
        J[k, 5] = -fgx * yz + fgy * xz
        J[k, 6] = I_R[k]
        J[k, 7] = one
    return P_R, I_R, J
