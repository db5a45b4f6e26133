"""First-order low-pass of the gyro rates: :math:`{}^Q\\bar ω_Q → {}^Q\\hat ω_Q` (paper §3.2).

The estimate feeds the lever-arm term of eq. 4. The lab code runs, per IMU sample,
``ω̂ ← 0.8 ω̂ + 0.2 ω`` at ≈ 1080 Hz (docs/references.md [R-GYRO-LOWPASS-LAB]). This module
writes the same filter with a cutoff so it also holds for a variable time step Δt:

    ω̂ ← ω̂ + a (ω − ω̂),    a = 1 − exp(−2π f_c Δt)

(the exact discretisation of ``τ dω̂/dt = ω − ω̂`` for a sample held over Δt, τ = 1/(2π f_c)).
The lab's weight ``w`` at rate ``f_s`` is the cutoff ``f_c = −ln(1 − w)·f_s / (2π)``:
0.2 at 1080 Hz is 38.36 Hz (τ = 4.15 ms); see :meth:`GyroLowPassParams.from_sample_weight`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

LAB_IMU_RATE_HZ = 1080.0
"""IMU rate [Hz] assumed by the lab code (1/1080 s per sample)."""

LAB_SAMPLE_WEIGHT = 0.2
"""Weight of the new sample in the lab's ``ω̂ ← 0.8 ω̂ + 0.2 ω``."""


@dataclass(frozen=True)
class GyroLowPassParams:
    """Cutoff ``cutoff_hz`` [Hz] (> 0) of the first-order gyro low-pass."""

    cutoff_hz: float = -math.log(1.0 - LAB_SAMPLE_WEIGHT) * LAB_IMU_RATE_HZ / (2.0 * math.pi)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cutoff_hz) and self.cutoff_hz > 0.0):
            raise ValueError(f"cutoff_hz must be finite and > 0, got {self.cutoff_hz!r}")

    @classmethod
    def from_sample_weight(cls, weight: float, rate_hz: float) -> GyroLowPassParams:
        """The cutoff equivalent to ``ω̂ ← (1 − weight) ω̂ + weight ω`` at ``rate_hz`` [Hz]."""
        if not 0.0 < weight < 1.0:
            raise ValueError(f"weight must be in (0, 1), got {weight!r}")
        return cls(cutoff_hz=-math.log(1.0 - weight) * rate_hz / (2.0 * math.pi))

    @property
    def time_constant_s(self) -> float:
        """Time constant τ = 1/(2π f_c) [s]."""
        return 1.0 / (2.0 * math.pi * self.cutoff_hz)


STATE_SIZE = 6
"""Low-pass state: ω̂ (3) [rad/s], initialised (0/1), the Δt [s] the weight was computed for,
the weight ``a``."""


@numba.njit(cache=True)
def lowpass_update(s: np.ndarray, k: float, dt: float, wx: float, wy: float, wz: float) -> None:
    """One gyro sample [rad/s], ``dt`` [s] after the previous one, applied to the state ``s``
    (``STATE_SIZE``,) in place; ``k = −2π f_c``. The first sample initialises the state."""
    if s[3] == 0.0:
        s[0], s[1], s[2], s[3] = wx, wy, wz, 1.0
        return
    if dt != s[4]:
        s[4] = dt
        s[5] = -math.expm1(k * dt)
    a = s[5]
    s[0] += a * (wx - s[0])
    s[1] += a * (wy - s[1])
    s[2] += a * (wz - s[2])


class GyroLowPass:
    """Stateful first-order low-pass of a 3-vector rate [rad/s], one IMU sample per call.

    The step is compiled (:func:`lowpass_update`, also run by the estimator's 1 kHz path);
    the state lives in :attr:`state`. The first sample initialises it.
    """

    def __init__(self, params: GyroLowPassParams | None = None) -> None:
        self.params = params if params is not None else GyroLowPassParams()
        self.k = -2.0 * math.pi * self.params.cutoff_hz
        """``−2π f_c`` [rad/s], the constant of :func:`lowpass_update`."""
        self.state = np.zeros(STATE_SIZE)
        self.reset()

    def reset(self) -> None:
        """Forget the state; the next sample initialises it."""
        self.state[:] = (0.0, 0.0, 0.0, 0.0, -1.0, 0.0)

    @property
    def value(self) -> tuple[float, float, float]:
        """Current estimate ω̂ [rad/s] (zeros before the first sample)."""
        s = self.state.tolist()
        return (s[0], s[1], s[2])

    def update(self, dt: float, omega: tuple[float, float, float]) -> tuple[float, float, float]:
        """Feed one gyro sample ``omega`` [rad/s] taken ``dt`` [s] after the previous one."""
        lowpass_update(
            self.state, self.k, float(dt), float(omega[0]), float(omega[1]), float(omega[2])
        )
        return self.value
