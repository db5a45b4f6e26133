"""The haptic process's batch of paced cycles in one compiled call
(:mod:`station.processes.haptic_batch`): the same rows as the loop's per-cycle Python path at
the same times, bit for bit; where a batch returns (a command due, ``max_cycles``, the end of
the block, a new estimate before a cycle, which then runs with that cycle's time); the
deadline grid and its overruns; the periods in the statistics; and the GIL released while the
batch sleeps, so that another thread (the link's) runs meanwhile."""

from __future__ import annotations

import threading
import time

import numpy as np

from drone_link.messages import Estimate
from haptics.mock import MockDevice
from haptics.scripted_hand import HandWaypoint, ScriptedHand
from station.processes.haptic_batch import (
    FLAG_ESTIMATE,
    PACE_NEXT_NS,
    PACE_OVERRUNS,
    PACE_SIZE,
    PACE_STARTED,
    MockBatch,
    pace_ns,
)
from station.teleop.cycle_kernel import ROW_SENT, ROW_SIZE, ROW_T
from station.teleop.haptic_loop import HapticLoop, HapticLoopConfig
from station.teleop.period_stats import PeriodStats

PERIOD_S = 1e-3


def _hand() -> ScriptedHand:
    return ScriptedHand(
        [
            HandWaypoint(0.0, (0.0, 0.0, 0.0), buttons=1),
            HandWaypoint(0.04, (0.03, -0.01, 0.02), buttons=1),
            HandWaypoint(0.08, (0.0, 0.02, -0.01), buttons=1),
        ]
    )


def _loop() -> HapticLoop:
    device = MockDevice()
    device.open()
    loop = HapticLoop(device, HapticLoopConfig(alpha_rad=0.7))
    device.enable_force(True, 0.0)
    return loop


def _batch(loop: HapticLoop, max_cycles: int = 10) -> tuple[MockBatch, PeriodStats, np.ndarray]:
    stats, flags = PeriodStats(capacity=1000), np.zeros(1)
    return MockBatch(loop, stats, flags, offset_s=0.0, max_cycles=max_cycles), stats, flags


def _run(batch: MockBatch, n_cycles: int) -> tuple[np.ndarray, list[int]]:
    """``n_cycles`` cycles through the batch; the rows and the size of each call's batch."""
    rows = np.zeros((n_cycles + 16, ROW_SIZE))
    done, sizes = 0, []
    while done < n_cycles:
        n = batch.run(rows, done)
        sizes.append(n)
        done += n
    return rows[:done], sizes


def test_the_batch_gives_the_per_cycle_rows_and_returns_at_each_command() -> None:
    loop = _loop()
    batch, stats, _ = _batch(loop)
    t0 = time.perf_counter() + 0.01  # the cycles' clock (offset 0): the hand moves in them
    loop.start_script(_hand(), t0)
    estimate = Estimate(t=0.0, v=(0.2, -0.1, 0.05), omega=(0.0, 0.0, 0.1))
    loop.update_estimate(estimate, t0)
    rows, sizes = _run(batch, 120)

    reference = _loop()  # the same cycles through the loop's Python API at the same times
    reference.start_script(_hand(), t0)
    reference.update_estimate(estimate, t0)
    row = np.zeros(ROW_SIZE)
    for k, t in enumerate(rows[:, ROW_T]):
        reference.cycle_into(float(t), row)
        np.testing.assert_array_equal(row, rows[k])

    sent = np.flatnonzero(rows[:, ROW_SENT])
    ends = np.cumsum(sizes) - 1
    assert len(sent) >= 10
    assert set(sent) <= set(ends)  # a batch ends at each command due
    assert max(sizes) <= 10
    t = rows[:, ROW_T]
    # The deadline grid: the k-th cycle never before t0 + k·period (it only moves later).
    assert np.all(t - t[0] >= np.arange(len(t)) * PERIOD_S - 1e-6)
    assert stats.count == len(t) - 1
    np.testing.assert_allclose(stats.periods(), np.diff(t), atol=1e-9)


def test_a_batch_stops_at_max_cycles_and_at_the_end_of_the_block() -> None:
    loop = _loop()
    batch, _, _ = _batch(loop, max_cycles=3)
    rows = np.zeros((5, ROW_SIZE))
    assert batch.run(rows, 0) <= 3
    assert batch.run(rows, 4) == 1
    assert batch.run(rows, 5) == 0


def test_a_new_estimate_returns_before_the_cycle_which_then_runs_at_its_time() -> None:
    loop = _loop()
    batch, stats, flags = _batch(loop, max_cycles=200)
    rows = np.zeros((400, ROW_SIZE))
    done = 0
    while not rows[max(done - 1, 0), ROW_SENT] or done == 0:  # to the first command
        done += batch.run(rows, done)
    setter = threading.Timer(0.02, lambda: flags.__setitem__(FLAG_ESTIMATE, 1.0))
    setter.start()
    n = 0
    while not batch.pending:  # commands end batches too: run on until the flag is seen
        assert n < 400 - done - 20
        n_run = batch.run(rows, done + n)
        n += n_run
    setter.join()
    assert batch.pending and n <= 40
    t_pending = batch.pending_t
    assert t_pending > rows[done + n - 1, ROW_T]
    flags[FLAG_ESTIMATE] = 0.0
    count = stats.count
    assert batch.run(rows, done + n) >= 1
    assert not batch.pending
    assert rows[done + n, ROW_T] == t_pending
    assert stats.count >= count  # the pending cycle's period was recorded once, before


def test_the_pacer_counts_an_overrun_and_starts_a_new_grid() -> None:
    pace = np.zeros(PACE_SIZE, np.int64)
    period = 1_000_000
    t0 = pace_ns(pace, period, 0)
    assert pace[PACE_STARTED] == 1 and pace[PACE_NEXT_NS] == t0
    t1 = pace_ns(pace, period, 0)
    assert t1 >= t0 + period
    pace[PACE_NEXT_NS] = t1 - 20 * period  # twenty periods late
    overruns = pace[PACE_OVERRUNS]
    t2 = pace_ns(pace, period, 0)
    assert pace[PACE_OVERRUNS] == overruns + 1 and pace[PACE_NEXT_NS] == t2
    t3 = pace_ns(pace, period, 200_000)  # the last 0.2 ms spun
    assert t3 >= t2 + period


def test_another_thread_runs_while_a_batch_sleeps() -> None:
    """``nogil``: a Python thread stamps ``time.perf_counter`` (CLOCK_MONOTONIC, the cycles'
    clock with offset 0) while calls of several cycles run; it stamps between the first and
    the last cycle of a call. With the GIL held it could not run until the call returns."""
    loop = _loop()
    batch, _, _ = _batch(loop, max_cycles=100)
    rows = np.zeros((100, ROW_SIZE))
    stop = threading.Event()
    stamps: list[float] = []

    def stamp() -> None:
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0)

    thread = threading.Thread(target=stamp)
    thread.start()
    inside = 0
    try:
        for _ in range(10):
            n = batch.run(rows, 0)
            if n >= 3:
                first, last = rows[0, ROW_T], rows[n - 1, ROW_T]
                inside += sum(first < s < last for s in stamps[-20000:])
    finally:
        stop.set()
        thread.join()
    assert inside > 0
