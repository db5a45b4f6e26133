"""The station's window layout, shared by the live window and the replay viewer.

Camera, an optional side view (the arena map) and plots side by side in a splitter
(3 : 2 : 2), a fixed-height row of panels under them,
and optional full-width widgets above (the live window's banner) and below (the replay
timeline).
"""

from __future__ import annotations

from collections.abc import Sequence

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QHBoxLayout, QSplitter, QVBoxLayout, QWidget


def station_layout(
    camera: QWidget,
    plots: QWidget,
    bottom: Sequence[tuple[QWidget, int]],
    bottom_height_px: int,
    above: Sequence[QWidget] = (),
    below: Sequence[QWidget] = (),
    side: QWidget | None = None,
) -> QWidget:
    """The central widget: ``above``, camera | ``side`` | plots, the ``bottom`` row (widget,
    stretch factor) at ``bottom_height_px``, then ``below``."""
    splitter = QSplitter(Qt.Orientation.Horizontal)
    panes = [(camera, 3), *([(side, 2)] if side is not None else []), (plots, 2)]
    for index, (widget, stretch) in enumerate(panes):
        splitter.addWidget(widget)
        splitter.setStretchFactor(index, stretch)
    row = QHBoxLayout()
    for widget, stretch in bottom:
        row.addWidget(widget, stretch)
    row_widget = QWidget()
    row_widget.setLayout(row)
    row_widget.setFixedHeight(bottom_height_px)
    central = QWidget()
    layout = QVBoxLayout(central)
    layout.setContentsMargins(4, 4, 4, 4)
    for widget in above:
        layout.addWidget(widget)
    layout.addWidget(splitter, 1)
    layout.addWidget(row_widget)
    for widget in below:
        layout.addWidget(widget)
    return central
