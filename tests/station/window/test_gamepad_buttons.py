"""The gamepad's buttons as the window's flight actions, and the gamepad options."""

from __future__ import annotations

from pathlib import Path

import pytest

from haptics.gamepad import (
    AxisBinding,
    GamepadError,
    GamepadMapping,
    GamepadState,
    NotAJoystickError,
)
from station.window.gamepad_buttons import (
    STATION_ACTIONS,
    ButtonBinding,
    GamepadButtons,
    GamepadButtonsError,
    GamepadChoice,
    button_bindings,
    gamepad_choice,
)
from station.window.operator_actions import StationActions


def buttons(*pressed: int, connected: bool = True) -> GamepadState:
    return GamepadState(
        "pad", (0.0,) * 6, buttons=sum(1 << b for b in pressed), connected=connected
    )


def test_every_station_action_is_a_flight_request_of_the_window() -> None:
    for name in STATION_ACTIONS:
        assert callable(getattr(StationActions, name, None)), name


def test_button_presses_trigger_their_actions_once() -> None:
    m = GamepadButtons()  # Start arm, A take off, X land, B emergency stop
    assert m.pressed_actions(buttons(), buttons(0)) == ("take_off",)
    assert m.pressed_actions(buttons(0), buttons(0)) == ()  # held: no repeat
    assert m.pressed_actions(buttons(0), buttons()) == ()  # release: nothing
    assert m.pressed_actions(buttons(), buttons(7, 1, 3)) == ("arm", "emergency_stop")  # Y unbound
    assert m.pressed_actions(buttons(), buttons(2, connected=False)) == ()
    # after a reconnect the new pad's open state is "before": a held button waits for a release
    assert m.pressed_actions(buttons(connected=False), buttons(2)) == ("land",)


def test_button_bindings_from_the_command_line() -> None:
    bound = button_bindings("9,1,2,3")
    assert [(b.number, b.action) for b in bound.bindings] == [
        (9, "arm"),
        (1, "take_off"),
        (2, "land"),
        (3, "emergency_stop"),
    ]
    choice = gamepad_choice("auto", "generic", "9,1,2,3")
    assert choice is not None
    assert choice.buttons.pressed_actions(buttons(), buttons(9)) == ("arm",)
    assert choice.mapping.z == AxisBinding(3, -1.0)  # the layout's axes stay
    for bad, match in (("1,2,3", "four numbers"), ("a,b,c,d", "four"), ("1,1,2,3", "one button")):
        with pytest.raises(GamepadButtonsError, match=match):
            button_bindings(bad)
    with pytest.raises(GamepadButtonsError, match="dead-man"):
        GamepadChoice(mapping=GamepadMapping(deadman_button=0))  # A is bound to take off
    with pytest.raises(GamepadButtonsError, match="one action per button"):
        GamepadButtons((ButtonBinding(0, "arm"), ButtonBinding(0, "land")))
    with pytest.raises(ValueError):
        ButtonBinding(0, "flip")


def test_gamepad_option() -> None:
    assert gamepad_choice("auto") == GamepadChoice()
    assert GamepadChoice().directory == Path("/dev/input")
    assert gamepad_choice("none") is None
    with pytest.raises(NotAJoystickError, match="/dev/null"):
        gamepad_choice("/dev/null")
    with pytest.raises(GamepadError, match="unknown gamepad layout"):
        gamepad_choice("auto", "dualshock")
