"""The training task on screen: the scenario's title and task, its progress and the time left.

A view of :class:`station.training.score.Progress` (from the run's
:class:`~station.training.score.ScoreTracker`, the same code that scores a log); the
:class:`ui.training_run.ScenarioRun` calls :meth:`TaskPanel.show_progress` on every refresh.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QHBoxLayout, QLabel, QProgressBar, QVBoxLayout, QWidget

from station.training.scenario import TrainingScenario
from station.training.score import Progress

DONE_STYLE = "QProgressBar::chunk { background: #2e7d32; }"
RUNNING_STYLE = "QProgressBar::chunk { background: #1565c0; }"
FAILED_STYLE = "QProgressBar::chunk { background: #c62828; }"


class TaskPanel(QWidget):
    """Title, description, a progress bar with the task's own text, and the clock."""

    def __init__(self, scenario: TrainingScenario, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.scenario = scenario
        self.title = QLabel(f"<b>Task: {scenario.title}</b> ({scenario.name}, {scenario.arena})")
        self.description = QLabel(scenario.description)
        self.description.setWordWrap(True)
        self.bar = QProgressBar()
        self.bar.setRange(0, 1000)
        self.bar.setTextVisible(False)
        self.bar.setStyleSheet(RUNNING_STYLE)
        self.text = QLabel("waiting for the drone …")
        self.clock = QLabel("")
        self.clock.setAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
        row = QHBoxLayout()
        row.addWidget(self.text, 1)
        row.addWidget(self.clock)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 2, 6, 2)
        layout.addWidget(self.title)
        layout.addWidget(self.description)
        layout.addWidget(self.bar)
        layout.addLayout(row)
        self._shown: Progress | None = None

    def show_progress(self, progress: Progress) -> None:
        """Show ``progress`` (redraws only what changed)."""
        if progress == self._shown:
            return
        self._shown = progress
        self.bar.setValue(round(1000 * progress.fraction))
        text = progress.text
        if progress.finished:
            text = ("DONE — " if progress.completed else "TIME UP — ") + text
            style = DONE_STYLE if progress.completed else FAILED_STYLE
        else:
            style = RUNNING_STYLE
        if self.bar.styleSheet() != style:
            self.bar.setStyleSheet(style)
        self.text.setText(text)
        self.clock.setText(
            f"{progress.elapsed_s:5.1f} s of {self.scenario.time_limit_s:g} s "
            f"({progress.time_left_s:.0f} s left)"
        )
