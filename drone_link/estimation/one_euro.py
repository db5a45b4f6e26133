"""The 1€ filter (Casiez, Roussel, Vogel, CHI 2012) for scalars and vectors, variable time step.

The paper filters the visual-odometry positions with it before differentiating them (eq. 2).
Per sample, with rate ``f = 1/Δt`` [Hz] taken from the timestamps:

    dx   = (x − x_ref)·f                      x_ref: previous filtered (or raw) value
    d̂x  ← d̂x + a(f_d)·(dx − d̂x)               derivative low-pass, cutoff f_d [Hz]
    f_c  = f_min + β·|d̂x|                     adaptive cutoff [Hz]
    x̂   ← x̂ + a(f_c)·(x − x̂),   a(f_c) = 1 / (1 + f / (2π f_c))

Vectors are filtered component by component (each component has its own cutoff), exactly
like one scalar filter per component, as the lab code did.

Derivative variant (:class:`DerivativeSource`): ``FILTERED`` takes ``x_ref`` as the previous
*filtered* value, like the PyPI reference ``OneEuroFilter`` 0.2.1 and the algorithm printed by
Casiez et al.; ``RAW`` takes the previous *raw* sample, as the original 2012 code and the
paper's lab code did. The default is ``FILTERED``; :data:`LAB_ONE_EURO` is the lab's setting.

Differences from the reference, on purpose: the timestamp ``t = 0`` is an ordinary time (the
reference treats it as "no timestamp"), and :meth:`OneEuroFilter.reset` forgets everything
(the reference keeps the last filtered value, which then leaks into the first derivative).
Like the reference, a timestamp that does not increase keeps the previous rate, and the first
sample is returned unchanged with a zero derivative estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import overload

import numpy as np

Value = float | np.ndarray
"""A filtered quantity: a scalar or an array of fixed shape."""


class DerivativeSource(Enum):
    """Which previous value the derivative ``dx`` is taken from."""

    FILTERED = "filtered"
    RAW = "raw"


@dataclass(frozen=True)
class OneEuroParams:
    """Parameters of the 1€ filter.

    Attributes
    ----------
    freq_hz : rate [Hz] assumed until two timestamps have been seen (> 0).
    min_cutoff_hz : cutoff at rest f_min [Hz] (> 0); lower removes more jitter.
    beta : speed coefficient β [Hz per (unit/s)] (≥ 0); higher reduces lag when moving.
    d_cutoff_hz : cutoff of the derivative low-pass f_d [Hz] (> 0).
    derivative : see :class:`DerivativeSource`.
    """

    freq_hz: float = 30.0
    min_cutoff_hz: float = 1.0
    beta: float = 0.0
    d_cutoff_hz: float = 1.0
    derivative: DerivativeSource = DerivativeSource.FILTERED

    def __post_init__(self) -> None:
        for name in ("freq_hz", "min_cutoff_hz", "d_cutoff_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"OneEuroParams.{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.beta) and self.beta >= 0.0):
            raise ValueError(f"OneEuroParams.beta must be finite and >= 0, got {self.beta!r}")


LAB_ONE_EURO = OneEuroParams(
    freq_hz=33.0,
    min_cutoff_hz=0.5,
    beta=1.0,
    d_cutoff_hz=1.0,
    derivative=DerivativeSource.RAW,
)
"""The lab's setting for VO positions and quaternion components (docs/references.md
[R-ONE-EURO-LAB])."""


def smoothing_factor(rate_hz: float, cutoff_hz: float | np.ndarray) -> float | np.ndarray:
    """Exponential-smoothing weight ``a = 1 / (1 + rate / (2π·cutoff))`` of the 1€ filter."""
    return 1.0 / (1.0 + rate_hz / (2.0 * math.pi * cutoff_hz))


class OneEuroFilter:
    """Stateful 1€ filter of a scalar or of a vector of fixed shape (component-wise).

    Call :meth:`update` once per sample with its timestamp ``t`` [s]. The output has the
    shape of the input (a Python ``float`` for a scalar input).
    """

    def __init__(self, params: OneEuroParams | None = None) -> None:
        self.params = params if params is not None else OneEuroParams()
        self.reset()

    def reset(self) -> None:
        """Forget the state: the next sample is returned unchanged."""
        self._rate_hz = self.params.freq_hz
        self._t_last: float | None = None
        self._x_hat: Value | None = None
        self._x_raw: Value = 0.0
        self._dx_hat: Value = 0.0

    @property
    def rate_hz(self) -> float:
        """Sampling rate [Hz] in use (from the last two increasing timestamps)."""
        return self._rate_hz

    @property
    def derivative(self) -> Value:
        """Low-passed derivative d̂x [unit/s] of the last update (0 before the second)."""
        return _copy(self._dx_hat)

    @overload
    def update(self, t: float, x: float) -> float: ...
    @overload
    def update(self, t: float, x: np.ndarray) -> np.ndarray: ...
    def update(self, t: float, x: float | np.ndarray) -> Value:
        """Filter the sample ``x`` taken at time ``t`` [s]; returns the filtered value
        (a ``float`` for a scalar ``x``, else a new array of the shape of ``x``)."""
        if self._t_last is not None and t > self._t_last:
            self._rate_hz = 1.0 / (t - self._t_last)
        self._t_last = t
        x_val: Value = float(x) if isinstance(x, float | int) else np.array(x, dtype=float)
        x_hat = self._x_hat
        if x_hat is None:
            self._x_hat = self._x_raw = x_val
            self._dx_hat = 0.0 * x_val
            return _copy(x_val)
        p = self.params
        rate = self._rate_hz
        x_ref = x_hat if p.derivative is DerivativeSource.FILTERED else self._x_raw
        dx_hat: Value = self._dx_hat + smoothing_factor(rate, p.d_cutoff_hz) * (
            (x_val - x_ref) * rate - self._dx_hat
        )
        speed = np.abs(dx_hat) if isinstance(dx_hat, np.ndarray) else abs(dx_hat)
        cutoff = p.min_cutoff_hz + p.beta * speed
        self._x_hat = x_hat + smoothing_factor(rate, cutoff) * (x_val - x_hat)
        self._dx_hat = dx_hat
        self._x_raw = x_val
        return _copy(self._x_hat)


def _copy(value: Value) -> Value:
    return value.copy() if isinstance(value, np.ndarray) else value
