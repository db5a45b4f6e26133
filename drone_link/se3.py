"""Rigid transforms SE(3) as 4×4 homogeneous matrices, pure numpy.

Naming follows :mod:`drone_link.frames`: ``T_AB`` takes homogeneous coordinates in A to
coordinates in B (``x_B = T_AB @ x_A``), i.e. ``T_AB = [[R_AB, p_BA_B], [0, 1]]`` where
``p_BA_B`` is the origin of A seen from B. Twists are ``xi = (v, omega)``: translational part
first [m], rotational part second [rad], as in Kerl et al. 2013.
"""

from __future__ import annotations

import numpy as np

from drone_link.frames import quat_from_matrix, quat_to_matrix, skew, so3_exp, so3_log


def make_T(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The 4×4 transform with rotation ``R`` (3×3) and translation ``p`` (3,)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def invert_T(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform: ``T_BA`` from ``T_AB``."""
    R = T[:3, :3]
    return make_T(R.T, -R.T @ T[:3, 3])


def orthonormalised(T: np.ndarray) -> np.ndarray:
    """``T`` with its rotation replaced by the nearest rotation matrix (SVD, Frobenius norm).

    Long chains of products (odometry poses) drift off SO(3) by rounding, and
    :func:`invert_T`'s transpose is the inverse only on SO(3): a chain that uses both
    compounds the drift. Cost: one 3×3 SVD."""
    U, _, Vt = np.linalg.svd(T[:3, :3])
    if np.linalg.det(U @ Vt) < 0.0:
        U[:, 2] = -U[:, 2]
    return make_T(U @ Vt, T[:3, 3])


def _left_jacobian(phi: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-8:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return (
        np.eye(3)
        + ((1.0 - np.cos(angle)) / angle**2) * K
        + ((angle - np.sin(angle)) / angle**3) * K @ K
    )


def se3_exp(xi: np.ndarray) -> np.ndarray:
    """Exponential map of the twist ``xi = (v, omega)`` (6,) to a 4×4 transform."""
    xi = np.asarray(xi, dtype=float)
    v, phi = xi[:3], xi[3:]
    return make_T(so3_exp(phi), _left_jacobian(phi) @ v)


def se3_log(T: np.ndarray) -> np.ndarray:
    """Twist ``(v, omega)`` (6,) of the 4×4 transform ``T`` (inverse of :func:`se3_exp`)."""
    phi = so3_log(T[:3, :3])
    v = np.linalg.solve(_left_jacobian(phi), T[:3, 3])
    return np.concatenate([v, phi])


def T_from_tum(p: np.ndarray, q_xyzw: np.ndarray) -> np.ndarray:
    """Transform of one TUM trajectory line: position ``p`` and scalar-last quaternion."""
    x, y, z, w = q_xyzw
    return make_T(quat_to_matrix(np.array([w, x, y, z])), p)


def tum_from_T(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(p, q_xyzw)`` of a transform for a TUM trajectory line (quaternion scalar-last)."""
    w, x, y, z = quat_from_matrix(T[:3, :3])
    return T[:3, 3].copy(), np.array([x, y, z, w])


def rotation_angle(R: np.ndarray) -> float:
    """Angle [rad] of the rotation matrix ``R``, in [0, π] (numerically safe)."""
    c = 0.5 * (float(np.trace(R)) - 1.0)
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def poses_at(t_gt: np.ndarray, T_gt: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Poses (N, 4, 4) at the times ``t`` (N,) [s], interpolated between the samples
    ``(t_gt, T_gt)`` (sorted by time) that bracket each: rotation by slerp, position linearly;
    clamped at the ends."""
    t = np.clip(np.asarray(t, float), t_gt[0], t_gt[-1])
    k = np.clip(np.searchsorted(t_gt, t, side="right") - 1, 0, t_gt.size - 2)
    s = (t - t_gt[k]) / (t_gt[k + 1] - t_gt[k])
    out = np.tile(np.eye(4), (t.size, 1, 1))
    for n, (i, si) in enumerate(zip(k, s, strict=True)):
        R_i, R_j = T_gt[i, :3, :3], T_gt[i + 1, :3, :3]
        out[n, :3, :3] = R_i @ so3_exp(si * so3_log(R_i.T @ R_j))
        out[n, :3, 3] = (1.0 - si) * T_gt[i, :3, 3] + si * T_gt[i + 1, :3, 3]
    return out
