"""Fixtures of the GUI tests: a window on a fake clock, a recording action sink, a feeder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from drone_link.messages import ColorImage, DepthImage
from drone_link.sim.synthetic_stream import HandleGains, SyntheticConfig, SyntheticStream
from station.settings import Settings
from station.teleop.force_cue import ForceCueParams
from station.teleop.mapping import MappingParams

STATION_GAINS = HandleGains(
    MappingParams().k_v, MappingParams().k_psi, ForceCueParams().k_p_N_per_m
)
"""The station's own defaults place the synthetic handle."""

SMALL = SyntheticConfig(STATION_GAINS, width=160, height=120, n_poses=3)
"""A small camera keeps the tests fast; the projection uses the same intrinsics."""


class FakeClock:
    """The station's monotonic clock, advanced by hand."""

    def __init__(self, start: float = 1000.0) -> None:
        self.now = start

    def __call__(self) -> float:
        return self.now


class RecordingActions:
    """A :class:`StationActions` that records the calls; ``fail`` makes one raise."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple]] = []
        self.fail: dict[str, Exception] = {}

    def _record(self, name: str, *args: object) -> None:
        self.calls.append((name, args))
        if name in self.fail:
            raise self.fail[name]

    def names(self) -> list[str]:
        return [name for name, _ in self.calls]

    def arm(self) -> None:
        self._record("arm")

    def take_off(self) -> None:
        self._record("take_off")

    def land(self) -> None:
        self._record("land")

    def emergency_stop(self) -> None:
        self._record("emergency_stop")

    def set_hand_target(self, p_D) -> None:
        self._record("set_hand_target", p_D)

    def reset_training(self, arena: str, scenario: str) -> None:
        self._record("reset_training", arena, scenario)

    def apply_settings(self, settings: Settings) -> None:
        self._record("apply_settings", settings)


@pytest.fixture(scope="session")
def synthetic_items() -> list:
    """Three seconds of the small synthetic stream (rendered once per session)."""
    stream = SyntheticStream(SMALL, np.random.default_rng(11))
    return stream.until(3.0)


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def actions() -> RecordingActions:
    return RecordingActions()


@pytest.fixture
def make_window(qtbot, clock: FakeClock, actions: RecordingActions, tmp_path: Path):
    """``make_window(training=False, **kwargs)``: a shown window whose bridge ticks by hand."""
    from ui.app import make_application
    from ui.bridge import StationBridge
    from ui.main_window import StationWindow

    make_application()

    def build(training: bool = False, **kwargs: object) -> StationWindow:
        bridge = StationBridge(clock=clock)
        window = StationWindow(
            bridge,
            actions,
            kwargs.pop("settings", Settings()),
            geometry=SMALL.camera.geometry,
            training=training,
            arenas=("paper", "empty_room"),
            scenarios=kwargs.pop("scenarios", ()),
            settings_file=tmp_path / "settings.json",
            start_on_show=False,
            **kwargs,
        )
        # The tests tick without advancing the clock: every tick redraws the camera, the plots
        # and the text (their rate limits are tested on their own, test_ui_window.py,
        # test_window_display_rate.py).
        window.camera.max_hz = None
        window.plots.max_hz = None
        window.text_hz = None
        qtbot.addWidget(window)
        window.show()
        window.activateWindow()
        qtbot.waitUntil(window.isActiveWindow, timeout=2000)  # shortcuts need the active window
        return window

    return build


@pytest.fixture
def feed(clock: FakeClock) -> Callable:
    """``feed(window, items)``: post items through the inbox as the link thread would, tick."""

    def run(window, items: list, tick: bool = True) -> None:
        inbox = window.bridge.inbox
        for item in items:
            if isinstance(item, DepthImage | ColorImage):
                inbox.post_frame(item)
            else:
                inbox.post(item)
        if tick:
            window.bridge.tick()

    return run
