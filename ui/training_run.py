"""One run of a training scenario in the station window (``train --scenario NAME``).

:class:`ScenarioRun` observes the window's telemetry model (every small message goes to the
run's :class:`~station.training.score.ScoreTracker`, the code ``hapteleop score`` runs on a
log), shows the task and its progress in a :class:`ui.task_panel.TaskPanel` docked at the top
of the window, and when the run ends (task done or time limit, in drone time) writes the run
to the trainee's history (:class:`~station.training.history.TrainingHistory`) and shows the
:class:`ui.score_card.ScoreCard`. With a :class:`~station.training.pilot.DemoPilot` it also
plays the trainee on every refresh: its mode requests and hand targets go through the
window's actions like the operator's, keyed to the drone's time.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QObject, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QDockWidget

from drone_link.messages import GroundTruth, Message, ModeRequestKind
from station.training.history import HistoryError, TrainingHistory
from station.training.pilot import CENTRE, DemoPilot
from station.training.scenario import TrainingScenario
from station.training.score import Score, ScoreTracker
from station.window.telemetry_model import Level
from ui.history_dialog import HistoryDialog
from ui.main_window import StationWindow
from ui.score_card import ScoreCard
from ui.task_panel import TaskPanel

NO_RESET = "a scenario is flown once: start train --scenario again for another run"


@dataclass(frozen=True)
class ScenarioOptions:
    """A scenario run: the ``scenario``, its ``tracker``, the ``trainee``, the history
    database, the flight log being written (None: not recorded), the scripted trainee
    (None: a person flies) and, for unattended runs, how long after the card the window
    closes [s] (None: it stays open)."""

    scenario: TrainingScenario
    tracker: ScoreTracker
    trainee: str
    history_path: Path
    log_path: Path | None = None
    pilot: DemoPilot | None = None
    close_after_card_s: float | None = None


class ScenarioRun(QObject):
    """Runs :class:`ScenarioOptions` in ``window`` (see the module docstring); emits
    :attr:`ended` with the final score once."""

    ended = Signal(object)

    def __init__(self, window: StationWindow, options: ScenarioOptions) -> None:
        super().__init__(window)
        self.window = window
        self.options = options
        self.tracker = options.tracker
        self.truth: GroundTruth | None = None
        self.score: Score | None = None
        self.card: ScoreCard | None = None
        self.history_dialog: HistoryDialog | None = None
        self.saved = ""
        self.panel = TaskPanel(options.scenario)
        self.dock = QDockWidget("Training task", window)
        self.dock.setObjectName("training-task")
        self.dock.setFeatures(QDockWidget.DockWidgetFeature.NoDockWidgetFeatures)
        self.dock.setWidget(self.panel)
        window.addDockWidget(Qt.DockWidgetArea.TopDockWidgetArea, self.dock)
        self.dock.show()  # also when the window is already shown
        history = QAction("Training history", window)
        history.setShortcut(QKeySequence("Ctrl+H"))
        history.triggered.connect(self.open_history)
        window.addAction(history)
        if window.training is not None:  # one run per start: no reset into another flight
            for widget in (window.training.arena_box, window.training.scenario_box):
                widget.setEnabled(False)
            window.training.arena_box.setCurrentText(options.scenario.arena)
            window.training.reset_button.setEnabled(False)
            window.training.reset_button.setToolTip(NO_RESET)
        window.bridge.model.listeners.append(self._observe)
        window.bridge.refreshed.connect(self.refresh)

    def _observe(self, message: Message) -> None:
        self.tracker.feed(message)
        if isinstance(message, GroundTruth):
            self.truth = message

    def refresh(self) -> None:
        """Show the progress; play the scripted trainee; end the run when it is over."""
        self.panel.show_progress(self.tracker.progress())
        if self.score is not None:
            return
        if self.tracker.finished:
            self._end()
        elif self.options.pilot is not None:
            self._fly(self.options.pilot)

    def _fly(self, pilot: DemoPilot) -> None:
        model, actions = self.window.bridge.model, self.window.actions_sink
        mode = model.status.mode if model.status is not None else None
        step = pilot.step(model.drone_time, self.truth, mode, self.tracker.alpha)
        if step.request is not None:
            request = {
                ModeRequestKind.ARM: actions.arm,
                ModeRequestKind.TAKE_OFF: actions.take_off,
                ModeRequestKind.LAND: actions.land,
            }[step.request]
            self.window.invoke(f"demo: {step.request.value.replace('_', ' ')}", request)
        target = step.hand_target_D
        self.window.invoke("hand target", lambda: actions.set_hand_target(target), quiet=True)

    def _end(self) -> None:
        options = self.options
        self.score = score = self.tracker.score()
        actions = self.window.actions_sink
        if options.pilot is not None:  # the hand stays, the handle centred: the vehicle hovers
            self.window.invoke("hand target", lambda: actions.set_hand_target(CENTRE), quiet=True)
        try:
            with TrainingHistory(options.history_path) as history:
                run_id = history.add(options.trainee, score, options.log_path)
            self.saved = f"saved as run {run_id} in {options.history_path}"
        except HistoryError as exc:
            self.saved = f"NOT SAVED: {exc}"
        model = self.window.bridge.model
        level = Level.ERROR if self.saved.startswith("NOT") else Level.INFO
        text = f"{options.scenario.name}: {score.points:.1f} points; {self.saved}"
        model.report(level, text, self.window.bridge.now())
        print(f"station: score {text}", file=sys.stderr)
        self.card = ScoreCard(
            score, options.scenario.title, options.trainee, self.saved, self.open_history,
            self.window,
        )  # fmt: skip
        self.card.setModal(False)
        self.card.show()
        self.ended.emit(score)
        if options.close_after_card_s is not None:
            QTimer.singleShot(round(1000 * options.close_after_card_s), self.window.close)

    def open_history(self) -> HistoryDialog | None:
        """Show the trainee's history (None when the database cannot be opened: the error
        goes to the window's log)."""
        try:
            history = TrainingHistory(self.options.history_path)
        except HistoryError as exc:
            self.window.bridge.model.report(Level.ERROR, str(exc), self.window.bridge.now())
            return None
        self.history_dialog = HistoryDialog(history, self.options.trainee, self.window)
        self.history_dialog.finished.connect(history.close)
        self.history_dialog.show()
        return self.history_dialog
