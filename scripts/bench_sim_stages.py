"""Where the simulator's CPU goes, stage by stage: one batch flight in this process with CPU
timers (``time.process_time``) around the stages of :class:`SimulatedDrone`.

    .venv/bin/python scripts/bench_sim_stages.py [--scenario paper] [--duration 40] [--seed 0]

Flies the scenario with the default configuration (odometry on, 30 Hz camera) into a flight log
in a temporary folder, as ``hapteleop simulate`` does, and prints the CPU of the whole flight
and of each stage in ms per simulated second. Stages nest: ``camera frame`` holds the capture
(``render``, ``depth noise``), the odometry (``odometry``, with its ``frame pyramids`` and
``alignment``), the ``avoidance`` and the frames' flight-log records; ``telemetry`` holds the
small messages' records; ``flight log`` is every record of the flight. Timers cost ≈ 1 µs a call;
a py-spy profile gives the shares inside the stages.
"""

from __future__ import annotations

import argparse
import collections
import functools
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drone_link.control.obstacle_avoidance import ObstacleAvoidance
from drone_link.estimation.dvo.odometry import DenseRgbdOdometry
from drone_link.estimation.onboard import OnboardEstimator
from drone_link.flightlog.writer import FlightLogWriter, WriterOptions
from drone_link.sim import camera
from drone_link.sim.camera import RgbdCamera
from drone_link.sim.flight_runner import fly_scenario
from drone_link.sim.scenarios import get_scenario
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone

STAGES: tuple[tuple[Any, str, str], ...] = (
    (SimulatedDrone, "_camera", "camera frame"),
    (RgbdCamera, "render_view", "  render"),
    (camera, "measure_depth_mm", "  depth noise"),
    (OnboardEstimator, "measure_rgbd", "  odometry"),
    (DenseRgbdOdometry, "_make_frame", "    frame pyramids"),
    (DenseRgbdOdometry, "_align", "    alignment"),
    (ObstacleAvoidance, "update", "  avoidance"),
    (SimulatedDrone, "_telemetry", "telemetry"),
    (SimulatedDrone, "_control", "control"),
    (SimulatedDrone, "_physics", "physics (1 kHz loop)"),
)


def timed(f: Callable[..., Any], totals: collections.defaultdict[str, float], key: str) -> Callable:
    """``f`` adding its CPU time [s] to ``totals[key]``."""

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        try:
            return f(*args, **kwargs)
        finally:
            totals[key] += time.process_time() - t0

    return wrapper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--duration", type=float, default=40.0, help="simulated seconds")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    totals: collections.defaultdict[str, float] = collections.defaultdict(float)
    for owner, name, key in STAGES:
        setattr(owner, name, timed(getattr(owner, name), totals, key))
    config = SimConfig()
    scenario = get_scenario(args.scenario, config.vehicle.mount.heading_rad)
    with tempfile.TemporaryDirectory() as tmp:
        log = FlightLogWriter(Path(tmp) / "flight.mcap", options=WriterOptions(), metadata={})

        sink = timed(log.write_item, totals, "flight log")
        t0 = time.process_time()
        run = fly_scenario(scenario, config, args.seed, sink, duration_s=args.duration)
        log.close()
        total = time.process_time() - t0
    per_s = 1e3 / run.duration_s
    print(
        f"scenario {args.scenario}, seed {args.seed}, {run.duration_s:g} s simulated, "
        f"{run.frames} frames ({run.odometry_failures} odometry failures)"
    )
    print(f"{'whole flight':>22} {total * per_s:7.1f} ms per simulated s")
    for _, _, key in (*STAGES, (None, "", "flight log")):
        print(f"{key:<22} {totals[key] * per_s:7.1f}")


if __name__ == "__main__":
    main()
