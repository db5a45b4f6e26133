"""Project obstacle points given in H onto the onboard depth image (for the camera view).

The drone reports the obstacle minima of §3.1 as points ``p_H`` relative to O_Q in the
horizontal frame H (:class:`drone_link.messages.Obstacle`). The station knows the camera from
the drone's ``/drone/camera_info`` (:class:`drone_link.vehicle.info.CameraGeometry`):
intrinsics, ``R_CQ`` (C → Q) and the optical centre ``p_QC_Q``; the
roll/pitch estimate of the same instant gives ``R_QH = R_y(θ) R_x(φ)``
(:func:`drone_link.frames.R_QH_from_roll_pitch`, the paper's eq. 5 rotation). Then

    p_Q = R_QHᵀ p_H,    p_C = R_CQᵀ (p_Q − p_QC_Q),    (u, v) = (fx x/z + cx, fy y/z + cy)

with the pinhole convention of :class:`drone_link.intrinsics.PinholeIntrinsics` (pixel centres
at integer coordinates). This is the inverse of the back-projection in
:mod:`drone_link.control.obstacle_avoidance`.
"""

from __future__ import annotations

import numpy as np

from drone_link.frames import R_QH_from_roll_pitch
from drone_link.vehicle.info import CameraGeometry


def project_points_H(
    points_H: np.ndarray, roll: float, pitch: float, geometry: CameraGeometry
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates of points in H on the camera image.

    Parameters
    ----------
    points_H : (N, 3) points relative to O_Q in H (NED) [m].
    roll, pitch : the vehicle's roll φ and pitch θ [rad] when the points were measured.
    geometry : camera intrinsics and extrinsics.

    Returns
    -------
    uv : (N, 2) float pixel coordinates (u right, v down; NaN where not in front of the camera).
    visible : (N,) bool, in front of the camera (z_C > 0) and inside the image
        (−0.5 ≤ u < width − 0.5, likewise v).
    """
    p_H = np.asarray(points_H, dtype=float).reshape(-1, 3)
    R_HC = geometry.R_CQ.T @ R_QH_from_roll_pitch(roll, pitch).T
    p_C = p_H @ R_HC.T - geometry.R_CQ.T @ geometry.p_QC_Q
    k = geometry.intrinsics
    z = p_C[:, 2]
    front = z > 1e-6
    uv = np.full((len(p_H), 2), np.nan)
    zf = z[front]
    uv[front, 0] = k.fx * p_C[front, 0] / zf + k.cx
    uv[front, 1] = k.fy * p_C[front, 1] / zf + k.cy
    with np.errstate(invalid="ignore"):
        inside = (
            (uv[:, 0] >= -0.5)
            & (uv[:, 0] < k.width - 0.5)
            & (uv[:, 1] >= -0.5)
            & (uv[:, 1] < k.height - 0.5)
        )
    return uv, front & inside
