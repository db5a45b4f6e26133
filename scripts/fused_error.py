"""Where the fused velocity's error is (docs/estimation.md, "Why the fused pipeline lost accuracy
with latency"): per phase of a ``simulate --scenario paper`` flight log the horizontal RMSE of
``/drone/estimate`` against the truth, and over the flight (16–50 s) two fits of the error:

- a time shift: the error as c·a (a: the true acceleration), c the estimate's lead [s];
- the tilt: the error as the acceleration error g·(estimated − true tilt) (pitch on x, roll on
  y) through a first-order low-pass of time constant τ (the fusion's correction), with the
  share of the error's variance each explains.

    .venv/bin/python scripts/fused_error.py LOG [LOG ...] [--tau 0.12,0.2,0.3]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from drone_link.flightlog.reader import FlightLogReader
from drone_link.frames import GRAVITY
from drone_link.messages import Estimate, GroundTruth

PHASES = {
    "hover 16–20": (16.0, 20.0),
    "drive 20–28": (20.0, 28.0),
    "pushes 1–2, 28–34": (28.0, 34.0),
    "hover 34–41": (34.0, 41.0),
    "push 3, 41–44": (41.0, 44.0),
    "push 4, 46–49": (46.0, 49.0),
}
FLIGHT_S = (16.0, 50.0)


def load(log: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times [s], horizontal error of the estimate [m/s] (n, 2), true acceleration in H [m/s²]
    (n, 2) and the tilt error's acceleration g·(pitch error on x, roll error on y) in one array
    (n, 4) after the error: ``(t, err, rest)``."""
    gt, est = [], []
    with FlightLogReader(log) as reader:
        for entry in reader.iter_messages(topics=(GroundTruth.TOPIC, Estimate.TOPIC)):
            m = entry.message
            if isinstance(m, GroundTruth):
                gt.append((m.t, *m.v[:2], m.roll, m.pitch))
            elif isinstance(m, Estimate):
                est.append((m.t, *m.v[:2], m.roll, m.pitch))
    g, e = np.array(gt), np.array(est)
    t = e[:, 0]
    truth = np.stack([np.interp(t, g[:, 0], g[:, i]) for i in range(1, 5)], axis=1)
    err = e[:, 1:3] - truth[:, :2]
    accel = np.gradient(truth[:, :2], t, axis=0)
    d_roll, d_pitch = e[:, 3] - truth[:, 2], e[:, 4] - truth[:, 3]
    # a pitch error δθ tilts the estimated thrust by δθ: x gets −g δθ; a roll error, y +g δφ
    tilt_accel = np.stack([-GRAVITY * d_pitch, GRAVITY * d_roll], axis=1)
    return t, err, np.concatenate([accel, tilt_accel], axis=1)


def fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares ``y ≈ c x``: c and the share of y's variance it explains."""
    c = float(x @ y / (x @ x))
    return c, float(1.0 - np.var(y - c * x) / np.var(y))


def low_pass(t: np.ndarray, x: np.ndarray, tau: float) -> np.ndarray:
    """∫x dt through 1/(τ s + 1)·τ, i.e. x integrated with a leak of time constant τ [s]."""
    out = np.zeros_like(x)
    acc = np.zeros(x.shape[1])
    for i in range(1, len(t)):
        dt = t[i] - t[i - 1]
        acc += (x[i] - acc / tau) * dt
        out[i] = acc
    return out


def report(log: Path, taus: list[float]) -> None:
    t, err, rest = load(log)
    accel, tilt_accel = rest[:, :2], rest[:, 2:]
    phases = []
    for name, (a, b) in PHASES.items():
        m = (t >= a) & (t < b)
        phases.append(f"{name} {np.sqrt(np.mean(err[m] ** 2)):.3f}")
    fl = (t >= FLIGHT_S[0]) & (t < FLIGHT_S[1])
    rmse = np.sqrt(np.mean(err[fl] ** 2, axis=0))
    print(f"{log}: RMSE x / y {rmse[0]:.4f} / {rmse[1]:.4f} m/s")
    print("  per phase (x and y) [m/s]: " + "; ".join(phases))
    c, share = fit(accel[fl].ravel(), err[fl].ravel())
    print(f"  as a time shift: lead {c * 1e3:+.1f} ms, explains {share:.2f}")
    for tau in taus:
        model = low_pass(t, tilt_accel, tau)
        c, share = fit(model[fl].ravel(), err[fl].ravel())
        print(f"  as the tilt error through τ = {tau:.2f} s: gain {c:.2f}, explains {share:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("logs", type=Path, nargs="+", help="flight.mcap of simulate")
    parser.add_argument("--tau", default="0.12,0.2,0.3", help="time constants [s] to fit")
    args = parser.parse_args()
    taus = [float(v) for v in args.tau.split(",")]
    for log in args.logs:
        report(log, taus)


if __name__ == "__main__":
    main()
