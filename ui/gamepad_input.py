"""The gamepad as a training input: a thin Qt shell over :mod:`haptics.gamepad`.

A :class:`GamepadInput` polls a :class:`haptics.gamepad.GamepadReader` every
``poll_interval_ms`` (10 ms, 100 Hz: stick events coalesce to one target per tick), maps the
state with a :class:`haptics.gamepad.GamepadMapping` and emits :attr:`target_changed` only when
the target changes. An axis drives the target only once it has been seen inside the dead
zone since the pad was opened (a stick held over at plug-in, or a trigger that rests at −1
on a mapped axis of an unusual layout, commands nothing). While no pad is open (none found,
or after a disconnect) it re-scans every ``rescan_interval_ms`` (2 s), so a pad plugged in
later is picked up. A disconnect lets go (emits None). A press of a bound button emits
:attr:`action_pressed` with the station action's name (a button held when the pad opened
counts only once released and pressed again). :func:`add_gamepad` wires one into the
training panel and the window's flight actions.
"""

from __future__ import annotations

from collections.abc import Mapping

from PySide6.QtCore import QObject, QTimer, Signal
from PySide6.QtGui import QAction

from haptics.device import OMEGA6_CAPABILITIES
from haptics.force_shaping import Vec3
from haptics.gamepad import GamepadError, GamepadReader, GamepadState, find_gamepads
from station.window.gamepad_buttons import GamepadChoice
from ui.training_pad import TrainingPanel

NO_GAMEPAD = "no gamepad"


class GamepadInput(QObject):
    """Emits :attr:`target_changed` (hand target [m, D] or None), :attr:`action_pressed`
    (a name of :data:`station.window.gamepad_buttons.STATION_ACTIONS`) and :attr:`status_changed`.

    Parameters
    ----------
    choice : which pad (a fixed device, or the first ``js<N>`` of a directory), its
        mapping of sticks → target and of buttons → actions.
    radius_m : workspace radius the deflections are fractions of (omega.6: 0.075 m).
    poll_interval_ms, rescan_interval_ms : reader poll period and re-scan period.
    """

    target_changed = Signal(object)
    action_pressed = Signal(str)
    status_changed = Signal(str)

    def __init__(
        self,
        choice: GamepadChoice,
        radius_m: float = OMEGA6_CAPABILITIES.workspace_radius_m,
        *,
        poll_interval_ms: int = 10,
        rescan_interval_ms: int = 2000,
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self.choice = choice
        self.mapping = choice.mapping
        self.buttons = choice.buttons
        self.radius_m = radius_m
        self._reader: GamepadReader | None = None
        self._target: Vec3 | None = None
        self._state: GamepadState | None = None
        self._armed: frozenset[int] = frozenset()
        self._status = NO_GAMEPAD
        self._poll_timer = QTimer(self)
        self._poll_timer.setInterval(poll_interval_ms)
        self._poll_timer.timeout.connect(self.poll)
        self._scan_timer = QTimer(self)
        self._scan_timer.setInterval(rescan_interval_ms)
        self._scan_timer.timeout.connect(self.rescan)

    @property
    def status(self) -> str:
        """``gamepad: <name>``, ``no gamepad``, or ``no gamepad (<why>)`` when one failed."""
        return self._status

    def start(self) -> None:
        """Look for a pad now, then poll it or keep re-scanning."""
        self.rescan()
        if self._reader is None:
            self._scan_timer.start()

    def stop(self) -> None:
        """Stop the timers and close the pad (the target is left as it is)."""
        self._poll_timer.stop()
        self._scan_timer.stop()
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def rescan(self) -> bool:
        """Open the chosen device or the first pad found; True when one is open."""
        if self._reader is not None:
            return True
        choice = self.choice
        paths = [choice.device] if choice.device is not None else find_gamepads(choice.directory)
        failure = ""
        for path in paths:
            reader = GamepadReader(path)
            try:
                state = reader.open()
            except GamepadError as exc:
                failure = str(exc)
                continue
            self._reader = reader
            self._armed = frozenset()
            self._state = state
            self._scan_timer.stop()
            self._poll_timer.start()
            self._set_status(f"gamepad: {state.name}")
            self._update(state)
            return True
        self._set_status(f"{NO_GAMEPAD} ({failure})" if failure else NO_GAMEPAD)
        return False

    def poll(self) -> None:
        """Drain the pad, emit a changed target; on a disconnect let go and re-scan."""
        reader = self._reader
        if reader is None:
            return
        state = reader.poll()
        self._update(state)
        if not state.connected:
            self._reader = None
            self._poll_timer.stop()
            self._scan_timer.start()
            self._set_status(NO_GAMEPAD)

    def _update(self, state: GamepadState) -> None:
        before, self._state = self._state, state
        if before is not None:
            for action in self.buttons.pressed_actions(before, state):
                self.action_pressed.emit(action)
        self._armed |= self.mapping.centred_axes(state)
        target = self.mapping.target_D(state, self.radius_m, self._armed)
        if target != self._target:
            self._target = target
            self.target_changed.emit(target)

    def _set_status(self, text: str) -> None:
        if text != self._status:
            self._status = text
            self.status_changed.emit(text)


def add_gamepad(
    panel: TrainingPanel,
    choice: GamepadChoice,
    actions: Mapping[str, QAction] | None = None,
    *,
    rescan_interval_ms: int = 2000,
) -> GamepadInput:
    """A started :class:`GamepadInput` (child of ``panel``) that moves the panel's pad through
    :meth:`TrainingPad.set_external_target`, triggers ``actions[name]`` (the window's flight
    actions, by :data:`station.window.gamepad_buttons.STATION_ACTIONS` name) on a button press,
    and shows its status in the panel's title."""
    gamepad = GamepadInput(
        choice, panel.pad.radius_m, rescan_interval_ms=rescan_interval_ms, parent=panel
    )
    gamepad.target_changed.connect(panel.pad.set_external_target)
    if actions is not None:
        gamepad.action_pressed.connect(lambda name: actions[name].trigger())
    gamepad.status_changed.connect(panel.set_gamepad_status)
    panel.set_gamepad_status(gamepad.status)
    gamepad.start()
    return gamepad
