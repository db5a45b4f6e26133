"""Ablation of the velocity estimators on the paper scenario: paper vs fused, latency on vs off,
seeds 0–4 (docs/estimation.md, "Ablation"). Runs ``hapteleop simulate`` in batch mode, one
process per flight (minutes each), and prints a Markdown table.

    .venv/bin/python scripts/ablation_estimators.py --out /tmp/ablation [--jobs 2]
        [--seeds 0,1,2,3,4] [--estimators paper,paper-lead,fused] [--latencies default,none]

Flights whose ``summary.json`` already exists in ``OUT/ESTIMATOR_LATENCY_sSEED`` are not flown
again (delete the folder to re-fly), so an interrupted run resumes. Per flight: the velocity
RMSE estimate vs truth per axis in flight (``summary.json``), the drive phase (20–28 s: the
per-second RMSE of the true velocity against the command, worst second and axis; the same from
21 s, after the command's step at 20 s; and from 21 s against what the tracker was asked,
command + v_obs), collisions, and the v_obs peaks of the scenario's pushes (two in 28–32 s,
then at 41 and 46 s), during each push and in the 1.5 s after its release (a rebound).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from drone_link.flightlog.reader import FlightLogReader
from drone_link.messages import Command, GroundTruth, Obstacle
from drone_link.sim.scenarios import get_scenario

DRIVE_S = (20.0, 28.0)
RELEASE_S = 1.5
"""A push's rebound is looked for up to this long after its command ends [s]."""


def pushes_s() -> list[tuple[float, float]]:
    """(start, end) [s] of the paper scenario's pushes (command segments ≥ 0.3 m/s)."""
    segments = get_scenario("paper").segments
    return [(c.t_start, c.t_end) for c in segments if np.linalg.norm(c.v_des_H) >= 0.3]


def fly(out: Path, estimator: str, latency: str, seed: int) -> Path:
    """One ``hapteleop simulate`` flight into ``out`` (skipped when already flown)."""
    if (out / "summary.json").exists():
        return out
    cmd = [
        sys.executable, "-m", "station.cli", "simulate", "--scenario", "paper",
        "--estimator", estimator, "--latency", latency, "--seed", str(seed),
        "--out", str(out), "--force", "--quiet",
    ]  # fmt: skip
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return out


def drive_and_pushes(log: Path) -> dict[str, Any]:
    """Drive-phase tracking [m/s] and v_obs peaks [m/s] of one flight log."""
    gt: list[tuple[float, ...]] = []
    cmd: list[tuple[float, ...]] = []
    obs: list[tuple[float, ...]] = []
    topics = (GroundTruth.TOPIC, Command.TOPIC, Obstacle.TOPIC)
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages(topics=topics):
            msg = entry.message
            if isinstance(msg, GroundTruth):
                gt.append((msg.t, *msg.v))
            elif isinstance(msg, Command):
                cmd.append((msg.t, *msg.v_des))
            elif isinstance(msg, Obstacle):
                obs.append((msg.t, *msg.v_obs))
    g, c, o = np.array(gt), np.array(cmd), np.array(obs)
    t = g[:, 0]
    v_cmd = np.stack([np.interp(t, c[:, 0], c[:, i], left=0.0) for i in (1, 2, 3)], axis=1)
    held = np.clip(np.searchsorted(o[:, 0], t, side="right") - 1, 0, len(o) - 1)
    v_des = v_cmd + o[held, 1:4]  # what the tracker was asked: v*_des + v_obs (held)
    per_second, per_second_v_des = [], []
    for s in np.arange(*DRIVE_S):
        m = (t >= s) & (t < s + 1.0)
        per_second.append(np.sqrt(np.mean((g[m, 1:4] - v_cmd[m]) ** 2, axis=0)).tolist())
        per_second_v_des.append(np.sqrt(np.mean((g[m, 1:4] - v_des[m]) ** 2, axis=0)).tolist())
    ps, pd = np.array(per_second), np.array(per_second_v_des)
    speed = np.linalg.norm(o[:, 1:4], axis=1)

    def peak(a: float, b: float) -> float:
        return float(speed[(o[:, 0] >= a) & (o[:, 0] < b)].max(initial=0.0))

    pushes = pushes_s()
    peaks = [peak(a, b) for a, b in pushes]
    releases = [peak(b, b + RELEASE_S) for _, b in pushes]
    return {
        "drive_per_second_rmse_mps": per_second,
        "drive_worst_mps": float(ps.max()),
        "drive_settled_worst_mps": float(ps[1:].max()),
        "drive_v_des_settled_worst_mps": float(pd[1:].max()),
        "v_obs_peaks_mps": peaks,
        "v_obs_release_peaks_mps": releases,
    }


def result(out: Path) -> dict[str, Any]:
    """``summary.json`` of a flight with its drive-phase and push figures."""
    summary: dict[str, Any] = json.loads((out / "summary.json").read_text())
    summary.update(drive_and_pushes(out / "flight.mcap"))
    return summary


def table(results: list[dict]) -> str:
    """The Markdown table: one row per estimator and latency, figures over the seeds."""
    lines = [
        "| estimator | latency | seeds | velocity RMSE x / y / z, worst seed [m/s] | drive: worst "
        "second vs command, all / from 21 s; vs command + v_obs from 21 s; worst seed [m/s] | "
        "collisions (flights) | v_obs peaks during the pushes; after their release, median "
        "over seeds [m/s] |",
        "|---|---|---|---|---|---|---|",
    ]
    keys = sorted({(r["estimator"], r["latency"]) for r in results}, reverse=True)
    for est, lat in keys:
        rs = [r for r in results if (r["estimator"], r["latency"]) == (est, lat)]
        rmse = [max(r["velocity_rmse_mps"][a] for r in rs) for a in "xyz"]
        drive = max(r["drive_worst_mps"] for r in rs)
        settled = max(r["drive_settled_worst_mps"] for r in rs)
        asked = max(r["drive_v_des_settled_worst_mps"] for r in rs)
        hits = sum(1 for r in rs if r["collisions"] > 0)
        peaks = np.median(np.array([r["v_obs_peaks_mps"] for r in rs]), axis=0)
        releases = np.median(np.array([r["v_obs_release_peaks_mps"] for r in rs]), axis=0)
        seeds = ",".join(str(r["seed"]) for r in sorted(rs, key=lambda r: r["seed"]))
        lines.append(
            f"| {est} | {lat} | {seeds} | {rmse[0]:.3f} / {rmse[1]:.3f} / {rmse[2]:.3f} | "
            f"{drive:.3f} / {settled:.3f}; {asked:.3f} | {hits} | "
            + " / ".join(f"{p:.2f}" for p in peaks)
            + "; "
            + " / ".join(f"{p:.2f}" for p in releases)
            + " |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder of the flights")
    parser.add_argument("--jobs", type=int, default=1, help="flights at once (default 1)")
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--estimators", default="paper,paper-lead,fused")
    parser.add_argument("--latencies", default="default,none")
    args = parser.parse_args()
    runs = [
        (args.out / f"{e}_{lat}_s{s}", e, lat, int(s))
        for e in args.estimators.split(",")
        for lat in args.latencies.split(",")
        for s in args.seeds.split(",")
    ]
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        done = list(pool.map(lambda run: fly(*run), runs))
    results = [result(out) for out in done]
    (args.out / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    for r in sorted(results, key=lambda r: (r["estimator"], r["latency"], r["seed"])):
        rm = r["velocity_rmse_mps"]
        print(
            f"{r['estimator']:5s} {r['latency']:7s} seed {r['seed']}: RMSE "
            f"{rm['x']:.3f}/{rm['y']:.3f}/{rm['z']:.3f}, drive {r['drive_worst_mps']:.3f} / "
            f"{r['drive_settled_worst_mps']:.3f}; {r['drive_v_des_settled_worst_mps']:.3f}, "
            f"collisions {r['collisions']}, v_obs peaks "
            + "/".join(f"{p:.2f}" for p in r["v_obs_peaks_mps"])
            + ", after release "
            + "/".join(f"{p:.2f}" for p in r["v_obs_release_peaks_mps"]),
            file=sys.stderr,
        )
    print(table(results))


if __name__ == "__main__":
    main()
