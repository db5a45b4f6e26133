"""Kinematic avoidance checks of docs/obstacle_avoidance.md: a point vehicle driven at the box.

For each camera size, response (exact v = v_des, or a first-order lag with the tracker's
K_v = 7.5 s⁻¹), command profile (0.5 m/s cruise, then three 1 s pushes at the peak speed) and
memory setting, prints the smallest clearance [m] between the body surface (radius 0.3 m) and
any arena surface, the smallest and the final clearance to the box, the highest altitude [m]
(v_obs pushes up a little) and the largest |v_obs| [m/s].

    .venv/bin/python scripts/check_avoidance.py [--sizes 320x240,640x480] [--seed 11]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from drone_link.control.obstacle_avoidance import AvoidanceParams
from drone_link.evaluation.avoidance_check import fly_point_vehicle, push_profile
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import CameraConfig

START_W = (-2.3, 0.0, 1.0)
"""2 m south of the box face, camera heading north (at the box)."""


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got {text!r}") from exc
    return width, height


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="320x240,640x480", help="comma-separated WxH list")
    parser.add_argument("--seed", type=int, default=11, help="seed of the depth noise")
    parser.add_argument("--body-radius", type=float, default=0.3, help="body radius [m]")
    args = parser.parse_args()
    sizes = [_size(s) for s in args.sizes.split(",")]
    arena = load_arena("paper")
    base = dataclasses.replace(AvoidanceParams(), body_radius_m=args.body_radius)
    print(
        f"{'size':>8} {'response':>8} {'peak':>5} {'memory':>6} {'min clr':>8} {'min box':>7} "
        f"{'end box':>7} {'max z':>6} {'max|v_obs|':>10}"
    )
    for width, height in sizes:
        config = CameraConfig(width=width, height=height)
        for lag in (None, 7.5):
            for peak in (0.5, 1.0, 1.5, 2.0):
                for memory in (base.memory_s, 0.0):
                    params = dataclasses.replace(base, memory_s=memory)
                    rng = np.random.default_rng(args.seed)
                    flight = fly_point_vehicle(
                        arena,
                        START_W,
                        0.0,
                        push_profile(0.5, peak),
                        rng,
                        config,
                        params,
                        lag,
                        body_radius_m=args.body_radius,
                    )
                    box = arena.boxes[0]
                    q = np.abs(flight.p_W - box.center_m) - 0.5 * np.asarray(box.size_m)
                    to_box = np.linalg.norm(np.maximum(q, 0.0), axis=1) - args.body_radius
                    v_obs = float(np.linalg.norm(flight.v_obs_H, axis=1).max())
                    print(
                        f"{width}x{height:<4} {'lag' if lag else 'exact':>8} {peak:5.1f} "
                        f"{memory:6.2f} {flight.min_clearance_m:8.3f} {to_box.min():7.3f} "
                        f"{to_box[-1]:7.3f} {flight.p_W[:, 2].max():6.2f} {v_obs:10.2f}"
                    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
