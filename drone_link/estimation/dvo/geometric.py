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
import numpy as np

from drone_link.intrinsics import PinholeIntrinsics


def depth_gradients(depth_m: np.ndarray, max_step: float = 0.05) -> np.ndarray:
    """Stack (3, H, W) float32 of ``(Z, ∂Z/∂u, ∂Z/∂v)`` with invalid pixels set to NaN.

    A pixel is invalid without a reading, next to one without, or where its central
    differences jump by more than ``max_step`` × Z per pixel (depth edge).
    """
    z = np.where(depth_m > 0.0, depth_m, np.float32(np.nan)).astype(np.float32)
    zu = cv2.Sobel(z, cv2.CV_32F, 1, 0, ksize=1, scale=0.5, borderType=cv2.BORDER_REPLICATE)
    zv = cv2.Sobel(z, cv2.CV_32F, 0, 1, ksize=1, scale=0.5, borderType=cv2.BORDER_REPLICATE)
    limit = np.float32(max_step) * z
    bad = ~((np.abs(zu) < limit) & (np.abs(zv) < limit))
    out = np.stack([z, zu, zv])
    out[:, bad] = np.nan
    return out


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
    mu = u.reshape(-1, 1)
    mv = v.reshape(-1, 1)
    z, zu, zv = (
        cv2.remap(channel, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
        for channel in zgrad
    )
    ok = valid & np.isfinite(z) & np.isfinite(zu) & np.isfinite(zv)
    iz = np.float32(1.0) / P_K[:, 2]
    r = np.where(ok, z - P_K[:, 2], np.float32(0.0))
    fzu = np.where(ok, zu, np.float32(0.0)) * np.float32(intrinsics.fx) * iz
    fzv = np.where(ok, zv, np.float32(0.0)) * np.float32(intrinsics.fy) * iz
    a = np.empty_like(P_K)
    a[:, 0] = fzu
    a[:, 1] = fzv
    a[:, 2] = -(fzu * P_K[:, 0] + fzv * P_K[:, 1]) * iz - np.float32(1.0)
    a *= ok[:, None]
    b = a @ R_RK.astype(np.float32)
    J = np.empty((P_K.shape[0], 6), np.float32)
    J[:, :3] = b
    J[:, 3:] = np.cross(P_R, b)
    return r, J, ok
