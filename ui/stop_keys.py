"""The emergency-stop keys, Space and Esc, for every window and dialog of the station.

A window's shortcut only fires while that window is active, a dialog handles Esc itself
(closes), and a text field takes Space as a character: with the settings dialog focused,
neither key reached the drone. :class:`StopKeyFilter` is an event filter on the
``QApplication``, so it sees each key before any widget does. A press of Space or Esc (any
modifiers, first press only: auto-repeats and releases are swallowed) whose receiver belongs
to the station window (the window itself, its dialogs, their popups) triggers the stop and is
consumed:

* Esc stops the drone and does **not** close a dialog (use its Cancel or Close button);
* in a text or number field Space stops the drone and is **not** typed;
* the ``ShortcutOverride`` that precedes a press is accepted, so no shortcut of the same key
  fires as well (the stop is triggered once per press).
"""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtGui import QKeyEvent, QWindow
from PySide6.QtWidgets import QApplication, QWidget

STOP_KEYS: tuple[Qt.Key, ...] = (Qt.Key.Key_Space, Qt.Key.Key_Escape)
"""Keys that trigger the emergency stop wherever the focus is in the station."""
STOP_KEY_NAMES = ("Space", "Esc")
"""How :data:`STOP_KEYS` are written on the button and in the docs."""

_KEY_EVENTS = (QEvent.Type.ShortcutOverride, QEvent.Type.KeyPress, QEvent.Type.KeyRelease)


def _widget_of(obj: QObject) -> QWidget | None:
    """The widget a key event is for (a top-level ``QWindow`` stands for its widget)."""
    if isinstance(obj, QWidget):
        return obj
    if isinstance(obj, QWindow):
        for widget in QApplication.topLevelWidgets():
            if widget.windowHandle() is obj:
                return widget
    return None


class StopKeyFilter(QObject):
    """Calls ``stop`` on a first press of a stop key in ``owner`` or any window it owns.

    Install it with ``QApplication.instance().installEventFilter(f)``; the owner's destruction
    takes it off again.
    """

    def __init__(self, owner: QWidget, stop: Callable[[], None]) -> None:
        super().__init__(owner)
        self.owner = owner
        self.stop = stop

    def belongs(self, widget: QWidget) -> bool:
        """True when ``widget`` is ``owner``, inside it, or in a window parented to it."""
        w: QWidget | None = widget
        while w is not None:
            if w is self.owner:
                return True
            w = w.parentWidget()
        return False

    def eventFilter(self, obj: QObject, event: QEvent) -> bool:
        if event.type() not in _KEY_EVENTS or not isinstance(event, QKeyEvent):
            return False
        if Qt.Key(event.key()) not in STOP_KEYS:
            return False
        widget = _widget_of(obj)
        if widget is None or not self.belongs(widget):
            return False
        if event.type() is QEvent.Type.ShortcutOverride:
            event.accept()  # deliver it as a key press (below), not as a shortcut
        elif event.type() is QEvent.Type.KeyPress and not event.isAutoRepeat():
            self.stop()
        return True
