"""Barometric height of the MK board (pressure sensor MPX4115A, paper §2 v): the height of O_Q
above its start, which over the arena's flat floor is the height above ground that the
flight-mode machine uses for take-off and landing.

Reading: ``h = (z_W - z_W0) + d + n`` [m] with a drift d doing a random walk
(``d ← d + σ_d √dt · N(0, 1)``, pressure and temperature changes) and white noise n of
σ ``noise_std_m``, quantised to ``resolution_m``. The numbers are assumed (the MK amplifies
the MPX4115A's 46 mV/kPa onto its 10-bit ADC; 1 hPa ≈ 8.3 m, so a few cm is what a filtered
MK altitude shows); see docs/simulator.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drone_link.sim.dynamics import VehicleState


@dataclass(frozen=True)
class BarometerParams:
    """Noise of the barometric height."""

    rate_hz: float = 50.0
    noise_std_m: float = 0.04
    drift_std_m_per_sqrt_s: float = 0.005
    resolution_m: float = 0.01


class Barometer:
    """Height above the start point [m]; one :meth:`sample` per barometer period."""

    def __init__(self, z0_W: float, params: BarometerParams | None = None) -> None:
        self.params = params or BarometerParams()
        self.z0_W = z0_W
        self.drift_m = 0.0

    @classmethod
    def at_start(cls, state: VehicleState, params: BarometerParams | None = None) -> Barometer:
        """Zeroed at the height of ``state`` (the vehicle on the floor before take-off)."""
        return cls(float(state.p_W[2]), params)

    def sample(self, dt: float, state: VehicleState, rng: np.random.Generator) -> float:
        """Height reading [m] for the true ``state``; ``dt`` [s] since the previous sample."""
        p = self.params
        z = rng.standard_normal(2)
        self.drift_m += p.drift_std_m_per_sqrt_s * math.sqrt(dt) * float(z[0])
        h = float(state.p_W[2]) - self.z0_W + self.drift_m + p.noise_std_m * float(z[1])
        return round(h / p.resolution_m) * p.resolution_m
