"""The board's clock seen from the companion: MAVLink ``TIMESYNC`` exchanges, NTP-style
(docs/real_vehicle.md, [R-MAVLINK-TIMESYNC], [R-NTP]).

The companion sends a request stamped with its own clock ``ts1``; the board answers with its
clock ``tc1`` and the request's ``ts1``; the reply arrives at ``t_rx``. Assuming the two legs
take equally long, the board read ``tc1`` at the companion's midpoint ``(ts1 + t_rx) / 2``,
wrong by at most half the round trip ``t_rx − ts1``. :class:`ClockSync` keeps the recent
exchanges and fits the rate of ``t_board = offset + rate · t_companion`` by least squares on
the exchanges of the shortest round trips (the ones a busy host or link delayed least; NTP's
clock filter keeps the minimum-delay sample for the same reason), then anchors the offset on
the shortest round trip of the newest few exchanges, so that a clock whose pace varies (a
simulated board falling behind on a loaded host) is followed within a second. The rate
absorbs a board crystal's drift (tens of ppm) and a simulated board paced slower than the
wall clock (``fc-sim --speed``); over a short span the rate is taken as 1.

Pure: times in, estimates out; no clock of its own.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClockSyncParams:
    """window: exchanges kept; best_fraction: the share of them, by shortest round trip, whose
    rate is fitted; anchor: the newest exchanges the offset is anchored on (the shortest
    round trip of them); min_rate_span_s [s]: companion time the kept exchanges must span
    before the rate is fitted (below it the rate is 1); max_rtt_s [s]: longer round trips
    are dropped."""

    window: int = 24
    best_fraction: float = 0.5
    anchor: int = 8
    min_rate_span_s: float = 1.5
    max_rtt_s: float = 0.5

    def __post_init__(self) -> None:
        if not (self.window >= 2 and 0.0 < self.best_fraction <= 1.0 and self.anchor >= 1):
            raise ValueError(
                f"window must be >= 2, best_fraction in (0, 1] and anchor >= 1: {self}"
            )
        if not (self.min_rate_span_s > 0.0 and self.max_rtt_s > 0.0):
            raise ValueError(f"min_rate_span_s and max_rtt_s must be > 0: {self}")


@dataclass(frozen=True)
class ClockMap:
    """``t_board = offset_s + rate · t_companion`` [s]; ``rtt_s``: the shortest round trip of
    the fit (the mapping's error is at most half of it, plus the delay asymmetry)."""

    offset_s: float
    rate: float
    rtt_s: float
    samples: int

    def to_board(self, t_companion: float) -> float:
        """A companion time [s] on the board's clock [s]."""
        return self.offset_s + self.rate * t_companion


class ClockSync:
    """Running estimate of the board's clock from ``TIMESYNC`` exchanges (module docstring)."""

    def __init__(self, params: ClockSyncParams | None = None) -> None:
        self.params = params or ClockSyncParams()
        self._exchanges: deque[tuple[float, float, float]] = deque(maxlen=self.params.window)
        """(companion midpoint, board time, round trip) [s]."""
        self.map: ClockMap | None = None
        """The current mapping (None before the first exchange)."""

    def on_exchange(self, t_sent: float, t_board: float, t_received: float) -> ClockMap | None:
        """One answered request: sent at ``t_sent`` and received at ``t_received`` on the
        companion's clock [s], ``t_board`` the board's answer [s]. Returns the new mapping
        (unchanged when the exchange is refused: negative or too long a round trip)."""
        rtt = t_received - t_sent
        if not (0.0 <= rtt <= self.params.max_rtt_s) or not math.isfinite(t_board):
            return self.map
        self._exchanges.append((0.5 * (t_sent + t_received), t_board, rtt))
        self.map = self._fit()
        return self.map

    def _fit(self) -> ClockMap:
        rows = np.asarray(self._exchanges)
        keep = max(2, math.ceil(self.params.best_fraction * len(rows)))
        best = rows[np.argsort(rows[:, 2], kind="stable")[:keep]]
        t_c, t_b = best[:, 0], best[:, 1]
        span = float(t_c.max() - t_c.min()) if len(best) > 1 else 0.0
        rate = 1.0
        if span >= self.params.min_rate_span_s:
            rate = float(np.polyfit(t_c - t_c.mean(), t_b, 1)[0])
        recent = rows[-self.params.anchor :]
        t_c0, t_b0, rtt = recent[int(np.argmin(recent[:, 2]))]
        return ClockMap(float(t_b0 - rate * t_c0), rate, float(rtt), len(rows))
