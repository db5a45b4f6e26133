"""Geometric (depth) term of the dense RGB-D odometry (Kerl, Sturm, Cremers,
"Dense Visual SLAM for RGB-D Cameras", IROS 2013).

For a reference point ``P_R`` warped into the current camera, ``P' = T_RK P_R``, the residual
is the difference between the depth the current frame measures where ``P'`` projects and the
depth of ``P'`` itself: ``r_Z = Z_K(π(P')) − P'_z`` [m]. Its Jacobian is evaluated on the
current frame every iteration (the depth map moves with the points, so it cannot be
precomputed on the reference side); with the update ``T_RK ← T_RK exp(δ)⁻¹`` and the
convention ``r(δ) ≈ r − J δ`` it is ``J = [b, P_R × b]`` with
``b = (∇Z_K · ∂π/∂P' − e_z)ᵀ R_RK``.

Depth is sampled bilinearly only where all four neighbours hold a reading and no depth edge
lies between them; everything else is masked out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from drone_link.estimation.dvo.sampling import bilinear_taps
from drone_link.intrinsics import PinholeIntrinsics


def depth_gradients(depth_m: np.ndarray, max_step: float = 0.05) -> np.ndarray:
    """Image (H, W, 3) float32 of ``(Z, ∂Z/∂u, ∂Z/∂v)`` with invalid pixels set to NaN.

    A pixel is invalid without a reading, next to one without, or where its central
    differences (half the difference of the two neighbours, the border pixel repeated) jump by
    more than ``max_step`` × Z per pixel (depth edge). One 3-channel image, so that one
    bilinear lookup samples all three. Compiled (:func:`_depth_gradients_into`).
    """
    out = np.empty((*depth_m.shape, 3), np.float32)
    _depth_gradients_into(np.ascontiguousarray(depth_m, np.float32), np.float32(max_step), out)
    return out


@numba.njit(cache=True)
def _depth_gradients_into(depth_m: np.ndarray, max_step: np.float32, out: np.ndarray) -> None:
    h, w = depth_m.shape
    nan = np.float32(np.nan)
    half = np.float32(0.5)
    for i in range(h):
        up, down = max(i - 1, 0), min(i + 1, h - 1)
        for j in range(w):
            left, right = max(j - 1, 0), min(j + 1, w - 1)
            z = depth_m[i, j]
            zl, zr, zu_, zd = depth_m[i, left], depth_m[i, right], depth_m[up, j], depth_m[down, j]
            if z > 0.0 and zl > 0.0 and zr > 0.0 and zu_ > 0.0 and zd > 0.0:
                gu = (zr - zl) * half
                gv = (zd - zu_) * half
                limit = max_step * z
                if abs(gu) < limit and abs(gv) < limit:
                    out[i, j, 0], out[i, j, 1], out[i, j, 2] = z, gu, gv
                    continue
            out[i, j, 0] = out[i, j, 1] = out[i, j, 2] = nan


@dataclass(frozen=True)
class DepthBuffers:
    """Per-point outputs of :func:`depth_residuals`: ``r`` (N,) depth residuals [m], ``J``
    (N, 6) their Jacobians, ``ok`` (N,) where the residual is defined."""

    r: np.ndarray
    J: np.ndarray
    ok: np.ndarray

    @classmethod
    def empty(cls, n: int) -> DepthBuffers:
        """Buffers for ``n`` points (contents undefined)."""
        return cls(np.empty(n, np.float32), np.empty((n, 6), np.float32), np.empty(n, bool))

    def head(self, n: int) -> DepthBuffers:
        """Views of the first ``n`` rows."""
        return DepthBuffers(self.r[:n], self.J[:n], self.ok[:n])


def depth_residuals(
    P_K: np.ndarray,
    P_R: np.ndarray,
    R_RK: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    valid: np.ndarray,
    intrinsics: PinholeIntrinsics,
    zgrad: np.ndarray,
    out: DepthBuffers,
) -> int:
    """Fill ``out`` (at least N rows) with ``r_Z``, ``J_Z`` and validity of the warped
    points ``P_K`` (N, 3) float32; returns the number of valid residuals.

    ``u``, ``v`` are their pixel coordinates in the current level, ``valid`` the photometric
    validity; ``zgrad`` comes from :func:`depth_gradients` of the current level (bilinear
    lookup as ``cv2.remap``, :mod:`.sampling`). Invalid entries have ``r_Z = 0`` and
    ``J_Z = 0``. One compiled pass, float32.
    """
    n = P_K.shape[0]
    return int(
        _depth_kernel(
            P_K,
            P_R,
            np.ascontiguousarray(R_RK, np.float32),
            u,
            v,
            valid,
            np.float32(intrinsics.fx),
            np.float32(intrinsics.fy),
            zgrad,
            out.r[:n],
            out.J[:n],
            out.ok[:n],
        )
    )


@numba.njit(cache=True)
def _depth_kernel(
    P_K: np.ndarray,
    P_R: np.ndarray,
    R: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    valid: np.ndarray,
    fx: np.float32,
    fy: np.float32,
    zgrad: np.ndarray,
    r_out: np.ndarray,
    J_out: np.ndarray,
    ok_out: np.ndarray,
) -> int:
    h, w = zgrad.shape[0], zgrad.shape[1]
    zero = np.float32(0.0)
    one = np.float32(1.0)
    n_ok = 0
    for i in range(P_K.shape[0]):
        z = zu = zv = zero
        ok = False
        if valid[i]:
            x0, x1, y0, y1, w00, w01, w10, w11 = bilinear_taps(u[i], v[i], w, h)
            q00, q01 = zgrad[y0, x0], zgrad[y0, x1]
            q10, q11 = zgrad[y1, x0], zgrad[y1, x1]
            z = q00[0] * w00 + q01[0] * w01 + q10[0] * w10 + q11[0] * w11
            zu = q00[1] * w00 + q01[1] * w01 + q10[1] * w10 + q11[1] * w11
            zv = q00[2] * w00 + q01[2] * w01 + q10[2] * w10 + q11[2] * w11
            ok = np.isfinite(z + zu + zv)
        ok_out[i] = ok
        if not ok:
            r_out[i] = zero
            for k in range(6):
                J_out[i, k] = zero
            continue
        n_ok += 1
        px, py, pz = P_K[i, 0], P_K[i, 1], P_K[i, 2]
        iz = one / pz
        r_out[i] = z - pz
        a0 = zu * fx * iz
        a1 = zv * fy * iz
        a2 = -(a0 * px + a1 * py) * iz - one
        b0 = a0 * R[0, 0] + a1 * R[1, 0] + a2 * R[2, 0]
        b1 = a0 * R[0, 1] + a1 * R[1, 1] + a2 * R[2, 1]
        b2 = a0 * R[0, 2] + a1 * R[1, 2] + a2 * R[2, 2]
        X, Y, Z = P_R[i, 0], P_R[i, 1], P_R[i, 2]
        J_out[i, 0], J_out[i, 1], J_out[i, 2] = b0, b1, b2
        J_out[i, 3] = Y * b2 - Z * b1
        J_out[i, 4] = Z * b0 - X * b2
        J_out[i, 5] = X * b1 - Y * b0
    return n_ok
