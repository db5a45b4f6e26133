"""``hapteleop recover``: rebuild the index of a flight log that a crash left truncated, or a
complete one without its damaged chunks (those that fail their CRC)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drone_link.cli.arguments import input_file, output_file

NAME = "recover"
HELP = "rebuild the index of a truncated flight log (keeps every complete chunk)"
ORDER = 71


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="truncated flight log (.mcap); never modified")
    parser.add_argument(
        "--out",
        type=Path,
        help="recovered file to write (default: FILE with .recovered.mcap beside it)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="overwrite --out if it exists; rewrite FILE even if it is complete",
    )


def default_output(path: Path) -> Path:
    """``flight.mcap`` → ``flight.recovered.mcap`` in the same directory."""
    return path.with_name(path.stem + ".recovered.mcap")


class _Progress:
    """A percentage on stderr, redrawn when it changes."""

    def __init__(self) -> None:
        self.shown = -1
        self.finished = False

    def __call__(self, done: int, total: int) -> None:
        pct = 100 * done // max(total, 1)
        if not self.finished and (pct != self.shown or done >= total):
            self.shown = pct
            self.finished = done >= total
            end = "\n" if done >= total else ""
            sys.stderr.write(f"\rrecovering: {pct:3d} % of {total / 1e6:.1f} MB{end}")
            sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from drone_link.flightlog import FlightLogReader, has_index, recover

    src = input_file(args.file)
    with open(src, "rb") as f:
        complete = has_index(f)
    if complete and not args.force:
        with FlightLogReader(src) as reader:
            complete = not reader.damaged_chunks()
    if complete and not args.force:
        print(f"{src} is complete (it has its index) and every chunk is intact: nothing to recover")
        return 0
    out = output_file(args.out or default_output(src))
    if out.exists() and not args.force:
        raise FileExistsError(f"{out} exists (use --force to overwrite it, or --out)")
    report = recover(src, out, overwrite=args.force, progress=_Progress())
    with FlightLogReader(out) as reader:
        stats = reader.summary().statistics
    start_s, end_s = (
        (stats.message_start_time * 1e-9, stats.message_end_time * 1e-9) if stats else (0.0, 0.0)
    )
    lost = report.source_bytes - report.good_bytes
    print(
        f"recovered {report.messages:,} messages on {len(report.topics)} topics, "
        f"t = {start_s:.3f} – {end_s:.3f} s, "
        f"{report.metadata_records} metadata records, into {out}"
    )
    if lost and not report.was_complete:
        print(f"dropped the last {lost:,} bytes of {src} ({report.stop_reason or 'incomplete'})")
    for damage in report.damaged:
        print(f"left out damaged {damage.describe()}")
    if report.orphaned_messages:
        print(
            f"left out {report.orphaned_messages:,} messages whose channel was defined in a "
            "damaged chunk"
        )
    return 0
