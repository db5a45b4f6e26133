"""The gamepad's buttons as the station window's flight actions, and the choice of a pad.

The device package reads the pad and maps its sticks to a hand target
(:mod:`haptics.gamepad`); which button triggers which of the window's actions is the
station's business: :data:`STATION_ACTIONS` names methods of
:class:`~station.window.operator_actions.StationActions`. :class:`GamepadButtons` turns button
presses into those names; :func:`gamepad_choice` reads the ``--gamepad``, ``--gamepad-layout``
and ``--gamepad-buttons`` options into a :class:`GamepadChoice` (validation at the CLI edge).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from haptics.gamepad import (
    GAMEPAD_LAYOUTS,
    JOYSTICK_DIR,
    GamepadError,
    GamepadMapping,
    GamepadState,
    check_joystick,
)
from station.errors import StationError

STATION_ACTIONS = ("arm", "take_off", "land", "emergency_stop")
"""The station actions a gamepad button can trigger: names of the flight-request methods of
:class:`~station.window.operator_actions.StationActions` (and of the window's flight
actions)."""


class GamepadButtonsError(StationError, ValueError):
    """Button bindings that cannot be used (the message says why)."""


@dataclass(frozen=True)
class ButtonBinding:
    """A joystick button (``number``) and the station ``action`` (one of
    :data:`STATION_ACTIONS`) its press triggers."""

    number: int
    action: str

    def __post_init__(self) -> None:
        if self.number < 0 or self.action not in STATION_ACTIONS:
            raise GamepadButtonsError(
                f"ButtonBinding needs number >= 0 and an action of {STATION_ACTIONS}, got {self}"
            )


XPAD_BUTTONS = (
    ButtonBinding(7, "arm"),
    ButtonBinding(0, "take_off"),
    ButtonBinding(2, "land"),
    ButtonBinding(1, "emergency_stop"),
)
"""Start → arm, A → take off, X → land, B → emergency stop (xpad numbering: 0 A, 1 B, 2 X,
3 Y, 4 LB, 5 RB, 6 Back, 7 Start)."""


@dataclass(frozen=True)
class GamepadButtons:
    """Button presses → station actions (one action per button; default :data:`XPAD_BUTTONS`,
    which ``hid-generic`` pads mostly share)."""

    bindings: tuple[ButtonBinding, ...] = XPAD_BUTTONS

    def __post_init__(self) -> None:
        numbers = [b.number for b in self.bindings]
        if len(set(numbers)) != len(numbers):
            raise GamepadButtonsError(f"one action per button, got {self.bindings}")

    @property
    def numbers(self) -> frozenset[int]:
        """The bound buttons."""
        return frozenset(b.number for b in self.bindings)

    def pressed_actions(self, before: GamepadState, after: GamepadState) -> tuple[str, ...]:
        """The actions of the bound buttons that went from released in ``before`` to pressed
        in ``after`` (in binding order); none when ``after`` is disconnected. A button held
        when the pad opened is in ``before`` already: it triggers nothing until released
        and pressed again."""
        if not after.connected:
            return ()
        return tuple(
            b.action
            for b in self.bindings
            if after.button(b.number) and not (before.connected and before.button(b.number))
        )


def button_bindings(text: str) -> GamepadButtons:
    """``"ARM,TAKE_OFF,LAND,STOP"``: four button numbers, in the order of
    :data:`STATION_ACTIONS` (``--gamepad-buttons``); raises :class:`GamepadButtonsError`."""
    try:
        numbers = [int(v) for v in text.split(",")]
    except ValueError:
        numbers = []
    if len(numbers) != len(STATION_ACTIONS) or min(numbers, default=-1) < 0:
        raise GamepadButtonsError(
            f"gamepad buttons want four numbers >= 0 for arm,take-off,land,emergency-stop, "
            f"got {text!r}"
        )
    if len(set(numbers)) != len(numbers):
        raise GamepadButtonsError(f"gamepad buttons {text!r}: one button per action")
    return GamepadButtons(
        tuple(ButtonBinding(n, a) for n, a in zip(numbers, STATION_ACTIONS, strict=True))
    )


@dataclass(frozen=True)
class GamepadChoice:
    """Which gamepad to use: ``device`` (a fixed path), or None for the first ``js<N>`` found
    in ``directory`` (auto; re-scanned while none is open); ``mapping``: its sticks → target;
    ``buttons``: its buttons → station actions (the dead-man button may not be one of them)."""

    device: Path | None = None
    directory: Path = JOYSTICK_DIR
    mapping: GamepadMapping = field(default_factory=GamepadMapping)
    buttons: GamepadButtons = field(default_factory=GamepadButtons)

    def __post_init__(self) -> None:
        if self.mapping.deadman_button in self.buttons.numbers:
            raise GamepadButtonsError(
                f"gamepad button {self.mapping.deadman_button} is the dead-man and "
                f"bound to an action: {self.buttons.bindings}"
            )


def gamepad_choice(
    option: str, layout: str = "xpad", buttons: str | None = None
) -> GamepadChoice | None:
    """``--gamepad auto|none|PATH`` with ``--gamepad-layout`` (a key of
    :data:`~haptics.gamepad.GAMEPAD_LAYOUTS`) and ``--gamepad-buttons`` (:func:`button_bindings`;
    None: :data:`XPAD_BUTTONS`): auto → the first pad found, none → None, a path → that device
    once :func:`~haptics.gamepad.check_joystick` accepts it (else
    :class:`~haptics.gamepad.GamepadError`)."""
    if layout not in GAMEPAD_LAYOUTS:
        raise GamepadError(
            f"unknown gamepad layout {layout!r} (one of {', '.join(GAMEPAD_LAYOUTS)})"
        )
    choice = GamepadChoice(
        mapping=GAMEPAD_LAYOUTS[layout],
        buttons=GamepadButtons() if buttons is None else button_bindings(buttons),
    )
    if option == "auto":
        return choice
    if option == "none":
        return None
    check_joystick(option)
    return dataclasses.replace(choice, device=Path(option))
