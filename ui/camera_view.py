"""Onboard camera view: the newest depth frame colour-mapped (or the colour frame), a scale
bar, the obstacle minima projected onto the image, the frame's age and a STALE badge. The
palette spans the camera's depth range as the drone describes it (``/drone/camera_info``).

Depth (uint16 mm) becomes 32-bit pixels with one ``np.take`` through a 65 536-entry table into
a preallocated buffer (:mod:`station.window.depth_colormap`), wrapped without a copy in a
``QImage.Format_RGB32``, which Qt's raster engine draws without a conversion (an indexed
8-bit or RGB888 image would be converted on every repaint). The minima
arrive as points in H (:class:`Obstacle`); they are projected with
:func:`station.window.camera_projection.project_points_H` and the roll/pitch of the newest estimate.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF, Qt
from PySide6.QtGui import QImage, QPainter
from PySide6.QtWidgets import QCheckBox, QHBoxLayout, QLabel, QVBoxLayout, QWidget

from station.window.camera_projection import CameraGeometry, project_points_H
from station.window.depth_colormap import apply_table, depth_index_table
from station.window.telemetry_model import TelemetryModel
from ui.live_label import live_label
from ui.marker_item import MarkerItem
from ui.redraw_gate import RateGrid

COLORMAP = "turbo"
"""pyqtgraph colour map of the depth palette and scale bar."""
UNDESCRIBED_DEPTH_RANGE_M = (0.5, 5.0)
"""Depths [m] of the palette's ends until the drone's camera_info gives the camera's range."""


def depth_palette(name: str = COLORMAP) -> np.ndarray:
    """(256,) uint32 ``0xFFRRGGBB`` palette: entry 0 black (no reading), 1…255 the colour map,
    near → far."""
    rgb = np.zeros((256, 3), np.uint32)
    rgb[1:] = pg.colormap.get(name).getLookupTable(0.0, 1.0, 255, alpha=False)
    return np.uint32(0xFF000000) | (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]


class RasterItem(pg.GraphicsObject):
    """An image in view coordinates: pixel (col, row) covers [col, col + 1) × [row, row + 1).

    It draws a ``QImage`` that wraps a numpy buffer; :meth:`set_image` keeps the buffer alive.
    """

    def __init__(self) -> None:
        super().__init__()
        self._qimage: QImage | None = None
        self._buffer: np.ndarray | None = None
        self._rect = QRectF()

    def set_image(self, buffer: np.ndarray, fmt: QImage.Format, bytes_per_pixel: int) -> bool:
        """Show the C-contiguous H×W(×C) ``buffer``; True when the image size changed."""
        h, w = buffer.shape[:2]
        self._buffer = buffer
        self._qimage = QImage(buffer.data, w, h, w * bytes_per_pixel, fmt)
        resized = self._rect.width() != w or self._rect.height() != h
        if resized:
            self.prepareGeometryChange()
            self._rect = QRectF(0.0, 0.0, w, h)
        self.update()
        return resized

    @property
    def buffer(self) -> np.ndarray | None:
        """The array shown (do not modify)."""
        return self._buffer

    def boundingRect(self) -> QRectF:
        return self._rect

    def paint(self, painter: QPainter, *args: object) -> None:
        if self._qimage is not None:
            painter.drawImage(self._rect, self._qimage)


def age_text(age_s: float) -> str:
    """A frame's age, at most as long as "age 9999 ms": ms below 10 s, then s, then "> 999 s"."""
    if age_s < 10.0:
        return f"age {age_s * 1e3:.0f} ms"
    return f"age {age_s:.0f} s" if age_s < 999.5 else "age > 999 s"


CAMERA_GRID_TOLERANCE = 0.25
"""How early a tick may come for a frame at :attr:`CameraView.max_hz` (a fraction of its
period; the bridge's timer jitters by a few ms)."""


class CameraView(QWidget):
    """The camera panel; call :meth:`refresh` from the bridge's ``refreshed`` signal."""

    def __init__(
        self,
        geometry: CameraGeometry | None = None,
        depth_range_m: tuple[float, float] = UNDESCRIBED_DEPTH_RANGE_M,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.camera_geometry = geometry
        self._palette = depth_palette()
        self._depth_buf = np.zeros((0, 0), np.uint32)
        self._shown_revision = -1
        self._shown_obstacle: object = None
        self.max_hz: float | None = None
        """Most frames shown per second [Hz] (None: every new frame); the window sets it."""
        self._grid = RateGrid(tolerance=CAMERA_GRID_TOLERANCE)

        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setFocusPolicy(Qt.FocusPolicy.NoFocus)  # keys go to the window
        self.view = self.graphics.addViewBox(row=0, col=0, lockAspect=True, invertY=True)
        self.view.setMenuEnabled(False)
        self.image = RasterItem()
        self.view.addItem(self.image)
        self.minima = MarkerItem(11.0, pg.mkPen("w", width=2), pg.mkBrush(255, 0, 255, 200))
        self.view.addItem(self.minima)
        self.colorbar = pg.ColorBarItem(
            values=depth_range_m,
            colorMap=pg.colormap.get(COLORMAP),
            label="depth [m]",
            interactive=False,
            colorMapMenu=False,
        )
        self.graphics.addItem(self.colorbar, row=0, col=1)

        self.colour_toggle = QCheckBox("Colour image (C)")
        self.colour_toggle.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.colour_toggle.toggled.connect(self._force_redraw)
        self.age_label = live_label(("age 9999 ms", "age > 999 s", "no frame yet"), "no frame yet")
        self.stale_badge = QLabel("STALE")
        self.stale_badge.setStyleSheet(
            "background:#c62828; color:white; font-weight:bold; padding:2px 8px; border-radius:3px"
        )
        self.stale_badge.setVisible(False)
        self.minima_label = live_label("999 minima, 999 in view, nearest 99.99 m")
        self._minima_text = ""

        bar = QHBoxLayout()
        bar.addWidget(self.colour_toggle)
        bar.addStretch(1)
        bar.addWidget(self.minima_label)
        bar.addWidget(self.age_label)
        bar.addWidget(self.stale_badge)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.graphics, 1)
        layout.addLayout(bar)
        self.set_depth_range(depth_range_m)
        # The compiled look-up loads (≈ 0.4 s, from numba's cache) now, not at the first frame.
        apply_table(np.zeros((1, 1), np.uint16), self._table, np.empty((1, 1), np.uint32))

    def set_depth_range(self, depth_range_m: tuple[float, float]) -> None:
        """Depths [m] mapped to the two ends of the palette (the drone's camera_info sets them
        on :meth:`refresh`)."""
        self.depth_range_m = lo, hi = depth_range_m
        self._table = self._palette[depth_index_table(lo * 1000.0, hi * 1000.0)]
        self.colorbar.setLevels(values=(lo, hi))
        self._force_redraw()

    @property
    def showing_colour(self) -> bool:
        """True when the colour frame is shown instead of depth."""
        return self.colour_toggle.isChecked()

    def _force_redraw(self) -> None:
        self._shown_revision = -1
        self._grid.reset()

    def refresh(self, model: TelemetryModel, now_s: float, text: bool = True) -> None:
        """Show the newest frame and the minima (at most at :attr:`max_hz` of the time
        ``now_s`` [s]) and staleness (always); with ``text`` also the frame's age and the
        minima's line (the window asks for those at its text rate)."""
        info = model.camera_info
        if info is not None and (info.depth_min_m, info.depth_max_m) != self.depth_range_m:
            self.set_depth_range((info.depth_min_m, info.depth_max_m))
        stale = model.frame_stale(now_s)
        self.stale_badge.setVisible(stale)
        changed = (
            model.frame_revision != self._shown_revision
            or model.obstacle is not self._shown_obstacle
        )
        if changed and (self.max_hz is None or self._grid.due(now_s, self.max_hz)):
            if model.frame_revision != self._shown_revision:
                self._shown_revision = model.frame_revision
                self._show_frame(model)
            if model.obstacle is not self._shown_obstacle:
                self._shown_obstacle = model.obstacle
                self._show_minima(model)
        if text:
            age = model.frame_age_s()
            self.age_label.setText("no frame yet" if math.isnan(age) else age_text(age))
            self.minima_label.setText(self._minima_text)

    def _show_frame(self, model: TelemetryModel) -> None:
        if self.showing_colour:
            if model.color is None:
                return
            rgb = np.ascontiguousarray(model.color.rgb, dtype=np.uint8)
            resized = self.image.set_image(rgb, QImage.Format.Format_RGB888, 3)
        else:
            if model.depth is None:
                return
            depth = model.depth.depth_mm
            if self._depth_buf.shape != depth.shape:
                self._depth_buf = np.empty(depth.shape, np.uint32)
            # Refilled in place: the previous QImage is never painted again after this.
            apply_table(depth, self._table, self._depth_buf)
            resized = self.image.set_image(self._depth_buf, QImage.Format.Format_RGB32, 4)
        if resized:
            self.view.autoRange(padding=0.0)

    def _show_minima(self, model: TelemetryModel) -> None:
        obstacle, estimate = model.obstacle, model.estimate
        geometry = model.geometry if model.geometry is not None else self.camera_geometry
        if obstacle is None or not obstacle.points:
            self.minima.setData([], [])
            self._minima_text = ""
            return
        if geometry is None or estimate is None:
            self.minima.setData([], [])
            self._minima_text = f"{len(obstacle.points)} minima (no camera geometry)"
            return
        k = geometry.intrinsics
        if model.depth is not None and model.depth.depth_mm.shape != (k.height, k.width):
            self.minima.setData([], [])
            self._minima_text = f"{len(obstacle.points)} minima (geometry is {k.width}×{k.height})"
            return
        uv, visible = project_points_H(
            np.asarray(obstacle.points), estimate.roll, estimate.pitch, geometry
        )
        # ImageItem pixel (col, row) covers [col, col + 1) × [row, row + 1): centre at +0.5.
        self.minima.setData(uv[visible, 0] + 0.5, uv[visible, 1] + 0.5)
        nearest = min(math.dist((0.0, 0.0, 0.0), p) for p in obstacle.points)
        self._minima_text = (
            f"{len(obstacle.points)} minima, {int(visible.sum())} in view, nearest {nearest:.2f} m"
        )
