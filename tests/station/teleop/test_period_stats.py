"""The loop's period statistics: the histogram's percentiles against ``numpy.percentile`` of
the same window, the exact fallback for a stalled loop, gaps and the max; and (opt-in
benchmark, ``-m benchmark -s``) the summary's cost against ``numpy.percentile``'s."""

from __future__ import annotations

import time

import numpy as np
import pytest

from station.teleop.period_stats import PeriodStats


def _fed(periods: np.ndarray, capacity: int) -> PeriodStats:
    stats = PeriodStats(capacity=capacity)
    t = 100.0
    stats.tick(t)
    for p in periods:
        t += p
        stats.tick(t)
    return stats


def test_period_stats_match_numpy_within_a_bin_and_count_gaps() -> None:
    rng = np.random.default_rng(7)
    periods = rng.normal(1e-3, 5e-5, 5000)
    periods[[100, 2000, 4500]] = [6e-3, 0.02, 0.003]
    stats = _fed(periods, capacity=4096)
    s = stats.summary()
    window = np.diff(np.concatenate(([100.0], 100.0 + np.cumsum(periods))))[-4096:]
    assert s.count == 5000
    assert s.gaps == 2 and s.max_s == pytest.approx(0.02)
    for got, q in ((s.p50_s, 50.0), (s.p99_s, 99.0), (s.p999_s, 99.9)):
        assert got == pytest.approx(np.percentile(window, q), abs=stats.resolution_s)
    np.testing.assert_allclose(stats.periods(), window)
    assert "gaps > 5 ms" in s.line()


def test_a_steady_loop_reports_its_period_finer_than_a_bin() -> None:
    """Periods of 1 ms ± 30 ns straddle two 1 µs bins: the median is 1 ms, not a bin centre
    half a microsecond off (the status' loop rate is 1/p50)."""
    rng = np.random.default_rng(5)
    s = _fed(rng.normal(1e-3, 3e-8, 20_000), capacity=10_000).summary()
    assert s.p50_s == pytest.approx(1e-3, abs=5e-8)


def test_old_periods_leave_the_histogram_with_the_ring() -> None:
    slow = np.full(3000, 4e-3)
    fast = np.full(1000, 1e-3)
    s = _fed(np.concatenate((slow, fast)), capacity=1000).summary()
    assert s.p999_s == pytest.approx(1e-3, abs=1e-6)
    assert s.max_s == pytest.approx(4e-3)


def test_a_stalled_loop_gets_exact_percentiles_above_the_histogram_range() -> None:
    rng = np.random.default_rng(3)
    periods = rng.uniform(0.025, 0.2, 500)  # every period beyond the 10 ms of the bins
    stats = _fed(periods, capacity=400)
    s = stats.summary()
    window = stats.periods()
    assert s.p50_s == pytest.approx(np.percentile(window, 50.0), rel=1e-12)
    assert s.p999_s == pytest.approx(np.percentile(window, 99.9), rel=1e-12)


def test_an_empty_window_has_no_percentiles() -> None:
    s = PeriodStats(capacity=10).summary()
    assert s.count == 0 and np.isnan(s.p999_s)


def _best_cpu_s(f, rounds: int = 9) -> float:
    best = float("inf")
    for _ in range(rounds):
        c0 = time.thread_time()
        for _ in range(10):
            f()
        best = min(best, (time.thread_time() - c0) / 10)
    return best


@pytest.mark.benchmark
def test_the_summary_of_ten_seconds_costs_a_fraction_of_numpy_percentile() -> None:
    """The server summarises the 10 s window ten times a second, in the loop thread."""
    rng = np.random.default_rng(1)
    stats = _fed(rng.normal(1e-3, 5e-5, 12_000), capacity=10_000)
    window = stats.periods()
    ours = _best_cpu_s(stats.summary)
    numpy = _best_cpu_s(lambda: np.percentile(window, [50.0, 99.0, 99.9]))
    print(f"summary {1e6 * ours:.0f} µs, numpy.percentile {1e6 * numpy:.0f} µs")
    assert ours < 0.3 * numpy
