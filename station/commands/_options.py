"""Options of the station's commands that the drone side has no use for."""

from __future__ import annotations

import argparse


def add_passivity_option(parser: argparse.ArgumentParser) -> None:
    """``--passivity off|observer|tank|auto`` (the force cue's passivity layer under delay)."""
    from station.teleop.passivity import PassivityMode

    parser.add_argument(
        "--passivity",
        type=PassivityMode,
        choices=list(PassivityMode),
        default=PassivityMode.AUTO,
        help="keep the force cue passive under delay: a passivity observer/controller, an "
        "energy tank, or the tank once the measured round trip exceeds 50 ms (auto, "
        "default); docs/haptics.md",
    )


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
