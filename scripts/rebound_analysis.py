"""Where the v_obs peaks of the paper scenario come from: the pushes or the rebounds after their
release (docs/estimation.md, "The rebound after a push"). Reads one ``simulate --scenario
paper`` flight log; per push prints the largest ‖v_obs‖ while the push is commanded and in the
2 s after its release (up to the next push's start), with, at each peak, the number of
remembered obstacle points inside the avoidance's influence, their nearest clearance and the
elevation of the camera's optical axis; plots the same over 26–50 s.

    .venv/bin/python scripts/rebound_analysis.py LOG [LOG ...] [--out docs/figures/rebound.png]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from drone_link.control.obstacle_avoidance import AvoidanceParams
from drone_link.flightlog.reader import FlightLogReader
from drone_link.frames import R_QW_from_euler
from drone_link.messages import GroundTruth, Obstacle
from drone_link.vehicle.description import default_vehicle

RELEASE_S = 2.0
"""How long after a push's release its rebound is looked for [s]."""
WINDOW_S = (26.0, 50.0)


def series(log: Path) -> dict[str, np.ndarray]:
    """Per obstacle message: t [s], ‖v_obs‖ [m/s], remembered points inside the influence,
    their nearest clearance [m]; per ground truth: t [s], the optical axis' elevation [deg]."""
    vehicle = default_vehicle()
    radius = vehicle.airframe.body_radius_m
    influence = AvoidanceParams().influence_m
    R_CQ = vehicle.mount.R_CQ
    obs, axis = [], []
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages(topics=(Obstacle.TOPIC, GroundTruth.TOPIC)):
            m = entry.message
            if isinstance(m, Obstacle):
                p = np.array(m.points, dtype=float).reshape(-1, 3)
                clearance = np.linalg.norm(p, axis=1) - radius
                inside = clearance < influence
                nearest = float(clearance.min()) if len(p) else math.inf
                obs.append((m.t, float(np.linalg.norm(m.v_obs)), int(inside.sum()), nearest))
            elif isinstance(m, GroundTruth):
                z_W = R_QW_from_euler(m.roll, m.pitch, m.yaw) @ R_CQ[:, 2]
                axis.append((m.t, math.degrees(math.asin(float(z_W[2])))))
    o, a = np.array(obs), np.array(axis)
    return {"t_obs": o[:, 0], "v_obs": o[:, 1], "points": o[:, 2], "nearest": o[:, 3],
            "t_axis": a[:, 0], "elevation": a[:, 1]}  # fmt: skip


def peaks(s: dict[str, np.ndarray], pushes: list[tuple[float, float]]) -> list[dict]:
    """Per push, the ‖v_obs‖ peak during it and after its release, with what the avoidance saw."""
    out = []
    for k, (a, b) in enumerate(pushes):
        row: dict = {"push_s": (a, b)}
        after = min(b + RELEASE_S, pushes[k + 1][0]) if k + 1 < len(pushes) else b + RELEASE_S
        for name, (lo, hi) in (("push", (a, b)), ("release", (b, after))):
            m = np.flatnonzero((s["t_obs"] >= lo) & (s["t_obs"] < hi))
            i = m[np.argmax(s["v_obs"][m])]
            t = s["t_obs"][i]
            row[name] = {
                "t_s": float(t),
                "v_obs_mps": float(s["v_obs"][i]),
                "points": int(s["points"][i]),
                "nearest_m": float(s["nearest"][i]),
                "axis_elevation_deg": float(np.interp(t, s["t_axis"], s["elevation"])),
            }
        out.append(row)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("logs", type=Path, nargs="+", help="flight.mcap of simulate")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/rebound.png"))
    args = parser.parse_args()
    from drone_link.sim.scenarios import get_scenario

    pushes = [
        (c.t_start, c.t_end)
        for c in get_scenario("paper").segments
        if np.linalg.norm(c.v_des_H) >= 0.3
    ]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8.0, 7.0), sharex=True)
    for log in args.logs:
        s = series(log)
        label = log.parent.name
        print(f"{label}:")
        rows = peaks(s, pushes)
        above = sum(r["release"]["v_obs_mps"] > r["push"]["v_obs_mps"] for r in rows)
        print(f"  rebounds above their push: {above} of {len(rows)}")
        for row in rows:
            p, r = row["push"], row["release"]
            print(
                f"  push {row['push_s'][0]:.1f}-{row['push_s'][1]:.1f} s: peak {p['v_obs_mps']:.2f}"
                f" m/s at {p['t_s']:.2f} s ({p['points']} points, nearest {p['nearest_m']:.2f} m,"
                f" axis {p['axis_elevation_deg']:+.1f}°); after release {r['v_obs_mps']:.2f} m/s"
                f" at {r['t_s']:.2f} s ({r['points']} points, nearest {r['nearest_m']:.2f} m,"
                f" axis {r['axis_elevation_deg']:+.1f}°)"
            )
        w = (s["t_obs"] >= WINDOW_S[0]) & (s["t_obs"] < WINDOW_S[1])
        (line,) = axes[0].plot(s["t_obs"][w], s["v_obs"][w], lw=0.9, label=label)
        axes[1].plot(s["t_obs"][w], s["points"][w], lw=0.9, color=line.get_color())
        wa = (s["t_axis"] >= WINDOW_S[0]) & (s["t_axis"] < WINDOW_S[1])
        axes[2].plot(s["t_axis"][wa], s["elevation"][wa], lw=0.9, color=line.get_color())
    for ax in axes:
        for i, (a, b) in enumerate(pushes):
            ax.axvspan(a, b, color="0.9", zorder=0, label="push command" if i == 0 else None)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("‖v_obs‖ [m/s]")
    axes[1].set_ylabel("points within ρ₀")
    axes[2].set_ylabel("optical axis elevation [°]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(fontsize=7)
    axes[0].set_title("v_obs, the points it sums and the camera's tilt (paper scenario)")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
