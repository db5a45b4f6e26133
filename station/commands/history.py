"""``hapteleop history``: a trainee's training runs from the history database (SQLite), as a
table or as CSV (``--csv``); the station's history view (Ctrl+H in ``train --scenario``)
shows the same rows."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "history"
HELP = "the training history of a trainee: score per session and scenario, CSV export"
ORDER = 41


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop history``."""
    parser.add_argument(
        "--trainee",
        default=None,
        metavar="NAME",
        help="whose runs (default: the settings' trainee, else the login name)",
    )
    parser.add_argument(
        "--everyone", action="store_true", help="the runs of every trainee (not with --trainee)"
    )
    parser.add_argument("--scenario", default=None, metavar="NAME", help="only this scenario")
    parser.add_argument(
        "--csv",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the runs to FILE as CSV ('-' for stdout) instead of the table",
    )
    parser.add_argument(
        "--db",
        type=Path,
        default=None,
        metavar="FILE",
        help="history database (default $XDG_DATA_HOME/hapteleop/training.db, "
        "~/.local/share/hapteleop/training.db)",
    )


def run(args: argparse.Namespace) -> int:
    """Print the table, or write the CSV."""
    from drone_link.cli.arguments import output_file
    from station.errors import StationError
    from station.settings import load_settings
    from station.training.history import (
        TrainingHistory,
        default_trainee,
        history_path,
        write_csv,
    )

    if args.everyone and args.trainee is not None:
        raise StationError("--everyone and --trainee exclude each other")
    path = args.db or history_path()
    if args.db is not None and not path.is_file():
        raise StationError(f"{path}: no such history database")
    trainee = None
    if not args.everyone:
        trainee = default_trainee(args.trainee or load_settings().trainee)
    with TrainingHistory(path) as history:
        rows = history.rows(trainee, args.scenario)
    if args.csv is not None:
        if str(args.csv) == "-":
            write_csv(rows, sys.stdout)
        else:
            with open(output_file(args.csv), "w", encoding="utf-8", newline="") as out:
                write_csv(rows, out)
            print(f"{len(rows)} runs written to {args.csv}", file=sys.stderr)
        return 0
    who = "everyone" if trainee is None else trainee
    if not rows:
        print(f"no training runs of {who} in {path}")
        return 0
    print(f"training runs of {who} ({path}):")
    print(f"  {'when (UTC)':<19}  {'trainee':<12} {'scenario':<10} {'points':>6}  "
          f"{'done':>4}  {'time':>7}  {'coll.':>5}  {'near':>4}  {'clear.':>6}")  # fmt: skip
    for r in rows:
        s = r.score
        done = "yes" if s.completed else f"{100 * s.progress:.0f}%"
        when = r.finished_utc.replace("T", " ")[:19]
        print(
            f"  {when:<19}  {r.trainee[:12]:<12} {s.scenario[:10]:<10} {s.points:6.1f}  "
            f"{done:>4}  {s.time_s:6.1f}s  {s.collisions:5d}  {s.near_misses:4d}  "
            f"{s.min_clearance_m:5.2f}m"
        )
    return 0
