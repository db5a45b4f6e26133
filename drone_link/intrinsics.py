"""Pinhole camera intrinsics shared by the RGB-D odometry, the datasets and the simulator."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PinholeIntrinsics:
    """Pinhole model of the optical frame C (x right, y down, z forward), no distortion.

    ``u = fx * x / z + cx``, ``v = fy * y / z + cy`` [px], pixel centres at integer
    coordinates; ``width`` × ``height`` is the image size [px].
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 640
    height: int = 480

    def K(self) -> np.ndarray:
        """The 3×3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, level: int) -> PinholeIntrinsics:
        """Intrinsics of pyramid ``level`` (each level halves the image, as ``cv2.pyrDown``).

        A pixel centre ``u`` at level ``l`` lies at ``(u + 0.5) * 2**l - 0.5`` at level 0.
        """
        s = 0.5**level
        return PinholeIntrinsics(
            fx=self.fx * s,
            fy=self.fy * s,
            cx=(self.cx + 0.5) * s - 0.5,
            cy=(self.cy + 0.5) * s - 0.5,
            width=(self.width + 2**level - 1) // 2**level,
            height=(self.height + 2**level - 1) // 2**level,
        )
