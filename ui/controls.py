"""Flight controls: arm, take off, land, emergency stop and settings, as window-wide actions.

Each control is a ``QAction``; the main window adds them to itself, so their keyboard
shortcuts (:data:`SHORTCUTS`) work wherever the focus is in it; the buttons trigger the same
actions and never take the focus (Space would otherwise "click" a focused button). The
emergency stop has the largest, red button and two keys, Space and Esc, which are not
shortcuts of its action but an application-wide filter (:mod:`ui.stop_keys`): they stop the
drone from every window and dialog of the station, a text field included.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QGridLayout, QLabel, QPushButton, QSizePolicy, QVBoxLayout, QWidget

from ui.stop_keys import STOP_KEY_NAMES

SHORTCUTS: dict[str, tuple[str, ...]] = {
    "arm": ("Ctrl+A",),
    "take_off": ("Ctrl+T",),
    "land": ("Ctrl+L",),
    "emergency_stop": (),
    "settings": ("Ctrl+,",),
}
"""Action name → key sequences of its window shortcut."""
KEYS_SHOWN = {**SHORTCUTS, "emergency_stop": STOP_KEY_NAMES}
"""Action name → the keys written on its button."""

LABELS = {
    "arm": "Arm",
    "take_off": "Take off",
    "land": "Land",
    "emergency_stop": "EMERGENCY STOP",
    "settings": "Settings…",
}


class FlightControls(QWidget):
    """Buttons bound to :attr:`flight_actions` (name → QAction); connect ``triggered`` of each."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.flight_actions: dict[str, QAction] = {}
        self.buttons: dict[str, QPushButton] = {}
        for name, keys in SHORTCUTS.items():
            action = QAction(LABELS[name], self)
            action.setShortcuts([QKeySequence(k) for k in keys])
            action.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
            self.flight_actions[name] = action
            button = QPushButton(f"{LABELS[name]}\n({' / '.join(KEYS_SHOWN[name])})")
            button.setFocusPolicy(Qt.FocusPolicy.NoFocus)
            button.clicked.connect(action.trigger)
            button.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
            self.buttons[name] = button
        self.buttons["emergency_stop"].setStyleSheet(
            "QPushButton { background:#c62828; color:white; font-weight:bold; font-size:15px;"
            " border-radius:4px; padding:6px } QPushButton:pressed { background:#8e0000 }"
        )
        grid = QGridLayout()
        grid.addWidget(self.buttons["arm"], 0, 0)
        grid.addWidget(self.buttons["take_off"], 0, 1)
        grid.addWidget(self.buttons["land"], 1, 0)
        grid.addWidget(self.buttons["settings"], 1, 1)
        grid.addWidget(self.buttons["emergency_stop"], 2, 0, 1, 2)
        grid.setRowStretch(2, 2)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(QLabel("<b>Flight</b>"))
        layout.addLayout(grid, 1)
