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

The bias ``b_H`` is also what the estimator's velocity-aided attitude turns back toward zero
(:mod:`drone_link.estimation.onboard`). The last sample's ``a_H`` is kept, to bring the velocity
to the present over the IMU samples' age (:meth:`VelocityFusion.v_ahead`).

The propagation is compiled (:func:`fusion_propagate`, numba, no allocation; also run by the
estimator's 1 kHz path); the state and the history (a ring buffer of ``HISTORY_CAPACITY``
samples, 0.3 s up to ≈ 6.8 kHz) live in arrays of :class:`VelocityFusion`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from drone_link.frames import GRAVITY

STATE_SIZE = 13
"""Fusion state: ``v`` (3) [m/s], ``bias`` (3) [m/s²], initialised (0/1), history head and
count, rejections in a row, the last sample's acceleration ``a_H`` (3) [m/s²]."""
HISTORY_CAPACITY = 2048
"""Samples the history holds; past it the oldest are dropped (only above ≈ 6.8 kHz)."""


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


@numba.njit(cache=True)
def fusion_lose_velocity(s: np.ndarray) -> None:
    """Forget the velocity of the state ``s`` (``STATE_SIZE``,) and its history; keep the bias."""
    s[0] = s[1] = s[2] = 0.0
    s[6] = s[7] = s[8] = s[9] = 0.0
    s[10] = s[11] = s[12] = 0.0


@numba.njit(cache=True)
def fusion_propagate(
    s: np.ndarray,
    history: np.ndarray,
    gravity: float,
    history_s: float,
    t: float,
    dt: float,
    fx: float,
    fy: float,
    fz: float,
    wy: float,
    wz: float,
    roll: float,
    pitch: float,
) -> None:
    """One IMU sample at ``t`` [s], ``dt`` [s] after the previous one (specific force ``f``
    [m/s²] and gyro y, z [rad/s] in Q; estimated ``roll``, ``pitch`` [rad]) applied to the
    state ``s`` (``STATE_SIZE``,) and the ``history`` (``HISTORY_CAPACITY``, 4) of
    ``(t, v)`` in place."""
    if s[6] == 0.0:
        return
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    # R_QH = Ry(θ) Rx(φ) applied to f_Q.
    y1 = cr * fy - sr * fz
    z1 = sr * fy + cr * fz
    ax = cp * fx + sp * z1 - s[3]
    ay = y1 - s[4]
    az = -sp * fx + cp * z1 + gravity - s[5]
    yaw_rate = (wy * sr + wz * cr) / cp
    c, sn = math.cos(yaw_rate * dt), math.sin(yaw_rate * dt)
    vx, vy, vz = s[0], s[1], s[2]
    s[0] = c * vx + sn * vy + ax * dt
    s[1] = -sn * vx + c * vy + ay * dt
    s[2] = vz + az * dt
    s[10], s[11], s[12] = ax, ay, az
    capacity = history.shape[0]
    head, count = int(s[7]), int(s[8])
    if count == capacity:
        head = (head + 1) % capacity
        count -= 1
    i = (head + count) % capacity
    history[i, 0], history[i, 1], history[i, 2], history[i, 3] = t, s[0], s[1], s[2]
    count += 1
    while count > 0 and history[head, 0] < t - history_s:
        head = (head + 1) % capacity
        count -= 1
    s[7], s[8] = head, count


class VelocityFusion:
    """State ``v`` (velocity of Q in H [m/s]) and ``bias`` (acceleration bias in H [m/s²]),
    kept in :attr:`state` with the history in :attr:`history` (module docstring)."""

    def __init__(self, params: FusionParams | None = None) -> None:
        self.params = params or FusionParams()
        self.state = np.zeros(STATE_SIZE)
        self.history = np.zeros((HISTORY_CAPACITY, 4))
        self.reset()

    @property
    def v(self) -> list[float]:
        """Velocity of Q in H [m/s] (3 floats)."""
        return self.state[0:3].tolist()

    def v_ahead(self, dt: float) -> list[float]:
        """Velocity [m/s] ``dt`` [s] after the last IMU sample, with that sample's acceleration
        (3 floats; the turn of H over ``dt`` is left out: ≤ 0.1 mrad at 1 rad/s over 7 ms)."""
        s = self.state
        return [s[0] + s[10] * dt, s[1] + s[11] * dt, s[2] + s[12] * dt]

    @property
    def bias(self) -> list[float]:
        """Acceleration bias in H [m/s²] (3 floats)."""
        return self.state[3:6].tolist()

    @bias.setter
    def bias(self, b: tuple[float, float, float] | list[float]) -> None:
        self.state[3:6] = b

    @property
    def initialised(self) -> bool:
        """True while the velocity is known."""
        return bool(self.state[6])

    @property
    def rejections(self) -> int:
        """Measurements rejected in a row."""
        return int(self.state[9])

    def reset(self) -> None:
        """Unknown velocity: the next measurement initialises it."""
        self.state[3:6] = 0.0
        self.rejected_total = 0
        fusion_lose_velocity(self.state)

    def set_velocity(self, v: tuple[float, float, float]) -> None:
        """Known velocity [m/s] (e.g. zero while standing on the floor)."""
        fusion_lose_velocity(self.state)
        self.state[0:3] = (float(v[0]), float(v[1]), float(v[2]))
        self.state[6] = 1.0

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
        p = self.params
        fusion_propagate(
            self.state,
            self.history,
            p.gravity,
            p.history_s,
            float(t),
            float(dt),
            float(accel_Q[0]),
            float(accel_Q[1]),
            float(accel_Q[2]),
            float(gyro_Q[1]),
            float(gyro_Q[2]),
            float(roll),
            float(pitch),
        )

    def _history_rows(self) -> np.ndarray:
        head, count = int(self.state[7]), int(self.state[8])
        return (head + np.arange(count)) % HISTORY_CAPACITY

    def correct(self, t_meas: float, v_meas: tuple[float, float, float], dt_frame: float) -> bool:
        """Correct with a visual velocity valid at ``t_meas`` [s]; False if rejected."""
        p = self.params
        if not self.initialised:
            self.set_velocity(v_meas)
            return True
        rows = self._history_rows()
        if rows.size:
            nearest = rows[np.argmin(np.abs(self.history[rows, 0] - t_meas))]
            vx, vy, vz = self.history[nearest, 1:4].tolist()
        else:
            vx, vy, vz = self.v
        ex, ey, ez = v_meas[0] - vx, v_meas[1] - vy, v_meas[2] - vz
        if math.sqrt(ex * ex + ey * ey + ez * ez) > p.gate_mps:
            if self.rejections < p.max_rejections:
                self.state[9] += 1.0
                self.rejected_total += 1
                return False
            k = 1.0
        else:
            k = 1.0 - math.exp(-dt_frame / p.correction_time_s)
        self.state[9] = 0.0
        shift = np.array([k * ex, k * ey, k * ez])
        self.state[0:3] += shift
        kb = p.bias_gain * dt_frame
        self.state[3:6] = np.clip(
            self.state[3:6] - kb * np.array([ex, ey, ez]), -p.max_bias, p.max_bias
        )
        self.history[rows, 1:4] += shift
        return True
