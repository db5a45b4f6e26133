"""The score card shown at the end of a training scenario: the points and every figure of
:class:`station.training.score.Score` (the same as ``hapteleop score FLIGHT.mcap``), and a
button to the trainee's history (:mod:`ui.history_dialog`)."""

from __future__ import annotations

from collections.abc import Callable

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QDialog,
    QDialogButtonBox,
    QFormLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from station.training.score import Score, score_lines


class ScoreCard(QDialog):
    """The card of one run; ``trainee`` and ``saved`` (where the run was stored) are shown
    under the points; ``open_history`` (None: no button) opens the history view."""

    def __init__(
        self,
        score: Score,
        title: str,
        trainee: str,
        saved: str,
        open_history: Callable[[], object] | None = None,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.score = score
        self.setWindowTitle(f"Score — {title}")
        points = QLabel(f"<span style='font-size:28px'><b>{score.points:.1f}</b></span> / 100")
        points.setAlignment(Qt.AlignmentFlag.AlignCenter)
        who = QLabel(f"{title} — {trainee}<br><small>{saved}</small>")
        who.setAlignment(Qt.AlignmentFlag.AlignCenter)
        form = QFormLayout()
        self.values: dict[str, QLabel] = {}
        for label, value in score_lines(score):
            shown = QLabel(value)
            self.values[label] = shown
            form.addRow(label, shown)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.reject)
        self.history_button: QPushButton | None = None
        if open_history is not None:
            self.history_button = buttons.addButton(
                "History …", QDialogButtonBox.ButtonRole.ActionRole
            )
            self.history_button.clicked.connect(open_history)
        layout = QVBoxLayout(self)
        layout.addWidget(points)
        layout.addWidget(who)
        layout.addLayout(form)
        layout.addWidget(buttons)
