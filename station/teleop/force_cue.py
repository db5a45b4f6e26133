"""Force cue of the haptic handle (paper §3.3, after Franchi et al. 2012b), pure and explicit.

The operator feels the difference between the command and its execution as estimated onboard:

    f_D = K_p p + K_d ṗ − w · K_e M⁺(c − ĉ)

p, ṗ   handle position [m] and velocity [m/s] in D (:mod:`station.teleop.mapping`);
c      the command of eq. 6–10, c = M p: v*_des in H [m/s] and yaw rate ψ̇* [rad/s];
ĉ      its execution as estimated onboard: v̂_H (``Estimate.v``, eq. 5) and the measured yaw
       rate (``Estimate.omega`` z);
M⁺     the pseudo-inverse of the linear part of eq. 6–10 (:func:`mismatch_D`);
w      the telemetry weight in [0, 1] (:func:`telemetry_weight`): 1 for fresh telemetry,
       fading linearly to 0 between ``fade_start_s`` and ``stale_after_s`` (200 ms) of age, and
       0 while the estimate is FAILED, the dead-man is released or the vehicle is not under
       the operator's velocity control (flight mode not ``FLYING``: on the ground, during the
       autonomous take-off and landing, after an emergency stop; the vehicle then ignores the
       command, so a mismatch says nothing about the operator's push).

K_p ≤ 0 is a centring spring, K_d ≤ 0 local damping, K_e ≥ 0 the push back: the lab's
formation-control cue f = K_p p + K_d ṗ + K_e (v̂ − λ p)/λ (docs/references.md
[R-HAPTIC-CUE-LAB]) with λ p replaced by the command map, since (v̂ − λ p)/λ = −M⁺(c − ĉ) for
the linear map c = λ p. The drone flies v*_des + v_obs (§3.1), so the mismatch also renders
the obstacle push.

Signs, in D (x away from the operator): the operator pushes the handle away (p_x > 0), the
command is forward along the camera heading α; while the drone is slower than commanded, or
pushed back by an obstacle, c − ĉ points forward, M⁺(c − ĉ) has x > 0 and the cue pulls the
handle back toward the operator (f_x < 0). A drone faster than commanded pulls the handle on.
Horizontal velocity across α cannot be commanded (eq. 6–7) and is not rendered.

The cue has one source, compiled (numba): :func:`cue_into` (with :func:`weight_of_age` and
:func:`mismatch_xyz`), which the haptic loop's per-cycle kernel
(:mod:`station.teleop.cycle_kernel`) calls; :func:`force_cue`, :func:`telemetry_weight` and
:func:`mismatch_D` are its thin callers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from drone_link.messages import Estimate, FlightMode, Health
from haptics.vectors import Vec3
from station.errors import StationError
from station.teleop.mapping import MappingParams

ZERO: Vec3 = (0.0, 0.0, 0.0)
CUE_CENTRING, CUE_DAMPING, CUE_MISMATCH, CUE_TOTAL, CUE_ERROR, CUE_WEIGHT = 0, 3, 6, 9, 12, 15
CUE_SIZE = 16
"""Layout of the cue's terms as :func:`cue_into` writes them (float64, from an offset): the
:class:`CueTerms` fields in order, 3 floats each, the weight last."""


class ForceCueError(StationError, ValueError):
    """Force-cue parameters out of range."""


@dataclass(frozen=True)
class ForceCueParams:
    """Gains of the cue and the telemetry fade (lab gains: docs/references.md
    [R-HAPTIC-CUE-LAB]).

    Attributes
    ----------
    k_p_N_per_m : K_p, centring spring [N/m] (≤ 0).
    k_d_Ns_per_m : K_d, damping [N·s/m] (≤ 0).
    k_e_N_per_m : K_e, mismatch gain [N/m] on M⁺(c − ĉ) [m] (≥ 0).
    fade_start_s : telemetry age [s] at which the mismatch term starts to fade (≥ 0).
    stale_after_s : telemetry age [s] from which the mismatch term is zero (> fade_start_s).
    """

    k_p_N_per_m: float = -20.0
    k_d_Ns_per_m: float = -5.0
    k_e_N_per_m: float = 100.0
    fade_start_s: float = 0.1
    stale_after_s: float = 0.2

    def __post_init__(self) -> None:
        for name in ("k_p_N_per_m", "k_d_Ns_per_m", "k_e_N_per_m", "fade_start_s"):
            if not math.isfinite(getattr(self, name)):
                raise ForceCueError(f"ForceCueParams.{name} must be finite")
        if self.k_p_N_per_m > 0.0 or self.k_d_Ns_per_m > 0.0:
            raise ForceCueError("K_p and K_d must be <= 0 (centring spring, damping)")
        if self.k_e_N_per_m < 0.0:
            raise ForceCueError(f"K_e must be >= 0, got {self.k_e_N_per_m}")
        if not 0.0 <= self.fade_start_s < self.stale_after_s < math.inf:
            raise ForceCueError(
                "need 0 <= fade_start_s < stale_after_s, got "
                f"{self.fade_start_s} and {self.stale_after_s}"
            )


@dataclass(frozen=True)
class CueTerms:
    """One evaluation of the cue, every force [N] in D.

    centring = K_p p, damping = K_d ṗ, mismatch = −w K_e M⁺(c − ĉ), total = their sum (not
    saturated: the loop saturates); ``error_D`` = M⁺(c − ĉ) [m]; ``weight`` = w.
    """

    centring: Vec3
    damping: Vec3
    mismatch: Vec3
    total: Vec3
    error_D: Vec3
    weight: float


@numba.njit(cache=True)
def mismatch_xyz(
    vx_cmd: float,
    vy_cmd: float,
    vz_cmd: float,
    yaw_rate_cmd: float,
    vx_exec: float,
    vy_exec: float,
    vz_exec: float,
    yaw_rate_exec: float,
    cos_alpha: float,
    sin_alpha: float,
    k_v: float,
    k_psi: float,
) -> tuple[float, float, float]:
    """M⁺(c − ĉ) [m, D] (:func:`mismatch_D`), with cos α, sin α of the heading and the gains
    k_v [1/s], k_ψ [rad/(s·m)] of eq. 6–10."""
    forward = (vx_cmd - vx_exec) * cos_alpha + (vy_cmd - vy_exec) * sin_alpha
    return forward / k_v, -(yaw_rate_cmd - yaw_rate_exec) / k_psi, -(vz_cmd - vz_exec) / k_v


def mismatch_D(
    v_cmd_H: Vec3,
    yaw_rate_cmd: float,
    v_exec_H: Vec3,
    yaw_rate_exec: float,
    alpha: float,
    mapping: MappingParams,
) -> Vec3:
    """M⁺(c − ĉ) [m, D]: the command error mapped back to a handle displacement.

    The pseudo-inverse of eq. 6–10's linear part (no deadband, no saturation, unlike
    :func:`station.teleop.mapping.device_from_command`, so a small error gives a small force):
    x = (e_x cos α + e_y sin α)/k_v, y = −e_ψ̇/k_ψ, z = −e_z/k_v for e = c − ĉ (velocities
    in H [m/s], yaw rates [rad/s]). The error across the heading α is dropped (least squares).
    """
    return mismatch_xyz(
        float(v_cmd_H[0]),
        float(v_cmd_H[1]),
        float(v_cmd_H[2]),
        float(yaw_rate_cmd),
        float(v_exec_H[0]),
        float(v_exec_H[1]),
        float(v_exec_H[2]),
        float(yaw_rate_exec),
        math.cos(alpha),
        math.sin(alpha),
        float(mapping.k_v),
        float(mapping.k_psi),
    )


@numba.njit(cache=True)
def weight_of_age(age_s: float, fade_start_s: float, stale_after_s: float) -> float:
    """w(age): 1 up to ``fade_start_s``, linear to 0 at ``stale_after_s``, 0 beyond [s]."""
    if not age_s <= stale_after_s:  # also NaN
        return 0.0
    if age_s <= fade_start_s:
        return 1.0
    return (stale_after_s - age_s) / (stale_after_s - fade_start_s)


def telemetry_weight(age_s: float, params: ForceCueParams) -> float:
    """w(age): 1 up to ``fade_start_s``, linear to 0 at ``stale_after_s``, 0 beyond [s]."""
    return weight_of_age(float(age_s), float(params.fade_start_s), float(params.stale_after_s))


def executed_command(estimate: Estimate) -> tuple[Vec3, float]:
    """ĉ from the onboard estimate: v̂ in H [m/s] and the yaw rate [rad/s] (ω̂ z of Q)."""
    return estimate.v, estimate.omega[2]


@numba.njit(cache=True)
def cue_into(
    out: np.ndarray,
    i: int,
    p: np.ndarray,
    v: np.ndarray,
    command: np.ndarray,
    executed: np.ndarray,
    gated_on: bool,
    age_s: float,
    cos_alpha: float,
    sin_alpha: float,
    k_v: float,
    k_psi: float,
    gains: np.ndarray,
) -> None:
    """The cue's terms (``CUE_*``) into ``out[i:i + CUE_SIZE]``.

    p, v : handle position [m] and velocity [m/s] in D (3,); command : c = (v*_des in H
    [m/s], ψ̇* [rad/s]) (4,); executed : ĉ alike (4,); gated_on : the mismatch term acts (the
    dead-man held, the vehicle flying or its mode unknown, an estimate there and not FAILED);
    age_s : the estimate's age [s]; cos α, sin α, k_v, k_ψ of eq. 6–10; gains : K_p, K_d,
    K_e, fade start, stale after of :class:`ForceCueParams` (5,).
    """
    kp, kd, ke = gains[0], gains[1], gains[2]
    weight = 0.0
    ex = ey = ez = 0.0
    if gated_on:
        weight = weight_of_age(age_s, gains[3], gains[4])
        ex, ey, ez = mismatch_xyz(
            command[0],
            command[1],
            command[2],
            command[3],
            executed[0],
            executed[1],
            executed[2],
            executed[3],
            cos_alpha,
            sin_alpha,
            k_v,
            k_psi,
        )
    g = -weight * ke
    error = (ex, ey, ez)
    for k in range(3):
        c, d, m = kp * p[k], kd * v[k], g * error[k]
        out[i + CUE_CENTRING + k] = c
        out[i + CUE_DAMPING + k] = d
        out[i + CUE_MISMATCH + k] = m
        out[i + CUE_TOTAL + k] = c + d + m
        out[i + CUE_ERROR + k] = error[k]
    out[i + CUE_WEIGHT] = weight


def cue_gains(params: ForceCueParams) -> np.ndarray:
    """The ``gains`` argument of :func:`cue_into` for ``params``."""
    return np.array(
        [
            params.k_p_N_per_m,
            params.k_d_Ns_per_m,
            params.k_e_N_per_m,
            params.fade_start_s,
            params.stale_after_s,
        ],
        dtype=float,
    )


def cue_terms(row: np.ndarray, i: int = 0) -> CueTerms:
    """The :class:`CueTerms` written by :func:`cue_into` at ``row[i:]``."""
    v = [float(x) for x in row[i : i + CUE_SIZE]]
    return CueTerms(
        (v[0], v[1], v[2]),
        (v[3], v[4], v[5]),
        (v[6], v[7], v[8]),
        (v[9], v[10], v[11]),
        (v[12], v[13], v[14]),
        v[15],
    )


def force_cue(
    p_D: Vec3,
    v_D: Vec3,
    command: tuple[Vec3, float],
    estimate: Estimate | None,
    age_s: float,
    deadman: bool,
    alpha: float,
    mapping: MappingParams,
    params: ForceCueParams,
    *,
    mode: FlightMode | None,
) -> CueTerms:
    """The cue at one servo cycle (:func:`cue_into`).

    Parameters
    ----------
    p_D, v_D : handle position [m] and velocity [m/s] in D.
    command : c = (v*_des in H [m/s], ψ̇* [rad/s]) sent for this handle position (zero while
        the dead-man is released).
    estimate : newest onboard estimate (None before the first).
    age_s : age of ``estimate`` on the station's clock [s].
    deadman : True while the dead-man button is held; released → centring and damping only.
    alpha : camera heading α [rad] (eq. 9).
    mode : the vehicle's newest flight mode (``/drone/status``); the mismatch term only while
        ``FLYING`` (module docstring), or None when the drone has not told it (no gating).
    """
    executed = np.zeros(4)
    if estimate is not None:
        v_exec, r_exec = executed_command(estimate)
        executed[:] = (*v_exec, r_exec)
    out = np.empty(CUE_SIZE)
    cue_into(
        out,
        0,
        np.asarray(p_D, dtype=float),
        np.asarray(v_D, dtype=float),
        np.array([*command[0], command[1]], dtype=float),
        executed,
        bool(deadman and cue_gate(estimate, mode)),
        float(age_s),
        math.cos(alpha),
        math.sin(alpha),
        float(mapping.k_v),
        float(mapping.k_psi),
        cue_gains(params),
    )
    return cue_terms(out)


def operated(mode: FlightMode | None) -> bool:
    """Whether the vehicle flies under the operator's velocity command: ``FLYING``, or its
    mode not told yet (no gating)."""
    return mode is None or mode is FlightMode.FLYING


def estimate_usable(estimate: Estimate | None) -> bool:
    """Whether an estimate may drive the mismatch term: there, and not FAILED."""
    return estimate is not None and estimate.health is not Health.FAILED


def cue_gate(estimate: Estimate | None, mode: FlightMode | None) -> bool:
    """Whether the mismatch term may act while the dead-man is held."""
    return operated(mode) and estimate_usable(estimate)
