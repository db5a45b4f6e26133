"""Software force limit and force ramp-in shared by every device (pure, explicit time).

A force request ``f_D`` [N] becomes the force sent to the device as

    f_sent = s(t) · sat(f_D),   sat(f) = f · min(1, F_max / |f|),
    s(t) = clip((t − t_enable) / T_ramp, 0, 1)

while forces are enabled, and zero while they are disabled or when the request is not finite.
The ramp avoids a step in force when the operator enables forces with the handle off-centre.

The formulas are compiled (numba, :func:`saturate_xyz`, :func:`ramp_gain`,
:func:`shape_into`): the haptic loop's per-cycle kernel (:mod:`station.teleop.cycle_kernel`)
calls them on the shaper's state array (:attr:`ForceShaper.state`, layout ``SHAPER_*``), and
:class:`ForceShaper` and :func:`saturate` are their thin Python callers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from haptics.vectors import Vec3

ZERO: Vec3 = (0.0, 0.0, 0.0)

SHAPER_T_ENABLE, SHAPER_F, SHAPER_MAX_FORCE, SHAPER_RAMP_S, SHAPER_SIZE = 0, 1, 4, 5, 6
"""Layout of :attr:`ForceShaper.state` (float64): the time forces were enabled [s] (NaN while
disabled), the force last sent [N, D] (3), the norm limit [N] and the ramp time [s]."""


@dataclass(frozen=True)
class ForceLimits:
    """Limits applied in software before a force reaches a device.

    max_force_N : norm limit [N] (omega.6: 12 N continuous).
    ramp_time_s : duration [s] of the linear ramp-in after forces are enabled (0 = none).
    """

    max_force_N: float = 12.0
    ramp_time_s: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_force_N) and self.max_force_N > 0.0):
            raise ValueError(f"max_force_N must be finite and > 0, got {self.max_force_N}")
        if not (math.isfinite(self.ramp_time_s) and self.ramp_time_s >= 0.0):
            raise ValueError(f"ramp_time_s must be finite and >= 0, got {self.ramp_time_s}")


@numba.njit(cache=True)
def saturate_xyz(fx: float, fy: float, fz: float, max_force_N: float) -> Vec3:
    """(fx, fy, fz) [N] scaled down to norm ``max_force_N`` if longer (direction kept); zero
    if not finite."""
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not math.isfinite(n):
        return 0.0, 0.0, 0.0
    if n <= max_force_N:
        return fx, fy, fz
    s = max_force_N / n
    return fx * s, fy * s, fz * s


def saturate(f: Vec3, max_force_N: float) -> Vec3:
    """``f`` scaled down to norm ``max_force_N`` if longer (direction kept); zero if not finite."""
    return saturate_xyz(float(f[0]), float(f[1]), float(f[2]), float(max_force_N))


@numba.njit(cache=True)
def ramp_gain(t: float, t_enable: float, ramp_time_s: float) -> float:
    """Ramp factor s(t) in [0, 1]: 0 at ``t_enable``, 1 after ``ramp_time_s``."""
    if ramp_time_s <= 0.0:
        return 1.0
    return min(1.0, max(0.0, (t - t_enable) / ramp_time_s))


@numba.njit(cache=True)
def shape_into(state: np.ndarray, fx: float, fy: float, fz: float, t: float) -> None:
    """The force to send at time ``t`` [s] for the request (fx, fy, fz) [N, D], written to
    ``state[SHAPER_F:SHAPER_F + 3]``: zero while disabled (``state[SHAPER_T_ENABLE]`` NaN)."""
    t_enable = state[SHAPER_T_ENABLE]
    if math.isnan(t_enable):
        state[SHAPER_F] = state[SHAPER_F + 1] = state[SHAPER_F + 2] = 0.0
        return
    s = ramp_gain(t, t_enable, state[SHAPER_RAMP_S])
    fx, fy, fz = saturate_xyz(fx, fy, fz, state[SHAPER_MAX_FORCE])
    state[SHAPER_F] = fx * s
    state[SHAPER_F + 1] = fy * s
    state[SHAPER_F + 2] = fz * s


class ForceShaper:
    """Enable state plus :func:`saturate` and :func:`ramp_gain`: the force a device may send,
    and the force last sent; all in :attr:`state` (layout ``SHAPER_*``)."""

    def __init__(self, limits: ForceLimits) -> None:
        self.limits = limits
        self.state = np.zeros(SHAPER_SIZE)
        """Enable time, force sent, limit and ramp (``SHAPER_*``); compiled loops write it."""
        self.state[SHAPER_T_ENABLE] = math.nan
        self.state[SHAPER_MAX_FORCE] = limits.max_force_N
        self.state[SHAPER_RAMP_S] = limits.ramp_time_s

    @property
    def enabled(self) -> bool:
        """True between :meth:`enable` and :meth:`disable`."""
        return not math.isnan(self.state[SHAPER_T_ENABLE])

    @property
    def sent(self) -> Vec3:
        """The force last sent [N, D] (zero after :meth:`disable`)."""
        s = self.state
        return (float(s[SHAPER_F]), float(s[SHAPER_F + 1]), float(s[SHAPER_F + 2]))

    def enable(self, t: float) -> None:
        """Start the ramp-in at time ``t`` [s] (no effect if already enabled)."""
        if not self.enabled:
            self.state[SHAPER_T_ENABLE] = t

    def disable(self) -> None:
        """Forces off: :meth:`shape` returns zero until the next :meth:`enable`."""
        self.state[SHAPER_T_ENABLE] = math.nan
        self.state[SHAPER_F : SHAPER_F + 3] = 0.0

    def shape(self, f_D: Vec3, t: float) -> Vec3:
        """The force [N, D] to send at time ``t`` [s] for the request ``f_D`` (kept as
        :attr:`sent`)."""
        shape_into(self.state, float(f_D[0]), float(f_D[1]), float(f_D[2]), float(t))
        return self.sent
