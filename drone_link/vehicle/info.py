"""What a drone tells the station about itself: ``/drone/camera_info`` and ``/drone/vehicle_info``
built from its description, and the geometry the station derives back from them.

Every backend (the simulator, a flight-controller bridge) sends both on connect and at 1 Hz
(:data:`DESCRIBE_PERIOD_S`), so a late subscriber has them within a second and every flight
log records them near its start.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata

import numpy as np

from drone_link.frames import camera_heading
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.messages import CameraInfo, MessageError, VehicleInfo
from drone_link.vehicle.camera_model import CameraModel, CameraMount
from drone_link.vehicle.description import VehicleDescription

DESCRIBE_PERIOD_S = 1.0
"""Period [s] of the latched description messages."""


def software_version() -> str:
    """The installed hapteleop version (``unknown`` when run from a bare checkout)."""
    try:
        return metadata.version("hapteleop")
    except metadata.PackageNotFoundError:
        return "unknown"


def camera_info(t: float, camera: CameraModel, mount: CameraMount) -> CameraInfo:
    """The ``/drone/camera_info`` message at time ``t`` [s] of a camera and its mount."""
    k = camera
    return CameraInfo(
        t=t,
        width=k.width,
        height=k.height,
        distortion_model=k.distortion_model,
        D=tuple(k.distortion),
        K=(k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0),
        P=(k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0),
        depth_scale_m=k.depth_scale_m,
        depth_min_m=k.depth_min_m,
        depth_max_m=k.depth_max_m,
        rate_hz=k.rate_hz,
        model=k.model,
        R_CQ=tuple(float(v) for v in mount.R_CQ.ravel()),
        p_QC_Q=mount.p_QC_Q,
    )


def vehicle_info(
    t: float, vehicle: VehicleDescription, *, backend: str, estimator: str
) -> VehicleInfo:
    """The ``/drone/vehicle_info`` message at time ``t`` [s]."""
    return VehicleInfo(
        t=t,
        name=vehicle.name,
        sha256=vehicle.sha256,
        body_radius_m=vehicle.airframe.body_radius_m,
        max_speed_mps=vehicle.limits.max_speed_xy_mps,
        max_climb_mps=vehicle.limits.max_speed_z_mps,
        max_yaw_rate=vehicle.limits.max_yaw_rate,
        backend=backend,
        estimator=estimator,
        software_version=software_version(),
    )


@dataclass(frozen=True, eq=False)
class CameraGeometry:
    """The camera as the station knows it from ``/drone/camera_info``: intrinsics, ``R_CQ``
    (3×3, C → Q), the optical centre ``p_QC_Q`` (3,) [m] in Q, and α of eq. 9 [rad]."""

    intrinsics: PinholeIntrinsics
    R_CQ: np.ndarray
    p_QC_Q: np.ndarray

    @classmethod
    def from_camera_info(cls, info: CameraInfo) -> CameraGeometry:
        """The geometry a received :class:`~drone_link.messages.CameraInfo` describes; raises
        :class:`~drone_link.messages.MessageError` when it does not describe a camera (sizes
        of K and R_CQ, a positive image size and focal lengths, R_CQ a rotation, a depth
        range ``0 ≤ depth_min_m < depth_max_m``)."""
        if len(info.K) != 9 or len(info.R_CQ) != 9:
            raise MessageError("CameraInfo: K and R_CQ must have 9 numbers each")
        K = info.K
        R_CQ = np.asarray(info.R_CQ, dtype=float).reshape(3, 3)
        finite = np.all(np.isfinite(R_CQ)) and np.all(np.isfinite(K)) and info.is_finite()
        if not (finite and np.allclose(R_CQ @ R_CQ.T, np.eye(3), atol=1e-6)):
            raise MessageError("CameraInfo: R_CQ is not a rotation")
        if not (info.width > 0 and info.height > 0 and K[0] > 0.0 and K[4] > 0.0):
            raise MessageError(f"CameraInfo: image {info.width}x{info.height}, fx {K[0]}")
        if not 0.0 <= info.depth_min_m < info.depth_max_m:
            raise MessageError(
                f"CameraInfo: depth range {info.depth_min_m}–{info.depth_max_m} m is empty"
            )
        return cls(
            intrinsics=PinholeIntrinsics(K[0], K[4], K[2], K[5], info.width, info.height),
            R_CQ=R_CQ,
            p_QC_Q=np.asarray(info.p_QC_Q, dtype=float),
        )

    @property
    def heading_rad(self) -> float:
        """α of eq. 9 [rad]: the camera's heading in Q, positive to the right."""
        return camera_heading(self.R_CQ)
