"""MAVLink's attitude quaternion and the project's roll, pitch, yaw.

MAVLink's ``q`` = (w, x, y, z) rotates body (FRD = Q) into local NED with the ZYX Euler
angles ``R = Rz(ψ) Ry(θ) Rx(φ)``; the project's ``R_QW = Rx(π) Rz(ψ) Ry(θ) Rx(φ)``
(:mod:`drone_link.frames`) has the same roll, pitch and yaw, W (NWU) being NED turned by
``Rx(π)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drone_link.frames import (
    R_QH_from_roll_pitch,
    euler_from_R_QW,
    quat_from_matrix,
    quat_to_matrix,
    rot_x,
    rot_z,
)

R_X_PI = rot_x(np.pi)
"""Local NED to W (NWU) coordinates, and back."""


def euler_of_quaternion(q: Sequence[float]) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of a MAVLink quaternion ``(w, x, y, z)`` (normalised here)."""
    q_arr = np.asarray(q, dtype=float)
    return euler_from_R_QW(R_X_PI @ quat_to_matrix(q_arr / np.linalg.norm(q_arr)))


def quaternion_of_euler(roll: float, pitch: float, yaw: float) -> list[float]:
    """The MAVLink quaternion ``(w, x, y, z)`` of roll, pitch, yaw [rad]."""
    R_ned = rot_z(yaw) @ R_QH_from_roll_pitch(roll, pitch)
    return [float(v) for v in quat_from_matrix(R_ned)]
