"""Robust weights of the photometric residuals (Kerl et al. 2013).

The residuals are modelled as Student-t distributed with ν degrees of freedom (ν = 5 in the
paper) and scale σ; iteratively re-weighted least squares uses
``w(r) = (ν + 1) / (ν + (r / σ)²)``, with σ the fixed point of
``σ² = mean(w(r) r²)`` re-estimated at every Gauss–Newton iteration.
"""

from __future__ import annotations

import numpy as np


def student_t_weights(r: np.ndarray, sigma: float, nu: float) -> np.ndarray:
    """Weights ``(ν + 1) / (ν + (r/σ)²)`` of residuals ``r`` (float32 in, float32 out)."""
    s = np.float32(1.0 / (sigma * sigma))
    return np.float32(nu + 1.0) / (np.float32(nu) + (r * r) * s)


def student_t_scale(
    r: np.ndarray, nu: float, count: int, iterations: int = 3, sigma0: float = 0.0
) -> float:
    """Scale σ of the Student-t fit to the ``count`` valid residuals in ``r``.

    Entries of ``r`` that are exactly 0 beyond the valid ones (masked pixels) add nothing to
    the sums, so ``r`` may hold them. Fixed-point iteration from ``sigma0`` or, when it is 0,
    from the RMS. Returns a tiny positive value for an all-zero residual.
    """
    r2 = r * r
    inv_n = 1.0 / max(count, 1)
    var = float(sigma0 * sigma0) if sigma0 > 0.0 else float(r2.sum()) * inv_n
    for _ in range(iterations):
        if var <= 1e-20:
            break
        var = float(np.dot(r2, (nu + 1.0) / (nu + r2 * np.float32(1.0 / var)))) * inv_n
    return float(np.sqrt(max(var, 1e-20)))
