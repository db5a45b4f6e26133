"""The training history of a trainee: points over the sessions, one curve per scenario, the
runs in a table, and CSV export (the same as ``hapteleop history --csv``).

Reads :class:`station.training.history.TrainingHistory` when opened and when the trainee or
scenario choice changes (a few rows per session: cheap on the GUI thread).
"""

from __future__ import annotations

from pathlib import Path

import pyqtgraph as pg
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from station.training.history import HistoryRow, TrainingHistory, write_csv

ALL = "all scenarios"
COLOURS = ("#1565c0", "#c62828", "#2e7d32", "#ef6c00", "#6a1b9a", "#00838f")
TABLE_COLUMNS = (
    ("when (UTC)", lambda r: r.finished_utc.replace("T", " ").replace("+00:00", "")),
    ("scenario", lambda r: r.score.scenario),
    ("points", lambda r: f"{r.score.points:.1f}"),
    ("done", lambda r: "yes" if r.score.completed else f"{100 * r.score.progress:.0f} %"),
    ("time [s]", lambda r: f"{r.score.time_s:.1f}"),
    ("collisions", lambda r: str(r.score.collisions)),
    ("near misses", lambda r: str(r.score.near_misses)),
    ("clearance [m]", lambda r: f"{r.score.min_clearance_m:.2f}".replace("nan", "–")),
)


class HistoryDialog(QDialog):
    """The history of ``trainee`` (the choice offers every trainee in the database)."""

    def __init__(self, history: TrainingHistory, trainee: str, parent: QWidget | None = None):
        super().__init__(parent)
        self.history = history
        self.setWindowTitle("Training history")
        self.trainee = QComboBox()
        names = history.trainees()
        self.trainee.addItems(names if trainee in names else [trainee, *names])
        self.trainee.setCurrentText(trainee)
        self.scenario = QComboBox()
        self.plot = pg.PlotWidget()
        self.plot.setLabel("bottom", "session (run of this trainee)")
        self.plot.setLabel("left", "points")
        self.plot.setYRange(0, 100)
        self.plot.addLegend(offset=(10, -10))  # bottom left: the best points are at the top
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.table = QTableWidget(0, len(TABLE_COLUMNS))
        self.table.setHorizontalHeaderLabels([name for name, _ in TABLE_COLUMNS])
        self.table.verticalHeader().setVisible(False)
        self.summary = QLabel("")
        export = QPushButton("Export CSV …")
        export.clicked.connect(self._ask_csv)
        top = QHBoxLayout()
        top.addWidget(QLabel("trainee"))
        top.addWidget(self.trainee, 1)
        top.addWidget(QLabel("scenario"))
        top.addWidget(self.scenario, 1)
        top.addWidget(export)
        layout = QVBoxLayout(self)
        layout.addLayout(top)
        layout.addWidget(self.plot, 2)
        layout.addWidget(self.summary)
        layout.addWidget(self.table, 1)
        self.rows: list[HistoryRow] = []
        self.trainee.currentTextChanged.connect(self._trainee_changed)
        self.scenario.currentTextChanged.connect(lambda _: self.refresh())
        self._trainee_changed()
        self.resize(900, 650)

    def _trainee_changed(self) -> None:
        scenarios = sorted(
            {r.score.scenario for r in self.history.rows(self.trainee.currentText())}
        )
        self.scenario.blockSignals(True)
        self.scenario.clear()
        self.scenario.addItems([ALL, *scenarios])
        self.scenario.blockSignals(False)
        self.refresh()

    def refresh(self) -> None:
        """Read the chosen trainee's runs again and redraw."""
        chosen = self.scenario.currentText()
        every = self.history.rows(self.trainee.currentText())
        self.rows = [r for r in every if chosen in (ALL, r.score.scenario)]
        self.plot.clear()
        session = {r.id: n + 1 for n, r in enumerate(every)}
        for k, name in enumerate(sorted({r.score.scenario for r in self.rows})):
            runs = [r for r in self.rows if r.score.scenario == name]
            colour = COLOURS[k % len(COLOURS)]
            self.plot.plot(
                [session[r.id] for r in runs],
                [r.score.points for r in runs],
                pen=pg.mkPen(colour, width=2),
                symbol="o",
                symbolBrush=colour,
                name=name,
            )
        self.table.setRowCount(len(self.rows))
        for i, row in enumerate(reversed(self.rows)):  # newest first
            for j, (_, text) in enumerate(TABLE_COLUMNS):
                self.table.setItem(i, j, QTableWidgetItem(text(row)))
        self.table.resizeColumnsToContents()
        if self.rows:
            best = max(r.score.points for r in self.rows)
            last = self.rows[-1].score.points
            self.summary.setText(f"{len(self.rows)} runs, best {best:.1f}, last {last:.1f} points")
        else:
            self.summary.setText("no runs yet")

    def export_csv(self, path: Path) -> None:
        """Write the rows shown to ``path`` as CSV."""
        with open(path, "w", encoding="utf-8", newline="") as out:
            write_csv(self.rows, out)

    def _ask_csv(self) -> None:
        name, _ = QFileDialog.getSaveFileName(self, "Export history", "history.csv", "CSV (*.csv)")
        if name:
            try:
                self.export_csv(Path(name))
            except OSError as exc:
                self.summary.setText(f"not exported: {exc}")
