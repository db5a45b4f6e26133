"""Training pad: mouse and keys move the virtual hand; reset restarts in the chosen arena."""

from __future__ import annotations

import pytest
from PySide6.QtCore import QPoint, Qt

from haptics.device import OMEGA6_CAPABILITIES
from haptics.mock import MockDevice

pytestmark = pytest.mark.gui
R = OMEGA6_CAPABILITIES.workspace_radius_m


def _targets(actions) -> list:
    return [args[0] for name, args in actions.calls if name == "set_hand_target"]


def test_drag_sets_the_hand_target_and_release_lets_go(make_window, actions, qtbot) -> None:
    window = make_window(training=True)
    pad = window.training.pad
    # Up the screen is +x_D (away from the operator), left is +y_D.
    point = pad.to_screen(0.5 * R, 0.25 * R).toPoint()
    qtbot.mousePress(pad, Qt.MouseButton.LeftButton, pos=point)
    x, y, z = _targets(actions)[-1]
    px_m = R / (pad.width())  # one pixel is well under this
    assert x == pytest.approx(0.5 * R, abs=px_m) and y == pytest.approx(0.25 * R, abs=px_m)
    assert z == 0.0
    qtbot.mouseRelease(pad, Qt.MouseButton.LeftButton, pos=point)
    assert _targets(actions)[-1] is None


def test_targets_are_clamped_to_the_workspace(make_window, actions, qtbot) -> None:
    window = make_window(training=True)
    pad = window.training.pad
    qtbot.mousePress(pad, Qt.MouseButton.LeftButton, pos=QPoint(1, 1))
    x, y, _ = _targets(actions)[-1]
    assert (x * x + y * y) ** 0.5 == pytest.approx(R)
    assert x > 0 and y > 0  # top-left corner: away and to the left


def test_arrow_keys_act_like_a_joystick(make_window, actions, qtbot) -> None:
    window = make_window(training=True)
    d = window.training.pad.key_deflection * R
    qtbot.keyPress(window, Qt.Key.Key_Up)
    assert _targets(actions)[-1] == pytest.approx((d, 0.0, 0.0))
    qtbot.keyPress(window, Qt.Key.Key_Right)
    assert _targets(actions)[-1] == pytest.approx((d, -d, 0.0))
    qtbot.keyPress(window, Qt.Key.Key_PageUp)
    assert _targets(actions)[-1][2] == pytest.approx(d)
    for key in (Qt.Key.Key_Up, Qt.Key.Key_Right, Qt.Key.Key_PageUp):
        qtbot.keyRelease(window, key)
    assert _targets(actions)[-1] is None


def test_pad_drives_a_mock_device(make_window, qtbot) -> None:
    # The real consumer of the targets: the mock handle follows the hand.
    window = make_window(training=True)
    device = MockDevice()
    window.training.pad.hand_target_changed.connect(device.set_hand_target)
    qtbot.keyPress(window, Qt.Key.Key_Up)
    with device:
        for k in range(1, 1001):
            device.read(k * 1e-3)
        x = device.position_D[0]
    assert x == pytest.approx(window.training.pad.key_deflection * R, rel=0.05)


def test_reset_restarts_in_the_chosen_arena_and_clears(
    make_window, actions, feed, synthetic_items, qtbot
) -> None:
    window = make_window(training=True)
    feed(window, synthetic_items)
    window.training.arena_box.setCurrentText("empty_room")
    qtbot.mouseClick(window.training.reset_button, Qt.MouseButton.LeftButton)
    assert ("reset_training", ("empty_room", "")) in actions.calls
    assert len(window.bridge.model.v_est) == 0
    assert not window.training.scenario_box.isVisible()
    qtbot.keyClick(window, Qt.Key.Key_R, Qt.KeyboardModifier.ControlModifier)
    assert actions.calls[-1] == ("reset_training", ("empty_room", ""))


def test_reset_passes_the_chosen_scenario(make_window, actions, qtbot) -> None:
    from ui.app import available_scenarios

    scenarios = available_scenarios()
    assert "paper" in scenarios
    window = make_window(training=True, scenarios=scenarios)
    assert window.training.scenario_box.isVisible()
    window.training.scenario_box.setCurrentText("hover")
    qtbot.keyClick(window, Qt.Key.Key_R, Qt.KeyboardModifier.ControlModifier)
    assert actions.calls[-1] == ("reset_training", ("paper", "hover"))
    assert (
        window.bridge.model.log[-1].text == "reset training in 'paper', scenario 'hover' requested"
    )
