"""Normal equations of the robust Gauss–Newton of the dense RGB-D odometry (Kerl et al. 2013).

One iteratively re-weighted least-squares step of ``Σ_i w_i r_i²`` with the linearisation
``r(δ) ≈ r − J δ`` solves ``H δ = g``,

    H = Σ_i s w_i J_iᵀ J_i / σ²,   g = Σ_i s w_i J_iᵀ r_i / σ²,

with the Student-t weights ``w_i`` of :mod:`~drone_link.estimation.dvo.weights` at scale σ
and a term weight ``s`` (1 for the photometric term, λ_Z for the depth term). One compiled
pass forms the rows ``√(s w_i) / σ · [J_i, r_i]`` (float32) a block of
:data:`BLOCK_POINTS` points at a time, column-major in a caller-owned scratch block, and
adds the block's products (float32 dot products of :data:`BLOCK_POINTS` terms, vectorised)
to float64 sums: as fast as the former float32 matrix product ``AᵀA`` over all points and
closer to a float64 sum (its float32 sums ran over every point).
"""

from __future__ import annotations

import numba
import numpy as np

from drone_link.estimation.dvo.weights import student_t_weight

BLOCK_POINTS = 256
"""Points per block of :func:`accumulate_normal_equations` (its scratch is (9, this))."""


def normal_equations_scratch() -> np.ndarray:
    """A scratch block for :func:`accumulate_normal_equations` (float32, (9, BLOCK_POINTS))."""
    return np.empty((9, BLOCK_POINTS), np.float32)


@numba.njit(cache=True, fastmath={"reassoc", "contract"})
def _dot32(x: np.ndarray, y: np.ndarray, n: int) -> np.float32:
    s = np.float32(0.0)
    for i in range(n):
        s += x[i] * y[i]
    return s


@numba.njit(cache=True)
def accumulate_normal_equations(
    J: np.ndarray,
    r: np.ndarray,
    mask: np.ndarray,
    sigma: float,
    nu: float,
    scale: float,
    n: int,
    H: np.ndarray,
    g: np.ndarray,
    block: np.ndarray,
) -> None:
    """Add the term of the residuals ``r`` (N,) float32 with Jacobians ``J`` (N, ≥ n)
    float32 (its first ``n`` columns, n ≤ 8) where ``mask`` (N,) holds, Student-t weighted
    at scale ``sigma`` with ``nu`` degrees of freedom and times ``scale``, to ``H[:n, :n]``
    and ``g[:n]`` (float64, in place). ``block``: :func:`normal_equations_scratch`,
    overwritten."""
    inv_var = 1.0 / (sigma * sigma)
    c = scale * inv_var
    cols = n + 1
    size = block.shape[1]
    acc = np.zeros((cols, cols))
    start = 0
    N = r.shape[0]
    while start < N:
        m = 0
        for i in range(start, min(start + size, N)):
            if not mask[i]:
                continue
            ri = np.float64(r[i])
            s = np.float32(np.sqrt(c * student_t_weight(ri * ri, inv_var, nu)))
            for a in range(n):
                block[a, m] = J[i, a] * s
            block[n, m] = r[i] * s
            m += 1
        for a in range(cols):
            for b in range(a, cols):
                acc[a, b] += _dot32(block[a], block[b], m)
        start += size
    for a in range(n):
        for b in range(a, n):
            H[a, b] += acc[a, b]
            if b != a:
                H[b, a] += acc[a, b]
        g[a] += acc[a, n]
