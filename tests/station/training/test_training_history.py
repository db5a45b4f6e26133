"""The SQLite training history: round trip, per trainee and scenario, CSV, its location."""

from __future__ import annotations

import csv
import io
import math
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import pytest

from station.training.history import (
    COLUMNS,
    SCHEMA_VERSION,
    HistoryError,
    TrainingHistory,
    default_trainee,
    history_path,
    write_csv,
)
from station.training.score import Score
from station.training.tasks import TaskItem


def _score(scenario: str, pts: float, clearance: float = 0.25) -> Score:
    return Score(
        scenario=scenario, completed=pts > 50, progress=min(1.0, pts / 50), time_s=12.5,
        time_limit_s=60.0, collisions=1, near_misses=2, min_clearance_m=clearance,
        command_rate_rms_mps2=0.3, force_mean_N=1.25, force_peak_N=float("nan"), points=pts,
        items=(TaskItem("best_hold_s", "longest hold", 5.0, "s"),),
    )  # fmt: skip


def test_runs_come_back_as_stored_per_trainee_and_scenario_oldest_first(tmp_path: Path) -> None:
    path = tmp_path / "deep" / "training.db"
    day = datetime(2026, 12, 1, 9, 30, tzinfo=UTC)
    with TrainingHistory(path) as history:
        a2 = history.add("ann", _score("approach", 81.2), tmp_path / "b.mcap", day.replace(day=2))
        a1 = history.add("ann", _score("approach", 60.0), tmp_path / "a.mcap", day)
        history.add("ann", _score("slalom", 40.0, float("nan")), None, day.replace(day=3))
        history.add("bob", _score("approach", 90.0), None, day)
    with TrainingHistory(path) as history:  # reopened: persisted
        assert history.trainees() == ["ann", "bob"]
        rows = history.rows("ann", "approach")
        assert [r.id for r in rows] == [a1, a2]
        assert len(history.rows("ann")) == 3 and len(history.rows()) == 4
        slalom = history.rows("ann", "slalom")[0]
    row = rows[1]
    assert (row.trainee, row.finished_utc) == ("ann", "2026-12-02T09:30:00+00:00")
    assert _same(row.score, _score("approach", 81.2))  # the Score stored comes back
    assert row.score.completed is True and row.score.collisions == 1
    assert math.isnan(row.score.force_peak_N) and math.isnan(slalom.score.min_clearance_m)
    assert row.score.items == (TaskItem("best_hold_s", "longest hold", 5.0, "s"),)
    assert row.log_path == str(tmp_path / "b.mcap") and slalom.log_path == ""


def _same(a: Score, b: Score) -> bool:
    """Equal scores, NaN equal to NaN (``to_dict``: NaN as None), items with their labels."""
    labels = [[(i.key, i.label, i.unit) for i in s.items] for s in (a, b)]
    return a.to_dict() == b.to_dict() and labels[0] == labels[1]


def test_csv_has_a_header_and_one_line_per_run(tmp_path: Path) -> None:
    with TrainingHistory(tmp_path / "t.db") as history:
        history.add("ann", _score("approach", 81.2), None)
        rows = history.rows("ann")
    out = io.StringIO()
    write_csv(rows, out)
    table = list(csv.DictReader(io.StringIO(out.getvalue())))
    assert list(table[0]) == list(COLUMNS)
    assert len(table) == 1
    assert table[0]["points"] == "81.2" and table[0]["completed"] == "1"
    assert table[0]["force_peak_N"] == "" and table[0]["items_json"] == '{"best_hold_s": 5.0}'


def test_a_newer_or_broken_database_is_refused_with_one_line(tmp_path: Path) -> None:
    newer = tmp_path / "newer.db"
    with sqlite3.connect(newer) as db:
        db.execute("PRAGMA user_version = 99")
    with pytest.raises(HistoryError, match="version 99 is newer"):
        TrainingHistory(newer)
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(HistoryError, match=r"junk\.db") as caught:
        TrainingHistory(junk)
    assert "\n" not in str(caught.value)


def test_the_database_lives_under_xdg_data_home_and_the_trainee_defaults_to_the_login(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert history_path({"XDG_DATA_HOME": "/data"}) == Path("/data/hapteleop/training.db")
    home = Path.home() / ".local" / "share" / "hapteleop" / "training.db"
    assert history_path({"XDG_DATA_HOME": "relative"}) == home
    assert history_path({}) == home
    assert default_trainee("  ann ") == "ann"
    monkeypatch.setattr("getpass.getuser", lambda: "carol")
    assert default_trainee("  ") == "carol"


_VERSION_1 = """
CREATE TABLE runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, trainee TEXT NOT NULL, scenario TEXT NOT NULL,
    finished_utc TEXT NOT NULL, points REAL NOT NULL, completed INTEGER NOT NULL,
    progress REAL NOT NULL, time_s REAL NOT NULL, time_limit_s REAL NOT NULL,
    collisions INTEGER NOT NULL, near_misses INTEGER NOT NULL, min_clearance_m REAL,
    command_rate_rms_mps2 REAL, force_mean_N REAL, force_peak_N REAL,
    items_json TEXT NOT NULL, log_path TEXT NOT NULL
);
CREATE INDEX runs_by_trainee ON runs (trainee, scenario, finished_utc);
PRAGMA user_version = 1;
"""
"""The schema of version 1 (hapteleop before the task items' labels were stored)."""


def test_a_version_1_database_is_migrated_and_its_runs_read_and_exported_as_stored(
    tmp_path: Path,
) -> None:
    path = tmp_path / "old.db"
    stored = (
        1, "ann", "slalom", "2026-12-01T09:30:00+00:00", 42.5, 0, 0.5, 30.25, 90.0, 2, 3,
        None, 0.75, 1.5, None, '{"gates_passed": 3.0, "gates_skipped_ahead": 0, "x": null}',
        "/logs/a.mcap",
    )  # fmt: skip
    with sqlite3.connect(path) as db:
        db.executescript(_VERSION_1)
        db.execute(f"INSERT INTO runs VALUES ({', '.join('?' * len(stored))})", stored)
    db.close()
    with TrainingHistory(path) as history:
        (old,) = history.rows("ann")
        new_id = history.add("ann", _score("approach", 81.2), None)
        new = history.rows("ann", "approach")[0]
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION == 2
    db.close()
    assert (old.id, old.trainee, old.finished_utc, old.log_path) == (
        1, "ann", "2026-12-01T09:30:00+00:00", "/logs/a.mcap",
    )  # fmt: skip
    s = old.score
    assert (s.scenario, s.points, s.completed, s.progress, s.time_s) == (
        "slalom", 42.5, False, 0.5, 30.25,
    )  # fmt: skip
    assert (s.collisions, s.near_misses, s.command_rate_rms_mps2, s.force_mean_N) == (
        2,
        3,
        0.75,
        1.5,
    )
    assert math.isnan(s.min_clearance_m) and math.isnan(s.force_peak_N)
    assert [(i.key, i.label, i.unit) for i in s.items] == [
        ("gates_passed", "gates_passed", ""),  # no labels in version 1: the key, no unit
        ("gates_skipped_ahead", "gates_skipped_ahead", ""),
        ("x", "x", ""),
    ]
    assert math.isnan(s.items[2].value)
    assert new.id == new_id and _same(new.score, _score("approach", 81.2))
    out = io.StringIO()
    write_csv([old], out)
    (exported,) = csv.DictReader(io.StringIO(out.getvalue()))
    assert exported == {
        c: "" if v is None else str(v) for c, v in zip(COLUMNS, stored, strict=True)
    }
