"""Buttons and shortcuts send the right actions; failures become log lines; settings dialog."""

from __future__ import annotations

import json

import pytest
from PySide6.QtCore import Qt

from station.errors import StationError
from station.settings import Settings

pytestmark = pytest.mark.gui

BUTTONS = [
    ("arm", "arm"),
    ("take_off", "take_off"),
    ("land", "land"),
    ("emergency_stop", "emergency_stop"),
]


@pytest.mark.parametrize(("button", "action"), BUTTONS)
def test_buttons_send_their_action(make_window, actions, qtbot, button: str, action: str) -> None:
    window = make_window()
    qtbot.mouseClick(window.controls.buttons[button], Qt.MouseButton.LeftButton)
    assert actions.names() == [action]
    assert window.bridge.model.log[-1].text.endswith("requested")


@pytest.mark.parametrize(
    ("key", "modifier", "action"),
    [
        (Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier, "arm"),
        (Qt.Key.Key_T, Qt.KeyboardModifier.ControlModifier, "take_off"),
        (Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier, "land"),
        (Qt.Key.Key_Space, Qt.KeyboardModifier.NoModifier, "emergency_stop"),
        (Qt.Key.Key_Escape, Qt.KeyboardModifier.NoModifier, "emergency_stop"),
    ],
)
def test_shortcuts_send_their_action(make_window, actions, qtbot, key, modifier, action) -> None:
    window = make_window()
    qtbot.keyClick(window, key, modifier)
    assert actions.names() == [action]


def test_space_is_an_emergency_stop_even_after_a_button_click(make_window, actions, qtbot) -> None:
    # Buttons never take the focus, so Space cannot "click" the last button pressed.
    window = make_window()
    qtbot.mouseClick(window.controls.buttons["arm"], Qt.MouseButton.LeftButton)
    qtbot.keyClick(window, Qt.Key.Key_Space)
    assert actions.names() == ["arm", "emergency_stop"]


def test_a_failing_action_becomes_a_log_line(make_window, actions, qtbot) -> None:
    window = make_window()
    actions.fail["take_off"] = StationError("the drone is not armed")
    qtbot.mouseClick(window.controls.buttons["take_off"], Qt.MouseButton.LeftButton)
    assert window.bridge.model.log[-1].text == "take off failed: the drone is not armed"
    assert window.status.log_list.item(window.status.log_list.count() - 1).text() == (
        "ERROR: take off failed: the drone is not armed"
    )
    actions.fail["land"] = RuntimeError("bug in the link")
    qtbot.keyClick(window, Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    assert window.bridge.model.log[-1].text == "land failed: bug in the link"


def test_settings_dialog_saves_and_applies(make_window, actions, tmp_path) -> None:
    window = make_window()
    dialog = window.open_settings()
    dialog.spins["k_v"].setValue(6.5)
    dialog.spins["plot_window_s"].setValue(30.0)
    dialog.device_box.setCurrentText("omega")
    dialog.accept()
    applied = actions.calls[-1]
    assert applied[0] == "apply_settings"
    new: Settings = applied[1][0]
    assert (new.k_v, new.plot_window_s, new.device.value) == (6.5, 30.0, "omega")
    saved = json.loads((tmp_path / "settings.json").read_text())
    assert (saved["k_v"], saved["device"]) == (6.5, "omega")
    assert window.settings == new and window.plots.window_s == 30.0


def test_invalid_settings_keep_the_dialog_open(make_window, actions, tmp_path) -> None:
    window = make_window()
    dialog = window.open_settings()
    dialog.spins["k_v"].setMinimum(0.0)  # a value the spin's own range would refuse
    dialog.spins["k_v"].setValue(0.0)
    dialog.accept()
    assert dialog.isVisible()
    assert "k_v must be > 0" in dialog.error_label.text()
    assert actions.calls == []
    assert not (tmp_path / "settings.json").exists()
    dialog.reject()


def test_settings_shortcut_opens_the_dialog_and_estop_still_works(
    make_window, actions, qtbot
) -> None:
    window = make_window()
    qtbot.keyClick(window, Qt.Key.Key_Comma, Qt.KeyboardModifier.ControlModifier)
    assert window.settings_dialog is not None and window.settings_dialog.isVisible()
    assert not window.settings_dialog.isModal()
    qtbot.mouseClick(window.controls.buttons["emergency_stop"], Qt.MouseButton.LeftButton)
    assert actions.names() == ["emergency_stop"]
    window.settings_dialog.reject()
