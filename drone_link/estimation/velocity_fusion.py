"""IMU-aided velocity in H: accelerometer integration corrected by the visual velocity.

An extension of the paper's pipeline (§3.2 uses the 1€-filtered visual velocity directly):
between camera frames the velocity is propagated with the accelerometer, and each visual
velocity (eq. 2–5) corrects it, so the tracker sees a 1 kHz estimate without the lag of
the 1€ filters. In H (NED, yaw of Q), per IMU sample of specific force ``f_Q`` [m/s²]:

    a_H = R_Q^H(φ̂, θ̂) f_Q + (0, 0, g) − b_H                 (acceleration of O_Q in H)
    v_H ← R_z(ψ̇ Δt)ᵀ v_H + a_H Δt                           (H turns with the yaw rate ψ̇)

and per visual velocity ``v_m`` valid at ``t_m`` (the middle of its frame interval, minus the
filters' delay), with ``e = v_m − v_H(t_m)`` taken from the recent history:

    v_H ← v_H + k e,   b_H ← b_H − k_b e Δt_frame

``k = 1 − exp(−Δt_frame / τ)`` (τ = ``correction_time_s``). A measurement whose error exceeds
``gate_mps`` is rejected as an odometry outlier; ``max_rejections`` rejections in a row accept
the next one whole (the vehicle really changed speed while the filter drifted).

Plain floats on the 1 kHz path (no arrays).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from drone_link.frames import GRAVITY


@dataclass(frozen=True)
class FusionParams:
    """``correction_time_s`` τ [s] of the visual correction; ``bias_gain`` k_b [1/s²];
    ``gate_mps`` outlier gate on ‖e‖ [m/s]; ``max_rejections`` in a row before a reset;
    ``history_s`` [s] of kept states for delayed measurements; ``max_bias`` clamp [m/s²]."""

    correction_time_s: float = 0.12
    bias_gain: float = 2.0
    gate_mps: float = 0.6
    max_rejections: int = 4
    history_s: float = 0.3
    max_bias: float = 1.5
    gravity: float = GRAVITY


class VelocityFusion:
    """State ``v`` (velocity of Q in H [m/s]) and ``bias`` (acceleration bias in H [m/s²])."""

    def __init__(self, params: FusionParams | None = None) -> None:
        self.params = params or FusionParams()
        self.reset()

    def reset(self) -> None:
        """Unknown velocity: the next measurement initialises it."""
        self.v = [0.0, 0.0, 0.0]
        self.bias = [0.0, 0.0, 0.0]
        self.initialised = False
        self.rejections = 0
        self.rejected_total = 0
        self._history: deque[tuple[float, float, float, float]] = deque()

    def lose_velocity(self) -> None:
        """The velocity is no longer known (an unusable IMU sample); the bias estimate stays.
        Zero until the next measurement or :meth:`set_velocity` initialises it again."""
        self.v = [0.0, 0.0, 0.0]
        self.initialised = False
        self.rejections = 0
        self._history.clear()

    def set_velocity(self, v: tuple[float, float, float]) -> None:
        """Known velocity [m/s] (e.g. zero while standing on the floor)."""
        self.v = [float(v[0]), float(v[1]), float(v[2])]
        self.initialised = True
        self.rejections = 0
        self._history.clear()

    def propagate(
        self,
        t: float,
        dt: float,
        accel_Q: tuple[float, float, float],
        gyro_Q: tuple[float, float, float],
        roll: float,
        pitch: float,
    ) -> None:
        """One IMU sample at ``t`` [s], ``dt`` [s] after the previous one."""
        if not self.initialised:
            return
        sr, cr = math.sin(roll), math.cos(roll)
        sp, cp = math.sin(pitch), math.cos(pitch)
        fx, fy, fz = accel_Q
        # R_QH = Ry(θ) Rx(φ) applied to f_Q.
        y1 = cr * fy - sr * fz
        z1 = sr * fy + cr * fz
        ax = cp * fx + sp * z1 - self.bias[0]
        ay = y1 - self.bias[1]
        az = -sp * fx + cp * z1 + self.params.gravity - self.bias[2]
        _, wy, wz = gyro_Q
        yaw_rate = (wy * sr + wz * cr) / cp
        c, s = math.cos(yaw_rate * dt), math.sin(yaw_rate * dt)
        vx, vy, vz = self.v
        self.v = [c * vx + s * vy + ax * dt, -s * vx + c * vy + ay * dt, vz + az * dt]
        history = self._history
        history.append((t, self.v[0], self.v[1], self.v[2]))
        while history and history[0][0] < t - self.params.history_s:
            history.popleft()

    def _state_at(self, t: float) -> tuple[float, float, float]:
        best = None
        for entry in self._history:
            if best is None or abs(entry[0] - t) < abs(best[0] - t):
                best = entry
        if best is None:
            return self.v[0], self.v[1], self.v[2]
        return best[1], best[2], best[3]

    def correct(self, t_meas: float, v_meas: tuple[float, float, float], dt_frame: float) -> bool:
        """Correct with a visual velocity valid at ``t_meas`` [s]; False if rejected."""
        p = self.params
        if not self.initialised:
            self.set_velocity(v_meas)
            return True
        vx, vy, vz = self._state_at(t_meas)
        ex, ey, ez = v_meas[0] - vx, v_meas[1] - vy, v_meas[2] - vz
        if math.sqrt(ex * ex + ey * ey + ez * ez) > p.gate_mps:
            if self.rejections < p.max_rejections:
                self.rejections += 1
                self.rejected_total += 1
                return False
            k = 1.0
        else:
            k = 1.0 - math.exp(-dt_frame / p.correction_time_s)
        self.rejections = 0
        self.v = [self.v[0] + k * ex, self.v[1] + k * ey, self.v[2] + k * ez]
        kb = p.bias_gain * dt_frame
        self.bias = [
            min(max(b - kb * e, -p.max_bias), p.max_bias)
            for b, e in zip(self.bias, (ex, ey, ez), strict=True)
        ]
        shift = (k * ex, k * ey, k * ez)
        self._history = deque(
            (ts, hx + shift[0], hy + shift[1], hz + shift[2]) for ts, hx, hy, hz in self._history
        )
        return True
