"""The camera view's minima markers: circles of a fixed size in screen pixels at the points
given in view coordinates, whatever the view's zoom."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
import pytest
from PySide6.QtGui import QColor

from ui.marker_item import MarkerItem

pytestmark = pytest.mark.gui


def shown(widget) -> np.ndarray:
    """The widget's pixels as H×W×3 uint8 RGB, read back by Qt."""
    image = widget.grab().toImage()
    return np.array(
        [
            [QColor(image.pixel(x, y)).getRgb()[:3] for x in range(image.width())]
            for y in range(image.height())
        ],
        dtype=np.uint8,
    )


@pytest.mark.parametrize("view_span", [100.0, 400.0])
def test_markers_are_filled_circles_of_their_pixel_size_at_their_points(qtbot, view_span) -> None:
    widget = pg.GraphicsLayoutWidget()
    widget.setBackground("k")
    widget.resize(220, 220)
    view = widget.addViewBox(lockAspect=True, invertY=True, enableMouse=False)
    view.setRange(xRange=(0.0, view_span), yRange=(0.0, view_span), padding=0.0)
    markers = MarkerItem(11.0, pg.mkPen("w", width=2), pg.mkBrush(255, 0, 255, 255))
    view.addItem(markers)
    points = np.array([[0.25, 0.25], [0.7, 0.6]]) * view_span
    markers.setData(points[:, 0], points[:, 1])
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    np.testing.assert_array_equal(markers.getData()[0], points[:, 0])
    pixels = shown(widget)
    magenta = (pixels[..., 0] > 200) & (pixels[..., 1] < 60) & (pixels[..., 2] > 200)
    for x, y in points:
        centre = view.mapViewToDevice(pg.Point(x, y))
        cx, cy = round(centre.x()), round(centre.y())
        assert magenta[cy, cx]  # filled at the point
        assert all(magenta[cy + dy, cx + dx] for dx, dy in ((3, 0), (-3, 0), (0, 3), (0, -3)))
        for side in (-1.0, 1.0):  # the white outline, 5.5 px from the centre
            ring = pixels[cy, int(centre.x() + side * 5.5)]
            assert ring.min() > 150, ring
        assert not magenta[cy, cx + 10] and pixels[cy, cx + 10].max() < 40  # nothing beyond
