"""Software force limit and force ramp-in shared by every device (pure, explicit time).

A force request ``f_D`` [N] becomes the force sent to the device as

    f_sent = s(t) · sat(f_D),   sat(f) = f · min(1, F_max / |f|),
    s(t) = clip((t − t_enable) / T_ramp, 0, 1)

while forces are enabled, and zero while they are disabled or when the request is not finite.
The ramp avoids a step in force when the operator enables forces with the handle off-centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)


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


def saturate(f: Vec3, max_force_N: float) -> Vec3:
    """``f`` scaled down to norm ``max_force_N`` if longer (direction kept); zero if not finite."""
    n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    if not math.isfinite(n):
        return ZERO
    if n <= max_force_N:
        return (float(f[0]), float(f[1]), float(f[2]))
    s = max_force_N / n
    return (f[0] * s, f[1] * s, f[2] * s)


def ramp_gain(t: float, t_enable: float, ramp_time_s: float) -> float:
    """Ramp factor s(t) in [0, 1]: 0 at ``t_enable``, 1 after ``ramp_time_s``."""
    if ramp_time_s <= 0.0:
        return 1.0
    return min(1.0, max(0.0, (t - t_enable) / ramp_time_s))


class ForceShaper:
    """Enable state plus :func:`saturate` and :func:`ramp_gain`: the force a device may send."""

    def __init__(self, limits: ForceLimits) -> None:
        self.limits = limits
        self._t_enable: float | None = None

    @property
    def enabled(self) -> bool:
        """True between :meth:`enable` and :meth:`disable`."""
        return self._t_enable is not None

    def enable(self, t: float) -> None:
        """Start the ramp-in at time ``t`` [s] (no effect if already enabled)."""
        if self._t_enable is None:
            self._t_enable = t

    def disable(self) -> None:
        """Forces off: :meth:`shape` returns zero until the next :meth:`enable`."""
        self._t_enable = None

    def shape(self, f_D: Vec3, t: float) -> Vec3:
        """The force [N, D] to send at time ``t`` [s] for the request ``f_D``."""
        if self._t_enable is None:
            return ZERO
        s = ramp_gain(t, self._t_enable, self.limits.ramp_time_s)
        f = saturate(f_D, self.limits.max_force_N)
        return (f[0] * s, f[1] * s, f[2] * s)
