"""The training history: one row per scored run in SQLite, per trainee and scenario.

The database is ``$XDG_DATA_HOME/hapteleop/training.db`` (``~/.local/share/hapteleop/
training.db`` when ``XDG_DATA_HOME`` is unset, empty or relative: docs/references.md
[R-XDG-BASEDIR]), one table ``runs`` (columns :data:`COLUMNS`; the task's own items as JSON).
The schema's version is SQLite's ``user_version`` ([R-SQLITE-USER-VERSION]); a database of a
newer version is refused. Every write
is one transaction, so a crash leaves the history as it was.
"""

from __future__ import annotations

import csv
import getpass
import json
import os
import sqlite3
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from station.errors import StationError
from station.training.score import Score

SCHEMA_VERSION = 1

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
"""Columns of the ``runs`` table, and of the CSV export, in order."""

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
    log_path TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS runs_by_trainee ON runs (trainee, scenario, finished_utc);
"""


class HistoryError(StationError):
    """The history database cannot be opened, read or written."""


@dataclass(frozen=True)
class HistoryRow:
    """One run in the history (NULL figures as NaN); ``finished_utc`` ISO 8601."""

    id: int
    trainee: str
    scenario: str
    finished_utc: str
    points: float
    completed: bool
    progress: float
    time_s: float
    time_limit_s: float
    collisions: int
    near_misses: int
    min_clearance_m: float
    command_rate_rms_mps2: float
    force_mean_N: float
    force_peak_N: float
    items: Mapping[str, float | None]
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


def _nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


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
                self._db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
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
        d = score.to_dict()
        values = (
            trainee, score.scenario, when, score.points, int(score.completed), score.progress,
            score.time_s, score.time_limit_s, score.collisions, score.near_misses,
            d["min_clearance_m"], d["command_rate_rms_mps2"], d["force_mean_N"],
            d["force_peak_N"], json.dumps(d["items"]), "" if log_path is None else str(log_path),
        )  # fmt: skip
        try:
            with self._db:
                cursor = self._db.execute(
                    f"INSERT INTO runs ({', '.join(COLUMNS[1:])}) "
                    f"VALUES ({', '.join('?' * len(values))})",
                    values,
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
        sql = f"SELECT {', '.join(COLUMNS)} FROM runs"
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


def _row(r: Sequence[Any]) -> HistoryRow:
    (id_, trainee, scenario, finished, pts, completed, progress, time_s, limit, collisions,
     near, clearance, rms, force_mean, force_peak, items, log) = r  # fmt: skip
    return HistoryRow(
        id=int(id_),
        trainee=str(trainee),
        scenario=str(scenario),
        finished_utc=str(finished),
        points=float(pts),
        completed=bool(completed),
        progress=float(progress),
        time_s=float(time_s),
        time_limit_s=float(limit),
        collisions=int(collisions),
        near_misses=int(near),
        min_clearance_m=_nan(clearance),
        command_rate_rms_mps2=_nan(rms),
        force_mean_N=_nan(force_mean),
        force_peak_N=_nan(force_peak),
        items=json.loads(str(items)),
        log_path=str(log),
    )


def write_csv(rows: Sequence[HistoryRow], out: IO[str]) -> None:
    """The ``rows`` as CSV with a header (:data:`COLUMNS`; NaN as empty, items as JSON)."""
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        values = []
        for column in COLUMNS:
            value = json.dumps(row.items) if column == "items_json" else getattr(row, column)
            if isinstance(value, float) and value != value:
                value = ""
            elif isinstance(value, bool):
                value = int(value)
            values.append(value)
        writer.writerow(values)
