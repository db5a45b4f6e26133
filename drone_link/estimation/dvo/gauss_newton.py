"""The Gauss–Newton iterations of one pyramid level of the dense RGB-D odometry, compiled.

One call runs up to ``max_iterations`` robust Gauss–Newton steps of
:meth:`~drone_link.estimation.dvo.odometry.DenseRgbdOdometry._align` on one level (module
docstring there): warp and photometric residuals
(:mod:`~drone_link.estimation.dvo.photometric`), their Student-t scale and normal equations,
the motion prior's gradient ``Λ log(T_pred⁻¹ T_RK)``, the depth term
(:mod:`~drone_link.estimation.dvo.geometric`), the 8×8 (or 6×6) solve and the update
``T_RK ← T_RK exp(δ)⁻¹``, ``(a, b) ← (a, b) + δ_ab``, stopping when ``|δ_pose|`` falls below
``min_update``. The pose algebra is :mod:`~drone_link.estimation.dvo.se3_kernels`; numbers
are those of the step-by-step Python loop it replaced (float32 per point, float64 sums and
pose algebra).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numba
import numpy as np

from drone_link.estimation.dvo.geometric import DepthBuffers, _depth_kernel
from drone_link.estimation.dvo.normal_equations import (
    accumulate_normal_equations,
    normal_equations_scratch,
)
from drone_link.estimation.dvo.photometric import WarpBuffers, _warp_kernel
from drone_link.estimation.dvo.se3_kernels import invert_T_k, se3_exp_k, se3_log_k, solve_small
from drone_link.estimation.dvo.weights import student_t_scale
from drone_link.intrinsics import PinholeIntrinsics


class LevelStatus(IntEnum):
    """How :func:`gauss_newton_level` ended."""

    CONVERGED_OR_DONE = 0
    TOO_FEW_PIXELS = 1
    SINGULAR = 2


@dataclass(frozen=True)
class LevelOutcome:
    """``status``; ``n_valid`` photometric points valid in the last warp; ``sigma`` the
    photometric scale after the last iteration; ``iterations`` solved on this level."""

    status: LevelStatus
    n_valid: int
    sigma: float
    iterations: int


@dataclass(frozen=True)
class LevelSettings:
    """Constants of :func:`gauss_newton_level` (from
    :class:`~drone_link.estimation.dvo.odometry.DvoParams`): parameters ``n_params`` (8 with
    the brightness model, else 6), Student-t ``nu``, ``depth_weight`` (0: no depth term),
    ``max_iterations``, ``min_update``."""

    n_params: int
    nu: float
    depth_weight: float
    max_iterations: int
    min_update: float


class LevelBuffers:
    """Per-point buffers of the kernel for up to ``n`` reference points (grown on demand)."""

    def __init__(self, n: int) -> None:
        self.warp = WarpBuffers.empty(n)
        self.depth = DepthBuffers.empty(n)
        self.block = normal_equations_scratch()

    def ensure(self, n: int) -> None:
        """Room for ``n`` points."""
        if n > self.warp.r.size:
            self.warp = WarpBuffers.empty(n)
            self.depth = DepthBuffers.empty(n)


def gauss_newton_level(
    P_R: np.ndarray,
    I_R: np.ndarray,
    J: np.ndarray,
    intrinsics: PinholeIntrinsics,
    cur: np.ndarray,
    zgrad: np.ndarray,
    T_RK: np.ndarray,
    ab: np.ndarray,
    T_pred_inv: np.ndarray,
    prior: np.ndarray,
    sigma: float,
    min_pixels: int,
    settings: LevelSettings,
    buffers: LevelBuffers,
    H: np.ndarray,
) -> LevelOutcome:
    """Gauss–Newton on one level: reference points ``P_R`` (N, 3) float32 [m], intensities
    ``I_R`` (N,), Jacobians ``J`` (N, 8) float32 (:class:`~.reference.ReferenceLevel`), the
    level's ``intrinsics``, the current grey image ``cur`` (H, W) float32 and its
    :func:`~.geometric.depth_gradients` ``zgrad``. ``T_RK`` (4×4) and the brightness ``ab``
    (2,) are updated in place; ``T_pred_inv`` (4×4) is the inverse of the motion prior's
    prediction and ``prior`` its 6×6 precision (all zero: none); ``sigma`` the photometric
    scale so far (0: none yet); fewer than ``min_pixels`` valid points stops with
    ``TOO_FEW_PIXELS``. ``H`` (n_params × n_params) receives the last iteration's normal
    matrix without the prior (the information of the pose)."""
    K = intrinsics
    buffers.ensure(P_R.shape[0])
    n = P_R.shape[0]
    w, d = buffers.warp, buffers.depth
    s = settings
    status, n_valid, sigma_out, iterations = _level_kernel(
        P_R,
        I_R,
        J,
        cur,
        zgrad,
        np.array([K.fx, K.fy, K.cx, K.cy], np.float32),
        T_RK,
        ab,
        T_pred_inv,
        prior,
        bool(prior.any()),
        s.n_params,
        s.nu,
        s.depth_weight,
        min_pixels,
        s.max_iterations,
        s.min_update,
        sigma,
        w.P_K[:n],
        w.u[:n],
        w.v[:n],
        w.r[:n],
        w.valid[:n],
        d.r[:n],
        d.J[:n],
        d.ok[:n],
        buffers.block,
        H,
    )
    return LevelOutcome(LevelStatus(status), int(n_valid), float(sigma_out), int(iterations))


@numba.njit(cache=True)
def _level_kernel(
    P_R: np.ndarray,
    I_R: np.ndarray,
    J: np.ndarray,
    cur: np.ndarray,
    zgrad: np.ndarray,
    k: np.ndarray,
    T: np.ndarray,
    ab: np.ndarray,
    T_pred_inv: np.ndarray,
    prior: np.ndarray,
    has_prior: bool,
    n_params: int,
    nu: float,
    depth_weight: float,
    min_pixels: int,
    max_iterations: int,
    min_update: float,
    sigma: float,
    P_K: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    r: np.ndarray,
    valid: np.ndarray,
    r_z: np.ndarray,
    J_z: np.ndarray,
    ok_z: np.ndarray,
    block: np.ndarray,
    H: np.ndarray,
) -> tuple[int, int, float, int]:
    R32 = np.empty((3, 3), np.float32)
    p32 = np.empty(3, np.float32)
    g = np.zeros(n_params)
    A = np.empty((n_params, n_params))
    n_valid = 0
    iterations = 0
    sigma_z = 0.0
    for _ in range(max_iterations):
        for i in range(3):
            p32[i] = T[i, 3]
            for j in range(3):
                R32[i, j] = T[i, j]
        n_valid = _warp_kernel(
            P_R,
            I_R,
            cur,
            R32,
            p32,
            k,
            np.float32(1.0 + ab[0]),
            np.float32(ab[1]),
            P_K,
            u,
            v,
            r,
            valid,
        )
        if n_valid < min_pixels:
            return 1, n_valid, sigma, iterations
        sigma = student_t_scale(r, nu, n_valid, 1 if sigma > 0.0 else 3, sigma)
        H[:, :] = 0.0
        g[:] = 0.0
        accumulate_normal_equations(J, r, valid, sigma, nu, 1.0, n_params, H, g, block)
        if has_prior:
            eps = se3_log_k(T_pred_inv @ T)
            for i in range(6):
                acc = 0.0
                for j in range(6):
                    acc += prior[i, j] * eps[j]
                g[i] += acc
        if depth_weight > 0.0:
            n_z = _depth_kernel(P_K, P_R, R32, u, v, valid, k[0], k[1], zgrad, r_z, J_z, ok_z)
            if n_z > min_pixels:
                sigma_z = student_t_scale(r_z, nu, n_z, 3, sigma_z)
                accumulate_normal_equations(
                    J_z, r_z, ok_z, sigma_z, nu, depth_weight, 6, H, g, block
                )
        for i in range(n_params):
            for j in range(n_params):
                A[i, j] = H[i, j] + (prior[i, j] if i < 6 and j < 6 else 0.0)
        solved, delta = solve_small(A, g)
        if not solved:
            return 2, n_valid, sigma, iterations
        iterations += 1
        T[:, :] = T @ invert_T_k(se3_exp_k(delta[:6].copy()))
        if n_params == 8:
            ab[0] += delta[6]
            ab[1] += delta[7]
        step = 0.0
        for i in range(6):
            step += delta[i] * delta[i]
        if np.sqrt(step) < min_update:
            break
    return 0, n_valid, sigma, iterations
