"""Uncertainty of relative poses for the keyframe refinement of the dense RGB-D odometry.

A pose estimate ``T_AB`` (4×4, takes A coordinates to B) from the Gauss–Newton of
:mod:`~drone_link.estimation.dvo.odometry` is ``T_AB = T̂_AB exp(ε)``, ε a twist ``(v, ω)``
in A coordinates (right perturbation, the solver's update ``T ← T exp(δ)⁻¹``) with
information matrix ``Λ`` (6×6; the Gauss–Newton Hessian at the optimum, Kerl, Sturm,
Cremers, IROS 2013, §IV). Chaining two such estimates ``T_AC = T_BC T_AB`` gives, to first
order (Barfoot & Furgale, "Associating Uncertainty with Three-Dimensional Poses", T-RO
2014, eq. 55 for the compounding of independent poses),

    ε_AC = Ad(T̂_AB⁻¹) ε_BC + ε_AB,   Σ_AC = Ad Σ_BC Adᵀ + Σ_AB,

with the adjoint ``Ad(T) = [[R, [p]× R], [0, R]]`` of ``T = [[R, p], [0, 1]]`` for twists
ordered ``(v, ω)`` (``T exp(ξ) T⁻¹ = exp(Ad(T) ξ)``).
"""

from __future__ import annotations

import numpy as np

from drone_link.frames import skew
from drone_link.se3 import invert_T


def adjoint(T: np.ndarray) -> np.ndarray:
    """Adjoint (6×6) of the rigid transform ``T`` (4×4) acting on twists ``(v, ω)``."""
    R = T[:3, :3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[:3, 3:] = skew(T[:3, 3]) @ R
    Ad[3:, 3:] = R
    return Ad


def pose_information(H: np.ndarray) -> np.ndarray:
    """Information (6×6) of the pose alone from the Gauss–Newton Hessian ``H`` (n×n, n ≥ 6,
    pose first, nuisance parameters such as the brightness ``(a, b)`` after): the Schur
    complement that marginalises the nuisance parameters."""
    if H.shape[0] == 6:
        return H.copy()
    A, B, C = H[:6, :6], H[:6, 6:], H[6:, 6:]
    return A - B @ np.linalg.solve(C, B.T)


def chained_information(T_AB: np.ndarray, info_AB: np.ndarray, info_BC: np.ndarray) -> np.ndarray:
    """Information (6×6) of ``T_AC = T_BC T_AB`` (twist in A coordinates) from independent
    estimates of ``T_AB`` (information ``info_AB``, twist in A) and ``T_BC`` (``info_BC``,
    twist in B); raises ``numpy.linalg.LinAlgError`` when either is singular."""
    Ad = adjoint(invert_T(T_AB))
    cov = Ad @ np.linalg.inv(info_BC) @ Ad.T + np.linalg.inv(info_AB)
    return np.linalg.inv(0.5 * (cov + cov.T))
