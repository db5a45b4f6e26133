"""``hapteleop score``: the training score of a flight log, as the score card of ``train
--scenario`` shows it (the same code: :mod:`station.training.score`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "score"
HELP = "score a recorded training flight against its scenario (the train --scenario score card)"
ORDER = 40


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop score``."""
    parser.add_argument("file", type=Path, metavar="FLIGHT.mcap", help="flight log to score")
    parser.add_argument(
        "--scenario",
        default=None,
        metavar="NAME|FILE",
        help="training scenario to score against: a name in assets/scenarios or a .json file "
        "(default: the one the log's metadata names, written by train --scenario)",
    )
    parser.add_argument("--json", action="store_true", help="print the score as JSON")


def run(args: argparse.Namespace) -> int:
    """Print the score card (or its JSON) on stdout."""
    from station.training.score import score_lines, score_log

    score = score_log(args.file, args.scenario)
    if args.json:
        print(json.dumps(score.to_dict(), indent=2))
        return 0
    print(f"{args.file}: {score.scenario}, {score.points:.1f} points of 100")
    lines = score_lines(score)
    width = max(len(label) for label, _ in lines)
    for label, value in lines:
        print(f"  {label:<{width}}  {value}")
    return 0
