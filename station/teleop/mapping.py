"""Operator command mapping M (paper eq. 6–10): haptic handle position p_D → commands in H.

Device frame D
--------------
Origin at the handle's rest position; **x away from the operator, y to the operator's left,
z up** (right-handed). With this D the paper's signs give the intuitive behaviour:

    ṽ_x = k_v p_x cos α     (eq. 6)    push away   → fly forward along the camera heading α
    ṽ_y = k_v p_x sin α     (eq. 7)
    ṽ_z = −k_v p_z          (eq. 8)    lift handle → climb (ṽ_z < 0 is up in NED H)
    ψ̇   = −k_ψ p_y          (eq. 10)   handle right (p_y < 0) → ψ̇ > 0, clockwise from above

with α = atan2(r21, r11) of :math:`R_C^Q` (eq. 9, :func:`drone_link.frames.camera_heading`).
The paper calls D "NED"; read literally (y right, z down) its eq. 8 and 10 would climb on a
push down and yaw left on a push right, hence the explicit D above (docs/mapping.md).

The Force Dimension SDK reports positions in its own frame (+x toward the operator, +y to the
operator's right, +z up), so D = R_z(π)·SDK; the device drivers convert
(:mod:`haptics.frames`) and this module takes positions already in D.

Shaping, per axis of p_D: a deadband ``d`` that shifts the characteristic (continuous,
``p → sign(p)·max(|p| − d, 0)``), the gains, then saturation of the forward speed along α,
of the vertical speed and of the yaw rate. :func:`device_from_command` is the inverse
M⁺ used by the force cue: the smallest handle deflection that yields a command (the part of
a horizontal velocity across the heading α is dropped, i.e. least squares).

All functions accept one position ``(3,)`` or a batch ``(N, 3)``. Eq. 6–10 has one source,
:func:`command_xyz` (one position as floats), compiled (numba): the haptic loop's per-cycle
kernel (:mod:`station.teleop.cycle_kernel`) calls it, and :func:`command_from_device` is its
thin caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from drone_link.messages import Command
from station.errors import StationError


class MappingError(StationError, ValueError):
    """Mapping parameters or inputs out of range."""


@dataclass(frozen=True)
class MappingParams:
    """Gains and limits of eq. 6–10.

    Defaults for the omega.6 (±0.075 m): full deflection gives 0.70 m/s forward
    (k_v·(0.075 − d)), 0.5 m/s vertical (saturated) and 48 °/s of yaw rate.

    Attributes
    ----------
    k_v : velocity gain [1/s] of eq. 6–8 (> 0).
    k_psi : yaw-rate gain [rad/(s·m)] of eq. 10 (> 0).
    deadband_m : per-axis deadband on p_D [m] (≥ 0).
    v_forward_max : limit on |k_v p_x| along the heading [m/s] (> 0).
    v_vertical_max : limit on |ṽ_z| [m/s] (> 0).
    yaw_rate_max : limit on |ψ̇| [rad/s] (> 0).
    """

    k_v: float = 10.0
    k_psi: float = 12.0
    deadband_m: float = 0.005
    v_forward_max: float = 1.0
    v_vertical_max: float = 0.5
    yaw_rate_max: float = math.radians(60.0)

    def __post_init__(self) -> None:
        positive = ("k_v", "k_psi", "v_forward_max", "v_vertical_max", "yaw_rate_max")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise MappingError(f"MappingParams.{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.deadband_m) and self.deadband_m >= 0.0):
            raise MappingError(f"MappingParams.deadband_m must be >= 0, got {self.deadband_m!r}")

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        """(k_v, k_psi, deadband_m, v_forward_max, v_vertical_max, yaw_rate_max), the
        arguments of :func:`command_xyz` after the position and the heading."""
        return (
            float(self.k_v),
            float(self.k_psi),
            float(self.deadband_m),
            float(self.v_forward_max),
            float(self.v_vertical_max),
            float(self.yaw_rate_max),
        )


@numba.njit(cache=True, inline="always")
def _deadband_1(x: float, width: float) -> float:
    if x > width:
        return x - width
    if x < -width:
        return x + width
    return 0.0


@numba.njit(cache=True, inline="always")
def _clamp(x: float, limit: float) -> float:
    return -limit if x < -limit else (limit if x > limit else x)


@numba.njit(cache=True)
def command_xyz(
    px: float,
    py: float,
    pz: float,
    cos_alpha: float,
    sin_alpha: float,
    k_v: float,
    k_psi: float,
    deadband_m: float,
    v_forward_max: float,
    v_vertical_max: float,
    yaw_rate_max: float,
) -> tuple[float, float, float, float]:
    """Eq. 6–10 for one handle position p_D [m] (finite; not checked): (ṽ_x, ṽ_y, ṽ_z) in
    NED H [m/s] and ψ̇ [rad/s], positive clockwise from above. ``cos_alpha``, ``sin_alpha``:
    of the camera heading α of eq. 9; then the :class:`MappingParams` fields in order."""
    forward = _clamp(k_v * _deadband_1(px, deadband_m), v_forward_max)
    v_z = _clamp(-k_v * _deadband_1(pz, deadband_m), v_vertical_max)
    yaw_rate = _clamp(-k_psi * _deadband_1(py, deadband_m), yaw_rate_max)
    return forward * cos_alpha, forward * sin_alpha, v_z, yaw_rate


@numba.njit(cache=True)
def _commands_into(
    p: np.ndarray,
    cos_alpha: float,
    sin_alpha: float,
    params: tuple[float, float, float, float, float, float],
    v_H: np.ndarray,
    yaw_rate: np.ndarray,
) -> None:
    k_v, k_psi, d, vf, vz, yaw = params
    for i in range(p.shape[0]):
        v_H[i, 0], v_H[i, 1], v_H[i, 2], yaw_rate[i] = command_xyz(
            p[i, 0], p[i, 1], p[i, 2], cos_alpha, sin_alpha, k_v, k_psi, d, vf, vz, yaw
        )


def command_from_device(
    p_D: np.ndarray, alpha: float, params: MappingParams
) -> tuple[np.ndarray, np.ndarray | float]:
    """Eq. 6–10: commanded velocity ṽ in H [m/s] and yaw rate ψ̇ [rad/s] from p_D [m].

    Parameters
    ----------
    p_D : (3,) or (N, 3) handle position in D [m].
    alpha : camera heading α [rad] of eq. 9 (positive to the right of the nose).
    params : gains and limits.

    Returns
    -------
    v_H : (3,) or (N, 3), NED H.
    yaw_rate : float or (N,), positive clockwise seen from above.
    """
    p = np.asarray(p_D, dtype=float)
    flat = np.ascontiguousarray(p.reshape(-1, 3))
    v_H = np.empty(flat.shape)
    yaw_rate = np.empty(flat.shape[0])
    _commands_into(flat, math.cos(alpha), math.sin(alpha), params.as_tuple(), v_H, yaw_rate)
    if p.ndim == 1:
        return v_H[0], float(yaw_rate[0])
    return v_H.reshape(p.shape), yaw_rate.reshape(p.shape[:-1])


def device_from_command(
    v_H: np.ndarray, yaw_rate: np.ndarray | float, alpha: float, params: MappingParams
) -> np.ndarray:
    """M⁺: the smallest handle position p_D [m] whose command is (v_H, ψ̇) (see module doc).

    ``command_from_device(device_from_command(v, r)) == (v, r)`` for every command M can
    produce; commands beyond the limits map to the deflection where saturation begins.
    """
    v = np.asarray(v_H, dtype=float)
    forward = v[..., 0] * math.cos(alpha) + v[..., 1] * math.sin(alpha)
    forward = np.clip(forward, -params.v_forward_max, params.v_forward_max)
    v_z = np.clip(v[..., 2], -params.v_vertical_max, params.v_vertical_max)
    rate = np.clip(np.asarray(yaw_rate, dtype=float), -params.yaw_rate_max, params.yaw_rate_max)
    p = np.empty(v.shape)
    p[..., 0] = forward / params.k_v
    p[..., 1] = -rate / params.k_psi
    p[..., 2] = -v_z / params.k_v
    return np.sign(p) * (np.abs(p) + params.deadband_m)


def command_message(t: float, p_D: np.ndarray, alpha: float, params: MappingParams) -> Command:
    """The :class:`~drone_link.messages.Command` at time ``t`` [s] for one handle position."""
    v_H, yaw_rate = command_from_device(p_D, alpha, params)
    vx, vy, vz = (float(c) for c in v_H)
    return Command(t=t, v_des=(vx, vy, vz), yaw_rate=float(yaw_rate))
