"""The playback clock (speeds, reverse, ends, seek) and the typed-time parser of the replay."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from station.replay.playback_clock import (
    SPEEDS,
    PlaybackClock,
    ReplayError,
    format_time,
    parse_time,
)


def test_advances_by_wall_time_times_speed_only_while_playing() -> None:
    clock = PlaybackClock(0.0, 60.0, position_s=10.0)
    assert not clock.advance(1.0) and clock.position_s == 10.0  # paused
    clock.play()
    for speed, dt, expected in ((1.0, 0.5, 10.5), (10.0, 0.5, 15.5), (0.1, 1.0, 15.6),
                                (-2.0, 1.0, 13.6), (-0.5, 2.0, 12.6)):  # fmt: skip
        clock.set_speed(speed)
        assert clock.advance(dt)
        assert clock.position_s == pytest.approx(expected)
    assert not clock.advance(0.0) and not clock.advance(-1.0)


def test_stops_at_either_end_and_play_restarts_from_the_other() -> None:
    clock = PlaybackClock(2.0, 5.0, position_s=4.5)
    clock.play()
    clock.advance(10.0)
    assert clock.position_s == 5.0 and not clock.playing
    clock.play()
    assert clock.position_s == 2.0 and clock.playing
    clock.set_speed(-10.0)
    clock.advance(1.0)
    assert clock.position_s == 2.0 and not clock.playing
    clock.play()
    assert clock.position_s == 5.0
    clock.toggle()
    assert not clock.playing
    clock.toggle()
    assert clock.playing


def test_seek_clamps_and_rejects_non_finite_times() -> None:
    clock = PlaybackClock(0.0, 10.0)
    assert clock.position_s == 0.0
    assert clock.seek(-5.0) == 0.0 and clock.seek(50.0) == 10.0 and clock.seek(3.25) == 3.25
    for bad in (math.nan, math.inf):
        with pytest.raises(ReplayError):
            clock.seek(bad)
    with pytest.raises(ReplayError, match="empty time span"):
        PlaybackClock(5.0, 1.0)


@pytest.mark.parametrize("speed", [0.0, 0.05, -0.05, 10.5, -11.0, math.nan])
def test_speeds_outside_a_tenth_to_ten_are_refused(speed: float) -> None:
    clock = PlaybackClock(0.0, 1.0)
    with pytest.raises(ReplayError, match="speed"):
        clock.set_speed(speed)
    assert clock.speed == 1.0


def test_the_offered_speeds_are_all_accepted_and_include_reverse() -> None:
    clock = PlaybackClock(0.0, 1.0)
    for speed in SPEEDS:
        clock.set_speed(speed)
    assert min(SPEEDS) == -10.0 and max(SPEEDS) == 10.0 and 0.1 in SPEEDS and -0.1 in SPEEDS


@pytest.mark.parametrize(
    ("text", "seconds"),
    [("12.5", 12.5), (" 0 ", 0.0), ("1:02.5", 62.5), ("1:00:02.5", 3602.5), ("0:00:00", 0.0)],
)
def test_typed_times(text: str, seconds: float) -> None:
    assert parse_time(text) == seconds


@pytest.mark.parametrize("text", ["", "abc", "1::2", "-3", "1:2:3:4", "nan", "inf", "1:"])
def test_bad_typed_times_are_refused_with_a_hint(text: str) -> None:
    with pytest.raises(ReplayError, match="not a time"):
        parse_time(text)


@given(st.floats(min_value=0.0, max_value=36000.0))
def test_formatted_times_read_back_to_the_millisecond(t: float) -> None:
    assert parse_time(format_time(t)) == pytest.approx(t, abs=5e-4)
