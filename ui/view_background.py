"""Graphics views that repaint at the refresh rate paint their background as a plain fill.

pyqtgraph's ``GraphicsView`` turns on Qt's ``CacheBackground``: the background is rendered
once into a pixmap, and every repaint then draws that pixmap over the exposed area, an image
blit of the whole viewport for each redraw of the camera view, the plots and the map. Their
background is one colour, which the raster engine fills far faster than it copies an image
(docs/gui.md, Performance), so these views paint it without the cache.
"""

from __future__ import annotations

import pyqtgraph as pg
from PySide6.QtWidgets import QGraphicsView


def fill_background(view: pg.GraphicsView) -> None:
    """Paint ``view``'s background as a fill at each repaint instead of from a pixmap cache."""
    view.setCacheMode(QGraphicsView.CacheModeFlag.CacheNone)
