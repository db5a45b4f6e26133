"""``hapteleop simulate``: fly a scripted scenario on the simulated drone in batch mode and
write its flight log and summary."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drone_link.cli.arguments import CommandError, float_in, output_dir
from drone_link.cli.simulator_options import add_simulator_options

NAME = "simulate"
HELP = "fly a scripted scenario on the simulated drone; write flight.mcap and summary.json"
ORDER = 30

MAX_DURATION_S = 3600.0
"""Longest ``--duration`` [s] (an hour of flight is about an hour of computing)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hapteleop simulate``."""
    parser.add_argument("--scenario", default="paper", help="hover, paper or box_approach")
    parser.add_argument(
        "--duration",
        type=float_in(0.0, MAX_DURATION_S, low_open=True, unit="s"),
        default=None,
        metavar="S",
        help=f"seconds, at most {MAX_DURATION_S:g} (default: the scenario's)",
    )
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    add_simulator_options(parser, estimator_both=True)
    parser.add_argument("--no-avoidance", action="store_true", help="disable obstacle avoidance")
    parser.add_argument(
        "--lossless", action="store_true", help="record every camera frame losslessly"
    )
    parser.add_argument("--force", action="store_true", help="overwrite an existing flight.mcap")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """Run the flight (both pipelines' with ``--estimator both``, into ``OUT/paper`` and
    ``OUT/fused``); print the summary as JSON on stdout (both, keyed by estimator)."""
    from drone_link.cli.simulator_options import estimator_runs
    from drone_link.sim.arena import load_arena

    out: Path = output_dir(args.out)
    load_arena(args.arena)
    runs = estimator_runs(args, out)
    summaries = {estimator: _fly(args, run_out, estimator) for estimator, run_out in runs}
    both = len(runs) > 1
    print(json.dumps(summaries if both else summaries[runs[0][0]], indent=2))
    return 0


def _fly(args: argparse.Namespace, out: Path, estimator: str) -> dict[str, object]:
    """One flight into ``out`` on ``estimator``; returns its summary (also in summary.json)."""
    from drone_link.cli.simulator_options import sim_config_from_args
    from drone_link.evaluation.flight_score import run_scenario
    from drone_link.flightlog.writer import FlightLogWriter, WriterOptions
    from drone_link.sim.scenarios import get_scenario

    config = sim_config_from_args(
        args, estimator=estimator, avoidance_enabled=not args.no_avoidance
    )
    scenario = get_scenario(args.scenario, config.vehicle.mount.heading_rad)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "flight.mcap"
    if log_path.exists() and not args.force:
        raise CommandError(f"{log_path} exists (use --force to overwrite)")
    metadata = {
        "scenario": scenario.name,
        "seed": str(args.seed),
        "velocity_source": args.velocity_source,
        "estimator": config.estimator.kind.value,
        "latency": config.latency.preset,
        "odometry_time": config.latency.odometry_timing.value,
        "arena": args.arena,
        "camera": f"{config.camera.width}x{config.camera.height}",
        "avoidance": str(not args.no_avoidance),
        "vehicle": config.vehicle.name,
        "vehicle_sha256": config.vehicle.sha256,
        "extrinsics_R_CQ": json.dumps(config.camera.mount.R_CQ.tolist()),
        "extrinsics_p_QC_Q": json.dumps(list(config.camera.mount.p_QC_Q)),
        "tracker_gains": json.dumps(
            {
                "k_p": config.vehicle.tracker.k_p,
                "k_i": config.vehicle.tracker.k_i,
                "k_d": config.vehicle.tracker.k_d,
            }
        ),
    }
    options = WriterOptions.lossless() if args.lossless else WriterOptions()

    def progress(t: float, duration: float) -> None:
        if not args.quiet:
            line = f"\rsimulate ({estimator}): {t:5.1f} / {duration:.1f} s"
            print(line, end="", file=sys.stderr, flush=True)

    with FlightLogWriter(log_path, options=options, metadata=metadata, overwrite=True) as log:
        sink = log.write_item

        summary = run_scenario(
            scenario, config, args.seed, sink, duration_s=args.duration, progress=progress
        )
    if not args.quiet:
        print(file=sys.stderr)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
