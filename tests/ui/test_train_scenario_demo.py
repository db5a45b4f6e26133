"""``hapteleop train --scenario approach --demo`` end to end, offscreen: the simulated drone
starts at the scenario's pose in its arena, the scripted trainee flies the task, the score
card is shown, the run lands in the training history and the window closes by itself; the
flight log scores the same task with ``hapteleop score``'s code. Bounded by drone time (the
scenario's 60 s limit), not by the wall clock."""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from drone_link.flightlog.reader import FlightLogReader
from station.training.history import TrainingHistory
from station.training.score import score_log

REPO_ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.gui, pytest.mark.integration]


def test_train_scenario_demo_flies_scores_and_saves_the_run(tmp_path: Path) -> None:
    env = {
        **os.environ,
        "QT_QPA_PLATFORM": "offscreen",
        "XDG_CONFIG_HOME": str(tmp_path / "cfg"),
        "XDG_DATA_HOME": str(tmp_path / "data"),
        "HAPTELEOP_TEST_MARKER": uuid.uuid4().hex,
    }
    command = [sys.executable, "-m", "station.cli", "train", "--scenario", "approach", "--demo"]
    command += ["--trainee", "demo", "--log-dir", str(tmp_path / "logs")]
    done = subprocess.run(
        command, cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert "station: score approach: " in done.stderr
    with TrainingHistory(tmp_path / "data" / "hapteleop" / "training.db") as history:
        (row,) = history.rows("demo", "approach")
    score = row.score
    assert score.completed and score.progress == 1.0
    assert score.collisions == 0 and score.time_s < 60.0
    assert {item.key: item.value for item in score.items}["best_hold_s"] >= 4.0
    (log,) = (tmp_path / "logs").glob("*.mcap")
    assert row.log_path == str(log)
    with FlightLogReader(log) as reader:
        session = reader.metadata()["session"]
        first = next(reader.iter_messages("/drone/ground_truth")).message
    assert (session["training_scenario"], session["trainee"], session["arena"]) == (
        "approach", "demo", "paper",
    )  # fmt: skip
    assert first is not None and first.position[:2] == pytest.approx((-2.3, 0.0), abs=0.01)
    logged = score_log(log)  # the scenario from the log's metadata
    assert logged.completed and logged.collisions == 0
    # the window takes the drone's status once per refresh (the newest only), after the
    # telemetry of that refresh, and a loaded station drops telemetry: its run starts and sees
    # the mode a refresh or a few later (refreshes slow down to several 100 ms under load)
    assert logged.time_s == pytest.approx(score.time_s, abs=1.0)
