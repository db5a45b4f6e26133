"""A trainee's first minute: a hint over the camera view, shown until dismissed once.

It says why the camera is black on the ground (the floor is nearer than the depth camera's
minimum range), that the box may start out of view (the camera looks where the drone's
camera description says, shown in the log panel), which keys fly, stop and quit. "Got it"
hides it and remembers that in ``ui-state.ini`` beside the settings file (``QSettings``, INI
format), so it is not shown again; deleting that file brings it back.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QSettings, Qt
from PySide6.QtWidgets import QFrame, QLabel, QPushButton, QVBoxLayout, QWidget

SEEN_KEY = "hints/first_run_seen"
"""The ``ui-state.ini`` key set once the hint was dismissed."""

TEXT = (
    "<b>First flight in the simulator</b><ul>"
    "<li>On the ground the camera is <b>black</b>: the floor is nearer than the depth "
    "camera's minimum range. The picture appears after take-off.</li>"
    "<li>The camera need not look along the nose (its heading α is in the log panel), so "
    "the <b>box</b> may start out of view: yaw with the handle (← / →) until it appears.</li>"
    "<li>Arm <b>Ctrl+A</b>, take off <b>Ctrl+T</b>, land <b>Ctrl+L</b>; move with the pad "
    "(arrows, PgUp/PgDn) or a gamepad.</li>"
    "<li>Emergency stop: <b>Space</b> or <b>Esc</b>, from any window.</li>"
    "<li>Quit: <b>Ctrl+Q</b> or close the window.</li></ul>"
)


def ui_state_path(settings_file: Path) -> Path:
    """Where the window's remembered state lives: ``ui-state.ini`` beside ``settings_file``."""
    return settings_file.with_name("ui-state.ini")


class FirstRunHint(QFrame):
    """The hint, a child of ``parent`` placed over its top-left corner; hidden for good once
    :meth:`dismiss` ran (stored in ``state_file``)."""

    def __init__(self, state_file: Path, parent: QWidget) -> None:
        super().__init__(parent)
        self.state = QSettings(str(state_file), QSettings.Format.IniFormat)
        self.setObjectName("first_run_hint")
        self.setStyleSheet(
            "#first_run_hint { background: rgba(255, 255, 255, 235); border: 2px solid #1565c0;"
            " border-radius: 6px }"
        )
        self.label = QLabel(TEXT)
        self.label.setWordWrap(True)
        self.label.setTextFormat(Qt.TextFormat.RichText)
        self.button = QPushButton("Got it")
        self.button.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # Space stays the emergency stop
        self.button.clicked.connect(self.dismiss)
        layout = QVBoxLayout(self)
        layout.addWidget(self.label)
        layout.addWidget(self.button, 0, Qt.AlignmentFlag.AlignRight)
        self.setFixedWidth(460)
        self.adjustSize()
        self.move(12, 12)
        self.setVisible(not self.seen())

    def seen(self) -> bool:
        """True once the hint was dismissed (on this machine, for this settings file)."""
        return bool(self.state.value(SEEN_KEY, False, type=bool))

    def dismiss(self) -> None:
        """Hide the hint and remember it."""
        self.hide()
        self.state.setValue(SEEN_KEY, True)
        self.state.sync()
