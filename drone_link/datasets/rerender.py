"""Re-render a real RGB-D frame from another camera pose (synthetic sequences with known motion).

Every valid pixel of the source frame S is back-projected with its depth, moved into the
destination camera D by ``T_SD`` (takes S coordinates to D coordinates) and splatted onto the
nearest destination pixel; a z-buffer keeps the nearest surface. Destination pixels that no
source pixel reaches (disocclusions, the image border, cracks when the camera moves closer)
are holes: depth 0, intensity 0. That is intended: real depth has holes too. Only cracks, holes
with at least ``crack_neighbours`` of their 8 neighbours filled (the gaps nearest-pixel
splatting leaves when a surface is magnified), are filled with the mean of those neighbours.
"""

from __future__ import annotations

import cv2
import numpy as np

from drone_link.frames import so3_exp
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import make_T


def rerender(
    gray: np.ndarray,
    depth_m: np.ndarray,
    intrinsics: PinholeIntrinsics,
    T_SD: np.ndarray,
    crack_neighbours: int = 5,
) -> tuple[np.ndarray, np.ndarray]:
    """``(gray_D, depth_D)`` float32 (H, W) of the source frame seen from pose D.

    ``gray`` (H, W) and ``depth_m`` (H, W) [m, 0 = invalid] are the source frame S.
    """
    h, w = depth_m.shape
    v_s, u_s = np.nonzero(depth_m > 0.0)
    z_s = depth_m[v_s, u_s].astype(float)
    P_S = np.stack(
        [
            (u_s - intrinsics.cx) / intrinsics.fx * z_s,
            (v_s - intrinsics.cy) / intrinsics.fy * z_s,
            z_s,
        ],
        axis=1,
    )
    P_D = P_S @ T_SD[:3, :3].T + T_SD[:3, 3]
    z_d = P_D[:, 2]
    front = z_d > 1e-3
    u_d = np.rint(intrinsics.fx * P_D[:, 0] / np.where(front, z_d, 1.0) + intrinsics.cx)
    v_d = np.rint(intrinsics.fy * P_D[:, 1] / np.where(front, z_d, 1.0) + intrinsics.cy)
    inside = front & (u_d >= 0) & (u_d < w) & (v_d >= 0) & (v_d < h)
    target = (v_d[inside] * w + u_d[inside]).astype(np.int64)
    z_in = z_d[inside]
    values = gray[v_s[inside], u_s[inside]]
    order = np.lexsort((z_in, target))
    target, z_in, values = target[order], z_in[order], values[order]
    first = np.ones(target.size, bool)
    first[1:] = target[1:] != target[:-1]
    gray_d = np.zeros(h * w, np.float32)
    depth_d = np.zeros(h * w, np.float32)
    gray_d[target[first]] = values[first]
    depth_d[target[first]] = z_in[first]
    return _fill_cracks(gray_d.reshape(h, w), depth_d.reshape(h, w), crack_neighbours)


def _fill_cracks(
    gray: np.ndarray, depth: np.ndarray, min_neighbours: int
) -> tuple[np.ndarray, np.ndarray]:
    valid = (depth > 0.0).astype(np.float32)
    kernel = np.ones((3, 3), np.float32)
    kernel[1, 1] = 0.0
    count = cv2.filter2D(valid, -1, kernel, borderType=cv2.BORDER_CONSTANT)
    crack = (valid == 0.0) & (count >= min_neighbours - 0.5)
    safe = np.maximum(count, 1.0)
    gray_sum = cv2.filter2D(gray * valid, -1, kernel, borderType=cv2.BORDER_CONSTANT)
    depth_sum = cv2.filter2D(depth, -1, kernel, borderType=cv2.BORDER_CONSTANT)
    gray = np.where(crack, gray_sum / safe, gray).astype(np.float32)
    depth = np.where(crack, depth_sum / safe, depth).astype(np.float32)
    return gray, depth


def orbit_poses(
    n: int,
    rate_hz: float = 30.0,
    period_s: float = 1.5,
    amplitude_m: float = 0.03,
    amplitude_rad: float = 0.04,
) -> np.ndarray:
    """Poses ``T_CkC0`` (n, 4, 4) of a camera wobbling around its start C_0.

    A smooth closed loop of period ``period_s``: translation up to ``amplitude_m`` [m] and
    rotation up to ``amplitude_rad`` [rad] about every axis, sampled at ``rate_hz``; frame 0
    is the identity. Re-rendered with :func:`rerender` (``T_SD = T_CkC0⁻¹``) it gives a real
    frame moving along a known trajectory.
    """
    s = 2.0 * np.pi * np.arange(n) / rate_hz / period_s
    a, b = amplitude_m, amplitude_rad
    p_phi = np.stack(
        [
            a * np.sin(s),
            a / 3.0 * (1.0 - np.cos(s)),
            a * (2.0 / 3.0) * np.sin(0.5 * s),
            b * 0.5 * np.sin(s),
            b * np.sin(0.7 * s),
            b * 0.25 * np.sin(s),
        ],
        axis=1,
    )
    return np.array([make_T(so3_exp(x[3:]), x[:3]) for x in p_phi])
