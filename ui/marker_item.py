"""Round markers of a fixed size on screen at points of a view (the camera view's obstacle
minima).

``pg.ScatterPlotItem`` does the same for any number of points and symbols, with per-point
styles, a symbol atlas and spatial bookkeeping rebuilt on every ``setData``: for the few
minima of each 30 Hz obstacle message that bookkeeping cost 0.4–0.8 ms of the station window's
≈ 7 ms per tick (docs/gui.md, Performance). :class:`MarkerItem` keeps the points and draws one
circle per point in device pixels.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, QRectF
from PySide6.QtGui import QBrush, QPainter, QPen


class MarkerItem(pg.GraphicsObject):
    """Circles of ``diameter_px`` screen pixels, outlined with ``pen`` and filled with
    ``brush``, centred on points given in the view's coordinates."""

    def __init__(self, diameter_px: float, pen: QPen, brush: QBrush) -> None:
        super().__init__()
        self.radius_px = 0.5 * diameter_px
        self.pen, self.brush = pen, brush
        self._x = self._y = np.zeros(0)
        self._rect = QRectF()

    def setData(self, x, y) -> None:
        """Show markers at ``(x[i], y[i])`` (view coordinates); empty sequences: none."""
        self._x, self._y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        self.prepareGeometryChange()
        self._rect = self._data_rect()
        self.update()

    def getData(self) -> tuple[np.ndarray, np.ndarray]:
        """``(x, y)`` of the markers shown."""
        return self._x, self._y

    def _data_rect(self) -> QRectF:
        if not len(self._x):
            return QRectF()
        # The markers' size is in pixels: pad by it in the item's coordinates.
        px_w, px_h = self.pixelSize()  # (None, None) while in no view
        pad = self.radius_px + self.pen.widthF() + 1.0 if px_w is not None else 0.0
        px_w, px_h = px_w or 0.0, px_h or 0.0
        x0, x1 = float(self._x.min()), float(self._x.max())
        y0, y1 = float(self._y.min()), float(self._y.max())
        return QRectF(x0, y0, x1 - x0, y1 - y0).adjusted(
            -pad * px_w, -pad * px_h, pad * px_w, pad * px_h
        )

    def viewTransformChanged(self) -> None:
        """A zoom or resize changes the pixel size, so the padded rectangle."""
        self.prepareGeometryChange()
        self._rect = self._data_rect()

    def boundingRect(self) -> QRectF:
        return self._rect

    def paint(self, painter: QPainter, *args: object) -> None:
        if not len(self._x):
            return
        to_device = painter.transform()
        painter.resetTransform()
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setPen(self.pen)
        painter.setBrush(self.brush)
        r = self.radius_px
        for x, y in zip(self._x.tolist(), self._y.tolist(), strict=True):
            painter.drawEllipse(to_device.map(QPointF(x, y)), r, r)
