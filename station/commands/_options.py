"""Options of the station's commands that the drone side has no use for."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from station.processes.foxglove_server import FoxgloveConfig


def add_passivity_option(parser: argparse.ArgumentParser) -> None:
    """``--passivity off|observer|tank|auto`` (the force cue's passivity layer under delay)."""
    from station.teleop.passivity_mode import PassivityMode

    parser.add_argument(
        "--passivity",
        type=PassivityMode,
        choices=list(PassivityMode),
        default=PassivityMode.AUTO,
        help="keep the force cue passive under delay: a passivity observer/controller, an "
        "energy tank, or the tank once the measured round trip exceeds 50 ms (auto, "
        "default); docs/haptics.md",
    )


FOXGLOVE_PORT = 8765
"""Foxglove's usual WebSocket port (the app's *Open connection* default)."""


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a TCP port is 1–65535, got {text!r}")
    return port


def add_foxglove_options(parser: argparse.ArgumentParser) -> None:
    """``--foxglove [PORT]`` and ``--foxglove-host HOST``: the live view in Foxglove."""
    parser.add_argument(
        "--foxglove",
        type=_port,
        nargs="?",
        const=FOXGLOVE_PORT,
        default=None,
        metavar="PORT",
        help=f"serve the live topics to Foxglove over its WebSocket protocol on PORT (default "
        f"{FOXGLOVE_PORT}), with the flight log's schemas; needs the 'foxglove' extra "
        "(docs/gui.md)",
    )
    parser.add_argument(
        "--foxglove-host",
        default="127.0.0.1",
        metavar="HOST",
        help="address the Foxglove server binds (default 127.0.0.1, this machine only; "
        "0.0.0.0 serves every network interface)",
    )


def foxglove_config(args: argparse.Namespace) -> FoxgloveConfig | None:
    """The live view the options ask for (None without ``--foxglove``); raises
    :class:`~station.processes.foxglove_server.FoxgloveError` at once when ``foxglove-sdk``
    is missing."""
    from station.processes.foxglove_server import FoxgloveConfig, check_available

    if args.foxglove is None:
        return None
    check_available()
    return FoxgloveConfig(port=args.foxglove, host=args.foxglove_host)


def add_via_option(parser: argparse.ArgumentParser) -> None:
    """``--via sim|mavlink`` (the simulated drone behind the link, or the real-vehicle path)
    and ``--fc-speed FACTOR`` (fc-sim's pace)."""
    from drone_link.cli.arguments import float_in
    from station.processes.drone_via import DroneVia

    parser.add_argument(
        "--via",
        type=DroneVia,
        choices=list(DroneVia),
        default=DroneVia.SIM,
        help="sim: the simulated drone (hapteleop drone --sim, default); mavlink: the simulated "
        "PX4-like flight controller (hapteleop fc-sim) and the MAVLink bridge to it "
        "(hapteleop drone --fc), the real vehicle's path (docs/real_vehicle.md)",
    )
    parser.add_argument(
        "--fc-speed",
        type=float_in(0.0, 1.0, low_open=True),
        default=1.0,
        metavar="FACTOR",
        help="with --via mavlink: fc-sim's board seconds per wall second (fc-sim --speed; "
        "default 1, real time; 0.25-0.5 on a loaded host, docs/real_vehicle.md)",
    )
