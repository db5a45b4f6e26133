"""Photometric residuals of the dense RGB-D odometry (Kerl, Sturm, Cremers, ICRA 2013).

The reference points ``P_R`` are moved by the current estimate, ``P_K = T_RK P_R``, projected
into the current image and looked up there bilinearly (:mod:`.sampling`); the residual of the
affine brightness model is ``r = I_K(π(P_K)) − (1 + a) I_R − b``. A point is valid when it
lies in front of the camera (``z > 1 mm``) and projects inside the image; invalid points get
``r = 0``. One compiled pass over the points (float32, as the former numpy + ``cv2.remap``
code), writing into caller-owned :class:`WarpBuffers`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from drone_link.estimation.dvo.sampling import bilinear_taps
from drone_link.intrinsics import PinholeIntrinsics

_Z_MIN_M = np.float32(1e-3)


@dataclass(frozen=True)
class WarpBuffers:
    """Per-point outputs of :func:`photometric_residuals`, one row per reference point:
    ``P_K`` (N, 3) warped points [m] in the current camera, ``u``, ``v`` (N,) their pixel
    coordinates [px], ``r`` (N,) residuals (intensity 0..1, 0 where invalid), ``valid`` (N,)."""

    P_K: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    valid: np.ndarray

    @classmethod
    def empty(cls, n: int) -> WarpBuffers:
        """Buffers for ``n`` points (contents undefined)."""
        f32 = np.float32
        vectors = np.empty((n, 3), f32)
        return cls(vectors, np.empty(n, f32), np.empty(n, f32), np.empty(n, f32), np.empty(n, bool))

    def head(self, n: int) -> WarpBuffers:
        """Views of the first ``n`` rows."""
        return WarpBuffers(self.P_K[:n], self.u[:n], self.v[:n], self.r[:n], self.valid[:n])


def photometric_residuals(
    P_R: np.ndarray,
    I_R: np.ndarray,
    cur: np.ndarray,
    T_RK: np.ndarray,
    intrinsics: PinholeIntrinsics,
    gain: float,
    bias: float,
    out: WarpBuffers,
) -> int:
    """Warp the reference points ``P_R`` (N, 3) float32 [m] with intensities ``I_R`` (N,) by
    ``T_RK`` (4×4) into the current image ``cur`` (H, W) float32 of a camera with
    ``intrinsics``, and fill ``out`` (at least N rows; the first N are written) with the
    warped points, pixel coordinates, residuals under the brightness model ``(a, b) = (gain,
    bias)`` and validity. Returns the number of valid points."""
    n = P_R.shape[0]
    K = intrinsics
    return int(
        _warp_kernel(
            P_R,
            I_R,
            cur,
            np.ascontiguousarray(T_RK[:3, :3], np.float32),
            np.ascontiguousarray(T_RK[:3, 3], np.float32),
            np.array([K.fx, K.fy, K.cx, K.cy], np.float32),
            np.float32(1.0 + gain),
            np.float32(bias),
            out.P_K[:n],
            out.u[:n],
            out.v[:n],
            out.r[:n],
            out.valid[:n],
        )
    )


@numba.njit(cache=True)
def _warp_kernel(
    P_R: np.ndarray,
    I_R: np.ndarray,
    cur: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
    k: np.ndarray,
    gain1: np.float32,
    bias: np.float32,
    P_K: np.ndarray,
    u_out: np.ndarray,
    v_out: np.ndarray,
    r_out: np.ndarray,
    valid_out: np.ndarray,
) -> int:
    h, w = cur.shape
    fx, fy, cx, cy = k[0], k[1], k[2], k[3]
    u_max = np.float32(w - 1)
    v_max = np.float32(h - 1)
    zero = np.float32(0.0)
    one = np.float32(1.0)
    n_valid = 0
    for i in range(P_R.shape[0]):
        X, Y, Z = P_R[i, 0], P_R[i, 1], P_R[i, 2]
        x = R[0, 0] * X + R[0, 1] * Y + R[0, 2] * Z + p[0]
        y = R[1, 0] * X + R[1, 1] * Y + R[1, 2] * Z + p[1]
        z = R[2, 0] * X + R[2, 1] * Y + R[2, 2] * Z + p[2]
        P_K[i, 0], P_K[i, 1], P_K[i, 2] = x, y, z
        iz = one / (z if z > _Z_MIN_M else _Z_MIN_M)
        u = x * iz * fx + cx
        v = y * iz * fy + cy
        u_out[i] = u
        v_out[i] = v
        ok = z > _Z_MIN_M and u >= zero and u <= u_max and v >= zero and v <= v_max
        valid_out[i] = ok
        if ok:
            x0, x1, y0, y1, w00, w01, w10, w11 = bilinear_taps(u, v, w, h)
            sampled = cur[y0, x0] * w00 + cur[y0, x1] * w01 + cur[y1, x0] * w10 + cur[y1, x1] * w11
            r_out[i] = sampled - gain1 * I_R[i] - bias
            n_valid += 1
        else:
            r_out[i] = zero
    return n_valid
