"""Real-time factor of the whole simulated drone (physics + IMU + rendering + estimation +
avoidance + control on one core), in batch mode, at both camera resolutions.

    .venv/bin/python scripts/bench_sim_loop.py [--duration 20] [--scenario paper]

Prints, per resolution, the median real-time factor over ``--repeats`` runs and the estimator's
frame rate; the 320×240 run is the baseline the 640×480 ratio is quoted against.
"""

from __future__ import annotations

import argparse
import statistics

from drone_link.sim.flight_runner import run_scenario
from drone_link.sim.scenarios import get_scenario
from drone_link.sim.simulated_drone import SimConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hover")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scenario = get_scenario(args.scenario)
    rows = []
    for width, height in ((320, 240), (640, 480)):
        config = SimConfig(camera_size=(width, height))
        rtf, fps = [], []
        for seed in range(args.repeats):
            summary = run_scenario(
                scenario, config, seed, lambda _msg: None, duration_s=args.duration
            )
            rtf.append(summary["realtime_factor"])
            fps.append(summary["estimator_fps"])
        rows.append((f"{width}x{height}", statistics.median(rtf), statistics.median(fps)))
    base = rows[0][1]
    print(f"scenario {args.scenario}, {args.duration:.0f} s simulated, median of {args.repeats}")
    print(f"{'camera':>9} {'real-time factor':>17} {'vs 320x240':>11} {'estimator fps':>14}")
    for name, rtf, fps in rows:
        print(f"{name:>9} {rtf:17.2f} {rtf / base:11.2f} {fps:14.1f}")


if __name__ == "__main__":
    main()
