"""Statistics of the servo loop's measured periods, cheap enough to summarise every 100 ms.

:class:`PeriodStats` keeps the ``capacity`` newest periods [s] in a preallocated ring and,
beside it, a histogram of the same window in bins of ``resolution_s`` (1 µs) up to
``range_s`` (10 ms): :meth:`PeriodStats.tick` moves one count in and one out, so
:meth:`PeriodStats.summary` reads p50 / p99 / p99.9 from a cumulative sum of the bins (≈ 10 k
integers) instead of partitioning the whole window (``numpy.percentile`` on 10 000 periods
took ≈ 0.4 ms of the loop thread here, ten times a second, and delayed the cycle it ran in:
docs/haptics.md, CPU cost). The percentiles are those of ``numpy.percentile`` (linear
interpolation between order statistics) with the j-th of the c periods of a bin taken at
(j + ½)/c of the bin's width, so within ``resolution_s`` (and a loop that holds its period to
well under a bin reports it to about that: not a bin centre); when one falls at or above
``range_s`` (a stalled loop) they are computed exactly from the ring.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass

import numpy as np

_QUANTILES = (0.5, 0.99, 0.999)


@dataclass(frozen=True)
class PeriodSummary:
    """Loop period statistics over the retained window [s] and cumulative counters."""

    count: int
    p50_s: float
    p99_s: float
    p999_s: float
    max_s: float
    gaps: int
    """Periods above ``gap_s`` since the start (not only in the window)."""
    gap_s: float

    def line(self) -> str:
        """One human line: p50/p99/p99.9/max in ms and the gap count."""
        return (
            f"p50 {1e3 * self.p50_s:.3f} ms, p99 {1e3 * self.p99_s:.3f} ms, "
            f"p99.9 {1e3 * self.p999_s:.3f} ms, max {1e3 * self.max_s:.3f} ms, "
            f"{self.gaps} gaps > {1e3 * self.gap_s:.0f} ms over {self.count} periods"
        )


class PeriodStats:
    """Preallocated ring of measured periods [s] (``capacity`` newest), their histogram
    (bins of ``resolution_s`` up to ``range_s``), a gap counter and the all-time max."""

    def __init__(
        self,
        capacity: int = 1 << 16,
        gap_s: float = 5e-3,
        resolution_s: float = 1e-6,
        range_s: float = 0.01,
    ) -> None:
        if capacity < 1 or not 0.0 < resolution_s < range_s < math.inf:
            raise ValueError(f"need capacity >= 1 and 0 < resolution_s < range_s, got {capacity}")
        self._ring = array("d", bytes(8 * capacity))
        self._bins = array("q", bytes(8 * capacity))
        """Bin of each period in the ring."""
        self._top = math.ceil(range_s / resolution_s)
        """Index of the overflow bin (periods at or above ``range_s``)."""
        self._counts = array("q", bytes(8 * (self._top + 1)))
        self._per_bin = 1.0 / resolution_s
        self.resolution_s = resolution_s
        self._n = 0
        self._ranks_n = 0
        self._rank_frac = self._rank_targets = np.zeros(0)
        """Order statistics of the quantiles for a window of ``_ranks_n`` periods."""
        self._last: float | None = None
        self.gap_s = gap_s
        self.gaps = 0
        self.max_s = 0.0

    def tick(self, t: float) -> None:
        """Record a cycle that started at ``t`` [s] (the period is from the previous one)."""
        last, self._last = self._last, t
        if last is None:
            return
        dt = t - last
        n, size = self._n, len(self._ring)
        i = n % size
        b = min(max(int(dt * self._per_bin), 0), self._top)
        counts = self._counts
        if n >= size:
            counts[self._bins[i]] -= 1
        counts[b] += 1
        self._bins[i] = b
        self._ring[i] = dt
        self._n = n + 1
        if dt > self.gap_s:
            self.gaps += 1
        if dt > self.max_s:
            self.max_s = dt

    @property
    def count(self) -> int:
        """Periods recorded since the start."""
        return self._n

    def periods(self) -> np.ndarray:
        """The retained periods [s], oldest first (a copy)."""
        ring = np.frombuffer(self._ring, dtype=np.float64)
        n, size = self._n, ring.size
        if n <= size:
            return ring[:n].copy()
        i = n % size
        return np.concatenate((ring[i:], ring[:i]))

    def summary(self) -> PeriodSummary:
        """Percentiles of the retained window, the all-time max and gap count."""
        n = min(self._n, len(self._ring))
        if n == 0:
            nan = math.nan
            return PeriodSummary(0, nan, nan, nan, nan, self.gaps, self.gap_s)
        if n != self._ranks_n:  # the window fills up once; then the ranks stay
            self._ranks_n, ranks = n, np.array(_QUANTILES) * (n - 1)
            below = np.floor(ranks)
            self._rank_frac = ranks - below
            self._rank_targets = np.concatenate((below, np.ceil(ranks))) + 1.0
        counts = np.frombuffer(self._counts, dtype=np.int64)
        cumulative = np.cumsum(counts)
        targets = self._rank_targets
        bins = np.searchsorted(cumulative, targets)
        if bins[-1] >= self._top:  # a stalled loop: exact, from the ring
            values = np.percentile(self.periods(), [100.0 * q for q in _QUANTILES])
        else:  # the j-th of a bin's c periods at (j + 1/2)/c of its width
            in_bin = counts[bins]
            j = targets - 1 - (cumulative[bins] - in_bin)
            order = (bins + (j + 0.5) / in_bin) * self.resolution_s
            lo, hi = order[: len(_QUANTILES)], order[len(_QUANTILES) :]
            values = lo + (hi - lo) * self._rank_frac
        p50, p99, p999 = (float(v) for v in values)
        return PeriodSummary(self._n, p50, p99, p999, self.max_s, self.gaps, self.gap_s)
