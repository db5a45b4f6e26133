"""What the bridge's estimator gets from the board's IMU stream: rate and arrival gaps
(docs/real_vehicle.md, Measured)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass
class ImuStats:
    """Counts of the ``HIGHRES_IMU`` samples received (mutable statistics)."""

    samples: int = 0
    first_t: float = math.nan
    last_t: float = math.nan
    gaps_s: deque[float] = field(default_factory=lambda: deque(maxlen=5000))
    """Wall-clock time [s] between consecutive arrivals (bursts and stalls of delivery)."""
    last_arrival: float = math.nan

    def add(self, t: float, arrival: float) -> None:
        """One sample of board time ``t`` [s] that arrived at wall time ``arrival`` [s]."""
        self.samples += 1
        if self.samples == 1:
            self.first_t = t
        self.last_t = t
        if math.isfinite(self.last_arrival):
            self.gaps_s.append(arrival - self.last_arrival)
        self.last_arrival = arrival

    @property
    def rate_hz(self) -> float:
        """Samples per second of board time."""
        span = self.last_t - self.first_t
        return (self.samples - 1) / span if self.samples > 1 and span > 0 else 0.0

    def gap_s(self, q: float) -> float:
        """The ``q`` quantile (0–1) of the arrival gaps [s] (NaN before two samples)."""
        return float(np.quantile(self.gaps_s, q)) if self.gaps_s else math.nan
