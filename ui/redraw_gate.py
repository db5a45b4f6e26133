"""When a view redraws: a map only on a new revision of its model and at most ``max_rate_hz``
(:class:`RedrawGate`); the live plots and the window's text at most at a rate on a fixed grid
of the station clock (:class:`RateGrid`)."""

from __future__ import annotations

import math
from collections.abc import Callable


class RedrawGate:
    """Rate limit of a view fed by a revisioned model (the top-down and 3-D maps share it).

    clock       : seconds, monotonic.
    max_rate_hz : most redraws per second (> 0).
    """

    def __init__(self, clock: Callable[[], float], max_rate_hz: float) -> None:
        self.clock = clock
        self.set_max_rate_hz(max_rate_hz)
        self._drawn_at = float("-inf")
        self._shown_revision = -1
        self.redraws = 0
        """Redraws let through (tests read it to check the rate limit)."""

    def set_max_rate_hz(self, max_rate_hz: float) -> None:
        """Change the limit to ``max_rate_hz`` redraws per second (> 0)."""
        if not max_rate_hz > 0.0:
            raise ValueError(f"max_rate_hz must be > 0, got {max_rate_hz}")
        self.min_interval_s = 1.0 / max_rate_hz

    def due(self, revision: int) -> bool:
        """True (and counted as drawn now) when ``revision`` is new and the last redraw is at
        least ``min_interval_s`` old."""
        if revision == self._shown_revision:
            return False
        now = self.clock()
        if now - self._drawn_at < self.min_interval_s:
            return False
        self._drawn_at = now
        self._shown_revision = revision
        self.redraws += 1
        return True


class RateGrid:
    """Due times on a fixed grid of the caller's clock, at most ``max_hz`` per second: at 10 Hz
    and 30 ticks a second every third tick is due, whatever the ticks' jitter (a call late by
    less than a period is due and leaves the grid where it was); after a pause (a call more
    than a period late) that call is due at once and the grid starts again from it, one
    period on."""

    TOLERANCE = 1e-3
    """A call this fraction of a period before a grid point is due (ticks meant to fall on
    the grid, e.g. ``k / 30`` s, miss it by rounding)."""

    def __init__(self, tolerance: float = TOLERANCE) -> None:
        """``tolerance``: the fraction of a period a call may come early and be due (the grid
        stays anchored, so the mean rate stays at most ``max_hz``): a rate half the ticks'
        of a 33 ms timer needs more than the default, as every second tick is 0.7 ms early."""
        if not 0.0 <= tolerance < 0.5:
            raise ValueError(f"tolerance must be in [0, 0.5), got {tolerance}")
        self.tolerance = tolerance
        self._due_s = -math.inf

    def due(self, now_s: float, max_hz: float) -> bool:
        """True when the time ``now_s`` [s] has reached the next grid point (which moves on)."""
        period = 1.0 / max_hz
        if now_s < self._due_s - self.tolerance * period:
            return False
        following = self._due_s + period
        self._due_s = following if following > now_s else now_s + period
        return True

    def reset(self) -> None:
        """The next call is due."""
        self._due_s = -math.inf
