"""The NTP-style clock estimate of ``TIMESYNC`` exchanges (:mod:`drone_link.mavlink.timesync`)
against clocks of known offset and skew, with random, asymmetric delays; the reference is the
true mapping the exchanges were generated from."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.mavlink.timesync import ClockSync, ClockSyncParams


def _exchanges(
    sync: ClockSync,
    rng: np.random.Generator,
    *,
    offset_s: float,
    rate: float,
    n: int,
    period_s: float = 0.1,
    t0: float = 5000.0,
    up_s: float = 0.002,
    down_s: float = 0.001,
) -> None:
    """``n`` requests every ``period_s`` from companion time ``t0``: legs of ``up_s`` /
    ``down_s`` (unequal: the estimate cannot remove that) plus exponential queueing delays,
    mean 1 ms on the way out and 20 ms on the way back (a loaded companion reading late);
    the board reads ``offset_s + rate · t`` at the request's arrival."""
    for k in range(n):
        t_sent = t0 + k * period_s
        t_at_board = t_sent + up_s + rng.exponential(0.001)
        t_board = offset_s + rate * t_at_board
        t_received = t_at_board + down_s + rng.exponential(0.020)
        sync.on_exchange(t_sent, t_board, t_received)


@pytest.mark.parametrize(
    ("offset_s", "rate"),
    [(-4990.0, 1.0 + 50e-6), (-4990.0, 1.0 - 80e-6), (12.5, 0.5)],  # crystal drift; fc-sim --speed
)
def test_the_mapping_recovers_a_known_offset_and_skew(offset_s: float, rate: float) -> None:
    sync = ClockSync()
    _exchanges(sync, np.random.default_rng(7), offset_s=offset_s, rate=rate, n=200)
    clock = sync.map
    assert clock is not None and clock.samples == 24  # the window
    assert clock.rate == pytest.approx(rate, abs=2e-3)
    for t in (5018.0, 5019.9, 5020.5):  # inside and just past the exchanges
        error = clock.to_board(t) - (offset_s + rate * t)
        # half the legs' asymmetry (0.5 ms) and what the queueing leaves in the best half;
        # fitting every exchange would be ≈ 10 ms late (half the mean return queueing)
        assert abs(error) < 4e-3, (t, error)
    assert clock.rtt_s >= 0.003  # the legs: never below the true minimum round trip


def test_a_clock_whose_pace_changes_is_followed_by_the_newest_exchanges() -> None:
    sync = ClockSync()
    rng = np.random.default_rng(3)
    _exchanges(sync, rng, offset_s=0.0, rate=0.5, n=40)  # companion 5000..5004 s
    # the board falls behind: from 5004 s on it runs at 0.3 (its value at 5004 s kept);
    # after one window of exchanges (2.4 s) the old pace is forgotten
    _exchanges(sync, rng, offset_s=0.2 * 5004.0, rate=0.3, n=30, t0=5004.0)
    clock = sync.map
    assert clock is not None and clock.rate == pytest.approx(0.3, abs=2e-3)
    t = 5007.0  # the newest exchange's time
    assert abs(clock.to_board(t) - (0.2 * 5004.0 + 0.3 * t)) < 4e-3


def test_a_short_span_fits_the_offset_alone() -> None:
    sync = ClockSync(ClockSyncParams(min_rate_span_s=1.5))
    _exchanges(sync, np.random.default_rng(1), offset_s=-100.0, rate=1.0, n=5)
    clock = sync.map
    assert clock is not None and clock.rate == 1.0 and clock.samples == 5
    assert clock.to_board(5000.2) == pytest.approx(4900.2, abs=5e-3)


def test_long_and_negative_round_trips_are_refused() -> None:
    sync = ClockSync(ClockSyncParams(max_rtt_s=0.5))
    assert sync.on_exchange(10.0, 3.0, 10.9) is None  # 0.9 s round trip
    assert sync.on_exchange(10.0, 3.0, 9.9) is None  # answered before it was asked
    first = sync.on_exchange(10.0, 3.0, 10.01)
    assert first is not None and first.to_board(10.005) == pytest.approx(3.0)
    assert sync.on_exchange(11.0, 4.0, 11.8) is first  # refused: the mapping stays


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="window"):
        ClockSyncParams(window=1)
    with pytest.raises(ValueError, match="max_rtt_s"):
        ClockSyncParams(max_rtt_s=0.0)
