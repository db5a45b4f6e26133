"""Reproduce the dynamics check against RotorPy 3.0.0 (docs/simulator.md).

    .venv/bin/python scripts/compare_rotorpy.py [--duration 5] [--hold-dt 0.01] [--substeps 5]

Both models fly RotorPy's ``px4_sihsim_quadx`` preset from hover under one rotor-speed
sequence (see :mod:`drone_link.evaluation.rotorpy_compare`); prints the largest state differences
and, for scale, the same figures when our side is given mirrored yaw torques.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="flight time [s]")
    parser.add_argument("--hold-dt", type=float, default=0.01, help="command hold [s]")
    parser.add_argument("--substeps", type=int, default=5, help="our RK4 steps per hold")
    args = parser.parse_args()
    if args.duration <= 0 or args.hold_dt <= 0 or args.substeps < 1:
        parser.error("duration and hold-dt must be > 0, substeps ≥ 1")
    try:
        from rotorpy.vehicles.px4_sihsim_quadx_params import quad_params
    except ImportError:
        print("rotorpy is not installed: pip install rotorpy==3.0.0", file=sys.stderr)
        return 1
    from drone_link.evaluation.rotorpy_compare import compare_with_rotorpy
    from drone_link.vehicle.airframe import params_from_rotorpy

    print(
        f"flying {args.duration:g} s, commands held {args.hold_dt * 1e3:g} ms, "
        f"our step {args.hold_dt / args.substeps * 1e3:g} ms ...",
        flush=True,
    )
    good = compare_with_rotorpy(args.duration, args.hold_dt, args.substeps)
    params = params_from_rotorpy(quad_params)
    mirrored = replace(params, rotor_yaw_signs=tuple(-s for s in params.rotor_yaw_signs))
    bad = compare_with_rotorpy(args.duration, args.hold_dt, args.substeps, mirrored)
    print(f"path flown: {good.travel_m:.2f} m")
    print(f"{'max error':24s} {'ours vs RotorPy':>16s} {'mirrored yaw':>14s}")
    rows = [
        ("position [m]", good.max_position_error_m, bad.max_position_error_m),
        ("velocity [m/s]", good.max_velocity_error_m_s, bad.max_velocity_error_m_s),
        (
            "attitude [deg]",
            math.degrees(good.max_attitude_error_rad),
            math.degrees(bad.max_attitude_error_rad),
        ),
        ("body rate [rad/s]", good.max_rate_error_rad_s, bad.max_rate_error_rad_s),
        ("rotor speed [rad/s]", good.max_rotor_speed_error, bad.max_rotor_speed_error),
    ]
    for name, a, b in rows:
        print(f"{name:24s} {a:16.3e} {b:14.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
