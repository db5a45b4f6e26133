"""Command-line options shared by the commands that run the simulated drone (``drone``,
``simulate``, ``experiment``, ``train``), so they read the same everywhere."""

from __future__ import annotations

import argparse

from station.commands._arguments import SEED_MAX, seed


def add_simulator_options(
    parser: argparse.ArgumentParser, *, arena_default: str | None = "paper", camera: bool = True
) -> None:
    """``--arena``, ``--velocity-source``, ``--seed`` and (optionally) ``--camera``."""
    where = "default: settings" if arena_default is None else f"default {arena_default}"
    parser.add_argument(
        "--arena", default=arena_default, help=f"arena name in assets/arenas or a file ({where})"
    )
    parser.add_argument(
        "--velocity-source",
        choices=("estimate", "oracle"),
        default="estimate",
        help="what the drone's tracker flies on: its onboard estimate (default) or the truth",
    )
    parser.add_argument(
        "--seed", type=seed, default=0, help=f"simulator seed, 0 to {SEED_MAX} (default 0)"
    )
    if camera:
        parser.add_argument(
            "--camera",
            choices=("320x240", "640x480"),
            default="320x240",
            help="camera resolution (default 320x240, the Xtion's QVGA mode)",
        )
