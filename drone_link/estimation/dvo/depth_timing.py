"""Depth taken at another time than its colour image, moved to the colour image's camera pose.

An RGB-D camera without hardware synchronisation (Kinect v1 / Xtion, TUM freiburg1: depth
≈ 12–16 ms before colour) gives a depth map whose camera S sat elsewhere than the colour
camera D: at 0.36 m/s, 5 mm. The odometry back-projects colour pixels with that depth, so the
reference points are off by the motion in between. Given the motion ``T_SD`` (takes S
coordinates to D coordinates; the tracker predicts it from its constant-velocity estimate),
:func:`depth_in_image_camera` re-expresses the depth map in D, by a backward warp: for a
D pixel x with ray r = K⁻¹x, the point is guessed at the depth S read at x (the motion is
small), moved into S, projected there to pixel y, and the depth S reads at y (nearest pixel:
no mixing across depth edges) is moved back into D. The guess only chooses y: its error
moves y by (flow) × (relative depth error), sub-pixel except at depth edges, which the
tracker rejects anyway. Cost: one ``cv2.remap`` and a dozen array operations per level.
"""

from __future__ import annotations

import cv2
import numpy as np

from drone_link.intrinsics import PinholeIntrinsics


def pixel_rays(intrinsics: PinholeIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """``(x/z, y/z)`` (H, W) float32: the normalised ray of every pixel centre."""
    K = intrinsics
    u = (np.arange(K.width, dtype=np.float32) - np.float32(K.cx)) / np.float32(K.fx)
    v = (np.arange(K.height, dtype=np.float32) - np.float32(K.cy)) / np.float32(K.fy)
    return np.broadcast_to(u, (K.height, K.width)), np.broadcast_to(v[:, None], (K.height, K.width))


def depth_in_image_camera(
    depth_m: np.ndarray,
    intrinsics: PinholeIntrinsics,
    rays: tuple[np.ndarray, np.ndarray],
    T_SD: np.ndarray,
) -> np.ndarray:
    """Depth [m] (H, W) float32 of camera S seen from camera D (module docstring).

    ``depth_m``: depth of S (0 = no reading) at the resolution of ``intrinsics``; ``rays``:
    :func:`pixel_rays` of the same intrinsics; ``T_SD`` (4×4) takes S coordinates to D
    coordinates. 0 where S has no reading for the point or it falls outside S's image.
    """
    K = intrinsics
    R = T_SD[:3, :3].astype(np.float32)
    t = T_SD[:3, 3].astype(np.float32)
    rx, ry = rays
    z = depth_m
    # guess P_D = z r, then P_S = R_SDᵀ (P_D − t) with R_SD = R
    dx = rx * z - t[0]
    dy = ry * z - t[1]
    dz = z - t[2]
    xs = R[0, 0] * dx + R[1, 0] * dy + R[2, 0] * dz
    ys = R[0, 1] * dx + R[1, 1] * dy + R[2, 1] * dz
    zs = R[0, 2] * dx + R[1, 2] * dy + R[2, 2] * dz
    front = zs > np.float32(1e-3)
    izs = np.float32(1.0) / np.where(front, zs, np.float32(1.0))
    ax = xs * izs
    ay = ys * izs
    u = ax * np.float32(K.fx) + np.float32(K.cx)
    v = ay * np.float32(K.fy) + np.float32(K.cy)
    z_s = cv2.remap(depth_m, u, v, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    # the point S reads at y = (u, v), in D: z_D = R[2] · (z_s (ax, ay, 1)) + t_z
    z_d = z_s * (R[2, 0] * ax + R[2, 1] * ay + R[2, 2]) + t[2]
    ok = front & (z > 0.0) & (z_s > 0.0) & (z_d > 0.0)
    return np.where(ok, z_d, np.float32(0.0)).astype(np.float32, copy=False)
