"""Preparing real RGB-D sequences for the odometry benchmark (``scripts/bench_vo.py``,
``hapteleop vo-eval``, tests), applied identically to every method compared.

* :func:`undistort_rgbd` removes the lens distortion of a camera that the pinhole trackers
  ignore (TUM freiburg1: k1 = 0.26, about 10 px at the image corners). Depth is registered to
  the *distorted* colour image, so it is resampled with the same map, nearest neighbour (no
  mixing across depth edges) and "no reading" outside the image; the colour border is
  replicated so that it makes no edges.
* The ground truth is taken at the image timestamps (:func:`drone_link.se3.poses_at`)
  instead of at the nearest 100 Hz sample, which is up to 5 ms off (≈ 2 mm at fr1_xyz's
  0.36 m/s).

Poses are 4×4 camera-to-world transforms ``T_CW`` (:mod:`drone_link.se3` naming).
"""

from __future__ import annotations

import cv2
import numpy as np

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
