"""Preparing real RGB-D sequences for the odometry benchmark (``scripts/bench_vo.py``, tests).

Two steps, applied identically to every method compared:

* :func:`undistort_rgbd` removes the lens distortion of a camera that the pinhole trackers
  ignore (TUM freiburg1: k1 = 0.26, about 10 px at the image corners). Depth is registered to
  the *distorted* colour image, so it is resampled with the same map, nearest neighbour (no
  mixing across depth edges) and "no reading" outside the image; the colour border is
  replicated so that it makes no edges.
* :func:`poses_at` gives the ground truth at the image timestamps (rotation by slerp,
  position linearly, between the two bracketing samples), instead of the nearest 100 Hz
  sample, which is up to 5 ms off (≈ 2 mm at fr1_xyz's 0.36 m/s).

Poses are 4×4 camera-to-world transforms ``T_CW`` (:mod:`drone_link.se3` naming).
"""

from __future__ import annotations

import cv2
import numpy as np

from drone_link.frames import so3_exp, so3_log
from drone_link.intrinsics import PinholeIntrinsics

FR1_DISTORTION = (0.2624, -0.9531, -0.0054, 0.0026, 1.1633)
"""freiburg1 colour camera distortion ``(k1, k2, p1, p2, k3)`` (OpenCV order), from the TUM
RGB-D benchmark's calibration page, with ``TUM_INTRINSICS["fr1"]``."""


class RgbdUndistorter:
    """Undistort (gray, depth) pairs of a camera with intrinsics ``intrinsics`` and OpenCV
    distortion coefficients ``distortion``; the output follows ``intrinsics`` (pinhole)."""

    def __init__(self, intrinsics: PinholeIntrinsics, distortion: tuple[float, ...]) -> None:
        K = intrinsics.K()
        size = (intrinsics.width, intrinsics.height)
        self._maps = cv2.initUndistortRectifyMap(
            K, np.asarray(distortion, float), None, K, size, cv2.CV_32FC1
        )

    def __call__(self, gray: np.ndarray, depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(gray, depth_m)`` undistorted; depth 0 (no reading) outside the source image."""
        g = cv2.remap(gray, *self._maps, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        d = cv2.remap(depth_m, *self._maps, cv2.INTER_NEAREST, borderValue=0.0)
        return g, d


def undistort_rgbd(
    frames: list[tuple[np.ndarray, np.ndarray]],
    intrinsics: PinholeIntrinsics,
    distortion: tuple[float, ...],
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every (gray, depth [m]) pair of ``frames`` through :class:`RgbdUndistorter`."""
    undistort = RgbdUndistorter(intrinsics, distortion)
    return [undistort(g, d) for g, d in frames]


def poses_at(t_gt: np.ndarray, T_gt: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Ground-truth poses (N, 4, 4) at the times ``t`` (N,) [s], interpolated between the
    samples ``(t_gt, T_gt)`` (sorted by time) that bracket each; clamped at the ends."""
    t = np.clip(np.asarray(t, float), t_gt[0], t_gt[-1])
    k = np.clip(np.searchsorted(t_gt, t, side="right") - 1, 0, t_gt.size - 2)
    s = (t - t_gt[k]) / (t_gt[k + 1] - t_gt[k])
    out = np.tile(np.eye(4), (t.size, 1, 1))
    for n, (i, si) in enumerate(zip(k, s, strict=True)):
        R_i, R_j = T_gt[i, :3, :3], T_gt[i + 1, :3, :3]
        out[n, :3, :3] = R_i @ so3_exp(si * so3_log(R_i.T @ R_j))
        out[n, :3, 3] = (1.0 - si) * T_gt[i, :3, 3] + si * T_gt[i + 1, :3, 3]
    return out
