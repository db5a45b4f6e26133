"""The drift after take-off (docs/estimation.md, "The drift after take-off"): per second of
17–28 s of a ``simulate --scenario paper`` flight log, the true velocity against the operator's
command in H (RMSE and mean per axis) and the estimated roll and pitch minus the true ones; with
``--seeds``, the simulator's IMU offsets of those seeds (what the board's calibration left) and
the tilt error g·b / k_P they give the lab's complementary filter (k_I = 0).

    .venv/bin/python scripts/tilt_drift.py LOG [LOG ...] [--seeds 0,1,2,3,4]
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from drone_link.estimation.complementary import ComplementaryParams
from drone_link.flightlog.reader import FlightLogReader
from drone_link.frames import GRAVITY
from drone_link.messages import Command, Estimate, GroundTruth
from drone_link.sim.imu import ImuModel

SECONDS = (17, 18, 19, 20, 21, 22, 24, 26, 28)
"""Bounds [s] of the windows: hover after the take-off, the command's step at 20 s, the drive."""


def per_second(log: Path) -> None:
    """Print the windows of :data:`SECONDS` for one flight log."""
    gt, est, cmd = [], [], []
    topics = (GroundTruth.TOPIC, Estimate.TOPIC, Command.TOPIC)
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages(topics=topics):
            m = entry.message
            if isinstance(m, GroundTruth):
                gt.append((m.t, *m.v, m.roll, m.pitch))
            elif isinstance(m, Estimate):
                est.append((m.t, m.roll, m.pitch))
            elif isinstance(m, Command):
                cmd.append((m.t, *m.v_des))
    g, e, c = np.array(gt), np.array(est), np.array(cmd)
    t = g[:, 0]
    v_cmd = np.stack([np.interp(t, c[:, 0], c[:, i], left=0.0) for i in (1, 2, 3)], axis=1)
    tilt = np.stack([np.interp(t, e[:, 0], e[:, i]) for i in (1, 2)], axis=1)
    print(log)
    print("  window   RMSE x / y vs command   mean x / y   est − true roll / pitch [°]")
    for a, b in itertools.pairwise(SECONDS):
        m = (t >= a) & (t < b)
        err = g[m, 1:3] - v_cmd[m, :2]
        rmse, mean = np.sqrt(np.mean(err**2, axis=0)), np.mean(err, axis=0)
        off = np.degrees(np.mean(tilt[m] - g[m, 4:6], axis=0))
        print(
            f"  {a}–{b} s   {rmse[0]:.3f} / {rmse[1]:.3f}   {mean[0]:+.3f} / {mean[1]:+.3f}"
            f"   {off[0]:+.2f} / {off[1]:+.2f}"
        )


def imu_offsets(seeds: list[int]) -> None:
    """The simulator's IMU offsets of each seed (the first draws of its generator, as the
    simulated drone makes them) and the tilt error of the lab's filter at rest."""
    k_p = ComplementaryParams().k_p
    for seed in seeds:
        bias = ImuModel(np.random.default_rng(seed)).bias
        gyro = np.degrees(bias[:3])
        tilt = np.degrees(bias[:2] / k_p)
        accel = GRAVITY * np.sin(bias[:2] / k_p)
        print(
            f"seed {seed}: gyro offset {gyro[0]:+.2f} / {gyro[1]:+.2f} / {gyro[2]:+.2f} °/s, "
            f"tilt error b/k_P roll {tilt[0]:+.2f}° pitch {tilt[1]:+.2f}°, "
            f"g·sin(b/k_P) {accel[0]:+.3f} / {accel[1]:+.3f} m/s²"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("logs", nargs="*", type=Path, help="simulate --scenario paper logs")
    parser.add_argument("--seeds", default="", help="comma-separated seeds to show offsets of")
    args = parser.parse_args()
    for log in args.logs:
        per_second(log)
    if args.seeds:
        imu_offsets([int(s) for s in args.seeds.split(",")])
    if not args.logs and not args.seeds:
        parser.error("give flight logs, --seeds, or both")


if __name__ == "__main__":
    main()
