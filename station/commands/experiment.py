"""``hapteleop experiment``: the paper's §4 experiment through the real processes (simulated
drone, haptic loop with a scripted mock hand, recorder), then its summary and figures 6–8."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drone_link.cli.arguments import LINK_DELAY_HELP, float_in, link_delay
from drone_link.cli.simulator_options import add_simulator_options
from station.commands._options import add_passivity_option, add_via_option

NAME = "experiment"
HELP = "the paper's §4 experiment through the station's processes: flight.mcap, summary, figures"
ORDER = 35


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop experiment``."""
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    add_simulator_options(parser, camera=False, estimator_both=True)
    add_via_option(parser)
    parser.add_argument(
        "--link-delay", type=link_delay, metavar="MS[,JITTER_MS[,LOSS_PCT]]", help=LINK_DELAY_HELP
    )
    add_passivity_option(parser)
    parser.add_argument(
        "--k-e",
        type=float_in(0.0, unit="N/m"),
        metavar="N_PER_M",
        help="the force cue's mismatch gain K_e [N/m] (default: the lab's 100; a stiffer cue "
        "to test the passivity layer, docs/teleop_delay.md)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite an earlier run in DIR")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """Fly, analyse, print the summary as JSON on stdout (with ``--estimator both``, each
    pipeline into its own subfolder, and both summaries keyed by estimator)."""
    from drone_link.cli.simulator_options import estimator_runs
    from station.experiment import ExperimentConfig, run_experiment
    from station.teleop.force_cue import ForceCueParams
    from station.training_sim import check_arena

    check_arena(args.arena)

    def progress(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    runs = estimator_runs(args, args.out)
    summaries = {}
    for estimator, out in runs:
        config = ExperimentConfig(
            out_dir=out,
            seed=args.seed,
            via=args.via,
            fc_speed=args.fc_speed,
            velocity_source=args.velocity_source,
            estimator=estimator,
            latency=args.latency,
            odometry_time=args.odometry_time,
            arena=args.arena,
            vehicle=args.vehicle,
            overwrite=args.force,
            link_delay=args.link_delay,
            passivity=args.passivity,
            cue=ForceCueParams() if args.k_e is None else ForceCueParams(k_e_N_per_m=args.k_e),
        )
        summaries[estimator] = run_experiment(config, progress)
    print(json.dumps(summaries if len(runs) > 1 else summaries[runs[0][0]], indent=2))
    return 0
