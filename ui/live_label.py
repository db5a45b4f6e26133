"""Labels whose text changes at the refresh rate, sized once so they never re-lay-out the window.

``QLabel.setText`` asks the parent layout to recompute whenever the label's size is not fixed;
at 30 Hz that re-lays-out (and repaints) the whole window. A fixed-size label only repaints
itself.
"""

from __future__ import annotations

from PySide6.QtWidgets import QLabel, QWidget


def live_label(widest: str, text: str = "", parent: QWidget | None = None) -> QLabel:
    """A label fixed to the size of ``widest`` (its longest expected text), showing ``text``."""
    label = QLabel(widest, parent)
    label.setFixedSize(label.sizeHint())
    label.setText(text)
    return label
