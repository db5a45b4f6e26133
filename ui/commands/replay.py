"""``hapteleop replay FILE.mcap``: the station's panels driven from a flight log.

Opens a window (camera view, whole-flight plots, haptic panel, link and vehicle panel, timeline
with markers). With
``--export-csv`` and/or ``--screenshot`` it writes the plotted series / a picture at ``--at``
and exits without showing a window (the CSV needs no display at all).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from drone_link.cli.arguments import float_in, output_file

if TYPE_CHECKING:
    from station.replay.replay_model import ReplayModel

NAME = "replay"
HELP = "replay a flight log in the station's panels (timeline, speeds ±0.1–10×, CSV/PNG export)"
ORDER = 50

PANELS = ("window", "plots", "camera", "map")
MAX_WINDOW_S = 600.0
"""Widest ``--window`` [s], the settings' limit of the plot window."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="flight log (.mcap) written by the station")
    parser.add_argument(
        "--at",
        type=str,
        default=None,
        metavar="T",
        help="start at log time T (seconds, m:ss or h:mm:ss; default: start)",
    )
    parser.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="playback speed, ±0.1 to ±10 (negative = reverse; default 1)",
    )
    parser.add_argument("--play", action="store_true", help="start playing at once")
    parser.add_argument(
        "--window",
        type=float_in(0.0, MAX_WINDOW_S, low_open=True, unit="s"),
        default=None,
        metavar="S",
        help=f"plotted window [s], at most {MAX_WINDOW_S:g} (default: the settings' plot window)",
    )
    parser.add_argument(
        "--export-csv",
        type=Path,
        default=None,
        metavar="CSV",
        help="write the plotted series of the window at --at to CSV and exit",
    )
    parser.add_argument(
        "--screenshot",
        type=Path,
        default=None,
        metavar="PNG",
        help="render the window at --at offscreen to PNG and exit",
    )
    parser.add_argument(
        "--panel",
        choices=PANELS,
        default="window",
        help="what --screenshot shows (default: the whole window)",
    )
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="read the whole flight's plotted series from the log, without the cache kept "
        "under $XDG_CACHE_HOME/hapteleop/replay (~/.cache/...) since its first open",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def _progress(quiet: bool) -> Callable[[float], None] | None:
    if quiet:
        return None

    def show(fraction: float) -> None:
        print(
            f"\rreplay: loading the plotted window {100 * fraction:3.0f} %",
            end="",
            file=sys.stderr,
            flush=True,
        )

    return show


def _warn(text: str) -> None:
    """A warning of the replay (a damaged chunk skipped) on stderr, over any progress line."""
    print(f"\rreplay: {text}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from station.replay.export import write_series_csv
    from station.replay.playback_clock import ReplayError, parse_time
    from station.replay.replay_model import ReplayConfig, ReplayModel
    from station.replay.series_cache import default_cache_dir
    from station.settings import load_settings

    for out in (args.export_csv, args.screenshot):
        if out is not None:
            output_file(out)
    settings = load_settings()
    window_s = settings.plot_window_s if args.window is None else args.window
    interactive = args.export_csv is None and args.screenshot is None
    if interactive and not (
        os.environ.get("DISPLAY")
        or os.environ.get("WAYLAND_DISPLAY")
        or os.environ.get("QT_QPA_PLATFORM")
    ):
        raise ReplayError(
            "no display to open a window on (set DISPLAY, or use --export-csv / --screenshot)"
        )
    cache_dir = None if args.no_cache else default_cache_dir()
    config = ReplayConfig(window_s=window_s, cache_dir=cache_dir)
    replay = ReplayModel(args.file, config, warn=_warn)
    try:
        replay.playback.set_speed(args.speed)
        if args.at is not None:
            replay.seek(parse_time(args.at))
        if not interactive:
            replay.complete_window(_progress(args.quiet))
            if not args.quiet:
                print(file=sys.stderr)
        if args.export_csv is not None:
            t = replay.position_s
            n = write_series_csv(args.export_csv, replay.telemetry, t - window_s, t)
            print(
                f"replay: {n} samples of [{t - window_s:.3f}, {t:.3f}] s written to "
                f"{args.export_csv}"
            )
        if args.screenshot is None and not interactive:
            replay.close()
            return 0
    except BaseException:
        replay.close()
        raise
    return _show(args, replay)


def _show(args: argparse.Namespace, replay: ReplayModel) -> int:
    if args.screenshot is not None:
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from ui.app import make_application
    from ui.replay_window import ReplayWindow

    app = make_application()
    window = ReplayWindow(
        replay,
        start_timer=args.screenshot is None,
    )
    if args.screenshot is not None:
        window.show()
        app.processEvents()
        window.refresh()
        app.processEvents()
        ok = window.save_png(args.screenshot, args.panel)
        window.close()
        if not ok:
            raise OSError(f"could not write {args.screenshot}")
        print(f"replay: {args.panel} at t = {replay.position_s:.3f} s saved to {args.screenshot}")
        return 0
    if args.play:
        replay.playback.play()
    window.show()
    return int(app.exec())
