"""``hapteleop log-info``: what a flight log holds (topics, counts, rates, time span, metadata).

Every chunk is CRC-checked; damaged ones are listed and the exit code is then 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from drone_link.cli.arguments import input_file

NAME = "log-info"
HELP = "show the topics, message counts, time span and session metadata of a flight log"
ORDER = 70

_MAX_VALUE = 70


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="flight log (.mcap), complete or truncated")
    parser.add_argument(
        "--json", action="store_true", help="print everything as JSON (metadata in full)"
    )


def _short(value: str) -> str:
    value = " ".join(value.split())
    return value if len(value) <= _MAX_VALUE else value[: _MAX_VALUE - 1] + "…"


class _Progress:
    """The chunk check's percentage on stderr, redrawn when it changes, erased at the end."""

    def __init__(self) -> None:
        self.shown = -1

    def __call__(self, done: int, total: int) -> None:
        pct = 100 * done // max(total, 1)
        if pct != self.shown:
            self.shown = pct
            end = "\r\033[K" if done >= total else ""
            sys.stderr.write(f"\rchecking {total:,} chunks: {pct:3d} %{end}")
            sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from drone_link.flightlog import log_info

    info = log_info(input_file(args.file), _Progress() if sys.stderr.isatty() else None)
    if args.json:
        out = {
            "path": info.path,
            "size_bytes": info.size_bytes,
            "indexed": info.indexed,
            "library": info.library,
            "compression": info.compression,
            "chunk_count": info.chunk_count,
            "start_s": info.start_ns * 1e-9,
            "end_s": info.end_ns * 1e-9,
            "duration_s": info.duration_s,
            "message_count": info.message_count,
            "topics": [t.__dict__ for t in info.topics],
            "metadata": info.metadata,
            "damaged_chunks": [asdict(d) for d in info.damaged],
        }
        print(json.dumps(out, indent=2))
        return 1 if info.damaged else 0
    state = "indexed" if info.indexed else "TRUNCATED (no index)"
    chunks = f", {info.chunk_count} {'chunks' if info.indexed else 'complete chunks'}"
    print(
        f"{info.path}: {info.size_bytes / 1e6:.1f} MB, {state}, {info.compression}{chunks}, "
        f"written by {info.library or 'unknown'}"
    )
    if not info.indexed:
        print(
            "  showing the complete chunks only; "
            f"run `hapteleop recover {info.path}` to rebuild the index"
        )
    if info.damaged:
        lost = sum(d.messages for d in info.damaged)
        print(
            f"DAMAGED: {len(info.damaged)} chunk(s), {lost:,} messages lost; "
            f"run `hapteleop recover {info.path}` to rebuild the log without them"
        )
        for d in info.damaged:
            print(f"  {d.describe()}")
    print(
        f"time {info.start_ns * 1e-9:.3f} – {info.end_ns * 1e-9:.3f} s "
        f"({info.duration_s:.3f} s), {info.message_count:,} messages"
    )
    if info.topics:
        width = max(len(t.topic) for t in info.topics)
        swidth = max(len(t.schema) for t in info.topics)
        print(f"  {'topic':<{width}}  {'schema':<{swidth}}  {'count':>9}  {'rate':>10}")
        for t in info.topics:
            rate = f"{t.count / info.duration_s:.1f} Hz" if info.duration_s > 0 else "-"
            print(f"  {t.topic:<{width}}  {t.schema:<{swidth}}  {t.count:>9,}  {rate:>10}")
    for name, data in info.metadata.items():
        print(f"metadata {name}:")
        for key, value in data.items():
            print(f"  {key} = {_short(value)}")
    return 1 if info.damaged else 0
