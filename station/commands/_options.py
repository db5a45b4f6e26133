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
