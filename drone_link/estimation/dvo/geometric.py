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

import cv2
import numba
import numpy as np

from drone_link.intrinsics import PinholeIntrinsics


def depth_gradients(depth_m: np.ndarray, max_step: float = 0.05) -> np.ndarray:
    """Image (H, W, 3) float32 of ``(Z, ∂Z/∂u, ∂Z/∂v)`` with invalid pixels set to NaN.

    A pixel is invalid without a reading, next to one without, or where its central
    differences (half the difference of the two neighbours, the border pixel repeated) jump by
    more than ``max_step`` × Z per pixel (depth edge). One 3-channel image, so that a single
    ``cv2.remap`` samples all three. Compiled (:func:`_depth_gradients_into`).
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


def depth_residuals(
    P_K: np.ndarray,
    P_R: np.ndarray,
    R_RK: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    valid: np.ndarray,
    intrinsics: PinholeIntrinsics,
    zgrad: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(r_Z (N,), J_Z (N, 6), valid (N,))`` of the warped points ``P_K`` (N, 3).

    ``u``, ``v`` are their pixel coordinates in the current level, ``valid`` the photometric
    validity; ``zgrad`` comes from :func:`depth_gradients` of the current level. Invalid
    entries have ``r_Z = 0`` and ``J_Z = 0``.
    """
    sampled = cv2.remap(
        zgrad, u.reshape(-1, 1), v.reshape(-1, 1), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    ).reshape(-1, 3)
    z, zu, zv = sampled[:, 0], sampled[:, 1], sampled[:, 2]
    ok = valid & np.isfinite(z + zu + zv)
    zero = np.float32(0.0)
    iz = np.float32(1.0) / P_K[:, 2]
    r = np.where(ok, z - P_K[:, 2], zero)
    a = np.empty_like(P_K)
    a[:, 0] = np.where(ok, zu, zero) * np.float32(intrinsics.fx) * iz
    a[:, 1] = np.where(ok, zv, zero) * np.float32(intrinsics.fy) * iz
    a[:, 2] = -(a[:, 0] * P_K[:, 0] + a[:, 1] * P_K[:, 1]) * iz - ok
    b = a @ R_RK.astype(np.float32)
    J = np.empty((P_K.shape[0], 6), np.float32)
    J[:, :3] = b
    J[:, 3] = P_R[:, 1] * b[:, 2] - P_R[:, 2] * b[:, 1]
    J[:, 4] = P_R[:, 2] * b[:, 0] - P_R[:, 0] * b[:, 2]
    J[:, 5] = P_R[:, 0] * b[:, 1] - P_R[:, 1] * b[:, 0]
    return r, J, ok
