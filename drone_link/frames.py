"""Frames and rotations of the paper (Stegagno et al. 2013, §3), pure numpy.

Frames
------
W  world, North-West-Up (NWU); gravity is ``-g`` along ``Z_W``.
Q  body, North-East-Down (NED): x forward (nose), y right, z down.
H  horizontal, NED: ``O_H = O_Q``, ``Z_H ∥ -Z_W``, same yaw as Q (roll and pitch removed).
C  camera, optical convention: x right, y down, z along the optical axis.
L  camera "link" frame, x along the optical axis, y left, z up (the ROS ``camera_link``
   convention, in which the paper's eq. 9 is written).
D  haptic device, origin at the handle's rest position; see ``station.teleop.mapping``.

Naming
------
``R_AB`` is the rotation that takes coordinates in A to coordinates in B, i.e. the paper's
:math:`R_A^B` ("orientation of A in B"): ``x_B = R_AB @ x_A``. ``p_AB_C`` is the position of
the origin of B relative to the origin of A, in C coordinates; the paper's :math:`{}^Q p_C` is
``p_QC_Q``. Angles in radians, lengths in metres.

Euler angles
------------
The paper writes :math:`R_Q^W = R_x(\\pi) R_z(\\psi) R_y(\\theta) R_x(\\phi)` (roll φ, pitch θ,
yaw ψ of the NED body relative to the NED frame under W). Since H has the yaw of Q and no
roll or pitch, :math:`R_H^W = R_x(\\pi) R_z(\\psi)` and therefore

    R_Q^H = (R_H^W)^T R_Q^W = R_y(θ) R_x(φ).

The paper prints :math:`R_H^Q = R_z(\\theta) R_x(\\phi)`; that is inconsistent with its own
:math:`R_Q^W` (a pitch is a rotation about y, and the H→Q rotation is the transpose
:math:`R_x(-φ) R_y(-θ)`). This module implements the form derived from :math:`R_Q^W`, and
``tests/drone_link/test_frames.py`` checks it numerically.

Quaternions are scalar-first ``(w, x, y, z)``, unit norm, Hamilton product.
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY = 9.80665
"""Standard gravity [m/s²]."""

R_X_PI = np.diag([1.0, -1.0, -1.0])
"""Rx(π): takes NED coordinates under W to NWU (W) coordinates and back."""

R_LC = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""Camera link frame L (x forward, y left, z up) to optical frame C (x right, y down, z fwd)."""


def rot_x(angle: float) -> np.ndarray:
    """Canonical rotation about X by ``angle`` [rad] (3×3)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Canonical rotation about Y by ``angle`` [rad] (3×3)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Canonical rotation about Z by ``angle`` [rad] (3×3)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def R_QW_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """:math:`R_Q^W = R_x(π) R_z(ψ) R_y(θ) R_x(φ)` (paper §3): body Q (NED) to world W (NWU)."""
    return R_X_PI @ rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def euler_from_R_QW(R_QW: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`R_QW_from_euler`: ``(roll, pitch, yaw)`` [rad], pitch in [-π/2, π/2]."""
    # M = R_X_PI R_QW = Rz(ψ) Ry(θ) Rx(φ), the NED ZYX convention: rows 2 and 3 of R_QW
    # negated. Scalar math: called per telemetry message, where numpy's per-call cost dominates.
    (m00, _, _), (r10, _, _), (r20, r21, r22) = np.asarray(R_QW, dtype=float).tolist()
    pitch = math.asin(min(max(r20, -1.0), 1.0))
    roll = math.atan2(-r21, -r22)
    yaw = math.atan2(-r10, m00)
    return roll, pitch, yaw


def R_HW_from_yaw(yaw: float) -> np.ndarray:
    """:math:`R_H^W = R_x(π) R_z(ψ)`: horizontal frame H (NED) to world W (NWU)."""
    return R_X_PI @ rot_z(yaw)


def R_QH_from_roll_pitch(roll: float, pitch: float) -> np.ndarray:
    """:math:`R_Q^H = R_y(θ) R_x(φ)`: body Q to horizontal H, derived from :math:`R_Q^W`.

    Used by eq. 5 (``v_H = R_QH @ v_Q``). See the module docstring for why this differs from
    the paper's printed :math:`R_z(θ) R_x(φ)`.
    """
    return rot_y(pitch) @ rot_x(roll)


def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix ``[v]×`` with ``skew(a) @ b == cross(a, b)``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``phi`` [rad] (Rodrigues)."""
    phi = np.asarray(phi, dtype=float)
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (np.sin(angle) / angle) * K + ((1.0 - np.cos(angle)) / angle**2) * K @ K


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of the rotation matrix ``R`` (inverse of :func:`so3_exp`)."""
    return quat_to_rotvec(quat_from_matrix(R))


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` with ``w >= 0`` of the rotation matrix ``R``."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array(
            [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
        )
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array(
            [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
        )
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array(
            [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
        )
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array(
            [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the quaternion ``q = (w, x, y, z)`` (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of scalar-first quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of a unit quaternion ``(w, x, y, z)``, angle in [0, π]."""
    q = np.asarray(q, dtype=float)
    if q[0] < 0.0:
        q = -q
    v = q[1:]
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return 2.0 * v
    return (2.0 * np.arctan2(s, q[0]) / s) * v


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)``: the inverse rotation of a unit quaternion."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def quat_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of the rotation vector ``phi`` [rad] (inverse of
    :func:`quat_to_rotvec` for angles below π)."""
    phi = np.asarray(phi, dtype=float)
    half = 0.5 * float(np.linalg.norm(phi))
    k = 0.5 - half * half / 12.0 if half < 1e-6 else np.sin(half) / (2.0 * half)
    return np.array([np.cos(half), k * phi[0], k * phi[1], k * phi[2]])


def camera_R_CQ(yaw_right: float, pitch_down: float) -> np.ndarray:
    """:math:`R_C^Q` of a camera whose optical axis is turned ``yaw_right`` [rad] to the right
    of the nose and ``pitch_down`` [rad] below the body's horizontal plane, with no roll about
    the optical axis.

    Built as ``R_LQ = R_z(yaw_right) R_y(-pitch_down) R_x(π)`` for the link frame L (whose
    level, forward-looking pose is ``R_x(π)`` in the NED body), then ``R_CQ = R_LQ @ R_LC.T``.
    """
    R_LQ = rot_z(yaw_right) @ rot_y(-pitch_down) @ R_X_PI
    return R_LQ @ R_LC.T


def camera_heading(R_CQ: np.ndarray) -> float:
    """α of eq. 9: the yaw [rad] of the camera in Q, positive to the right.

    Eq. 9 reads ``α = atan2(r21, r11)`` of :math:`R_C^Q`, which is the heading of the camera
    frame's x axis; the paper's camera frame has x along the optical axis (ROS ``camera_link``,
    frame L here). For the optical frame C used in this code base that is the heading of z_C,
    ``atan2(R_CQ[1, 2], R_CQ[0, 2])``; both are the same number and the tests check it.
    """
    R_LQ = R_CQ @ R_LC
    return float(np.arctan2(R_LQ[1, 0], R_LQ[0, 0]))
