"""Velocity-step figures of docs/simulator.md: 0 → 0.5 m/s with oracle feedback.

    .venv/bin/python scripts/velocity_step.py          # the defaults (default_vehicle().airframe)
    .venv/bin/python scripts/velocity_step.py --scan   # + attitude gains × motor lag

Prints overshoot, settling times (5 % and 2 % bands) and the largest vertical speed.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from drone_link.control.attitude_controller import AttitudeGains
from drone_link.evaluation.step_response import fly_velocity_step
from drone_link.vehicle.description import default_vehicle


def _row(label: str, params, gains: AttitudeGains) -> None:
    r = fly_velocity_step(params, default_vehicle().tracker, gains)
    s5, s2 = r.settling_time(0.05), r.settling_time(0.02)
    print(
        f"{label:34s} overshoot {100 * r.overshoot():5.1f} %   settle 5 % {s5:4.2f} s"
        f"   2 % {s2:4.2f} s   |v_z| max {np.abs(r.v_H[:, 2]).max():.3f} m/s",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scan", action="store_true", help="also scan gains and motor lag")
    args = parser.parse_args()
    _row("defaults", default_vehicle().airframe, default_vehicle().attitude)
    if not args.scan:
        return
    for tau in (0.03, 0.04, 0.05):
        params = replace(default_vehicle().airframe, motor_time_constant_s=tau)
        for k_angle, k_rate in ((200.0, 25.0), (300.0, 30.0), (400.0, 35.0), (600.0, 50.0)):
            gains = AttitudeGains((k_angle, k_angle, 0.0), (k_rate, k_rate, 12.0))
            _row(f"tau {tau * 1e3:.0f} ms, k_R {k_angle:.0f}, k_w {k_rate:.0f}", params, gains)


if __name__ == "__main__":
    main()
