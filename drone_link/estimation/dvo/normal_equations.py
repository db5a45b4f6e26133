"""Normal equations of the robust Gauss–Newton of the dense RGB-D odometry (Kerl et al. 2013).

One iteratively re-weighted least-squares step of ``Σ_i w_i r_i²`` with the linearisation
``r(δ) ≈ r − J δ`` solves ``H δ = g``,

    H = Σ_i s w_i J_iᵀ J_i / σ²,   g = Σ_i s w_i J_iᵀ r_i / σ²,

with the Student-t weights ``w_i`` of :mod:`~drone_link.estimation.dvo.weights` at scale σ
and a term weight ``s`` (1 for the photometric term, λ_Z for the depth term). A compiled pass
forms the weights and the rows ``√(s w_i) / σ · [J_i, r_i]`` (float32) in a caller-owned
scratch matrix ``A``; one float32 matrix product ``AᵀA`` (BLAS, as the former numpy code's
``(J w)ᵀ J``) then holds ``H`` and ``g``. That is faster here than any float64 loop tried
(a row-wise loop with the triangle in registers took 1.8×, column dot products 1.8×, the
plain row-wise loop 4× as long, 6000 points).
"""

from __future__ import annotations

import numba
import numpy as np

from drone_link.estimation.dvo.weights import student_t_weight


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
    scratch: np.ndarray,
) -> None:
    """Add the term of the residuals ``r`` (N,) float32 with Jacobians ``J`` (N, ≥ n)
    float32 (its first ``n`` columns) where ``mask`` (N,) holds, Student-t weighted at scale
    ``sigma`` with ``nu`` degrees of freedom and times ``scale``, to ``H[:n, :n]`` and
    ``g[:n]`` (float64, in place). ``scratch``: float32 (≥ N, ≥ n + 1), overwritten."""
    N = r.shape[0]
    A = scratch[:N, : n + 1]
    _weighted_rows(J, r, mask, sigma, nu, scale, A)
    M = A.T @ A
    H[:n, :n] += M[:n, :n]
    g[:n] += M[:n, n]


@numba.njit(cache=True)
def _weighted_rows(
    J: np.ndarray,
    r: np.ndarray,
    mask: np.ndarray,
    sigma: float,
    nu: float,
    scale: float,
    A: np.ndarray,
) -> None:
    n = A.shape[1] - 1
    inv_var = 1.0 / (sigma * sigma)
    c = scale * inv_var
    for i in range(r.shape[0]):
        s = np.float32(0.0)
        if mask[i]:
            ri = np.float64(r[i])
            s = np.float32(np.sqrt(c * student_t_weight(ri * ri, inv_var, nu)))
        for a in range(n):
            A[i, a] = J[i, a] * s
        A[i, n] = r[i] * s
