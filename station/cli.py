"""Entry point of the ``hapteleop`` command: dispatches to :mod:`station.commands`
and :mod:`drone_link.commands`.

Exit codes: 0 success; 1 a user error at run time (one line on stderr); 2 a bad command line
(one line on stderr, from :class:`OneLineParser`); 130 interrupted; 141 (128 + SIGPIPE, what a
shell shows for ``yes | head``) when the reader of stdout or stderr went away
(``hapteleop log-info FILE | head``), quietly. Some commands give other codes (``device-info``:
2 for a loop below ``--min-rate``).
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import sys
from collections.abc import Sequence
from typing import NoReturn

from drone_link.errors import DroneLinkError
from haptics.errors import HapticsError
from station import commands
from station.errors import StationError

USER_ERRORS = (StationError, DroneLinkError, HapticsError, OSError)
"""Errors shown to the user as one plain line (no traceback)."""

EXIT_READER_GONE = 128 + signal.SIGPIPE
"""Exit code when stdout or stderr is a pipe that its reader closed."""


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line on stderr,
    ``PROG: error: MESSAGE``, exit 2 (argparse's own adds the usage, several lines for the
    longer commands; ``--help`` shows it)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one sub-parser per command module
    (:func:`station.commands.command_modules`)."""
    parser = OneLineParser(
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


def _reader_gone() -> bool:
    """True when stdout or stderr is a pipe whose reader has closed it (poll reports POLLERR
    on such a pipe)."""
    poller = select.poll()
    for fd in (1, 2):
        poller.register(fd, select.POLLOUT)
    return any(event & select.POLLERR for _, event in poller.poll(0))


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args._run(args) or 0)
    except USER_ERRORS as exc:
        if isinstance(exc, BrokenPipeError) and _reader_gone():
            raise
        print(f"hapteleop {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"hapteleop {args.command}: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the subcommand; see the module docstring for the exit codes."""
    parser = build_parser()
    try:
        try:
            return _run(parser.parse_args(argv))
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        # The standard handling (Python's signal module docs, "Note on SIGPIPE"): the
        # interpreter flushes stdout again at exit, so point both streams at /dev/null.
        devnull = os.open(os.devnull, os.O_WRONLY)
        for stream in (sys.stdout, sys.stderr):
            os.dup2(devnull, stream.fileno())
        return EXIT_READER_GONE


if __name__ == "__main__":
    sys.exit(main())
