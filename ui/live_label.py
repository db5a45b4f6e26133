"""Labels whose text changes at the refresh rate, sized once so they never re-lay-out the window.

``QLabel.setText`` asks the parent layout to recompute whenever the label's size is not fixed;
at 30 Hz that re-lays-out (and repaints) the whole window. A fixed-size label only repaints
itself. The size is the largest of the label's candidate texts (its longest possible ones,
e.g. every flight mode) in the font it is shown in, measured again when its font or style
changes (a status bar or a style sheet can change it after construction), so no text is cut.
"""

from __future__ import annotations

from collections.abc import Sequence

from PySide6.QtCore import QEvent, QSize
from PySide6.QtWidgets import QLabel, QWidget


class LiveLabel(QLabel):
    """A label of fixed size: the largest size hint of ``candidates`` in its current font."""

    def __init__(
        self, candidates: Sequence[str], text: str = "", parent: QWidget | None = None
    ) -> None:
        super().__init__(text, parent)
        self.candidates = tuple(candidates)
        self._fitted_for: tuple[str, str] | None = None
        self.fit()

    def _fit_key(self) -> tuple[str, str]:
        return self.font().key(), self.styleSheet()

    def fit(self) -> QSize:
        """Fix the size to that of the largest candidate (and of the current text)."""
        shown = self.text()
        width = height = 0
        for text in (*self.candidates, shown):
            self.setText(text)
            hint = self.sizeHint()
            width, height = max(width, hint.width()), max(height, hint.height())
        self.setText(shown)
        self._fitted_for = self._fit_key()
        size = QSize(width, height)
        if self.minimumSize() != size or self.maximumSize() != size:
            self.setFixedSize(size)
        return size

    def changeEvent(self, event: QEvent) -> None:
        super().changeEvent(event)
        changed = event.type() in (QEvent.Type.FontChange, QEvent.Type.StyleChange)
        if changed and self._fit_key() != self._fitted_for:
            self.fit()


def live_label(
    widest: str | Sequence[str], text: str = "", parent: QWidget | None = None
) -> LiveLabel:
    """A label fixed to the size of ``widest`` (its longest expected text, or several
    candidates of which the largest counts), showing ``text``."""
    candidates = (widest,) if isinstance(widest, str) else tuple(widest)
    return LiveLabel(candidates, text, parent)
