"""Phase margin of the horizontal velocity loop on the paper's estimator (docs/estimation.md,
"Why the paper's pipeline oscillates").

A linear model of one horizontal axis, from the tracker's velocity error to the estimate it
reads back:

    L(s) = (K_v + K_i/s) · A(s) · 1/(s + c/m) · exp(−s T_f) · F(s) · exp(−s T_b)

- A(s) = k_R / (τ_m s³ + s² + k_ω s + k_R): the attitude loop, whose torque reaches the body
  through the motor lag τ_m (θ̈ (1 + τ_m s) = k_R (θ_d − θ) − k_ω θ̇); the tracker's
  acceleration a_d sets θ_d = a_d / g and the thrust turns θ back into g θ (small angles);
- 1/(s + c/m): the vehicle's velocity under linear drag;
- F(s) = 1/(1 + s/(2π f_c)): the 1€ filter on the odometry positions (eq. 2) at its cut-off
  f_c = f_min + β |ẋ| (per component; |ẋ| the speed along that axis), which the velocity of
  eq. 2 inherits; F = 1 for the oracle;
- T_f: half a control period (the set-point is held) and the set-point link; T_b: half a frame
  for the difference of two poses (eq. 2 gives the mean over the frame interval), half a frame
  for the hold until the next frame, the camera and the odometry (``drone_link.sim.latency``).
  The fused estimate has neither F nor T_b (its IMU propagation brings the correction to now).

With the tracker's lead over the estimate's age (``--estimator paper-lead``,
``drone_link.control.velocity_tracker``) the tracker adds its own proportional increments
k_p e over [t − L − D, t − L] to the estimate, D the estimate's age (T_b and the 1€ lag at its
cut-off), L the response lag (the attitude loop's k_ω/k_R and the forward delay): the error
then obeys e (1 + P(s)) = v_des − v̂ with P(s) = k_p (e^(−sL) − e^(−s(L+D)))/s, so the loop is
L(s) + P(s).

The obstacle avoidance closes a second, outer loop: near a surface v_obs grows as the clearance
ρ shrinks, locally dv_obs/dρ = k_obs, so a push is a position loop k_obs e^(−s d) T(s)/s around
the closed velocity loop T (d: camera latency plus half a frame). Both margins are printed.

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
from scipy.optimize import brentq

from drone_link.control.obstacle_avoidance import AvoidanceParams
from drone_link.estimation.estimator_config import EstimatorConfig
from drone_link.sim.latency import LatencyParams
from drone_link.vehicle.description import default_vehicle

FRAME_S = 1.0 / 30.0
CONTROL_S = 0.01
DRIVE_SPEED_AXIS_MPS = 0.08 / math.sqrt(2.0)
"""Speed along each horizontal axis of H in the 20–28 s drive (0.08 m/s at 45°)."""


@dataclass(frozen=True)
class Loop:
    """One horizontal axis: tracker gains [1/s, 1/s²], attitude gains [1/s², 1/s], motor lag
    [s], drag over mass [1/s], 1€ cut-off [Hz] (None: no filter), the pure delays of the
    forward path (control hold, set-point link) and of the feedback (frame, camera, odometry)
    [s]."""

    k_v: float
    k_i: float
    k_angle: float
    k_rate: float
    tau_motor_s: float
    drag_per_mass: float
    cutoff_hz: float | None
    forward_delay_s: float
    feedback_delay_s: float
    lead: bool = False

    def _forward(self, s: np.ndarray) -> np.ndarray:
        tracker = self.k_v + self.k_i / s
        attitude = self.k_angle / (self.tau_motor_s * s**3 + s * s + self.k_rate * s + self.k_angle)
        plant = 1.0 / (s + self.drag_per_mass)
        return tracker * attitude * plant * np.exp(-s * self.forward_delay_s)

    def _feedback(self, s: np.ndarray) -> np.ndarray:
        filt = 1.0 if self.cutoff_hz is None else 1.0 / (1.0 + s / (2.0 * math.pi * self.cutoff_hz))
        return filt * np.exp(-s * self.feedback_delay_s)

    def _lead(self, s: np.ndarray) -> np.ndarray | float:
        """P(s) of the tracker's lead (module docstring); 0 without it."""
        if not self.lead:
            return 0.0
        tau = 0.0 if self.cutoff_hz is None else 1.0 / (2.0 * math.pi * self.cutoff_hz)
        age = self.feedback_delay_s + tau
        lag = self.k_rate / self.k_angle + self.forward_delay_s
        return self.k_v * (np.exp(-s * lag) - np.exp(-s * (lag + age))) / s

    def open_loop(self, w: np.ndarray) -> np.ndarray:
        """L(jω) (+ P(jω) with the lead) at angular frequencies ``w`` [rad/s]."""
        s = 1j * w
        return self._forward(s) * self._feedback(s) + self._lead(s)

    def velocity_response(self, w: np.ndarray) -> np.ndarray:
        """Closed loop from the tracker's v_des to the true velocity."""
        s = 1j * w
        return self._forward(s) / (1.0 + self.open_loop(w))

    def avoidance_loop(self, w: np.ndarray, k_obs: float, delay_s: float) -> np.ndarray:
        """The avoidance as an outer position loop: a repulsion of local stiffness ``k_obs``
        [1/s] (dv_obs/dρ), computed ``delay_s`` [s] after the frame, around the closed velocity
        loop: k_obs e^(−s d) T(s) / s."""
        s = 1j * w
        return k_obs * np.exp(-s * delay_s) * self.velocity_response(w) / s

    def step_overshoot(self, t_end_s: float = 4.0, dt: float = 1e-4) -> float:
        """Overshoot of the closed-loop step with oracle feedback (no filter, no delay), by
        integrating the model's state equations (forward Euler, fine step)."""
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


W = np.logspace(-1.5, 2.5, 40000)
"""Angular frequencies [rad/s] of the margin search."""


def margin(L: np.ndarray) -> tuple[float, float]:
    """(phase margin [deg], crossover [rad/s]) of an open loop sampled on :data:`W`, at its
    first |L| = 1."""
    i = int(np.argmax(np.abs(L) < 1.0))
    return 180.0 + math.degrees(np.unwrap(np.angle(L))[i]), float(W[i])


def lab_loop(latency: LatencyParams, estimator: EstimatorConfig, speed_mps: float) -> Loop:
    """The loop of the default vehicle flying ``estimator`` with ``latency``; the fused
    estimate carries neither the 1€ lag nor the camera's delay (its IMU propagation brings
    the visual correction to the present), only the IMU samples' mean age on their link."""
    vehicle = default_vehicle()
    tracker, attitude, air = vehicle.tracker, vehicle.attitude, vehicle.airframe
    f = estimator.vo_velocity.position_filter
    visual = estimator.fusion is None and f is not None
    cutoff = f.min_cutoff_hz + f.beta * speed_mps if visual and f is not None else None
    imu_age_s = latency.imu_s + 0.5 * latency.imu_period_s
    feedback = FRAME_S + latency.camera_s + latency.odometry_budget_s if visual else imu_age_s
    return Loop(
        k_v=tracker.k_p[0],
        k_i=tracker.k_i[0],
        k_angle=attitude.k_angle[0],
        k_rate=attitude.k_rate[0],
        tau_motor_s=air.motor_time_constant_s,
        drag_per_mass=air.drag_linear_Q[0] / air.mass_kg,
        cutoff_hz=cutoff,
        forward_delay_s=0.5 * CONTROL_S + latency.setpoint_s,
        feedback_delay_s=feedback,
    )


def push_stiffness(push_mps: float = 0.35) -> float:
    """dv_obs/dρ [1/s] of one repulsive point where it balances a push of ``push_mps``."""
    p = AvoidanceParams()

    def v_obs(rho: float) -> float:
        return p.eta * (1.0 / rho - 1.0 / p.influence_m) / rho**2

    rho = brentq(lambda r: v_obs(r) - push_mps, p.min_clearance_m, p.influence_m - 1e-6)
    return -(v_obs(rho + 1e-6) - v_obs(rho - 1e-6)) / 2e-6


CASES = (
    ("paper, lab: f_min 0.5 Hz, K_v 7.5", "paper", 0.5, 7.5),
    ("paper, lab 1€ and K_v 7.5, lead", "paper-lead", 0.5, 7.5),
    ("paper, f_min 1 Hz, K_v 7.5, lead", "paper-lead", 1.0, 7.5),
    ("paper-lead: f_min 2 Hz, K_v 7.5, lead", "paper-lead", 2.0, 7.5),
    ("paper, f_min 4 Hz, K_v 7.5, lead", "paper-lead", 4.0, 7.5),
    ("paper, f_min 2 Hz, K_v 7.5, no lead", "paper", 2.0, 7.5),
    ("paper, K_v 3", "paper", 0.5, 3.0),
    ("paper, K_v 2", "paper", 0.5, 2.0),
    ("paper, f_min 2 Hz, K_v 3", "paper", 2.0, 3.0),
    ("paper, f_min 4 Hz, K_v 3", "paper", 4.0, 3.0),
    ("paper, f_min 4 Hz, K_v 2", "paper", 4.0, 2.0),
    ("paper, f_min 8 Hz, K_v 3", "paper", 8.0, 3.0),
    ("fused, K_v 7.5", "fused", 0.5, 7.5),
    ("fused, K_v 3", "fused", 0.5, 3.0),
)
"""(label, estimator: paper, paper-lead (the paper's with the tracker's lead) or fused, 1€ f_min
[Hz], K_v [1/s]) of the table."""


def case_loop(latency: LatencyParams, estimator: str, f_min: float, k_v: float) -> Loop:
    """A case of :data:`CASES` as a :class:`Loop`."""
    est = EstimatorConfig() if estimator == "fused" else EstimatorConfig.paper()
    loop = replace(
        lab_loop(latency, est, DRIVE_SPEED_AXIS_MPS), k_v=k_v, lead=estimator == "paper-lead"
    )
    if loop.cutoff_hz is not None:
        loop = replace(loop, cutoff_hz=f_min + DRIVE_SPEED_AXIS_MPS)
    return loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/velocity_loop_margin.png"))
    args = parser.parse_args()
    oracle = replace(
        case_loop(LatencyParams.none(), "paper", 0.5, 7.5),
        cutoff_hz=None,
        forward_delay_s=0.0,
        feedback_delay_s=0.0,
    )
    print(f"oracle step overshoot (model): {100 * oracle.step_overshoot():.1f} %")
    k_obs = push_stiffness()
    print(f"avoidance stiffness at the 0.35 m/s push's balance: {k_obs:.2f} 1/s")
    print("| latency | case | velocity loop PM [deg] at [Hz] | avoidance loop PM [deg] at [Hz] |")
    print("|---|---|---|---|")
    for name, lat in (("none", LatencyParams.none()), ("default", LatencyParams.default())):
        for label, est, f_min, k_v in CASES:
            loop = case_loop(lat, est, f_min, k_v)
            pm, wc = margin(loop.open_loop(W))
            outer = "unstable inside"
            if pm > 0.0:
                pm_o, wc_o = margin(loop.avoidance_loop(W, k_obs, lat.camera_s + 0.5 * FRAME_S))
                outer = f"{pm_o:.0f} at {wc_o / (2 * math.pi):.2f}"
            print(f"| {name} | {label} | {pm:.0f} at {wc / (2 * math.pi):.2f} | {outer} |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.logspace(-1, 2, 2000)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    for label, lat, case in FIGURE_CURVES:
        loop = case_loop(lat, *case)
        L = loop.open_loop(w)
        pm, wc = margin(loop.open_loop(W))
        (line,) = ax_m.loglog(w / (2 * math.pi), np.abs(L), label=f"{label}: PM {pm:.0f}°")
        ax_p.semilogx(w / (2 * math.pi), np.degrees(np.unwrap(np.angle(L))), color=line.get_color())
        ax_p.axvline(wc / (2 * math.pi), color=line.get_color(), lw=0.6, ls=":")
    ax_m.axhline(1.0, color="k", lw=0.6)
    ax_p.axhline(-180.0, color="k", lw=0.6)
    ax_p.set_ylim(-400, -60)
    ax_m.set_ylabel("|L|")
    ax_p.set_ylabel("phase of L [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.set_title("velocity loop L(jω), one horizontal axis (drive at 0.08 m/s)")
    ax_m.legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


FIGURE_CURVES: tuple[tuple[str, LatencyParams, tuple[str, float, float]], ...] = (
    ("paper, lab gains and 1€, no latency", LatencyParams.none(), ("paper", 0.5, 7.5)),
    ("paper, lab gains and 1€, latency", LatencyParams.default(), ("paper", 0.5, 7.5)),
    ("paper, f_min 4 Hz, K_v 3, latency", LatencyParams.default(), ("paper", 4.0, 3.0)),
    (
        "paper-lead (f_min 2 Hz, K_v 7.5, lead), latency",
        LatencyParams.default(),
        ("paper-lead", 2.0, 7.5),
    ),
    ("fused, K_v 7.5, latency", LatencyParams.default(), ("fused", 0.5, 7.5)),
)
"""(label, latency, case) of the figure's curves."""


if __name__ == "__main__":
    main()
