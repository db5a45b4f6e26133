"""The training scenario on screen: the task panel, the score card, the history view, and a
scenario run in the station window (fed through its inbox, scored, stored, shown)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest

from drone_link.messages import DroneStatus, FlightMode, GroundTruth, VehicleInfo
from station.teleop.haptic_loop import HapticLoopConfig
from station.training.history import TrainingHistory
from station.training.pilot import DemoPilot
from station.training.scenario import load_training_scenario
from station.training.score import Progress, Score, score_lines, tracker_for
from station.training.tasks import TaskItem
from ui.history_dialog import HistoryDialog
from ui.score_card import ScoreCard
from ui.task_panel import DONE_STYLE, FAILED_STYLE, TaskPanel
from ui.training_run import ScenarioOptions, ScenarioRun

pytestmark = pytest.mark.gui


def _score(scenario: str = "approach", pts: float = 81.2) -> Score:
    return Score(
        scenario=scenario, completed=True, progress=1.0, time_s=12.5, time_limit_s=60.0,
        collisions=1, near_misses=2, min_clearance_m=0.25, command_rate_rms_mps2=0.3,
        force_mean_N=1.25, force_peak_N=float("nan"), points=pts,
        items=(TaskItem("best_hold_s", "longest hold in the zone", 5.0, "s"),),
    )  # fmt: skip


def test_task_panel_shows_the_task_its_progress_and_the_clock(qtbot) -> None:
    scenario = load_training_scenario("approach")
    panel = TaskPanel(scenario)
    qtbot.addWidget(panel)
    assert scenario.title in panel.title.text() and panel.description.text()
    panel.show_progress(Progress(0.4, "holding 2.0 / 5 s", 12.0, 48.0, False, False))
    assert panel.bar.value() == 400
    assert panel.text.text() == "holding 2.0 / 5 s"
    assert "12.0 s of 60 s (48 s left)" in panel.clock.text()
    panel.show_progress(Progress(1.0, "holding 5.0 / 5 s", 20.0, 40.0, True, True))
    assert panel.text.text().startswith("DONE") and panel.bar.styleSheet() == DONE_STYLE
    panel.show_progress(Progress(0.2, "gates passed 1 of 3", 60.0, 0.0, True, False))
    assert panel.text.text().startswith("TIME UP") and panel.bar.styleSheet() == FAILED_STYLE


def test_score_card_shows_every_figure_and_opens_the_history(qtbot) -> None:
    opened = []
    score = _score()
    card = ScoreCard(score, "Approach and hold", "ann", "saved as run 3", lambda: opened.append(1))
    qtbot.addWidget(card)
    for label, value in score_lines(score):
        assert card.values[label].text() == value
    assert card.values["near misses"].text() == "2"
    assert card.values["force felt, peak"].text() == "–"
    assert card.values["longest hold in the zone"].text() == "5.00 s"
    assert card.history_button is not None
    card.history_button.click()
    assert opened == [1]


def test_history_view_plots_each_scenario_over_the_sessions_and_exports(
    qtbot, tmp_path: Path
) -> None:
    with TrainingHistory(tmp_path / "t.db") as history:
        for pts, scenario in ((50.0, "approach"), (60.0, "slalom"), (70.0, "approach")):
            history.add("ann", _score(scenario, pts), None)
        history.add("bob", _score("approach", 99.0), None)
        dialog = HistoryDialog(history, "ann")
        qtbot.addWidget(dialog)
        curves = {c.name(): c.getData() for c in dialog.plot.getPlotItem().listDataItems()}
        assert list(curves["approach"][0]) == [1, 3] and list(curves["approach"][1]) == [50, 70]
        assert list(curves["slalom"][0]) == [2]
        assert dialog.table.rowCount() == 3
        assert dialog.table.item(0, 2).text() == "70.0"  # newest first
        dialog.scenario.setCurrentText("slalom")
        assert dialog.table.rowCount() == 1 and len(dialog.plot.getPlotItem().listDataItems()) == 1
        out = tmp_path / "slalom.csv"
        dialog.export_csv(out)
        assert [r["points"] for r in csv.DictReader(out.open())] == ["60.0"]
        dialog.trainee.setCurrentText("bob")
        assert dialog.table.rowCount() == 1 and dialog.summary.text().startswith("1 runs")


def test_a_scenario_run_scores_stores_and_shows_its_card(make_window, feed, tmp_path) -> None:
    window = make_window(training=True)
    scenario = load_training_scenario("landing")
    db = tmp_path / "data" / "training.db"
    options = ScenarioOptions(scenario, tracker_for(scenario), "ann", db, tmp_path / "f.mcap")
    run = ScenarioRun(window, options)
    ended: list[Score] = []
    run.ended.connect(ended.append)
    assert run.dock.widget() is run.panel and run.panel.isVisible()
    assert window.training is not None and not window.training.reset_button.isEnabled()
    feed(
        window, [VehicleInfo(t=0.0, body_radius_m=0.377), DroneStatus(t=0.0, mode=FlightMode.ARMED)]
    )
    feed(
        window,
        [DroneStatus(t=1.0, mode=FlightMode.FLYING), GroundTruth(t=1.0, position=(0.0, -1.0, 1.0))],
    )
    assert run.panel.text.text() == "pad 1.8 m away: land on it" and run.card is None
    feed(
        window,
        [
            GroundTruth(t=4.0, position=(1.85, -1.0, 0.3)),
            DroneStatus(t=5.0, mode=FlightMode.LANDED),
        ],
    )
    feed(window, [GroundTruth(t=5.01, position=(1.85, -1.0, 0.0))])
    assert run.card is not None and run.card.isVisible()
    assert len(ended) == 1 and ended[0].completed and ended[0].time_s == pytest.approx(5.01)
    assert run.panel.text.text().startswith("DONE — landed 0.05 m")
    with TrainingHistory(db) as history:
        (row,) = history.rows("ann", "landing")
    assert row.score.to_dict() == ended[0].to_dict() and row.log_path == str(tmp_path / "f.mcap")
    assert f"run {row.id}" in run.saved
    dialog = run.open_history()
    assert dialog is not None and dialog.table.rowCount() == 1
    feed(window, [GroundTruth(t=6.0, position=(0.0, 0.0, 1.0))])
    assert len(ended) == 1  # ended once


def test_the_scripted_trainee_arms_takes_off_and_flies_through_the_actions(
    make_window, feed, actions, tmp_path
) -> None:
    window = make_window(training=True)
    scenario = load_training_scenario("approach")
    pilot = DemoPilot(scenario.demo, HapticLoopConfig())
    options = ScenarioOptions(
        scenario, tracker_for(scenario), "ann", tmp_path / "t.db", pilot=pilot
    )
    ScenarioRun(window, options)
    feed(
        window,
        [DroneStatus(t=0.0, mode=FlightMode.LANDED), GroundTruth(t=0.0, position=(-2.3, 0.0, 0.0))],
    )
    feed(window, [DroneStatus(t=2.0, mode=FlightMode.ARMED)])
    feed(
        window,
        [DroneStatus(t=4.0, mode=FlightMode.FLYING), GroundTruth(t=4.0, position=(-2.3, 0.0, 1.0))],
    )
    names = actions.names()
    assert names.index("arm") < names.index("take_off")
    targets = [args[0] for name, args in actions.calls if name == "set_hand_target"]
    # flying, the camera (α = 0 before the camera is described) straight at the waypoint
    # 0.6 m ahead: the hand pushes the handle away (+x_D), no turn
    assert targets[-1][0] > 0.0 and math.isclose(targets[-1][1], 0.0, abs_tol=1e-12)
