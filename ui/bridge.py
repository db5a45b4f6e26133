"""The bridge between the station's threads and the Qt views: a 30 Hz poll of one inbox.

Design choice: background threads post into :class:`station.window.telemetry_inbox.TelemetryInbox`
(Qt-free, one short lock) and a ``QTimer`` on the GUI thread takes everything at
``refresh_hz``, applies it to the :class:`station.window.telemetry_model.TelemetryModel` and emits
:attr:`StationBridge.refreshed` once; the views redraw from the model in that slot. Compared
with one queued signal per message this costs the GUI thread a fixed 30 wake-ups per second
whatever the message rates (100 Hz telemetry, 1 kHz haptic state, 30 Hz frames), coalesces
frames to the newest by construction, and keeps the producers free of Qt.

Pollers (:meth:`StationBridge.add_poller`) run on the GUI thread at the start of every tick
for sources that are read rather than pushed (e.g. ``LinkClient.stats``); they must not
block. An exception in a poller becomes an error line in the window's log.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from PySide6.QtCore import QObject, QTimer, Signal

from station.window.telemetry_inbox import TelemetryInbox
from station.window.telemetry_model import TelemetryModel

Poller = Callable[[TelemetryInbox], None]
"""Called on the GUI thread each tick with the inbox to post into."""


class StationBridge(QObject):
    """Owns the inbox, the model and the refresh timer; emits :attr:`refreshed` per tick."""

    refreshed = Signal()
    """Emitted on the GUI thread after each tick has updated the model."""

    def __init__(
        self,
        inbox: TelemetryInbox | None = None,
        model: TelemetryModel | None = None,
        refresh_hz: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self.inbox = inbox if inbox is not None else TelemetryInbox(clock=clock)
        self.model = model if model is not None else TelemetryModel()
        self.clock = clock
        self._pollers: list[Poller] = []
        self._timer = QTimer(self)
        self._timer.setInterval(max(1, round(1000.0 / refresh_hz)))
        self._timer.timeout.connect(self.tick)

    def add_poller(self, poller: Poller) -> None:
        """Run ``poller(inbox)`` at the start of every tick (GUI thread, must not block)."""
        self._pollers.append(poller)

    def start(self) -> None:
        """Start the refresh timer."""
        self._timer.start()

    def stop(self) -> None:
        """Stop the refresh timer."""
        self._timer.stop()

    @property
    def running(self) -> bool:
        """True while the refresh timer runs."""
        return self._timer.isActive()

    def now(self) -> float:
        """The station's monotonic time [s] (the clock staleness is judged on)."""
        return self.clock()

    def tick(self) -> None:
        """Poll, apply everything posted since the last tick, emit :attr:`refreshed`."""
        for poller in self._pollers:
            try:
                poller(self.inbox)
            except Exception as exc:  # a broken source must not stop the display
                self.inbox.post_error(f"{type(exc).__name__}: {exc}")
        self.inbox.take().apply(self.model)
        self.refreshed.emit()
