"""Phase margin of the horizontal velocity loop on the paper's estimator (docs/estimation.md,
"Why the paper's pipeline oscillates").

A linear model of one horizontal axis, from the tracker's velocity error to the estimate it
reads back:

    L(s) = (K_v + K_i/s) · A(s) · 1/(s + c/m) · F(s) · exp(−s T_d)

- A(s) = k_R / (τ_m s³ + s² + k_ω s + k_R): the attitude loop, whose torque reaches the body
  through the motor lag τ_m (θ̈ (1 + τ_m s) = k_R (θ_d − θ) − k_ω θ̇); the tracker's
  acceleration a_d sets θ_d = a_d / g and the thrust turns θ back into g θ (small angles);
- 1/(s + c/m): the vehicle's velocity under linear drag;
- F(s) = 1/(1 + s/(2π f_c)): the 1€ filter on the odometry positions (eq. 2) at its cut-off
  f_c = f_min + β |ẋ| (per component; |ẋ| the speed along that axis), which the velocity of
  eq. 2 inherits; F = 1 for the oracle;
- T_d: pure delays: half a frame for the difference of two poses (eq. 2 gives the mean over the
  frame interval), half a frame for the hold until the next frame, half a control period, and
  the latency (camera, odometry, set-point link) of ``drone_link.sim.latency``.

The model is checked against the simulator in two ways: its oracle step response (F = 1, no
delay) against ``scripts/velocity_step.py`` (overshoot), and the predicted resonance against the
limit cycle a simulated flight shows. Writes docs/figures/velocity_loop_margin.png and prints a
table of phase margins.

    .venv/bin/python scripts/velocity_loop_margin.py [--out docs/figures/velocity_loop_margin.png]
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from drone_link.estimation.onboard import EstimatorConfig
from drone_link.sim.latency import LatencyParams
from drone_link.vehicle.description import default_vehicle

FRAME_S = 1.0 / 30.0
CONTROL_S = 0.01
DRIVE_SPEED_AXIS_MPS = 0.12 / math.sqrt(2.0)
"""Speed along each horizontal axis of H in the 20–28 s drive (0.12 m/s at 45°)."""


@dataclass(frozen=True)
class Loop:
    """One horizontal axis: tracker gains [1/s, 1/s²], attitude gains [1/s², 1/s], motor lag
    [s], drag over mass [1/s], 1€ cut-off [Hz] (None: no filter) and pure delay [s]."""

    k_v: float
    k_i: float
    k_angle: float
    k_rate: float
    tau_motor_s: float
    drag_per_mass: float
    cutoff_hz: float | None
    delay_s: float

    def open_loop(self, w: np.ndarray) -> np.ndarray:
        """L(jω) at angular frequencies ``w`` [rad/s]."""
        s = 1j * w
        tracker = self.k_v + self.k_i / s
        attitude = self.k_angle / (self.tau_motor_s * s**3 + s * s + self.k_rate * s + self.k_angle)
        plant = 1.0 / (s + self.drag_per_mass)
        filt = 1.0 if self.cutoff_hz is None else 1.0 / (1.0 + s / (2.0 * math.pi * self.cutoff_hz))
        return tracker * attitude * plant * filt * np.exp(-s * self.delay_s)

    def margin(self) -> tuple[float, float]:
        """(phase margin [deg], crossover [rad/s]) at the first |L| = 1."""
        w = np.logspace(-1.5, 2.5, 40000)
        L = self.open_loop(w)
        i = int(np.argmax(np.abs(L) < 1.0))
        phase = np.unwrap(np.angle(L))
        return 180.0 + math.degrees(phase[i]), float(w[i])

    def step_overshoot(self, t_end_s: float = 4.0, dt: float = 1e-4) -> float:
        """Overshoot of the closed-loop step (oracle, no delay: F = 1, T_d = 0) by integrating
        the model's state equations (forward Euler, fine step)."""
        v = a = a_dot = integ = torque = 0.0
        peak = 0.0
        for _ in range(int(t_end_s / dt)):
            e = 1.0 - v
            integ += e * dt
            u = self.k_v * e + self.k_i * integ
            torque_cmd = self.k_angle * (u - a) - self.k_rate * a_dot
            torque += (torque_cmd - torque) / self.tau_motor_s * dt
            a_dot += torque * dt
            a += a_dot * dt
            v += (a - self.drag_per_mass * v) * dt
            peak = max(peak, v)
        return peak - 1.0


def lab_loop(latency: LatencyParams, estimator: EstimatorConfig, speed_mps: float) -> Loop:
    """The loop of the default vehicle flying ``estimator`` with ``latency``."""
    vehicle = default_vehicle()
    tracker, attitude, air = vehicle.tracker, vehicle.attitude, vehicle.airframe
    f = estimator.vo_velocity.position_filter
    cutoff = (
        None
        if estimator.fusion is not None or f is None
        else (f.min_cutoff_hz + f.beta * speed_mps)
    )
    delay = FRAME_S + 0.5 * CONTROL_S if cutoff is not None else 0.5 * CONTROL_S
    if cutoff is not None:
        delay += latency.camera_s + latency.odometry_budget_s
    delay += latency.setpoint_s
    return Loop(
        k_v=tracker.k_p[0],
        k_i=tracker.k_i[0],
        k_angle=attitude.k_angle[0],
        k_rate=attitude.k_rate[0],
        tau_motor_s=air.motor_time_constant_s,
        drag_per_mass=air.drag_linear_Q[0] / air.mass_kg,
        cutoff_hz=cutoff,
        delay_s=delay,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/velocity_loop_margin.png"))
    args = parser.parse_args()
    paper = EstimatorConfig.paper()
    oracle = replace(lab_loop(LatencyParams.none(), paper, 0.0), cutoff_hz=None, delay_s=0.0)
    print(f"oracle step overshoot (model): {100 * oracle.step_overshoot():.1f} %")
    rows = []
    for name, lat in (("none", LatencyParams.none()), ("default", LatencyParams.default())):
        base = lab_loop(lat, paper, DRIVE_SPEED_AXIS_MPS)
        for f_min in (0.5, 1.0, 2.0, 4.0):
            for k_v in (7.5, 5.0, 3.0, 2.0):
                loop = replace(base, k_v=k_v, cutoff_hz=f_min + DRIVE_SPEED_AXIS_MPS)
                pm, wc = loop.margin()
                rows.append((name, f_min, k_v, pm, wc, base.delay_s))
    print("latency  f_min[Hz]  K_v[1/s]  PM[deg]  crossover[rad/s] (Hz)  delay[ms]")
    for name, f_min, k_v, pm, wc, d in rows:
        print(
            f"{name:8s} {f_min:9.1f} {k_v:9.1f} {pm:8.1f} {wc:10.2f} ({wc / 2 / math.pi:4.2f})"
            f" {1000 * d:9.0f}"
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-1, 2, 2000)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    styles = (
        ("lab: 1€ f_min 0.5 Hz, K_v 7.5, no latency", LatencyParams.none(), 0.5, 7.5),
        ("lab: 1€ f_min 0.5 Hz, K_v 7.5, latency", LatencyParams.default(), 0.5, 7.5),
    )
    for label, lat, f_min, k_v in styles + EXTRA_CURVES:
        loop = replace(
            lab_loop(lat, paper, DRIVE_SPEED_AXIS_MPS),
            k_v=k_v,
            cutoff_hz=f_min + DRIVE_SPEED_AXIS_MPS,
        )
        L = loop.open_loop(w)
        pm, wc = loop.margin()
        (line,) = ax_m.loglog(w / (2 * math.pi), np.abs(L), label=f"{label} (PM {pm:.0f}°)")
        ax_p.semilogx(w / (2 * math.pi), np.degrees(np.unwrap(np.angle(L))), color=line.get_color())
        ax_p.axvline(wc / (2 * math.pi), color=line.get_color(), lw=0.6, ls=":")
    ax_m.axhline(1.0, color="k", lw=0.6)
    ax_p.axhline(-180.0, color="k", lw=0.6)
    ax_p.set_ylim(-360, -60)
    ax_m.set_ylabel("|L|")
    ax_p.set_ylabel("phase of L [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.set_title("velocity loop, one horizontal axis, paper estimator (drive at 0.12 m/s)")
    ax_m.legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


EXTRA_CURVES: tuple[tuple[str, LatencyParams, float, float], ...] = ()
"""Further (label, latency, f_min [Hz], K_v [1/s]) curves of the figure."""


if __name__ == "__main__":
    main()
