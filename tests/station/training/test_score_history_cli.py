"""``hapteleop score`` and ``hapteleop history`` through the CLI's entry point
(:func:`station.cli.main`: its parser, its one-line errors and exit codes)."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import DroneStatus, FlightMode, GroundTruth
from station.cli import main
from station.training.history import TrainingHistory
from station.training.scenario import load_training_scenario
from station.training.score import scenario_metadata, score_log, tracker_for


@dataclass(frozen=True)
class Result:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def cli(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> Callable[..., Result]:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))

    def run(*args: str) -> Result:
        code = main(list(args))
        out, err = capsys.readouterr()
        return Result(code, out, err)

    return run


def _landing_log(path: Path) -> None:
    """A landing 0.1 m from the pad centre (x = 1.9 m), named in the log's metadata."""
    with FlightLogWriter(path, metadata=scenario_metadata("landing", "ann")) as log:
        log.write(DroneStatus(t=0.0, mode=FlightMode.FLYING))
        for k in range(100):
            log.write(GroundTruth(t=0.01 * k, position=(1.9, -1.0, 1.0 - 0.01 * k)))
        log.write(DroneStatus(t=1.0, mode=FlightMode.LANDED))
        log.write(GroundTruth(t=1.01, position=(1.9, -1.0, 0.0)))


def test_score_prints_the_card_or_its_json(tmp_path: Path, cli: Callable[..., Result]) -> None:
    log = tmp_path / "flight.mcap"
    _landing_log(log)
    shown = cli("score", str(log))
    assert shown.returncode == 0, shown.stderr
    assert "landing" in shown.stdout and "landed on the pad" in shown.stdout
    as_json = cli("score", str(log), "--json")
    assert as_json.returncode == 0, as_json.stderr
    data = json.loads(as_json.stdout)
    assert data == score_log(log).to_dict()
    assert data["completed"] is True
    assert abs(data["items"]["landing_error_m"] - 0.1) < 1e-9


def test_score_errors_are_one_line(tmp_path: Path, cli: Callable[..., Result]) -> None:
    log = tmp_path / "flight.mcap"
    _landing_log(log)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"garbage" * 50)
    cases = [
        (("score", str(tmp_path / "missing.mcap")), "no such flight log"),
        (("score", str(junk)), "junk.mcap"),
        (("score", str(log), "--scenario", "nope"), "unknown scenario 'nope'"),
    ]
    for args, message in cases:
        result = cli(*args)
        assert result.returncode == 1, result
        assert result.stderr.count("\n") == 1 and message in result.stderr
        assert result.stderr.startswith("hapteleop score: error: ")


def test_history_lists_and_exports_a_trainees_runs(
    tmp_path: Path, cli: Callable[..., Result]
) -> None:
    db = tmp_path / "data" / "hapteleop" / "training.db"
    approach = load_training_scenario("approach")
    score = tracker_for(approach).score()
    with TrainingHistory(db) as history:
        history.add("ann", score, None)
        history.add("ann", score, None)
        history.add("bob", score, None)
    table = cli("history", "--trainee", "ann")
    assert table.returncode == 0, table.stderr
    assert table.stdout.count(" approach ") == 2 and "bob" not in table.stdout
    everyone = cli("history", "--everyone")
    assert everyone.stdout.count(" approach ") == 3
    exported = cli("history", "--trainee", "bob", "--csv", "-")
    rows = list(csv.DictReader(io.StringIO(exported.stdout)))
    assert [r["trainee"] for r in rows] == ["bob"]
    out = tmp_path / "ann.csv"
    assert cli("history", "--trainee", "ann", "--csv", str(out)).returncode == 0
    assert len(list(csv.DictReader(out.open()))) == 2
    nobody = cli("history", "--trainee", "zed")
    assert nobody.returncode == 0 and "no training runs of zed" in nobody.stdout
    bad = cli("history", "--db", str(tmp_path / "none.db"))
    assert bad.returncode == 1 and "no such history database" in bad.stderr
