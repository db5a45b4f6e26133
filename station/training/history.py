"""The training history: one row per scored run in SQLite, per trainee and scenario.

The database is ``$XDG_DATA_HOME/hapteleop/training.db`` (``~/.local/share/hapteleop/
training.db`` when ``XDG_DATA_HOME`` is unset, empty or relative: docs/references.md
[R-XDG-BASEDIR]), one table ``runs`` (columns :data:`COLUMNS` and ``item_labels_json``; the
task's own items as JSON). A row holds its run's :class:`~station.training.score.Score`. The
schema's version is SQLite's ``user_version`` ([R-SQLITE-USER-VERSION], :data:`SCHEMA_VERSION`):
an older database is brought up to date when opened, a newer one is refused. Every write is one
transaction, so a crash leaves the history as it was.
"""

from __future__ import annotations

import csv
import getpass
import json
import math
import os
import sqlite3
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from station.errors import StationError
from station.training.score import Score
from station.training.tasks import TaskItem

SCHEMA_VERSION = 2
"""1: the columns of :data:`COLUMNS`; 2: and ``item_labels_json``, each task item's label and
unit (a version-1 database gains the column when opened, NULL for its runs, whose items come
back labelled by their key, with no unit)."""

COLUMNS: tuple[str, ...] = (
    "id",
    "trainee",
    "scenario",
    "finished_utc",
    "points",
    "completed",
    "progress",
    "time_s",
    "time_limit_s",
    "collisions",
    "near_misses",
    "min_clearance_m",
    "command_rate_rms_mps2",
    "force_mean_N",
    "force_peak_N",
    "items_json",
    "log_path",
)
"""Columns of the CSV export, in order, and of the ``runs`` table (which has
``item_labels_json`` too)."""

_CREATE = """
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    trainee TEXT NOT NULL,
    scenario TEXT NOT NULL,
    finished_utc TEXT NOT NULL,
    points REAL NOT NULL,
    completed INTEGER NOT NULL,
    progress REAL NOT NULL,
    time_s REAL NOT NULL,
    time_limit_s REAL NOT NULL,
    collisions INTEGER NOT NULL,
    near_misses INTEGER NOT NULL,
    min_clearance_m REAL,
    command_rate_rms_mps2 REAL,
    force_mean_N REAL,
    force_peak_N REAL,
    items_json TEXT NOT NULL,
    log_path TEXT NOT NULL,
    item_labels_json TEXT
);
CREATE INDEX IF NOT EXISTS runs_by_trainee ON runs (trainee, scenario, finished_utc);
"""
_TABLE_COLUMNS = (*COLUMNS, "item_labels_json")


class HistoryError(StationError):
    """The history database cannot be opened, read or written."""


@dataclass(frozen=True)
class HistoryRow:
    """One run in the history: its id, who flew it, when it ended (``finished_utc``, ISO 8601),
    its :class:`~station.training.score.Score` (NULL figures as NaN) and its flight log's path
    (``""``: none)."""

    id: int
    trainee: str
    finished_utc: str
    score: Score
    log_path: str


def history_path(environ: Mapping[str, str] | None = None) -> Path:
    """``$XDG_DATA_HOME/hapteleop/training.db`` (see the module docstring)."""
    env = os.environ if environ is None else environ
    base = env.get("XDG_DATA_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "share"
    return root / "hapteleop" / "training.db"


def default_trainee(configured: str) -> str:
    """The trainee's name: ``configured`` (the settings' ``trainee``) or the login name."""
    name = configured.strip()
    if name:
        return name
    try:
        return getpass.getuser()
    except (OSError, KeyError):
        return "trainee"


class TrainingHistory:
    """The history database at ``path`` (created with its folder on first use)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(path)
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            if version > SCHEMA_VERSION:
                self._db.close()
                raise HistoryError(
                    f"{path}: history version {version} is newer than this hapteleop's "
                    f"({SCHEMA_VERSION})"
                )
            with self._db:
                self._db.executescript(_CREATE)
                columns = {r[1] for r in self._db.execute("PRAGMA table_info(runs)")}
                if "item_labels_json" not in columns:  # version 1
                    self._db.execute("ALTER TABLE runs ADD COLUMN item_labels_json TEXT")
                self._db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            self._db.row_factory = sqlite3.Row
        except (OSError, sqlite3.Error) as exc:
            raise HistoryError(f"training history {path}: {exc}") from None

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> TrainingHistory:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def add(
        self, trainee: str, score: Score, log_path: Path | None, finished: datetime | None = None
    ) -> int:
        """Store one scored run; returns its id. ``finished``: when the run ended (default: now)."""
        when = (finished or datetime.now(UTC)).astimezone(UTC).isoformat(timespec="seconds")
        values = _columns(trainee, when, score, "" if log_path is None else str(log_path))
        names = _TABLE_COLUMNS[1:]
        try:
            with self._db:
                cursor = self._db.execute(
                    f"INSERT INTO runs ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                    [values[name] for name in names],
                )
        except sqlite3.Error as exc:
            raise HistoryError(f"training history {self.path}: {exc}") from None
        assert cursor.lastrowid is not None  # an INSERT sets it
        return cursor.lastrowid

    def rows(self, trainee: str | None = None, scenario: str | None = None) -> list[HistoryRow]:
        """The runs of ``trainee`` (None: everyone's) in ``scenario`` (None: all), oldest
        first."""
        where, args = [], []
        for column, value in (("trainee", trainee), ("scenario", scenario)):
            if value is not None:
                where.append(f"{column} = ?")
                args.append(value)
        sql = f"SELECT {', '.join(_TABLE_COLUMNS)} FROM runs"
        if where:
            sql += " WHERE " + " AND ".join(where)
        try:
            found = self._db.execute(sql + " ORDER BY finished_utc, id", args).fetchall()
        except sqlite3.Error as exc:
            raise HistoryError(f"training history {self.path}: {exc}") from None
        return [_row(r) for r in found]

    def trainees(self) -> list[str]:
        """Every trainee with a run, sorted."""
        try:
            found = self._db.execute("SELECT DISTINCT trainee FROM runs ORDER BY trainee")
            return [r[0] for r in found.fetchall()]
        except sqlite3.Error as exc:
            raise HistoryError(f"training history {self.path}: {exc}") from None


def _columns(trainee: str, finished_utc: str, score: Score, log_path: str) -> dict[str, Any]:
    """The columns of one run but its id: NaN as None, ``completed`` 0 or 1, the items'
    values and their labels and units as JSON."""
    figures = score.to_dict()
    return {
        "trainee": trainee,
        "finished_utc": finished_utc,
        **figures,
        "completed": int(score.completed),
        "items_json": json.dumps(figures["items"]),
        "log_path": log_path,
        "item_labels_json": json.dumps({i.key: [i.label, i.unit] for i in score.items}),
    }


def _nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


def _items(values_json: str, labels_json: str | None) -> tuple[TaskItem, ...]:
    """The task items of ``items_json`` and ``item_labels_json`` (NULL, version 1: labelled
    by key, no unit); a value stored as NULL (NaN) comes back as NaN."""
    values: dict[str, float | None] = json.loads(values_json)
    labels: dict[str, list[str]] = {} if labels_json is None else json.loads(labels_json)
    items = []
    for key, value in values.items():
        label, unit = labels.get(key, (key, ""))
        items.append(TaskItem(key, label, math.nan if value is None else value, unit))
    return tuple(items)


def _row(r: sqlite3.Row) -> HistoryRow:
    score = Score(
        scenario=str(r["scenario"]),
        completed=bool(r["completed"]),
        progress=float(r["progress"]),
        time_s=float(r["time_s"]),
        time_limit_s=float(r["time_limit_s"]),
        collisions=int(r["collisions"]),
        near_misses=int(r["near_misses"]),
        min_clearance_m=_nan(r["min_clearance_m"]),
        command_rate_rms_mps2=_nan(r["command_rate_rms_mps2"]),
        force_mean_N=_nan(r["force_mean_N"]),
        force_peak_N=_nan(r["force_peak_N"]),
        points=float(r["points"]),
        items=_items(str(r["items_json"]), r["item_labels_json"]),
    )
    return HistoryRow(
        id=int(r["id"]),
        trainee=str(r["trainee"]),
        finished_utc=str(r["finished_utc"]),
        score=score,
        log_path=str(r["log_path"]),
    )


def write_csv(rows: Sequence[HistoryRow], out: IO[str]) -> None:
    """The ``rows`` as CSV with a header (:data:`COLUMNS`; NaN as empty, items as JSON)."""
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        values = {"id": row.id, **_columns(row.trainee, row.finished_utc, row.score, row.log_path)}
        writer.writerow([values[column] for column in COLUMNS])
