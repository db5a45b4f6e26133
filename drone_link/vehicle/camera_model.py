"""The onboard RGB-D camera as a vehicle describes it: the depth sensor's model and its mount.

:class:`CameraModel` is what the drone tells the station on ``/drone/camera_info``: image
size, pinhole intrinsics of the registered depth/colour image, distortion (zero for the
rectified streams of the Xtion and the RealSense), depth unit and range, frame rate.
:class:`CameraMount` places the optical frame C (x right, y down, z forward) on the body Q
(NED): the optical axis turned ``yaw_right_rad`` to the right of the nose and
``pitch_down_rad`` below Q's horizontal plane, then ``roll_optical_rad`` about the optical
axis, with the optical centre at ``p_QC_Q`` [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drone_link.errors import DroneLinkError
from drone_link.frames import camera_heading, camera_R_CQ, rot_z
from drone_link.intrinsics import PinholeIntrinsics

Vec3 = tuple[float, float, float]


class CameraModelError(DroneLinkError, ValueError):
    """A camera model or mount out of range."""


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics [px], distortion, depth unit and range [m], frame rate [Hz] of the camera."""

    model: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: str = "plumb_bob"
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    depth_scale_m: float = 0.001
    """Metres per unit of the depth image (1 mm for the Xtion and the RealSense)."""
    depth_min_m: float = 0.8
    depth_max_m: float = 3.5
    rate_hz: float = 30.0

    def __post_init__(self) -> None:
        if not (self.width > 0 and self.height > 0):
            raise CameraModelError(f"image size must be positive, got {self.width}x{self.height}")
        if not all(math.isfinite(v) and v > 0.0 for v in (self.fx, self.fy)):
            raise CameraModelError(f"fx, fy must be finite and > 0, got {self.fx}, {self.fy}")
        if not (0.0 < self.depth_min_m < self.depth_max_m and self.depth_scale_m > 0.0):
            raise CameraModelError(
                f"need 0 < depth_min_m < depth_max_m and depth_scale_m > 0: {self}"
            )
        if not self.rate_hz > 0.0:
            raise CameraModelError(f"rate_hz must be > 0, got {self.rate_hz}")

    @property
    def intrinsics(self) -> PinholeIntrinsics:
        """The pinhole model of the image (pixel centres at integer coordinates)."""
        return PinholeIntrinsics(self.fx, self.fy, self.cx, self.cy, self.width, self.height)

    @property
    def fov_rad(self) -> tuple[float, float]:
        """Full horizontal and vertical fields of view [rad]."""
        return (
            2.0 * math.atan(0.5 * self.width / self.fx),
            2.0 * math.atan(0.5 * self.height / self.fy),
        )

    def resized(self, width: int, height: int) -> CameraModel:
        """The same optics at another image size (the sensor's other modes): intrinsics
        scaled with the image, pixel centres kept at integers."""
        sx, sy = width / self.width, height / self.height
        return CameraModel(
            model=self.model,
            width=width,
            height=height,
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            distortion_model=self.distortion_model,
            distortion=self.distortion,
            depth_scale_m=self.depth_scale_m,
            depth_min_m=self.depth_min_m,
            depth_max_m=self.depth_max_m,
            rate_hz=self.rate_hz,
        )


@dataclass(frozen=True)
class CameraMount:
    """Extrinsics of C in Q (module docstring): angles [rad], optical centre ``p_QC_Q`` [m]."""

    yaw_right_rad: float
    pitch_down_rad: float
    roll_optical_rad: float
    p_QC_Q: Vec3

    def __post_init__(self) -> None:
        values = (self.yaw_right_rad, self.pitch_down_rad, self.roll_optical_rad, *self.p_QC_Q)
        if not all(math.isfinite(v) for v in values):
            raise CameraModelError(f"camera mount must be finite: {self}")

    @property
    def R_CQ(self) -> np.ndarray:
        """:math:`R_C^Q` (3×3): C coordinates to Q coordinates."""
        return camera_R_CQ(self.yaw_right_rad, self.pitch_down_rad) @ rot_z(self.roll_optical_rad)

    @property
    def heading_rad(self) -> float:
        """α of eq. 9 [rad]: the camera's heading in Q, positive to the right."""
        return camera_heading(self.R_CQ)
