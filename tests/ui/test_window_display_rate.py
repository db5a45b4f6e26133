"""The window yields to a simulated drone that falls behind real time: its views' rates step
down (camera, maps, plots, text), hold, and come back with hysteresis; the banner, the mode
and the STALE badge keep every tick; the pilot sees a note and the log says so."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.messages import DepthImage, DroneStatus, Estimate, FlightMode, Health
from station.window.display_rate import DISPLAY_RATES, DisplayLevel
from station.window.telemetry_model import Level, LinkState
from ui.link_state import shown_link_state
from ui.main_window import DISPLAY_NOTES

pytestmark = pytest.mark.gui

TICK_S = 1.0 / 30.0


class Flight:
    """A simulated drone at ``factor`` × real time: on every 30 Hz tick of the station clock
    its clock moves on ``factor`` ticks, it sends a depth frame and an estimate, and a status
    every third tick (10 Hz), with the flight mode alternating so a change shows each time."""

    def __init__(self, window, feed, clock) -> None:
        self.window, self.feed, self.clock = window, feed, clock
        self.t_drone_s = 0.0
        self.k = 0
        self.frames_shown = 0
        self.modes_behind = 0
        show_frame = window.camera._show_frame

        def counted(model) -> None:
            self.frames_shown += 1
            show_frame(model)

        window.camera._show_frame = counted

    def fly(self, seconds: float, factor: float) -> list[tuple[float, DisplayLevel]]:
        """Fly ``seconds`` of station time; the display level changes on the way."""
        changes = []
        for _ in range(round(seconds / TICK_S)):
            self.k += 1
            self.t_drone_s += factor * TICK_S
            t = self.t_drone_s
            depth = np.full((120, 160), 1000 + self.k % 1000, np.uint16)
            items: list = [
                Estimate(t=t, v=(0.1 * np.sin(t), 0.0, 0.0)),
                DepthImage(t=t, depth_mm=depth),
            ]
            mode = (FlightMode.ARMED, FlightMode.FLYING)[self.k % 2]
            if self.k % 3 == 0:
                items.append(DroneStatus(t=t, mode=mode, health=Health.OK, realtime_factor=factor))
            before = self.window.display.level
            self.feed(self.window, items)
            status = self.window.bridge.model.status
            if status is not None and self.window.status_mode.text() != f"mode {status.mode.value}":
                self.modes_behind += 1
            if self.window.display.level is not before:
                changes.append((self.clock.now, self.window.display.level))
            self.clock.now += TICK_S
        return changes


def _rates_shown(window) -> tuple[float | None, float, float | None, float | None]:
    return (
        window.camera.max_hz,
        1.0 / window.map_tabs.top_down.gate.min_interval_s,
        window.plots.max_hz,
        window.text_hz,
    )


def _expected(level: DisplayLevel) -> tuple[float, float, float, float]:
    r = DISPLAY_RATES[level]
    return (r.camera_hz, pytest.approx(r.maps_hz), r.plots_hz, r.text_hz)


def test_rates_step_down_hold_and_restore_with_hysteresis(make_window, feed, clock) -> None:
    window = make_window()
    window.apply_display_rates(DISPLAY_RATES[DisplayLevel.FULL])  # the fixture's: every tick
    flight = Flight(window, feed, clock)
    start = clock.now
    assert flight.fly(5.0, 1.0) == []
    assert _rates_shown(window) == _expected(DisplayLevel.FULL)
    frames, plots = flight.frames_shown, window.plots.redraws
    flight.fly(2.0, 1.0)  # full rate: every frame (30 Hz), the plots at 10 Hz
    assert flight.frames_shown - frames == pytest.approx(60, abs=2)
    assert window.plots.redraws - plots == pytest.approx(20, abs=1)
    assert window.status.display_label.text() == ""

    t0 = clock.now
    changes = flight.fly(4.0, 0.8)
    assert [level for _, level in changes] == [DisplayLevel.REDUCED, DisplayLevel.MINIMAL]
    down_s = [t - t0 for t, _ in changes]  # a status every 0.1 s; then 1 s below 0.97
    assert down_s[0] == pytest.approx(1.1, abs=0.15)
    assert down_s[1] - down_s[0] == pytest.approx(1.0, abs=0.05)
    assert _rates_shown(window) == _expected(DisplayLevel.MINIMAL)
    assert DISPLAY_NOTES[DisplayLevel.MINIMAL] in window.status.display_label.text()
    warnings = [e.text for e in window.bridge.model.log if e.level is Level.WARNING]
    assert any(DISPLAY_NOTES[DisplayLevel.REDUCED] in text for text in warnings)
    assert any("0.80× real time" in text and "camera 10 Hz" in text for text in warnings)

    frames, plots = flight.frames_shown, window.plots.redraws
    assert flight.fly(3.0, 0.8) == []  # minimal: held
    assert flight.frames_shown - frames == pytest.approx(30, abs=2)  # 10 Hz
    assert window.plots.redraws - plots == pytest.approx(6, abs=1)  # 2 Hz

    assert flight.fly(4.5, 1.0) == []  # recovered, but not yet for 5 s
    assert flight.fly(0.5, 0.96) == []  # slow for less than 1 s: the 5 s start again
    t0 = clock.now
    changes = flight.fly(12.0, 1.0)
    assert [level for _, level in changes] == [DisplayLevel.REDUCED, DisplayLevel.FULL]
    up_s = [t - t0 for t, _ in changes]
    assert up_s[0] == pytest.approx(5.0, abs=0.15)
    assert up_s[1] - up_s[0] == pytest.approx(5.0, abs=0.05)
    assert _rates_shown(window) == _expected(DisplayLevel.FULL)
    assert window.status.display_label.text() == ""
    infos = [e.text for e in window.bridge.model.log if e.level is Level.INFO]
    assert any(text.startswith("display at full rate again") for text in infos)
    assert flight.modes_behind == 0  # the mode followed every tick at every level
    assert clock.now - start == pytest.approx(31.0, abs=0.1)


def test_the_banner_and_the_stale_badge_keep_every_tick_at_the_minimal_rate(
    make_window, feed, clock
) -> None:
    window = make_window()
    window.apply_display_rates(DISPLAY_RATES[DisplayLevel.FULL])
    flight = Flight(window, feed, clock)
    flight.fly(3.0, 0.7)
    assert window.display.level is DisplayLevel.MINIMAL
    lost_at = stale_at = None
    for k in range(60):  # the drone goes silent: no frames, no telemetry
        feed(window, [])
        model, now = window.bridge.model, clock.now
        lost = shown_link_state(model, now) is LinkState.LOST
        assert window.banner.isVisibleTo(window) == lost  # on the very tick
        assert window.camera.stale_badge.isVisibleTo(window) == model.frame_stale(now)
        lost_at = k if lost and lost_at is None else lost_at
        stale_at = k if model.frame_stale(now) and stale_at is None else stale_at
        clock.now += TICK_S
    assert lost_at is not None and stale_at is not None  # both happened within the 2 s
    assert window.display.level is DisplayLevel.MINIMAL  # no evidence while lost: held
