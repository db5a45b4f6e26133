"""The haptic process's servo loop on the mock: a batch of paced cycles in one compiled call.

:func:`mock_batch` runs up to ``max_cycles`` cycles without returning to Python and without
the GIL (``nogil``: the link's I/O thread runs meanwhile): for each one it sleeps to the next
absolute deadline of ``CLOCK_MONOTONIC`` (``clock_nanosleep`` with ``TIMER_ABSTIME``, called
from the kernel; the clock of ``time.perf_counter`` on Linux), records the period
(:func:`station.teleop.period_stats.tick_into`) and runs the whole cycle
(:func:`station.teleop.cycle_kernel.mock_cycle`) into the next row of the preallocated block.
It returns

* after a cycle whose command is due (100 Hz): the caller hands it to the link;
* after ``max_cycles`` cycles (10: the caller checks control messages, stop and status at
  least every 10 ms) or when the block is full;
* before a cycle, once paced, when the link's I/O thread has set ``flags[FLAG_ESTIMATE]`` (a
  new estimate): the cycle is *pending* (:attr:`MockBatch.pending`); the caller stamps the
  estimate with that cycle's time and calls again, which runs it without waiting.

The pacing is :class:`station.teleop.haptic_loop.Pacer`'s: deadlines ``t0 + k·period``, a
cycle found more than a period late starts a new grid (an overrun), the last ``spin_s`` of a
period spun. Times are ``CLOCK_MONOTONIC`` plus the station clock's offset [s].

numba caches :func:`mock_batch` by this file only: after editing a kernel it calls (the
cycle, the period statistics, and what they call) delete
``station/processes/__pycache__/haptic_batch*.nb?``.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numba import types

from station.teleop.cycle_kernel import ROW_SIZE, mock_cycle
from station.teleop.haptic_loop import HapticLoop
from station.teleop.period_stats import PeriodStats, tick_into

CLOCK_MONOTONIC, TIMER_ABSTIME, EINTR = 1, 1, 4
"""Linux's ``<time.h>`` and ``<errno.h>`` constants."""

_clock_gettime: Any = types.ExternalFunction(
    "clock_gettime", types.int32(types.int32, types.voidptr)
)
_clock_nanosleep: Any = types.ExternalFunction(
    "clock_nanosleep", types.int32(types.int32, types.int32, types.voidptr, types.voidptr)
)

PACE_NEXT_NS, PACE_OVERRUNS, PACE_PENDING, PACE_T_NS, PACE_STARTED, PACE_TS, PACE_SIZE = (
    0,
    1,
    2,
    3,
    4,
    5,
    7,
)
"""``pace`` (int64): the next deadline [ns, CLOCK_MONOTONIC], overruns, 1 while a paced cycle
waits to be run, that cycle's wake-up [ns], 1 after the first cycle, and a ``struct timespec``
(two int64: s, ns) the clock calls use."""

FLAG_ESTIMATE, FLAG_SIZE = 0, 1
"""``flags`` (float64): set to 1.0 by the link's I/O thread when a new estimate arrived."""

BATCH_CYCLES = 10
"""Cycles per call at most: the process checks its control messages, stop and parent every
10 cycles, as the per-cycle loop did."""

_NS = 1_000_000_000


@numba.njit(cache=True, nogil=True)
def _now_ns(pace: np.ndarray) -> int:
    ts = pace[PACE_TS : PACE_TS + 2]
    _clock_gettime(CLOCK_MONOTONIC, ts.ctypes)
    return ts[0] * _NS + ts[1]


@numba.njit(cache=True, nogil=True)
def _sleep_until(pace: np.ndarray, deadline_ns: int) -> None:
    ts = pace[PACE_TS : PACE_TS + 2]
    ts[0], ts[1] = deadline_ns // _NS, deadline_ns % _NS
    while _clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, ts.ctypes, ts.ctypes) == EINTR:
        pass  # a signal: sleep on (its Python handler runs when the batch returns)


@numba.njit(cache=True, nogil=True)
def pace_ns(pace: np.ndarray, period_ns: int, spin_ns: int) -> int:
    """Block until the next deadline; the clock at wake-up [ns] (:class:`Pacer`'s grid)."""
    now = _now_ns(pace)
    if pace[PACE_STARTED] == 0:
        pace[PACE_STARTED] = 1
        pace[PACE_NEXT_NS] = now
        return now
    deadline = pace[PACE_NEXT_NS] + period_ns
    pace[PACE_NEXT_NS] = deadline
    if now - deadline > period_ns:
        pace[PACE_OVERRUNS] += 1
        pace[PACE_NEXT_NS] = now
        return now
    if deadline - spin_ns > now:
        _sleep_until(pace, deadline - spin_ns)
    while now < deadline:
        now = _now_ns(pace)
    return now


@numba.njit(cache=True, nogil=True)
def mock_batch(
    rows: np.ndarray,
    start: int,
    max_cycles: int,
    pace: np.ndarray,
    period_ns: int,
    spin_ns: int,
    offset_s: float,
    flags: np.ndarray,
    ring: np.ndarray,
    bins: np.ndarray,
    counts: np.ndarray,
    acc: np.ndarray,
    prm: np.ndarray,
    st: np.ndarray,
    passive: np.ndarray,
    shaper: np.ndarray,
    x: np.ndarray,
    mock_par: np.ndarray,
    times: np.ndarray,
    points: np.ndarray,
    buttons: np.ndarray,
    grips: np.ndarray,
    linear: bool,
) -> int:
    """Up to ``max_cycles`` paced cycles into ``rows[start:]``; the number run (module
    docstring: when it returns early)."""
    end = min(start + max_cycles, rows.shape[0])
    i = start
    while i < end:
        if pace[PACE_PENDING] == 0:
            t_ns = pace_ns(pace, period_ns, spin_ns)
            tick_into(ring, bins, counts, acc, t_ns * 1e-9 + offset_s)
            if flags[FLAG_ESTIMATE] != 0.0:
                pace[PACE_PENDING], pace[PACE_T_NS] = 1, t_ns
                break
        else:
            t_ns = pace[PACE_T_NS]
            pace[PACE_PENDING] = 0
        due = mock_cycle(
            t_ns * 1e-9 + offset_s,
            rows[i],
            prm,
            st,
            passive,
            shaper,
            x,
            mock_par,
            times,
            points,
            buttons,
            grips,
            linear,
        )
        i += 1
        if due:
            break
    return i - start


class PacedCycles:
    """Paced cycles of one loop through its Python API, one a call: the omega.6's path, whose
    SDK calls (ctypes) stay in Python (:meth:`HapticLoop.cycle_into`), paced and recorded by
    the same compiled :func:`pace_ns` and :func:`tick_into` as :class:`MockBatch`.

    ``offset_s`` is added to ``CLOCK_MONOTONIC`` for the cycles' times (the station clock's);
    ``stats`` records the periods; ``flags`` is the array whose :data:`FLAG_ESTIMATE` the
    link's I/O thread sets."""

    def __init__(
        self, loop: HapticLoop, stats: PeriodStats, flags: np.ndarray, offset_s: float
    ) -> None:
        if flags.dtype != np.float64 or flags.size < FLAG_SIZE:
            raise ValueError("flags must be a float64 array of at least FLAG_SIZE elements")
        self.loop, self.stats, self.flags = loop, stats, flags
        self.offset_s = offset_s
        config = loop.config
        self._period_ns = round(1e9 / config.rate_hz)
        self._spin_ns = round(1e9 * config.spin_s)
        self._pace = np.zeros(PACE_SIZE, np.int64)

    def run(self, rows: np.ndarray, start: int) -> int:
        """Paced cycles into ``rows[start:]`` (float64, ``ROW_SIZE`` columns): how many ran
        (here 0 or 1); the command of the last one may be due (``ROW_SENT``), or the next one
        :attr:`pending`."""
        pace = self._pace
        if pace[PACE_PENDING]:
            pace[PACE_PENDING] = 0
            t = int(pace[PACE_T_NS]) * 1e-9 + self.offset_s
        else:
            t_ns = pace_ns(pace, self._period_ns, self._spin_ns)
            t = t_ns * 1e-9 + self.offset_s
            self.stats.tick(t)
            if self.flags[FLAG_ESTIMATE] != 0.0:
                pace[PACE_PENDING], pace[PACE_T_NS] = 1, t_ns
                return 0
        self.loop.cycle_into(t, rows[start])
        return 1

    @property
    def pending(self) -> bool:
        """Whether a paced cycle waits to be run (a new estimate arrived before it)."""
        return bool(self._pace[PACE_PENDING])

    @property
    def pending_t(self) -> float:
        """The pending cycle's time [s, station clock] (NaN when none)."""
        if not self._pace[PACE_PENDING]:
            return math.nan
        return int(self._pace[PACE_T_NS]) * 1e-9 + self.offset_s

    @property
    def overruns(self) -> int:
        """Cycles that found themselves more than a period late (a new grid each)."""
        return int(self._pace[PACE_OVERRUNS])


class MockBatch(PacedCycles):
    """The mock's paced cycles of one loop, ``max_cycles`` (at most) a call, in one compiled
    call (:func:`mock_batch`). Building one loads (or compiles) the kernel."""

    def __init__(
        self,
        loop: HapticLoop,
        stats: PeriodStats,
        flags: np.ndarray,
        offset_s: float,
        max_cycles: int = BATCH_CYCLES,
    ) -> None:
        super().__init__(loop, stats, flags, offset_s)
        self.max_cycles = max_cycles
        scratch = np.zeros((1, ROW_SIZE))
        self._call(scratch, 0, 0)  # loads the kernel from numba's cache (or compiles it)

    def _call(self, rows: np.ndarray, start: int, max_cycles: int) -> int:
        s = self.stats.arrays
        return mock_batch(
            rows,
            start,
            max_cycles,
            self._pace,
            self._period_ns,
            self._spin_ns,
            self.offset_s,
            self.flags,
            s.ring,
            s.bins,
            s.counts,
            s.acc,
            *self.loop.mock_arguments(),
        )

    def run(self, rows: np.ndarray, start: int) -> int:
        """Up to ``max_cycles`` paced cycles into ``rows[start:]`` (C-contiguous float64,
        ``ROW_SIZE`` columns): how many ran; the command of the last one may be due
        (``ROW_SENT``), or the next one :attr:`pending`."""
        return self._call(rows, start, self.max_cycles)
