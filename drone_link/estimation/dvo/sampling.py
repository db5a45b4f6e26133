"""Bilinear image lookup of the compiled odometry kernels, the same as ``cv2.remap``.

OpenCV 5's ``cv2.remap`` with float maps and ``INTER_LINEAR`` interpolates a float32 image
exactly (no 1/32 px fixed-point grid as in OpenCV 4): neighbours ``floor(u)``, ``floor(u) + 1``
weighed by ``(1 − f, f)``, ``f = u − floor(u)``, in float32; ``BORDER_REPLICATE`` clamps the
neighbour indices to the image. :func:`bilinear_taps` gives those indices and weights, so the
kernels of :mod:`~drone_link.estimation.dvo.photometric` and
:mod:`~drone_link.estimation.dvo.geometric` sample what the former ``cv2.remap`` calls did (to
float32 rounding, ≈ 1e-7 of the intensity). A neighbour that is NaN makes the sample NaN.
"""

from __future__ import annotations

import numba
import numpy as np

_ONE = np.float32(1.0)


@numba.njit(cache=True, inline="always")
def bilinear_taps(
    u: np.float32, v: np.float32, width: int, height: int
) -> tuple[int, int, int, int, np.float32, np.float32, np.float32, np.float32]:
    """``(x0, x1, y0, y1, w00, w01, w10, w11)`` of the pixel position ``(u, v)`` [px, float32,
    finite] in an image ``width`` × ``height``: neighbour columns and rows (clamped to the
    image) and the weights of ``(y0, x0)``, ``(y0, x1)``, ``(y1, x0)``, ``(y1, x1)``."""
    fu = np.floor(u)
    fv = np.floor(v)
    ax = u - fu
    ay = v - fv
    x0 = int(fu)
    y0 = int(fv)
    x1 = min(max(x0 + 1, 0), width - 1)
    y1 = min(max(y0 + 1, 0), height - 1)
    x0 = min(max(x0, 0), width - 1)
    y0 = min(max(y0, 0), height - 1)
    bx = _ONE - ax
    by = _ONE - ay
    return x0, x1, y0, y1, by * bx, by * ax, ay * bx, ay * ax
