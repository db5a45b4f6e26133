"""Entry point of the ``hapteleop`` command: dispatches to :mod:`station.commands`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from drone_link.errors import DroneLinkError
from haptics.errors import HapticsError
from station import commands
from station.errors import StationError

USER_ERRORS = (StationError, DroneLinkError, HapticsError, OSError)
"""Errors shown to the user as one plain line (no traceback)."""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one sub-parser per module in :mod:`station.commands`."""
    parser = argparse.ArgumentParser(
        prog="hapteleop",
        description=(
            "Operator station for haptic teleoperation of a quadrotor that flies on its "
            "onboard IMU and RGB-D camera (Stegagno, Basile, Bülthoff, Franchi 2013)."
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in commands.command_modules():
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the subcommand; user errors become one line on stderr."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except USER_ERRORS as exc:
        print(f"hapteleop {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"hapteleop {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
