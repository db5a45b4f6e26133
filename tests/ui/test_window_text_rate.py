"""What the window no longer redoes: text at its rate, style sheets only on a change, curve
bounds from the refresh rather than a second scan of the data."""

from __future__ import annotations

import dataclasses

import numpy as np
import pyqtgraph as pg
import pytest

from drone_link.messages import DroneStatus, Estimate, FlightMode, HapticState, Health
from station.processes.haptic_ipc import LoopStatus
from ui.main_window import TEXT_HZ
from ui.plots import WindowCurve

pytestmark = pytest.mark.gui


class _CallCounter:
    """Wraps a bound method of a widget; counts the calls that go through it."""

    def __init__(self, method) -> None:
        self.method = method
        self.calls = 0

    def __call__(self, *args):
        self.calls += 1
        return self.method(*args)


def _count(widget, name: str) -> _CallCounter:
    counter = _CallCounter(getattr(widget, name))
    setattr(widget, name, counter)
    return counter


def test_the_text_follows_at_its_rate_and_the_handle_and_mode_at_every_tick(
    make_window, feed, clock
):
    window = make_window()
    window.text_hz = TEXT_HZ  # the fixture's windows write the text on every tick
    position_text = _count(window.haptic.position_label, "setText")
    mode_text = _count(window.status_mode, "setText")
    modes = (FlightMode.ARMED, FlightMode.FLYING)
    for k in range(90):  # 3 s of 30 Hz ticks, a new handle position and mode on each
        state = HapticState(t=k / 30.0, position=(1e-3 * k, 0.0, 0.0))
        status = DroneStatus(t=k / 30.0, mode=modes[k % 2], health=Health.OK)
        feed(window, [Estimate(t=k / 30.0), state, status])
        assert window.haptic.workspace.handle_D == state.position  # drawn at once
        clock.now += 1.0 / 30.0
    assert position_text.calls == pytest.approx(3 * TEXT_HZ, abs=1)
    assert mode_text.calls == 90  # the flight mode keeps every tick
    for _ in range(round(30 / TEXT_HZ)):  # the newest numbers show within one text period
        feed(window, [])
        clock.now += 1.0 / 30.0
    assert window.haptic.position_label.text() == "p_D [mm]:  +89.0   +0.0   +0.0"


def _loop(**changes) -> LoopStatus:
    base = LoopStatus(
        t=1.0, cycles=1000, rate_hz=1000.0, p50_s=1e-3, p99_s=1e-3, p999_s=1.1e-3,
        max_s=2e-3, gaps=0, overruns=0, deadman=True, forces_on=True, link_lost=False,
        estimate_age_s=0.01, realtime=True, cpu=1,
    )  # fmt: skip
    return dataclasses.replace(base, **changes)


def test_the_haptic_panel_sets_a_style_sheet_only_when_it_changes(make_window, feed) -> None:
    window = make_window()
    panel = window.haptic
    window.bridge.inbox.post_loop(_loop())
    feed(window, [HapticState(t=0.0, buttons=1)])  # dead-man held: green
    styles = [_count(label, "setStyleSheet") for label in (panel.loop_label, panel.deadman_label)]
    for k in range(1, 10):  # a new loop status and handle state each tick, the same colours
        window.bridge.inbox.post_loop(_loop(t=1.0 + k, cycles=1000 + k))
        feed(window, [HapticState(t=0.1 * k, buttons=1)])
    assert [counter.calls for counter in styles] == [0, 0]
    window.bridge.inbox.post_loop(_loop(realtime=False))
    feed(window, [])
    assert [counter.calls for counter in styles] == [1, 0]
    assert "#ffb300" in panel.loop_label.styleSheet()


def test_the_curves_take_their_bounds_from_the_refresh(
    make_window, feed, synthetic_items, monkeypatch
) -> None:
    scans: list[int] = []
    scan = pg.PlotCurveItem.dataBounds

    def counted_scan(self, ax, frac=1.0, orthoRange=None):
        if isinstance(self, WindowCurve):
            scans.append(ax)
        return scan(self, ax, frac, orthoRange)

    monkeypatch.setattr(pg.PlotCurveItem, "dataBounds", counted_scan)
    window = make_window()
    feed(window, synthetic_items)
    window.plots.grab()  # painted: every curve's bounding rectangle was asked for
    assert scans == []  # pyqtgraph's scan of the data did not run
    for row in window.plots.curves:
        for curve, _, _ in row:
            t, y = curve.getData()
            for ax, values in enumerate((t, y)):
                expected = (float(np.nanmin(values)), float(np.nanmax(values)))
                assert curve.dataBounds(ax) == pytest.approx(expected)
