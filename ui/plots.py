"""Live plots in the manner of the paper's Fig. 6–8, on the drone's timestamps.

Rows, sharing one scrolling time axis (the last ``window_s`` seconds of drone time):

* v_x, v_y, v_z in H [m/s]: estimate (blue), ground truth (red, simulation only) and the
  operator's command v*_des (green), as Fig. 6;
* v_obs per axis [m/s], as Fig. 7;
* yaw rate [rad/s]: commanded (green) and gyro-measured (blue), as Fig. 8.

:meth:`LivePlots.refresh` is called at the bridge's rate (30 Hz) whatever the message rates;
with ``max_hz`` (the station window: :data:`LIVE_PLOT_HZ`) it redraws at most at that rate on a
fixed grid of the caller's clock (10 Hz: one tick in three), the camera keeping the bridge's
rate, and a change it skips is drawn at the next tick that is due. It hands the curves the
windowed views of the ring buffers (the window is the clipping), peak-decimated with a fixed
factor (:func:`peak_decimate`: the minimum and maximum of one block of samples per pixel
column, as pyqtgraph's "peak" downsampling, whose view-dependent form would redo the work on
every range change). The curves are bare ``PlotCurveItem`` items: a ``PlotDataItem`` around
each redid bounds, finiteness and display-dataset bookkeeping on every ``setData``, a large
share of a redraw; and each is a :class:`WindowCurve`, given the data bounds the refresh has
computed anyway (pyqtgraph would scan the data again for its bounding rectangle). It sets both
ranges itself, once per plot, so a refresh costs one repaint and no cascade of linked-view
signals. The y range follows the data with hysteresis (:func:`y_range`) so the y axes, whose
tick labels are costly to lay out, stay still most of the time.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QGraphicsItem, QWidget

from station.window.display_rate import DISPLAY_RATES, DisplayLevel
from station.window.telemetry_model import TelemetryModel
from ui.redraw_gate import RateGrid

# One-pixel pens: wider pens cost several times more to rasterise in Qt.
ESTIMATE_PEN = pg.mkPen("#1f77b4")
TRUTH_PEN = pg.mkPen("#d62728")
COMMAND_PEN = pg.mkPen("#2ca02c")
AXIS_PENS = (pg.mkPen("#ff7f0e"), pg.mkPen("#9467bd"), pg.mkPen("#17becf"))

MIN_HALF_SPAN = 0.05
"""Smallest half-height of a plot's y range [m/s or rad/s]: noise alone does not fill it."""
SERIES = ("v_est", "v_gt", "v_cmd", "v_obs", "yaw_rate")
"""The :class:`TelemetryModel` ring buffers plotted."""
HEADROOM = 1.25
"""A new y range is this many times the data's half-span around its middle."""
SHRINK_AFTER = 4.0
"""The y range shrinks once it is wider than this many data half-spans."""
ROWS: tuple[tuple[str, tuple[tuple[str, int, object, str], ...]], ...] = (
    *(
        (
            f"v_{axis} H [m/s]",
            (
                ("v_est", k, ESTIMATE_PEN, "estimate"),
                ("v_gt", k, TRUTH_PEN, "ground truth"),
                ("v_cmd", k, COMMAND_PEN, "command v*_des"),
            ),
        )
        for k, axis in enumerate("xyz")
    ),
    ("v_obs H [m/s]", tuple(("v_obs", k, AXIS_PENS[k], f"v_obs,{a}") for k, a in enumerate("xyz"))),
    (
        "yaw rate [rad/s]",
        (("yaw_rate", 0, COMMAND_PEN, "commanded"), ("yaw_rate", 1, ESTIMATE_PEN, "gyro")),
    ),
)
"""Per row: its axis label and its curves (series, column, pen, legend name); the replay's
whole-flight plots (:mod:`ui.flight_plots`) have the same rows."""
LEGEND_ROWS = (0, 3, 4)
"""Rows with a legend (the first velocity row names the three velocity curves)."""
LIVE_PLOT_HZ = DISPLAY_RATES[DisplayLevel.FULL].plots_hz
"""Full redraw rate of the live plots in the station window [Hz] (lower on a busy host,
:mod:`station.window.display_rate`): a step of 0.1 s of a 20 s window
is 0.5 % of the plot's width (a few pixels), which reads as a smooth scroll; the pilot flies by
the camera and the handle, and the plots' updates and repaints are the largest share of the
window's CPU (docs/gui.md, Performance)."""


def y_range(
    current: tuple[float, float] | None, lo: float, hi: float, min_half: float = MIN_HALF_SPAN
) -> tuple[float, float]:
    """The y range to show data spanning ``[lo, hi]``: ``current`` while it still holds the
    data and is at most :data:`SHRINK_AFTER` half-spans wide, else a new range centred on the
    data, :data:`HEADROOM` half-spans (at least ``min_half``) each side."""
    half = max(0.5 * (hi - lo), min_half)
    if current is not None:
        a, b = current
        if a <= lo and hi <= b and b - a <= 2.0 * SHRINK_AFTER * half:
            return current
    mid = 0.5 * (lo + hi)
    return (mid - HEADROOM * half, mid + HEADROOM * half)


def peak_decimate(t: np.ndarray, y: np.ndarray, ds: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples ``(t, y)`` (1-D, same length) reduced to the minimum and maximum of each block
    of ``ds`` consecutive samples, in that order, both at the block's first time; the samples
    after the last whole block before the newest sample are kept as they are, so the newest
    one is always drawn at its time. ``ds`` ≤ 1 returns the inputs. A block with a NaN gives
    NaN (a gap in the curve)."""
    n = (len(y) - 1) // ds * ds if ds > 1 and len(y) else 0
    if n == 0:
        return t, y
    blocks = y[:n].reshape(-1, ds)
    out_y = np.empty(2 * len(blocks) + len(y) - n)
    out_y[0 : 2 * len(blocks) : 2] = blocks.min(axis=1)
    out_y[1 : 2 * len(blocks) : 2] = blocks.max(axis=1)
    out_y[2 * len(blocks) :] = y[n:]
    out_t = np.concatenate((np.repeat(t[:n:ds], 2), t[n:]))
    return out_t, out_y


class WindowCurve(pg.PlotCurveItem):
    """A ``PlotCurveItem`` fed only through :meth:`set_window`, which brings the data's bounds
    along: pyqtgraph's ``dataBounds``, asked for the bounding rectangle at every redraw, would
    scan the data again (NaN-aware minimum and maximum of both axes)."""

    NO_BOUNDS = ((None, None), (None, None))
    """pyqtgraph's bounds of a curve without data."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._bounds: tuple[tuple[float | None, float | None], ...] = self.NO_BOUNDS

    def set_window(
        self,
        t: np.ndarray,
        y: np.ndarray,
        t_bounds: tuple[float, float],
        y_bounds: tuple[float, float],
    ) -> None:
        """Show ``(t, y)``, whose finite values lie in ``t_bounds`` and ``y_bounds`` (each
        ``(min, max)``, ignored for an empty curve)."""
        self._bounds = (t_bounds, y_bounds) if len(t) else self.NO_BOUNDS
        self.setData(t, y)

    def dataBounds(self, ax: int, frac: float = 1.0, orthoRange=None):
        if frac < 1.0 or orthoRange is not None:
            return super().dataBounds(ax, frac, orthoRange)
        return self._bounds[ax]


class LivePlots(pg.GraphicsLayoutWidget):
    """Five stacked plots; see the module docstring."""

    def __init__(
        self, window_s: float = 20.0, max_hz: float | None = None, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setBackground("w")
        self.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # arrows fly the pad, not scroll the view
        self.window_s = window_s
        self.max_hz = max_hz
        self.redraws = 0
        """Redraws since construction (what :meth:`refresh` did not skip)."""
        self._shown_revision = -1
        self._grid = RateGrid()
        self.plots: list[pg.PlotItem] = []
        self._y_ranges: list[tuple[float, float] | None] = []
        self.curves: list[list[tuple[WindowCurve, str, int]]] = []
        """Per plot: (curve, series attribute of the model, column) of each curve."""
        for row, (title, curves) in enumerate(ROWS):
            plot = self._add_plot(title, legend=row in LEGEND_ROWS)
            for series, column, pen, label in curves:
                self._add_curve(plot, series, column, pen, label)
        self.plots[-1].setLabel("bottom", "drone time [s]")

    def _add_plot(self, title: str, legend: bool) -> pg.PlotItem:
        plot = self.addPlot(row=len(self.plots), col=0)
        plot.setLabel("left", title)
        for side in ("left", "bottom", "top", "right"):  # a prefix update re-renders HTML
            plot.getAxis(side).enableAutoSIPrefix(False)
        plot.showGrid(x=False, y=True, alpha=0.3)
        plot.setMouseEnabled(x=False, y=False)
        plot.disableAutoRange()  # ranges are set once per refresh: one repaint per tick
        plot.setMenuEnabled(False)
        plot.hideButtons()
        plot.getAxis("left").setWidth(55)
        if legend:
            legend_item = plot.addLegend(
                offset=(5, 1), labelTextSize="8pt", colCount=3, brush=pg.mkBrush(255, 255, 255, 200)
            )
            # Static items drawn from a pixmap cache: the curves under them change every tick.
            legend_item.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
        plot.getAxis("left").setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
        if self.plots:
            self.plots[-1].hideAxis("bottom")
        self.plots.append(plot)
        self.curves.append([])
        self._y_ranges.append(None)
        return plot

    def _add_curve(self, plot: pg.PlotItem, series: str, column: int, pen, name: str) -> None:
        curve = WindowCurve(pen=pen, name=name, connect="finite")  # NaN: a gap
        plot.addItem(curve)  # and into the plot's legend, by its name
        self.curves[self.plots.index(plot)].append((curve, series, column))

    def set_window(self, window_s: float) -> None:
        """Width of the scrolling time window [s]."""
        self.window_s = window_s
        self._shown_revision = -1
        self._grid.reset()

    def forget_y_ranges(self) -> None:
        """Forget the y ranges (after a reset of the model). Not ``clear``: the
        ``GraphicsLayoutWidget`` binds that name to its layout's ``clear``, which removes every
        plot (the plots went blank after a training reset)."""
        self._y_ranges = [None] * len(self.plots)
        self._shown_revision = -1
        self._grid.reset()

    def refresh(self, model: TelemetryModel, now_s: float | None = None) -> None:
        """Redraw from the model's ring buffers; skipped when nothing changed, and with
        ``max_hz`` and the caller's time ``now_s`` [s] before the next redraw is due."""
        if model.revision == self._shown_revision:
            return
        if self.max_hz is not None and now_s is not None and not self._grid.due(now_s, self.max_hz):
            return
        self._shown_revision = model.revision
        self.redraws += 1
        t_end = model.drone_time
        if t_end == float("-inf"):
            return
        t_from = t_end - self.window_s
        views: dict[str, tuple[np.ndarray, np.ndarray]] = {
            name: getattr(model, name).since(t_from) for name in SERIES
        }
        max_samples = max(len(t) for t, _ in views.values())
        for i, (plot, curves) in enumerate(zip(self.plots, self.curves, strict=True)):
            lo, hi = math.inf, -math.inf
            ds = max(1, math.ceil(max_samples / max(plot.vb.width(), 1.0)))
            for curve, name, column in curves:
                t, y = views[name]
                values = y[:, column]
                y_lo = y_hi = math.nan
                if len(values):
                    y_lo, y_hi = float(np.fmin.reduce(values)), float(np.fmax.reduce(values))
                    lo, hi = min(lo, y_lo), max(hi, y_hi)
                t_bounds = (float(t[0]), float(t[-1])) if len(t) else (math.nan, math.nan)
                curve.set_window(*peak_decimate(t, values, ds), t_bounds, (y_lo, y_hi))
            if math.isfinite(lo) and math.isfinite(hi):
                self._y_ranges[i] = y_range(self._y_ranges[i], lo, hi)
            y_shown = self._y_ranges[i] if self._y_ranges[i] is not None else (-1.0, 1.0)
            # Auto-range is off since construction: not switching it off again saves a state
            # signal per plot and redraw.
            plot.vb.setRange(
                xRange=(t_from, t_end), yRange=y_shown, padding=0.0, disableAutoRange=False
            )
            plot.vb.updateMatrix()  # now, not in paint, where it would schedule a 2nd repaint
