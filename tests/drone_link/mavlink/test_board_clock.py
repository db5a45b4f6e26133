"""The bridge's side of ``TIMESYNC`` and the camera frames restamped onto the board's clock
(``BoardClock``); the clock fit itself is test_timesync.py's."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.mavlink.board_clock import BoardClock
from drone_link.mavlink.timesync import ClockMap
from drone_link.messages import ColorImage, DepthImage


def _frame(t: float) -> tuple[DepthImage, ColorImage]:
    return DepthImage(t, np.zeros((2, 2), np.uint16)), ColorImage(t, np.zeros((2, 2, 3), np.uint8))


def test_only_answers_to_the_bridges_own_requests_feed_the_clock() -> None:
    clock = BoardClock()
    clock.on_answer(1_000_000_000, 51_000_000_000, 1.002)  # nobody asked
    assert clock.sync.map is None
    clock.requested(1_000_000_000)
    clock.on_answer(1_000_000_000, 51_000_000_000, 1.002)
    m = clock.sync.map
    assert m is not None and m.samples == 1
    assert m.to_board(1.001) == pytest.approx(51.0)  # read at the round trip's midpoint
    clock.on_answer(1_000_000_000, 52_000_000_000, 1.5)  # the same answer again: used once
    assert clock.sync.map is m


def test_frames_are_restamped_in_order_and_skipped_without_a_map_or_out_of_order() -> None:
    clock = BoardClock()
    assert clock.restamp(*_frame(5.0), None) is None
    skew = ClockMap(offset_s=-100.0, rate=0.5, rtt_s=0.001, samples=8)
    restamped = clock.restamp(*_frame(300.0), skew)
    assert restamped is not None
    assert [f.t for f in restamped] == [50.0, 50.0]  # -100 + 0.5 · 300
    assert clock.restamp(*_frame(300.0), skew) is None  # not after the previous frame
    moved = ClockMap(offset_s=-101.0, rate=0.5, rtt_s=0.001, samples=9)
    assert clock.restamp(*_frame(301.0), moved) is None  # the estimate moved back: 49.5
    assert clock.unmapped_frames == 3
    later = clock.restamp(*_frame(303.0), moved)
    assert later is not None and later[1].t == 50.5 and clock.unmapped_frames == 3
