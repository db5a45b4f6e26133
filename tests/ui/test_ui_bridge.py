"""The bridge's tick: pollers, posting from another thread, errors; the plots' y range rule."""

from __future__ import annotations

import threading

import pytest

from drone_link.messages import Estimate
from station.window.telemetry_model import Level
from ui.bridge import StationBridge
from ui.plots import HEADROOM, MIN_HALF_SPAN, y_range

pytestmark = pytest.mark.gui


def test_messages_posted_from_another_thread_arrive_on_tick(qtbot) -> None:
    bridge = StationBridge()
    with qtbot.waitSignal(bridge.refreshed, timeout=1000):
        thread = threading.Thread(
            target=lambda: [bridge.inbox.post(Estimate(t=i * 0.01)) for i in range(100)]
        )
        thread.start()
        thread.join()
        bridge.tick()
    assert len(bridge.model.v_est) == 100


def test_timer_ticks_at_the_refresh_rate(qtbot) -> None:
    bridge = StationBridge(refresh_hz=50.0)
    bridge.inbox.post(Estimate(t=1.0))
    bridge.start()
    try:
        with qtbot.waitSignal(bridge.refreshed, timeout=1000):
            pass
    finally:
        bridge.stop()
    assert not bridge.running
    assert len(bridge.model.v_est) == 1


def test_a_failing_poller_becomes_an_error_line(qtbot) -> None:
    bridge = StationBridge()
    calls = []

    def good(inbox) -> None:
        calls.append(1)
        inbox.post(Estimate(t=float(len(calls))))

    def broken(inbox) -> None:
        raise ConnectionError("socket closed")

    bridge.add_poller(good)
    bridge.add_poller(broken)
    bridge.tick()
    bridge.tick()
    assert len(calls) == 2 and len(bridge.model.v_est) == 2
    last = bridge.model.log[-1]
    assert (last.level, last.text, last.count) == (Level.ERROR, "ConnectionError: socket closed", 2)


def test_y_range_follows_data_with_hysteresis() -> None:
    first = y_range(None, -0.2, 0.4)
    assert first == pytest.approx((0.1 - HEADROOM * 0.3, 0.1 + HEADROOM * 0.3))
    assert y_range(first, -0.1, 0.3) == first  # still inside, not much narrower: kept
    grown = y_range(first, -0.2, 0.6)
    assert grown[0] <= -0.2 and grown[1] >= 0.6
    shrunk = y_range(first, 0.0, 0.01)  # data far narrower than the range: shrink
    assert shrunk == pytest.approx(
        (0.005 - HEADROOM * MIN_HALF_SPAN, 0.005 + HEADROOM * MIN_HALF_SPAN)
    )
