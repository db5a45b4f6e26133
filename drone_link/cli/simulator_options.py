"""Command-line options shared by the commands that run the simulated drone (``drone``,
``simulate``, ``experiment``, ``train``), so they read the same everywhere, and the one place
that turns them into a :class:`~drone_link.sim.simulated_drone.SimConfig`."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drone_link.cli.arguments import SEED_MAX, seed
from drone_link.vehicle import DEFAULT_VEHICLE

if TYPE_CHECKING:
    from drone_link.sim.simulated_drone import SimConfig

CAMERA_SIZES = ("320x240", "640x480")
ESTIMATORS = ("paper", "paper-lead", "fused")
"""``--estimator`` choices: the values of
:class:`~drone_link.estimation.estimator_config.EstimatorKind` (spelled out so that ``--help``
does not load the estimator's compiled code)."""
BOTH = ("paper", "fused")
"""The pipelines ``--estimator both`` flies: the paper's as the lab tuned it and the fused one."""
LATENCIES = ("default", "none")
"""``--latency`` choices: :class:`~drone_link.sim.latency.LatencyPreset`."""
ODOMETRY_TIMINGS = ("budget", "measured")
"""``--odometry-time`` choices: :class:`~drone_link.sim.latency.OdometryTiming`."""


def add_simulator_options(
    parser: argparse.ArgumentParser,
    *,
    arena_default: str | None = "paper",
    camera: bool = True,
    estimator_both: bool = False,
) -> None:
    """``--vehicle``, ``--arena``, ``--velocity-source``, ``--estimator`` (with
    ``estimator_both`` also ``both``: the command flies each pipeline, :func:`estimator_runs`),
    ``--latency``, ``--odometry-time``, ``--seed`` and (optionally) ``--camera``."""
    where = "default: settings" if arena_default is None else f"default {arena_default}"
    parser.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        metavar="NAME|FILE",
        help="vehicle description: a name in assets/vehicles (mk_quadro, mk_quadro_portrait, "
        f"quad250_d435) or a .json file (default {DEFAULT_VEHICLE}, the paper's MK-Quadro with "
        "the Xtion)",
    )
    parser.add_argument(
        "--arena", default=arena_default, help=f"arena name in assets/arenas or a file ({where})"
    )
    parser.add_argument(
        "--velocity-source",
        choices=("estimate", "oracle"),
        default="estimate",
        help="what the drone's tracker flies on: its onboard estimate (default) or the truth",
    )
    both = " or both (each in its own subfolder OUT/paper, OUT/fused)" if estimator_both else ""
    parser.add_argument(
        "--estimator",
        choices=ESTIMATORS + (("both",) if estimator_both else ()),
        default="fused",
        help="velocity estimator: paper (eq. 1-5 with the lab's 1€ settings, as the paper flew), "
        "paper-lead (the same with 1€ f_min 2 Hz and the tracker's lead over the estimate's "
        "age, which flies with the delays; docs/estimation.md), "
        f"fused (the visual velocity aided by the accelerometer){both} (default fused)",
    )
    parser.add_argument(
        "--latency",
        choices=LATENCIES,
        default="default",
        help="delays of the real loop: default (camera over USB, odometry time, serial links "
        "to and from the low-level board, station link; docs/simulator.md) or none "
        "(default: default)",
    )
    parser.add_argument(
        "--odometry-time",
        choices=ODOMETRY_TIMINGS,
        default="budget",
        help="compute time of a frame's odometry with --latency default: budget (the onboard "
        "computer's fixed budget: repeatable) or measured (what each frame took here) "
        "(default budget)",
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


def estimator_runs(args: argparse.Namespace, out: Path) -> list[tuple[str, Path]]:
    """(estimator, output folder) of each flight: ``out`` for one estimator, ``out/paper`` and
    ``out/fused`` for ``--estimator both``."""
    if args.estimator == "both":
        return [(name, out / name) for name in BOTH]
    return [(args.estimator, out)]


def sim_config_from_args(
    args: argparse.Namespace, *, estimator: str | None = None, **overrides: Any
) -> SimConfig:
    """The simulator configuration of the shared options (vehicle loaded and validated);
    ``estimator`` (``paper`` or ``fused``) in place of ``--estimator``."""
    from drone_link.estimation.estimator_config import EstimatorConfig, EstimatorKind
    from drone_link.sim.latency import LatencyParams, LatencyPreset, OdometryTiming
    from drone_link.sim.simulated_drone import SimConfig, VelocitySource
    from drone_link.vehicle.description import load_vehicle

    camera = getattr(args, "camera", None)
    size = None if camera is None else tuple(int(v) for v in camera.split("x"))
    return SimConfig(
        arena=args.arena,
        vehicle=load_vehicle(args.vehicle),
        camera_size=size,  # type: ignore[arg-type]
        velocity_source=VelocitySource(args.velocity_source),
        estimator=EstimatorConfig.of_kind(EstimatorKind(estimator or args.estimator)),
        latency=LatencyParams.of_preset(
            LatencyPreset(args.latency), OdometryTiming(args.odometry_time)
        ),
        **overrides,
    )
