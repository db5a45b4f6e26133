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

The ring, the bins and the counters are numpy arrays (:attr:`PeriodStats.arrays`) that the
compiled :func:`tick_into` updates, so a compiled loop (the haptic process's batch of cycles,
:mod:`station.processes.haptic_batch`) records its periods without returning to Python;
:meth:`PeriodStats.tick` calls the same function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

_QUANTILES = (0.5, 0.99, 0.999)

ACC_N, ACC_LAST, ACC_GAPS, ACC_MAX, ACC_PER_BIN, ACC_TOP, ACC_GAP_S, ACC_SIZE = range(8)
"""``acc``: periods recorded, the previous cycle's time [s] (NaN before the first), periods
above ``gap_s``, the largest period [s], bins per second, the overflow bin's index, ``gap_s``
[s] (counts are whole numbers in float64)."""


class StatsArrays(NamedTuple):
    """What :func:`tick_into` updates: the ring of periods [s], each one's bin, the bins'
    counts (int64, the last one the overflow bin) and the counters (``ACC_*``)."""

    ring: np.ndarray
    bins: np.ndarray
    counts: np.ndarray
    acc: np.ndarray


@numba.njit(cache=True, nogil=True)
def tick_into(
    ring: np.ndarray, bins: np.ndarray, counts: np.ndarray, acc: np.ndarray, t: float
) -> None:
    """Record a cycle that started at ``t`` [s] (the period is from the previous one)."""
    last = acc[ACC_LAST]
    acc[ACC_LAST] = t
    if math.isnan(last):
        return
    dt = t - last
    n, size = int(acc[ACC_N]), ring.size
    i = n % size
    top = int(acc[ACC_TOP])
    b = min(max(int(dt * acc[ACC_PER_BIN]), 0), top)
    if n >= size:
        counts[bins[i]] -= 1
    counts[b] += 1
    bins[i] = b
    ring[i] = dt
    acc[ACC_N] = n + 1
    if dt > acc[ACC_GAP_S]:
        acc[ACC_GAPS] += 1.0
    if dt > acc[ACC_MAX]:
        acc[ACC_MAX] = dt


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
        self._top = math.ceil(range_s / resolution_s)
        """Index of the overflow bin (periods at or above ``range_s``)."""
        acc = np.zeros(ACC_SIZE)
        acc[ACC_LAST] = math.nan
        acc[ACC_PER_BIN], acc[ACC_TOP], acc[ACC_GAP_S] = 1.0 / resolution_s, self._top, gap_s
        self.arrays = StatsArrays(
            np.zeros(capacity), np.zeros(capacity, np.int64), np.zeros(self._top + 1, np.int64), acc
        )
        """The state :func:`tick_into` updates (a compiled loop may pass it on)."""
        self.resolution_s = resolution_s
        self._ranks_n = 0
        self._rank_frac = self._rank_targets = np.zeros(0)
        """Order statistics of the quantiles for a window of ``_ranks_n`` periods."""
        self.gap_s = gap_s

    def tick(self, t: float) -> None:
        """Record a cycle that started at ``t`` [s] (the period is from the previous one)."""
        tick_into(*self.arrays, t)

    @property
    def count(self) -> int:
        """Periods recorded since the start."""
        return int(self.arrays.acc[ACC_N])

    @property
    def gaps(self) -> int:
        """Periods above ``gap_s`` since the start."""
        return int(self.arrays.acc[ACC_GAPS])

    @property
    def max_s(self) -> float:
        """The largest period since the start [s] (0 before the second tick)."""
        return float(self.arrays.acc[ACC_MAX])

    def periods(self) -> np.ndarray:
        """The retained periods [s], oldest first (a copy)."""
        ring = self.arrays.ring
        n, size = self.count, ring.size
        if n <= size:
            return ring[:n].copy()
        i = n % size
        return np.concatenate((ring[i:], ring[:i]))

    def summary(self) -> PeriodSummary:
        """Percentiles of the retained window, the all-time max and gap count."""
        count = self.count
        n = min(count, self.arrays.ring.size)
        if n == 0:
            nan = math.nan
            return PeriodSummary(0, nan, nan, nan, nan, self.gaps, self.gap_s)
        if n != self._ranks_n:  # the window fills up once; then the ranks stay
            self._ranks_n, ranks = n, np.array(_QUANTILES) * (n - 1)
            below = np.floor(ranks)
            self._rank_frac = ranks - below
            self._rank_targets = np.concatenate((below, np.ceil(ranks))) + 1.0
        counts = self.arrays.counts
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
        return PeriodSummary(count, p50, p99, p999, self.max_s, self.gaps, self.gap_s)
