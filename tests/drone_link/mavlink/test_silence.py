"""When the bridge counts the board or the camera as silent, and as back (``SilenceWatch``)."""

from __future__ import annotations

from drone_link.mavlink.silence import Silence, SilenceWatch


def test_a_source_is_lost_once_after_the_timeout_and_back_when_it_talks() -> None:
    watch = SilenceWatch(0.5, t_last_s=10.0)
    assert watch.change(10.5) is None  # not longer than the timeout
    assert watch.change(10.6) is Silence.LOST
    assert watch.silent_s(10.6) == 10.6 - 10.0
    assert watch.change(20.0) is None  # reported once
    watch.heard_at(20.1)
    assert watch.change(20.1) is Silence.BACK
    assert watch.change(20.2) is None


def test_nothing_is_reported_before_it_was_heard_or_while_not_watched() -> None:
    never = SilenceWatch(1.0)
    assert never.change(1e6) is None and never.silent_s(1e6) == 0.0
    unwatched = SilenceWatch(0.5, t_last_s=0.0)
    assert unwatched.change(5.0, watching=False) is None
    assert unwatched.change(5.0) is Silence.LOST
