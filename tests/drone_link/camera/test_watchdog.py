"""The camera watchdog: a short gap is ``None``, a long silence is one line, reads are bounded."""

from __future__ import annotations

import numpy as np
import pytest
from camera_test_helpers import FakeClock

from drone_link.camera.source import CameraSourceError
from drone_link.camera.watchdog import WatchedSource
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.camera_model import CameraModel


class ScriptedSource:
    """Delivers a frame on the reads listed in ``frames_on``; each read costs its timeout
    of ``clock`` time when there is no frame (a camera that is silent)."""

    camera = CameraModel("scripted camera", 4, 3, 2.0, 2.0, 1.5, 1.0)

    def __init__(self, clock: FakeClock, frames_on: set[int]) -> None:
        self.clock, self.frames_on = clock, frames_on
        self.reads = 0
        self.timeouts: list[float] = []
        self.closed = False

    def read(self, timeout_s: float):
        self.reads += 1
        self.timeouts.append(timeout_s)
        if self.reads in self.frames_on:
            t = self.clock.now()
            return DepthImage(t, np.zeros((3, 4), np.uint16)), ColorImage(
                t, np.zeros((3, 4, 3), np.uint8)
            )
        self.clock.sleep(timeout_s)
        return None

    def close(self) -> None:
        self.closed = True


def test_short_gaps_are_none_and_frames_reset_the_silence():
    clock = FakeClock()
    inner = ScriptedSource(clock, frames_on={1, 4, 7})
    source = WatchedSource(inner, silence_s=1.0, clock=clock.now)
    results = [source.read(0.4) for _ in range(9)]
    assert [r is not None for r in results] == [1, 0, 0, 1, 0, 0, 1, 0, 0]
    assert source.silent_for_s() == pytest.approx(0.8)


def test_silence_past_the_limit_is_one_line_naming_the_camera():
    clock = FakeClock()
    inner = ScriptedSource(clock, frames_on={1, 2})
    source = WatchedSource(inner, silence_s=1.0, clock=clock.now)
    assert source.read(0.3) is not None and source.read(0.3) is not None
    with pytest.raises(CameraSourceError) as info:
        for _ in range(10):
            assert source.read(0.3) is None
    message = str(info.value)
    assert "'scripted camera' stopped delivering: no frame for 1.2 s after 2 frames" in message
    assert "\n" not in message
    assert inner.reads == 6  # four silent reads of 0.3 s: the fourth passes 1.0 s


def test_a_camera_that_never_delivers_is_reported_from_the_first_read():
    clock = FakeClock()
    source = WatchedSource(ScriptedSource(clock, frames_on=set()), silence_s=0.5, clock=clock.now)
    with pytest.raises(CameraSourceError, match=r"no frame in its first 0\.5 s"):
        for _ in range(10):
            source.read(10.0)


def test_no_read_waits_longer_than_the_silence_limit():
    clock = FakeClock()
    inner = ScriptedSource(clock, frames_on=set())
    source = WatchedSource(inner, silence_s=0.5, clock=clock.now)
    with pytest.raises(CameraSourceError):
        source.read(60.0)
    assert inner.timeouts == [0.5]


def test_close_closes_the_camera():
    inner = ScriptedSource(FakeClock(), frames_on=set())
    WatchedSource(inner).close()
    assert inner.closed
