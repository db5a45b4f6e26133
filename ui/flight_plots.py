"""The replay's whole-flight plots: the live plots' rows over the whole log, a time cursor,
markers, and zoom.

Rows as :class:`ui.plots.LivePlots` (v_x, v_y, v_z in H: estimate, ground truth, command;
v_obs per axis; yaw rate commanded and gyro-measured), drawn once from a
:class:`~station.replay.flight_series.FlightSeries` as curves that pyqtgraph peak-decimates
to the pixels shown and clips to the view (so a 10-minute flight draws as fast as 20 s). A
vertical cursor in every row is the replay's current time (:meth:`FlightPlots.show_time`); the
timeline's markers are faint vertical lines in every row.

Zoom: the rows share one time axis. The mouse wheel zooms it around the pointer, a drag pans
it; :meth:`zoom` (keys + and −) zooms around the cursor; :meth:`show_whole_flight` (key 0,
the timeline's "Whole flight") shows the whole log again. The y axes follow the data in view.
While zoomed, a cursor leaving the view pans it along. A click in a row emits
:attr:`FlightPlots.time_clicked` with the time under the pointer.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtWidgets import QWidget

from station.replay.flight_series import FlightSeries
from station.replay.markers import Marker, MarkerKind
from ui.plots import LEGEND_ROWS, ROWS

CURSOR_PEN = pg.mkPen("#000000", width=1)
MARKER_COLOURS = {
    MarkerKind.MODE: "#1565c0",
    MarkerKind.COLLISION: "#c62828",
    MarkerKind.PUSH: "#ef6c00",
    MarkerKind.REQUEST: "#2e7d32",
}
"""Colour of each kind of marker (the timeline's strip uses the same)."""
ZOOM_STEP = 2.0
"""Factor of one zoom step (keys + and −)."""
MIN_SPAN_S = 0.5
"""Narrowest time span shown [s]."""
MARKER_LINE_Y = 1e4
"""Half-height of the marker lines [m/s, rad/s] (clipped to the view)."""
FOLLOW_AT = 0.1
"""A cursor that left the zoomed view is put back this fraction of the span from its edge."""


class FlightPlots(pg.GraphicsLayoutWidget):
    """See the module docstring.

    Parameters
    ----------
    flight : the whole flight's series.
    start_s, end_s : the log's time span [s] (the whole-flight view).
    markers : drawn as vertical lines.
    """

    time_clicked = Signal(float)
    """Log time [s] under a click in a row."""

    def __init__(
        self,
        flight: FlightSeries,
        start_s: float,
        end_s: float,
        markers: tuple[Marker, ...] | list[Marker] = (),
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.setBackground("w")
        self.start_s, self.end_s = start_s, max(end_s, start_s + MIN_SPAN_S)
        self.plots: list[pg.PlotItem] = []
        self.curves: list[list[tuple[pg.PlotDataItem, str, int]]] = []
        """Per row: (curve, series name, column) of each curve."""
        self.cursors: list[pg.InfiniteLine] = []
        self.marker_lines: list[pg.PlotCurveItem] = []
        """Per row and kind of marker: the vertical lines of the markers."""
        for title, curves in ROWS:
            plot = self._add_plot(title)
            row = []
            for name, column, pen, label in curves:
                series = flight.series[name]
                item = pg.PlotDataItem(pen=pen, name=label)
                plot.addItem(item)  # before the data: clipping asks the item's view box
                item.setDownsampling(auto=True, method="peak")
                item.setClipToView(True)
                item.setData(series.t_s, series.y[:, column])
                row.append((item, name, column))
            self.curves.append(row)
            for kind, colour in MARKER_COLOURS.items():
                times = np.array([m.t_s for m in markers if m.kind is kind])
                if len(times):
                    self._add_marker_lines(plot, times, colour)
            cursor = pg.InfiniteLine(start_s, angle=90, pen=CURSOR_PEN, movable=False)
            cursor.setZValue(10)
            plot.addItem(cursor, ignoreBounds=True)
            self.cursors.append(cursor)
        self.plots[-1].setLabel("bottom", "drone time [s]")
        self.scene().sigMouseClicked.connect(self._clicked)
        self.show_whole_flight()

    def _add_marker_lines(self, plot: pg.PlotItem, times: np.ndarray, colour: str) -> None:
        """One item of vertical lines at ``times`` [s] (one per marker would cost ≈ 10 ms
        each to build), outside the data bounds so the y range follows the curves only."""
        lines = pg.PlotCurveItem(
            np.repeat(times, 2),
            np.tile([-MARKER_LINE_Y, MARKER_LINE_Y], len(times)),
            connect="pairs",
            pen=pg.mkPen(colour, width=1),
        )
        lines.setOpacity(0.35)
        plot.addItem(lines, ignoreBounds=True)
        self.marker_lines.append(lines)

    def _add_plot(self, title: str) -> pg.PlotItem:
        plot = self.addPlot(row=len(self.plots), col=0)
        for side in ("left", "bottom", "top", "right"):  # a prefix update re-renders HTML
            plot.getAxis(side).enableAutoSIPrefix(False)  # and m/s stay m/s
        plot.setLabel("left", title)
        plot.showGrid(x=True, y=True, alpha=0.25)
        plot.setMenuEnabled(False)
        plot.hideButtons()
        plot.getAxis("left").setWidth(55)
        plot.setMouseEnabled(x=True, y=False)
        plot.enableAutoRange(axis="y")
        plot.setAutoVisible(y=True)
        plot.vb.setLimits(xMin=self.start_s, xMax=self.end_s, minXRange=MIN_SPAN_S)
        if len(self.plots) in LEGEND_ROWS:
            plot.addLegend(offset=(5, 1), labelTextSize="8pt", colCount=3)
        if self.plots:
            plot.setXLink(self.plots[0])
            self.plots[-1].hideAxis("bottom")
        self.plots.append(plot)
        return plot

    # --- view ------------------------------------------------------------------------------
    @property
    def cursor_s(self) -> float:
        """The time the cursor shows [s]."""
        return float(self.cursors[0].value())

    def x_range(self) -> tuple[float, float]:
        """The time span shown [s]."""
        a, b = self.plots[0].vb.viewRange()[0]
        return float(a), float(b)

    def set_x_range(self, a: float, b: float) -> None:
        """Show the time span ``[a, b]`` [s] (kept inside the log, at least ``MIN_SPAN_S``)."""
        span = min(max(b - a, MIN_SPAN_S), self.end_s - self.start_s)
        a = min(max(a, self.start_s), self.end_s - span)
        self.plots[0].vb.setXRange(a, a + span, padding=0.0)

    def show_whole_flight(self) -> None:
        """Show the whole log."""
        self.set_x_range(self.start_s, self.end_s)

    def zoom(self, factor: float) -> None:
        """Narrow the span shown by ``factor`` (> 1 zooms in) around the cursor."""
        a, b = self.x_range()
        t = self.cursor_s
        self.set_x_range(t - (t - a) / factor, t + (b - t) / factor)

    def whole_flight_shown(self) -> bool:
        """True when the whole log is in view."""
        a, b = self.x_range()
        tolerance = 1e-6 * (self.end_s - self.start_s)
        return a <= self.start_s + tolerance and b >= self.end_s - tolerance

    def show_time(self, t_s: float) -> None:
        """Move the cursor to ``t_s`` [s]; a zoomed view pans along when it leaves it."""
        if t_s == self.cursor_s:
            return
        for cursor in self.cursors:
            cursor.setValue(t_s)
        a, b = self.x_range()
        span = b - a
        if t_s > b:
            self.set_x_range(t_s - (1.0 - FOLLOW_AT) * span, t_s + FOLLOW_AT * span)
        elif t_s < a:
            self.set_x_range(t_s - FOLLOW_AT * span, t_s + (1.0 - FOLLOW_AT) * span)

    def _clicked(self, event) -> None:
        if event.button() != Qt.MouseButton.LeftButton or event.double():
            return
        position: QPointF = event.scenePos()
        for plot in self.plots:
            if plot.vb.sceneBoundingRect().contains(position):
                t = float(plot.vb.mapSceneToView(position).x())
                if math.isfinite(t):
                    self.time_clicked.emit(min(self.end_s, max(self.start_s, t)))
                return
