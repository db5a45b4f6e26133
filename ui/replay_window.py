"""The replay window of ``hapteleop replay FILE.mcap``: the live station's panels on a log,
with plots of the whole flight.

The camera view, the haptic panel, the arena map and the link and vehicle panel are the live
window's own classes (:mod:`ui.camera_view`, :mod:`ui.haptic_panel`, :mod:`ui.map_panel`,
:mod:`ui.status_panel`; the link row says "replay"), observing the
:class:`~station.window.telemetry_model.TelemetryModel` that a
:class:`~station.replay.replay_model.ReplayModel` keeps at the current log time; "now" for them is
the log time. The plots are the whole flight (:class:`ui.flight_plots.FlightPlots`, from
:meth:`ReplayModel.flight`) with a cursor at the current time and the markers of
:mod:`station.replay.markers`; a click in them seeks there. A ``QTimer`` at ``refresh_hz``
advances the replay by the wall time elapsed (times the speed) and redraws; the
:class:`~ui.timeline.Timeline` below plays, pauses, changes speed, scrubs, takes typed times
and jumps to a marker clicked. Keys: Space play/pause, ←/→ ∓/± 1 s, Home/End, + and − zoom the
plots around the cursor, 0 shows the whole flight again, Ctrl+Q quits.

Export: :meth:`ReplayWindow.export_csv` writes the series of the replay window ending at the
cursor (``ReplayConfig.window_s``, :mod:`station.replay.export`), :meth:`ReplayWindow.save_png`
a picture of the window or of one panel.
Errors (unreadable chunks, files that cannot be written) go to the log of the status panel.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import QTimer
from PySide6.QtGui import QAction, QCloseEvent, QKeySequence
from PySide6.QtWidgets import (
    QFileDialog,
    QMainWindow,
    QWidget,
)

from station.replay.export import write_series_csv
from station.replay.markers import find_markers
from station.replay.playback_clock import ReplayError
from station.replay.replay_model import ReplayModel
from station.training_sim import arena_from_metadata
from station.window.telemetry_model import Level
from ui.camera_view import CameraView
from ui.flight_plots import ZOOM_STEP, FlightPlots
from ui.haptic_panel import HapticPanel
from ui.map_panel import MapPanel
from ui.status_panel import StatusPanel
from ui.timeline import Timeline
from ui.window_layout import station_layout

STEP_S = 1.0
"""Seek step of the ←/→ keys [s]."""


class ReplayWindow(QMainWindow):
    """See the module docstring.

    Parameters
    ----------
    replay : the log on its playback clock (the window closes it when it closes).
    refresh_hz : redraw rate.
    clock : wall clock [s] playback advances on.
    start_timer : start the refresh timer when shown (tests call :meth:`step` themselves).
    """

    def __init__(
        self,
        replay: ReplayModel,
        *,
        refresh_hz: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
        start_timer: bool = True,
    ) -> None:
        super().__init__()
        self.replay = replay
        self.clock = clock
        self.start_timer = start_timer
        self.setWindowTitle(f"hapteleop — replay of {replay.path.name}")
        self.camera = CameraView()  # the log's camera_info (ReplayModel) sets the geometry
        flight = replay.flight()
        self.markers = find_markers(flight)
        self.plots = FlightPlots(flight, replay.start_s, replay.end_s, self.markers)
        self.haptic = HapticPanel()
        self.map = MapPanel(clock=clock)  # the wedge from the log's camera_info
        replay.telemetry.arena_map.set_arena(arena_from_metadata(replay.metadata))
        self.status = StatusPanel(replay=True)
        self.timeline = Timeline(replay.start_s, replay.end_s, self.markers)

        bottom = [(self.haptic, 2), (self.status, 3)]
        central = station_layout(
            self.camera, self.plots, bottom, 260, below=[self.timeline], side=self.map
        )
        self.setCentralWidget(central)

        self._timer = QTimer(self)
        self._timer.setInterval(max(1, round(1000.0 / refresh_hz)))
        self._timer.timeout.connect(self.step)
        self._last_wall = clock()
        self._connect()
        self.resize(1600, 1000)
        self.refresh()

    def _connect(self) -> None:
        t = self.timeline
        t.play_toggled.connect(self.toggle_play)
        t.speed_chosen.connect(self.set_speed)
        t.seek_requested.connect(self.seek)
        t.export_csv_requested.connect(self._ask_csv)
        t.save_png_requested.connect(self._ask_png)
        t.whole_flight_requested.connect(self.plots.show_whole_flight)
        self.plots.time_clicked.connect(self.seek)
        keys: dict[str, Callable[[], object]] = {
            "Space": self.toggle_play,
            "Left": lambda: self.seek(self.replay.position_s - STEP_S),
            "Right": lambda: self.seek(self.replay.position_s + STEP_S),
            "Home": lambda: self.seek(self.replay.start_s),
            "End": lambda: self.seek(self.replay.end_s),
            "+": lambda: self.plots.zoom(ZOOM_STEP),
            "=": lambda: self.plots.zoom(ZOOM_STEP),
            "-": lambda: self.plots.zoom(1.0 / ZOOM_STEP),
            "0": self.plots.show_whole_flight,
            "C": self.camera.colour_toggle.toggle,
            "Ctrl+Q": self.close,
        }
        for key, call in keys.items():
            action = QAction(key, self)
            action.setShortcut(QKeySequence(key))
            action.triggered.connect(call)
            self.addAction(action)

    # --- control ---------------------------------------------------------------------------
    def _report(self, level: Level, text: str) -> None:
        self.replay.telemetry.report(level, text, self.replay.position_s)
        self.refresh()

    def toggle_play(self) -> None:
        """Play or pause."""
        self.replay.playback.toggle()
        self._last_wall = self.clock()
        self.refresh()

    def set_speed(self, speed: float) -> None:
        """Playback speed (negative = reverse)."""
        try:
            self.replay.playback.set_speed(speed)
        except ReplayError as exc:
            self._report(Level.ERROR, str(exc))
            return
        self.refresh()

    def seek(self, t_s: float) -> None:
        """Show the log at time ``t_s`` [s] (clamped to the log)."""
        self.replay.seek(t_s)
        self.refresh()

    def step(self) -> None:
        """One timer tick: advance by the wall time since the last tick, redraw."""
        now = self.clock()
        dt, self._last_wall = now - self._last_wall, now
        self.replay.tick(dt)
        self.refresh()

    def refresh(self) -> None:
        """Redraw every panel from the replay's telemetry model."""
        model, now = self.replay.telemetry, self.replay.position_s
        self.camera.refresh(model, now)
        self.plots.show_time(now)
        self.map.refresh(model)
        self.haptic.refresh(model)
        self.status.refresh(model, now)
        playback = self.replay.playback
        self.timeline.show_position(now, playback.playing, playback.speed)

    # --- export ----------------------------------------------------------------------------
    def export_csv(self, path: str | Path) -> int:
        """Write the series of the replay window ending at the cursor to ``path``; the number
        of samples (−1 when the file could not be written: the reason is logged)."""
        t = self.replay.position_s
        try:
            n = write_series_csv(path, self.replay.telemetry, t - self.replay.config.window_s, t)
        except OSError as exc:
            self._report(Level.ERROR, f"CSV not written: {exc}")
            return -1
        self._report(Level.INFO, f"{n} samples written to {path}")
        return n

    def save_png(self, path: str | Path, panel: str = "window") -> bool:
        """Save a picture of the ``window``, the ``plots``, the ``camera`` view or the ``map``
        as PNG."""
        widgets: dict[str, QWidget] = {
            "window": self,
            "plots": self.plots,
            "camera": self.camera,
            "map": self.map,
        }
        if panel not in widgets:
            raise ReplayError(f"unknown panel {panel!r} (use {', '.join(widgets)})")
        ok = widgets[panel].grab().save(str(path), "PNG")
        if ok:
            self._report(Level.INFO, f"{panel} saved to {path}")
        else:
            self._report(Level.ERROR, f"PNG not written: {path}")
        return ok

    def _ask_csv(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export plotted series", "", "CSV (*.csv)")
        if path:
            self.export_csv(path)

    def _ask_png(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Save the plots", "", "PNG (*.png)")
        if path:
            self.save_png(path, "plots")

    # --- events ----------------------------------------------------------------------------
    def showEvent(self, event) -> None:
        super().showEvent(event)
        if self.start_timer and not self._timer.isActive():
            self._last_wall = self.clock()
            self._timer.start()

    def closeEvent(self, event: QCloseEvent) -> None:
        self._timer.stop()
        self.replay.close()
        super().closeEvent(event)
