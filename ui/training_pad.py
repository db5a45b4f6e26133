"""Training: a pad that moves the virtual handle (mouse or keys), arena and scenario choice, reset.

The pad is a :class:`ui.haptic_panel.WorkspaceView` that also takes input. It sets the target
of the trainee's hand on the mock device (``MockDevice.set_hand_target``, through
:meth:`StationActions.set_hand_target`); the handle itself, drawn filled with the force sent,
follows the hand through the mock's dynamics, so rendered forces are felt as a lag.

Mouse: press and drag in the disc to pull the handle there (x_D, y_D; z kept), the wheel
raises or lowers the target, release lets go (the handle returns on the force cue's spring).
Keys, held like a joystick: ↑/↓ push away / pull (±x_D), ←/→ left / right (±y_D), Page Up /
Page Down up / down (±z_D), each to ``key_deflection`` of the workspace radius; releasing
every key lets go. Another input (the gamepad, :mod:`ui.gamepad_input`) comes in through
:meth:`TrainingPad.set_external_target`; the most recent input wins.
"""

from __future__ import annotations

from collections.abc import Sequence

from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QKeyEvent, QMouseEvent, QWheelEvent
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QPushButton, QVBoxLayout, QWidget

from station.window.telemetry_model import TelemetryModel
from ui.haptic_panel import Vec3, WorkspaceView

KEY_AXES: dict[Qt.Key, tuple[int, float]] = {
    Qt.Key.Key_Up: (0, 1.0),
    Qt.Key.Key_Down: (0, -1.0),
    Qt.Key.Key_Left: (1, 1.0),
    Qt.Key.Key_Right: (1, -1.0),
    Qt.Key.Key_PageUp: (2, 1.0),
    Qt.Key.Key_PageDown: (2, -1.0),
}
"""Key → (axis of D, sign)."""

TITLE = "<b>Training pad</b> (drag, wheel, arrows, PgUp/PgDn)"


class TrainingPad(WorkspaceView):
    """Emits :attr:`hand_target_changed` with a target [m, D] or None (let go)."""

    hand_target_changed = Signal(object)

    def __init__(self, key_deflection: float = 0.6, parent: QWidget | None = None) -> None:
        super().__init__(parent=parent)
        self.key_deflection = key_deflection
        self._keys: set[Qt.Key] = set()
        self._dragging = False
        self._z_m = 0.0
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setCursor(Qt.CursorShape.CrossCursor)
        self.setToolTip("drag to move the handle, wheel for height; or hold the arrow keys")

    def _emit(self, target: Vec3 | None) -> None:
        self.target_D = target
        self.update()
        self.hand_target_changed.emit(target)

    def _clamped(self, x: float, y: float, z: float) -> Vec3:
        r = self.radius_m
        n = (x * x + y * y) ** 0.5
        if n > r:
            x, y = x * r / n, y * r / n
        return (x, y, max(-r, min(r, z)))

    # --- mouse -----------------------------------------------------------------------------
    def _drag_to(self, point: QPointF) -> None:
        x, y = self.from_screen(point)
        self._emit(self._clamped(x, y, self._z_m))

    def mousePressEvent(self, event: QMouseEvent) -> None:
        if event.button() == Qt.MouseButton.LeftButton:
            self._dragging = True
            self._drag_to(event.position())

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._dragging:
            self._drag_to(event.position())

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        if event.button() == Qt.MouseButton.LeftButton and self._dragging:
            self._dragging = False
            self._z_m = 0.0
            self._emit(None)

    def wheelEvent(self, event: QWheelEvent) -> None:
        step = 0.1 * self.radius_m * event.angleDelta().y() / 120.0
        self._z_m = max(-self.radius_m, min(self.radius_m, self._z_m + step))
        if self._dragging and self.target_D is not None:
            self._emit(self._clamped(self.target_D[0], self.target_D[1], self._z_m))

    # --- other inputs (gamepad) ------------------------------------------------------------
    def set_external_target(self, target: Vec3 | None) -> None:
        """A target [m, D] from another input, clamped like the mouse's and the keys'; None lets
        go. Shown and emitted like theirs (the most recent input wins)."""
        self._emit(None if target is None else self._clamped(*target))

    # --- keys ------------------------------------------------------------------------------
    def press_key(self, key: Qt.Key) -> bool:
        """Handle a key press; True when it is one of the pad's keys."""
        if key not in KEY_AXES:
            return False
        self._keys.add(key)
        self._emit_keys()
        return True

    def release_key(self, key: Qt.Key) -> bool:
        """Handle a key release; True when it is one of the pad's keys."""
        if key not in KEY_AXES:
            return False
        self._keys.discard(key)
        self._emit_keys()
        return True

    def _emit_keys(self) -> None:
        if not self._keys:
            self._emit(None)
            return
        p = [0.0, 0.0, 0.0]
        for key in self._keys:
            axis, sign = KEY_AXES[key]
            p[axis] += sign * self.key_deflection * self.radius_m
        self._emit(self._clamped(*p))

    def keyPressEvent(self, event: QKeyEvent) -> None:
        if event.isAutoRepeat() or not self.press_key(Qt.Key(event.key())):
            super().keyPressEvent(event)

    def keyReleaseEvent(self, event: QKeyEvent) -> None:
        if event.isAutoRepeat() or not self.release_key(Qt.Key(event.key())):
            super().keyReleaseEvent(event)


class TrainingPanel(QWidget):
    """The pad, the arena and scenario choice and the reset button; emits
    :attr:`reset_requested`. Without ``scenarios`` the scenario box is hidden (and "" sent)."""

    reset_requested = Signal(str, str)
    """The arena name and the scenario name ("" for none) to restart with."""

    def __init__(
        self,
        arenas: Sequence[str],
        arena: str,
        scenarios: Sequence[str] = (),
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.pad = TrainingPad()
        self.arena_box = QComboBox()
        self.arena_box.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        names = list(arenas) if arena in arenas else [arena, *arenas]
        self.arena_box.addItems(names)
        self.arena_box.setCurrentText(arena)
        self.scenario_box = QComboBox()
        self.scenario_box.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.scenario_box.addItems(list(scenarios))
        self.scenario_box.setVisible(bool(scenarios))
        self.reset_button = QPushButton("Reset (Ctrl+R)")
        self.reset_button.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.reset_button.clicked.connect(self.request_reset)
        row = QHBoxLayout()
        row.addWidget(QLabel("Arena"))
        row.addWidget(self.arena_box, 1)
        row.addWidget(self.scenario_box, 1)
        row.addWidget(self.reset_button)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        self.title = QLabel(TITLE)
        self.title.setWordWrap(True)  # a gamepad status with its reason can be long
        layout.addWidget(self.title)
        layout.addWidget(self.pad, 1)
        layout.addLayout(row)

    def set_gamepad_status(self, status: str) -> None:
        """Show the gamepad's status ("gamepad: <name>", "no gamepad") in the title."""
        self.title.setText(f"{TITLE} · {status}")

    def request_reset(self) -> None:
        """Emit :attr:`reset_requested` with the chosen arena and scenario."""
        self.reset_requested.emit(self.arena_box.currentText(), self.scenario_box.currentText())

    def refresh(self, model: TelemetryModel) -> None:
        """Draw the actual handle and the force sent under the pad's target."""
        state = model.haptic
        if state is None:
            self.pad.set_state(None, (0.0, 0.0, 0.0))
        else:
            self.pad.set_state(state.position, state.force)
