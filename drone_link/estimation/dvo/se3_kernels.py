"""Compiled pose algebra of the odometry's Gauss–Newton kernel: the formulas of
:mod:`drone_link.se3` and :mod:`drone_link.frames` (``se3_exp``, ``se3_log``, ``invert_T``;
Rodrigues, the SO(3) left Jacobian, the rotation vector through the quaternion) on 4×4
float64 arrays, plus a small dense solve, callable from numba code only.

Twists are ``xi = (v, omega)``, transforms ``T_AB`` take A coordinates to B, as in
:mod:`drone_link.se3`. Numba functions (``cache=True``): the numpy versions stay the
reference and the tests compare the two.
"""

from __future__ import annotations

import numba
import numpy as np

_SMALL_ANGLE_RAD = 1e-8


@numba.njit(cache=True)
def _rodrigues_terms(phi: np.ndarray, for_jacobian: bool) -> tuple[float, float, np.ndarray]:
    """``(c1, c2, K)`` with ``K = [phi]×``: ``I + c1 K + c2 K²`` is ``so3_exp(phi)`` or, with
    ``for_jacobian``, the left Jacobian of SO(3) at ``phi`` (small-angle series below 1e-8)."""
    x, y, z = phi[0], phi[1], phi[2]
    angle = np.sqrt(x * x + y * y + z * z)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if angle < _SMALL_ANGLE_RAD:
        return (0.5, 1.0 / 6.0, K) if for_jacobian else (1.0, 0.5, K)
    if for_jacobian:
        return (1.0 - np.cos(angle)) / angle**2, (angle - np.sin(angle)) / angle**3, K
    return np.sin(angle) / angle, (1.0 - np.cos(angle)) / angle**2, K


@numba.njit(cache=True)
def _series_matrix(phi: np.ndarray, for_jacobian: bool) -> np.ndarray:
    c1, c2, K = _rodrigues_terms(phi, for_jacobian)
    return np.eye(3) + c1 * K + c2 * (K @ K)


@numba.njit(cache=True)
def se3_exp_k(xi: np.ndarray) -> np.ndarray:
    """4×4 transform of the twist ``xi = (v, omega)`` (6,)."""
    phi = xi[3:].copy()
    T = np.eye(4)
    T[:3, :3] = _series_matrix(phi, False)
    T[:3, 3] = _series_matrix(phi, True) @ xi[:3].copy()
    return T


@numba.njit(cache=True)
def invert_T_k(T: np.ndarray) -> np.ndarray:
    """Inverse of the rigid transform ``T`` (4×4)."""
    out = np.eye(4)
    for i in range(3):
        for j in range(3):
            out[i, j] = T[j, i]
    for i in range(3):
        out[i, 3] = -(T[0, i] * T[0, 3] + T[1, i] * T[1, 3] + T[2, i] * T[2, 3])
    return out


@numba.njit(cache=True)
def so3_log_k(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of the rotation matrix ``R`` (3×3), angle in [0, π], through
    the unit quaternion ``w ≥ 0`` as :func:`drone_link.frames.so3_log`."""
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
    q /= np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        q = -q
    v = q[1:].copy()
    s = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if s < 1e-12:
        return 2.0 * v
    return (2.0 * np.arctan2(s, q[0]) / s) * v


@numba.njit(cache=True)
def se3_log_k(T: np.ndarray) -> np.ndarray:
    """Twist ``(v, omega)`` (6,) of the 4×4 transform ``T`` (inverse of :func:`se3_exp_k`)."""
    R = T[:3, :3].copy()
    phi = so3_log_k(R)
    out = np.empty(6)
    ok, v = solve_small(_series_matrix(phi, True), T[:3, 3].copy())
    out[:3] = v
    out[3:] = phi
    if not ok:  # the left Jacobian is regular for every angle below 2π
        out[:3] = np.nan
    return out


@numba.njit(cache=True)
def solve_small(A: np.ndarray, b: np.ndarray) -> tuple[bool, np.ndarray]:
    """``(ok, x)`` with ``A x = b`` for a small dense ``A`` (n×n): LU with partial pivoting
    (as LAPACK's ``gesv`` behind ``numpy.linalg.solve``); ``ok`` False when a pivot is exactly
    zero (singular: ``numpy.linalg.solve`` raises then)."""
    n = b.shape[0]
    M = A.copy()
    x = b.copy()
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(M[row, col]) > abs(M[pivot, col]):
                pivot = row
        if M[pivot, col] == 0.0:
            return False, x
        if pivot != col:
            for k in range(n):
                M[col, k], M[pivot, k] = M[pivot, k], M[col, k]
            x[col], x[pivot] = x[pivot], x[col]
        for row in range(col + 1, n):
            f = M[row, col] / M[col, col]
            if f != 0.0:
                for k in range(col, n):
                    M[row, k] -= f * M[col, k]
                x[row] -= f * x[col]
    for row in range(n - 1, -1, -1):
        s = x[row]
        for k in range(row + 1, n):
            s -= M[row, k] * x[k]
        x[row] = s / M[row, row]
    return True, x
