"""OpenCV 5's RGB-D odometry (``cv2.Odometry``) chained into a trajectory: the baseline that
:mod:`drone_link.estimation.dvo` is measured against (``scripts/bench_vo.py``, tests).

``cv2.Odometry.compute(src, dst)`` returns ``Rt`` with ``Rt · x_src = x_dst`` (takes the
previous frame's coordinates to the current one's, ``T_{K-1,K}`` here), so the pose of the
current camera in C_0 is ``T_{K-1}C0 · Rt⁻¹``. A failed ``compute`` keeps the last pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import cv2
import numpy as np

from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T


class OpenCvMode(Enum):
    """Cost of ``cv2.Odometry``: photometric, ICP on depth, or both."""

    RGB = cv2.OdometryType_RGB
    DEPTH = cv2.OdometryType_DEPTH
    RGB_DEPTH = cv2.OdometryType_RGB_DEPTH


@dataclass(frozen=True)
class OpenCvSettings:
    """The ``cv2.OdometrySettings`` that matter here; the defaults are OpenCV's.

    ``max_depth_m``: depth beyond it is ignored; ``max_depth_diff_m``: largest depth
    difference of an ICP correspondence; ``max_points_part``: fraction of the pixels ICP uses.
    """

    max_depth_m: float = 4.0
    max_depth_diff_m: float = 0.07
    max_points_part: float = 0.07


class OpenCvOdometry:
    """Frame-to-frame ``cv2.Odometry`` with our intrinsics (OpenCV's default settings unless
    ``settings`` says otherwise)."""

    def __init__(
        self,
        intrinsics: PinholeIntrinsics,
        mode: OpenCvMode,
        settings: OpenCvSettings | None = None,
    ) -> None:
        s = settings if settings is not None else OpenCvSettings()
        cv_settings = cv2.OdometrySettings()
        cv_settings.setCameraMatrix(intrinsics.K().astype(np.float32))
        cv_settings.setMaxDepth(s.max_depth_m)
        cv_settings.setMaxDepthDiff(s.max_depth_diff_m)
        cv_settings.setMaxPointsPart(s.max_points_part)
        self.mode = mode
        self._odometry = cv2.Odometry(mode.value, cv_settings, cv2.OdometryAlgoType_COMMON)
        self._prev: cv2.OdometryFrame | None = None
        self._T_KC0 = np.eye(4)
        self.failures = 0

    def track(self, gray: np.ndarray, depth_m: np.ndarray) -> np.ndarray:
        """Pose ``T_CkC0`` (4×4) of this frame; ``gray`` float in [0, 1] or uint8, depth [m]."""
        if gray.dtype != np.uint8:
            gray = np.clip(gray * 255.0 + 0.5, 0, 255).astype(np.uint8)
        frame = cv2.OdometryFrame(depth=depth_m.astype(np.float32), image=gray)
        self._odometry.prepareFrame(frame)
        if self._prev is not None:
            ok, Rt = self._odometry.compute(self._prev, frame)
            if ok and np.isfinite(Rt).all():
                self._T_KC0 = self._T_KC0 @ invert_T(Rt)
            else:
                self.failures += 1
        self._prev = frame
        return self._T_KC0.copy()
