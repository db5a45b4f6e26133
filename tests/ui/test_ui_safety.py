"""A safe station window: the emergency stop from every window and dialog, Ctrl+Q,
waiting for a drone that does not answer, the reset's outcome in the log, labels that are not
cut, the first-run hint."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pytest
from PySide6.QtCore import QEvent, Qt
from PySide6.QtGui import QFont, QKeyEvent
from PySide6.QtWidgets import QApplication, QLineEdit, QWidget

from drone_link.messages import DroneStatus, Estimate, FlightMode
from station.errors import StationError
from station.window.telemetry_model import Level

pytestmark = pytest.mark.gui

STOP_KEYS = [Qt.Key.Key_Space, Qt.Key.Key_Escape]
URL = "tcp://127.0.0.1:5999"
NO_ANSWER_AFTER_S = 10.0
"""The example: a reason after 10 s without an answer."""


@dataclass
class LostLink:
    """Link statistics of a client that never heard from the drone."""

    link_lost: bool = True
    age_s: float = math.inf
    latency_p50_s: float = math.nan
    latency_p99_s: float = math.nan
    rates_hz: dict = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.rates_hz = {}


def _focused(qtbot, widget: QWidget) -> QWidget:
    window = widget.window()
    window.activateWindow()
    qtbot.waitUntil(window.isActiveWindow, timeout=2000)
    widget.setFocus()
    qtbot.waitUntil(widget.hasFocus, timeout=2000)
    return widget


# --- the emergency stop, whatever has the focus ------------------------------------------------
@pytest.mark.parametrize("key", STOP_KEYS, ids=["Space", "Esc"])
def test_stop_keys_in_the_settings_dialog_stop_the_drone_and_keep_the_dialog(
    make_window, actions, qtbot, key
) -> None:
    window = make_window()
    dialog = window.open_settings()
    qtbot.waitExposed(dialog)
    spin = dialog.spins["k_v"]
    _focused(qtbot, spin)
    before = spin.text()
    qtbot.keyClick(spin, key)
    assert actions.names() == ["emergency_stop"]
    assert window.bridge.model.log[-1].text == "EMERGENCY STOP requested"
    assert dialog.isVisible()  # Esc stops the drone; it does not close the dialog
    assert spin.text() == before  # Space in a number field stops; it is not typed
    dialog.reject()


@pytest.mark.parametrize("key", STOP_KEYS, ids=["Space", "Esc"])
def test_stop_keys_in_a_text_field_of_the_station(make_window, actions, qtbot, key) -> None:
    window = make_window()
    edit = QLineEdit(window.status)  # any text field of the window
    edit.show()
    _focused(qtbot, edit)
    qtbot.keyClicks(edit, "ab")
    qtbot.keyClick(edit, key)
    assert actions.names() == ["emergency_stop"]
    assert edit.text() == "ab"


@pytest.mark.parametrize("key", STOP_KEYS, ids=["Space", "Esc"])
def test_stop_keys_on_the_training_pad_and_in_the_main_window(
    make_window, actions, qtbot, key
) -> None:
    window = make_window(training=True)
    window.hint.dismiss()
    qtbot.keyClick(_focused(qtbot, window.training.pad), key)
    window.setFocus()
    qtbot.keyClick(window, key)
    assert actions.names() == ["emergency_stop", "emergency_stop"]


@pytest.mark.parametrize("key", STOP_KEYS, ids=["Space", "Esc"])
def test_stop_keys_in_an_open_combo_box_popup(make_window, actions, qtbot, key) -> None:
    window = make_window(training=True)
    box = window.training.arena_box
    box.showPopup()
    view = box.view()
    qtbot.waitUntil(view.isVisible, timeout=2000)
    qtbot.keyClick(view, key)
    assert actions.names() == ["emergency_stop"]
    box.hidePopup()


def test_a_held_stop_key_stops_once_and_other_windows_are_not_the_station(
    make_window, actions, qtbot
) -> None:
    window = make_window()
    app = QApplication.instance()
    for repeat in (False, True, True):
        app.sendEvent(
            window, QKeyEvent(QEvent.Type.KeyPress, Qt.Key.Key_Space, Qt.NoModifier, "", repeat)
        )
    app.sendEvent(window, QKeyEvent(QEvent.Type.KeyRelease, Qt.Key.Key_Space, Qt.NoModifier))
    assert actions.names() == ["emergency_stop"]
    other = QLineEdit()
    qtbot.addWidget(other)
    other.show()
    _focused(qtbot, other)
    qtbot.keyClick(other, Qt.Key.Key_Space)
    assert actions.names() == ["emergency_stop"] and other.text() == " "


# --- Ctrl+Q ------------------------------------------------------------------------------------
def test_ctrl_q_quits_from_the_window_and_from_the_settings_dialog(make_window, qtbot) -> None:
    window = make_window()
    qtbot.keyClick(window, Qt.Key.Key_Q, Qt.KeyboardModifier.ControlModifier)
    assert not window.isVisible()
    window = make_window()
    dialog = window.open_settings()
    _focused(qtbot, dialog.spins["k_v"])
    qtbot.keyClick(dialog.spins["k_v"], Qt.Key.Key_Q, Qt.KeyboardModifier.ControlModifier)
    assert not window.isVisible()


# --- waiting for a drone that does not answer --------------------------------------------------
def test_an_unreachable_drone_is_waited_for_with_its_address_then_a_reason(
    make_window, clock
) -> None:
    window = make_window(drone_url=URL)
    window.bridge.inbox.post_link(LostLink())  # the link client says "lost" from the start
    window.bridge.tick()
    amber = "#f9a825"
    assert window.banner.text() == f"WAITING FOR THE DRONE at {URL}"
    assert amber in window.banner.styleSheet()
    assert "WAITING" in window.status.link_label.text()
    clock.now += NO_ANSWER_AFTER_S
    window.bridge.tick()
    reason = f"no answer from {URL} for 10 s: is `hapteleop drone` running there?"
    assert window.banner.text() == reason and amber in window.banner.styleSheet()
    clock.now += 5.0
    window.bridge.tick()
    warnings = [e.text for e in window.bridge.model.log if e.level is Level.WARNING]
    assert warnings == [reason]  # logged once, with the reason
    assert "LOST" not in window.banner.text() + window.status.link_label.text()


def test_a_drone_that_answered_and_went_silent_is_lost(make_window, feed, clock) -> None:
    window = make_window(drone_url=URL)
    feed(window, [Estimate(t=1.0)])
    clock.now += 1.5
    window.bridge.tick()
    assert window.banner.text() == "LINK LOST — no telemetry for 1.5 s"


# --- the training reset's outcome ------------------------------------------------------------
class FakeSession:
    def __init__(self, error: Exception | None) -> None:
        self.error = error

    def restart_training(self, drone_args: tuple[str, ...], record: Path | None) -> None:
        if self.error is not None:
            raise self.error


@pytest.mark.parametrize(
    ("error", "level", "text"),
    [
        (None, Level.INFO, "training reset: new flight started, recording to x.mcap"),
        (StationError("no drone"), Level.ERROR, "training reset failed: no drone"),
    ],
)
def test_the_reset_outcome_is_logged_at_its_level(make_window, qtbot, error, level, text) -> None:
    from ui.station_runner import TrainingReset

    window = make_window(training=True)
    reset = TrainingReset(FakeSession(error), lambda arena, scenario: ((), Path("/tmp/x.mcap")))
    reset.finished.connect(window.reset_finished)
    with qtbot.waitSignal(reset.finished, timeout=5000):
        reset("paper", "")
    qtbot.waitUntil(lambda: window.bridge.model.log[-1].text == text, timeout=5000)
    assert window.bridge.model.log[-1].level is level


def test_a_reset_in_progress_is_amber_not_link_lost(make_window, feed, clock, qtbot) -> None:
    window = make_window(training=True)
    feed(window, [Estimate(t=1.0)])
    qtbot.keyClick(window, Qt.Key.Key_R, Qt.KeyboardModifier.ControlModifier)
    feed(window, [Estimate(t=1.1)])  # the old drone streams until it is stopped ...
    clock.now += 5.0  # ... then nothing comes during the new drone's start-up
    window.bridge.tick()
    assert window.banner.text() == "RESTARTING THE SIMULATED FLIGHT …"
    assert "#f9a825" in window.banner.styleSheet()
    window.reset_finished(Level.INFO.value, "training reset: new flight started")
    feed(window, [Estimate(t=0.0)])
    assert not window.banner.isVisible()


def test_after_a_reset_the_plots_show_the_new_flight(
    make_window, feed, synthetic_items, clock
) -> None:
    window = make_window(training=True)
    feed(window, synthetic_items)  # 3 s of the old flight
    window.reset_training("paper")
    feed(window, [Estimate(t=3.1)])  # its last message, after the request
    window.reset_finished(Level.INFO.value, "training reset: new flight started")
    clock.now += 0.1
    feed(window, [Estimate(t=0.5)])  # the new drone's clock started at 0
    for plot in window.plots.plots:
        assert plot.scene() is window.plots.scene()  # still drawn (they used to be removed)
        assert plot.vb.viewRange()[0][1] == pytest.approx(0.5)
    assert not window.banner.isVisible()


# --- labels are not cut ------------------------------------------------------------------------
def _fits(label, text: str) -> bool:
    return label.fontMetrics().horizontalAdvance(text) <= label.contentsRect().width()


def test_status_bar_labels_fit_every_mode_and_a_long_stale_frame(make_window, feed, clock) -> None:
    window = make_window()
    for mode in FlightMode:
        feed(window, [Estimate(t=1.0), DroneStatus(t=1.0, mode=mode)])
        assert window.status_mode.text() == f"mode {mode.value}"
        assert _fits(window.status_mode, window.status_mode.text()), mode
    clock.now += 5000.0
    window.bridge.tick()
    assert window.status_frame.text() in ("no frame", "frame age > 999 s STALE")
    assert _fits(window.status_frame, "frame age > 999 s STALE")
    window.status_mode.setFont(QFont(window.status_mode.font().family(), 20))
    assert _fits(window.status_mode, f"mode {FlightMode.EMERGENCY.value}")  # refitted


# --- the first-run hint ------------------------------------------------------------------------
def test_the_first_run_hint_explains_the_first_minute_until_dismissed(make_window) -> None:
    window = make_window(training=True)
    hint = window.hint
    assert hint.isVisible()
    text = hint.label.text()
    for words in ("black", "minimum range", "box", "out of view", "Ctrl+Q", "Space", "Esc"):
        assert words in text
    hint.dismiss()
    assert not hint.isVisible()
    window.close()
    again = make_window(training=True)  # same settings folder: remembered
    assert not again.hint.isVisible()
    assert make_window().hint is None  # flying: no trainee hint
