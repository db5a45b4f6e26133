"""Command-line options shared by the commands that run the simulated drone (``drone``,
``simulate``, ``experiment``, ``train``), so they read the same everywhere, and the one place
that turns them into a :class:`~drone_link.sim.simulated_drone.SimConfig`."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from drone_link.cli.arguments import SEED_MAX, seed
from drone_link.vehicle import DEFAULT_VEHICLE

if TYPE_CHECKING:
    from drone_link.sim.simulated_drone import SimConfig

CAMERA_SIZES = ("320x240", "640x480")


def add_simulator_options(
    parser: argparse.ArgumentParser,
    *,
    arena_default: str | None = "paper",
    camera: bool = True,
    velocity_source: bool = True,
) -> None:
    """``--vehicle``, ``--arena``, ``--seed`` and (optionally) ``--velocity-source`` and
    ``--camera``."""
    where = "default: settings" if arena_default is None else f"default {arena_default}"
    parser.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        metavar="NAME|FILE",
        help="vehicle description: a name in assets/vehicles (mk_quadro, quad250_d435) or a "
        f".json file (default {DEFAULT_VEHICLE}, the paper's MK-Quadro with the Xtion)",
    )
    parser.add_argument(
        "--arena", default=arena_default, help=f"arena name in assets/arenas or a file ({where})"
    )
    if velocity_source:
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
            choices=CAMERA_SIZES,
            default=None,
            help="camera resolution (default: the vehicle's; 320x240 for mk_quadro, the "
            "Xtion's QVGA mode)",
        )


def sim_config_from_args(args: argparse.Namespace, **overrides: Any) -> SimConfig:
    """The simulator configuration of the shared options (vehicle loaded and validated)."""
    from drone_link.sim.simulated_drone import SimConfig, VelocitySource
    from drone_link.vehicle.description import load_vehicle

    camera = getattr(args, "camera", None)
    size = None if camera is None else tuple(int(v) for v in camera.split("x"))
    return SimConfig(
        arena=args.arena,
        vehicle=load_vehicle(args.vehicle),
        camera_size=size,  # type: ignore[arg-type]
        velocity_source=VelocitySource(getattr(args, "velocity_source", "estimate")),
        **overrides,
    )
