"""NTP-style round trip, clock offset, one-way delays and RFC 3550 jitter from heartbeats."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.link.link_delay import DelaySample, LinkDelayEstimator


def exchange(t1: float, up: float, hold: float, down: float, offset: float) -> DelaySample:
    """A heartbeat exchange with true delays: drone clock = station clock + offset."""
    t2 = t1 + up + offset
    t3 = t2 + hold
    t4 = t3 - offset + down
    return DelaySample(t1, t2, t3, t4)


@settings(max_examples=100, deadline=None)
@given(
    up=st.floats(0.0, 1.0),
    down=st.floats(0.0, 1.0),
    hold=st.floats(0.0, 0.2),
    offset=st.floats(-1e4, 1e4),
)
def test_rtt_is_the_sum_of_both_ways_and_offset_errs_by_half_the_asymmetry(
    up: float, down: float, hold: float, offset: float
) -> None:
    s = exchange(1000.0, up, hold, down, offset)
    assert s.rtt_s == pytest.approx(up + down, abs=1e-6)
    assert s.offset_s == pytest.approx(offset + 0.5 * (up - down), abs=1e-6)


def test_one_way_delays_are_recovered_with_a_skewed_clock() -> None:
    est = LinkDelayEstimator()
    rng = np.random.default_rng(3)
    offset = 123.456  # the drone's clock runs 123 s ahead
    for k in range(50):
        t1 = 10.0 + 0.1 * k
        up = 0.150 + 0.002 * rng.random()
        down = 0.150 + 0.002 * rng.random()
        s = exchange(t1, up, 0.01, down, offset)
        est.on_heartbeat(s.t1, s.t2, s.t3, s.t4)
        est.on_message(s.t3, s.t4)
    snap = est.snapshot()
    assert snap.samples == 50
    assert snap.offset_s == pytest.approx(offset, abs=0.002)
    assert snap.rtt_p50_s == pytest.approx(0.302, abs=0.002)
    assert snap.uplink_p50_s == pytest.approx(0.151, abs=0.003)
    assert snap.downlink_p50_s == pytest.approx(0.151, abs=0.003)


def test_the_same_echo_counts_once_and_no_echo_counts_never() -> None:
    est = LinkDelayEstimator()
    est.on_heartbeat(0.0, 0.0, 5.0, 5.1)
    assert est.snapshot().samples == 0
    assert math.isnan(est.snapshot().rtt_p50_s)
    est.on_heartbeat(1.0, 1.05, 1.06, 1.11)
    est.on_heartbeat(1.0, 1.05, 1.16, 1.21)  # the drone had no newer station beat
    assert est.snapshot().samples == 1


def test_jitter_follows_rfc3550() -> None:
    """Reference: RFC 3550 §6.4.1 written out independently over the same transits."""
    rng = np.random.default_rng(7)
    transits = 0.05 + 0.01 * rng.standard_normal(500)
    est = LinkDelayEstimator()
    for k, transit in enumerate(transits):
        stamp = 0.01 * k
        est.on_message(stamp, stamp + transit)
    reference = 0.0
    for a, b in itertools.pairwise(transits):
        reference = reference + (abs(b - a) - reference) / 16
    assert est._jitter == pytest.approx(reference, rel=1e-9)
    assert est.snapshot().jitter_s == est._jitter


@pytest.mark.parametrize(("swing", "expected"), [(0.0, 0.0), (0.01, 0.02)])
def test_jitter_of_constant_and_alternating_transits(swing: float, expected: float) -> None:
    est = LinkDelayEstimator()
    for k in range(400):
        stamp = 0.01 * k
        est.on_message(stamp, stamp + 0.05 + swing * (-1) ** k)
    assert est.snapshot().jitter_s == pytest.approx(expected, abs=1e-9)
