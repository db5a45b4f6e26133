"""Robust weights of the photometric residuals (Kerl et al. 2013).

The residuals are modelled as Student-t distributed with ν degrees of freedom (ν = 5 in the
paper) and scale σ; iteratively re-weighted least squares uses
``w(r) = (ν + 1) / (ν + (r / σ)²)``, with σ the fixed point of
``σ² = mean(w(r) r²)`` re-estimated at every Gauss–Newton iteration. Both compiled (numba),
sums in float64.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def student_t_weight(r2: float, inv_var: float, nu: float) -> float:
    """Weight ``(ν + 1) / (ν + r²/σ²)`` of a residual with square ``r2``, ``inv_var = 1/σ²``."""
    return (nu + 1.0) / (nu + r2 * inv_var)


@numba.njit(cache=True)
def student_t_scale(
    r: np.ndarray, nu: float, count: int, iterations: int = 3, sigma0: float = 0.0
) -> float:
    """Scale σ of the Student-t fit to the ``count`` valid residuals in ``r``.

    Entries of ``r`` that are exactly 0 beyond the valid ones (masked pixels) add nothing to
    the sums, so ``r`` may hold them. Fixed-point iteration from ``sigma0`` or, when it is 0,
    from the RMS. Returns a tiny positive value for an all-zero residual.
    """
    inv_n = 1.0 / max(count, 1)
    if sigma0 > 0.0:
        var = sigma0 * sigma0
    else:
        total = 0.0
        for x in r:
            total += np.float64(x) * x
        var = total * inv_n
    for _ in range(iterations):
        if var <= 1e-20:
            break
        inv_var = 1.0 / var
        total = 0.0
        for x in r:
            r2 = np.float64(x) * x
            total += r2 * student_t_weight(r2, inv_var, nu)
        var = total * inv_n
    return np.sqrt(max(var, 1e-20))
