"""Complementary filter for roll and pitch from gyro + accelerometer (paper §3.2).

The explicit complementary filter of Mahony, Hamel, Pflimlin (IEEE TAC 2008, eq. 32 / 48)
with the accelerometer as the only vector measurement (the attitude part of Martin & Salaün
2010). State: the unit quaternion ``q`` (w, x, y, z) of :math:`R_Q^N`, body Q (NED) to a
local NED frame N whose yaw is arbitrary (it drifts with the gyro; yaw is not observable
here and is not used), and a gyro-bias estimate ``b`` [rad/s]. Per IMU sample:

    d      = −f / |f|                 measured "down" in Q (f: specific force, ≈ (0, 0, −g) level)
    d̂      = (R_Q^N)ᵀ e_z             estimated "down" in Q
    ω_mes  = d × d̂                    correction [unit vector cross product]
    ḃ      = −k_I ω_mes
    q      ← q ⊗ exp(½ (ω − b + k_P ω_mes) Δt)    exact step for a rate held over Δt

Roll φ and pitch θ are those of ``R_Q^N = R_z(ψ) R_y(θ) R_x(φ)`` (the paper's Euler angles,
``R_Q^W = R_x(π) R_Q^N``), independent of the yaw ψ. The lab used k_P = 1.0 s⁻¹
(docs/references.md [R-COMPLEMENTARY-LAB]).

Conventions of the ``ahrs`` package (0.4.0, ``ahrs.filters.Mahony``; docs/references.md
[R-PKG-AHRS]) for comparisons: pass the *negated* specific force (it expects +g on z when level)
and the same gyro; its quaternion is then this ``q``. It integrates with an Euler step and skips
a sample whose gyro reads exactly zero; this filter does neither. On an accelerometer reading of
exactly zero the correction is skipped. With a constant gyro bias ``b`` about a horizontal axis
and k_I = 0 the tilt settles at an error of asin(|b|/k_P); the tests check it.

The step is compiled (:func:`complementary_update`, numba, no allocation) so the estimator's
1 kHz path (:func:`drone_link.estimation.onboard.imu_update`) runs it without the interpreter;
:class:`ComplementaryFilter` keeps its state in one float array (``STATE_SIZE``) for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

STATE_SIZE = 8
"""Filter state: ``q`` (w, x, y, z) of :math:`R_Q^N`, gyro bias ``b`` [rad/s], initialised (0/1)."""


@dataclass(frozen=True)
class ComplementaryParams:
    """Gains: ``k_p`` [1/s] toward the accelerometer's tilt, ``k_i`` [1/s²] for the gyro bias
    (0 = no bias estimation). Defaults are the lab's (k_P = 1.0 s⁻¹, no integral)."""

    k_p: float = 1.0
    k_i: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.k_p) and self.k_p >= 0.0):
            raise ValueError(f"k_p must be finite and >= 0, got {self.k_p!r}")
        if not (math.isfinite(self.k_i) and self.k_i >= 0.0):
            raise ValueError(f"k_i must be finite and >= 0, got {self.k_i!r}")


@numba.njit(cache=True)
def _tilt(fx: float, fy: float, fz: float) -> tuple[float, float]:
    return math.atan2(-fy, -fz), math.atan2(fx, math.hypot(fy, fz))


def tilt_from_accel(accel: tuple[float, float, float]) -> tuple[float, float]:
    """Roll and pitch [rad] of a body at rest whose accelerometer reads ``accel`` [m/s²]
    (specific force in Q, NED: ≈ (0, 0, −g) when level)."""
    return _tilt(float(accel[0]), float(accel[1]), float(accel[2]))


@numba.njit(cache=True)
def set_tilt(s: np.ndarray, roll: float, pitch: float) -> None:
    """Set the quaternion of the state ``s`` (``STATE_SIZE``,) to ``roll``, ``pitch`` [rad]
    and yaw 0."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    s[0], s[1], s[2], s[3] = cp * cr, cp * sr, sp * cr, -sp * sr


@numba.njit(cache=True)
def roll_pitch_of(s: np.ndarray) -> tuple[float, float]:
    """Roll φ and pitch θ [rad] of the state ``s`` (``STATE_SIZE``,)."""
    w, x, y, z = s[0], s[1], s[2], s[3]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    p = 2.0 * (w * y - x * z)
    pitch = math.asin(1.0 if p > 1.0 else -1.0 if p < -1.0 else p)
    return roll, pitch


@numba.njit(cache=True)
def complementary_update(
    s: np.ndarray,
    k_p: float,
    k_i: float,
    dt: float,
    wx: float,
    wy: float,
    wz: float,
    fx: float,
    fy: float,
    fz: float,
) -> None:
    """One IMU sample (gyro [rad/s], specific force [m/s²], in Q, ``dt`` [s] since the
    previous one) applied to the state ``s`` (``STATE_SIZE``,) in place (module docstring)."""
    norm_f = math.sqrt(fx * fx + fy * fy + fz * fz)
    if s[7] == 0.0 and norm_f > 0.0:
        roll, pitch = _tilt(fx, fy, fz)
        set_tilt(s, roll, pitch)
        s[7] = 1.0
        return
    w, x, y, z = s[0], s[1], s[2], s[3]
    if norm_f > 0.0:
        dx, dy, dz = -fx / norm_f, -fy / norm_f, -fz / norm_f
        ex = 2.0 * (x * z - w * y)
        ey = 2.0 * (y * z + w * x)
        ez = 1.0 - 2.0 * (x * x + y * y)
        mx = dy * ez - dz * ey
        my = dz * ex - dx * ez
        mz = dx * ey - dy * ex
        k_i_dt = k_i * dt
        s[4] -= k_i_dt * mx
        s[5] -= k_i_dt * my
        s[6] -= k_i_dt * mz
        wx += k_p * mx
        wy += k_p * my
        wz += k_p * mz
    wx -= s[4]
    wy -= s[5]
    wz -= s[6]
    rate = math.sqrt(wx * wx + wy * wy + wz * wz)
    half = 0.5 * rate * dt
    if half < 1e-6:
        c, k = 1.0 - 0.5 * half * half, 0.5 * dt * (1.0 - half * half / 6.0)
    else:
        c, k = math.cos(half), math.sin(half) / rate
    rx, ry, rz = k * wx, k * wy, k * wz
    qw = w * c - x * rx - y * ry - z * rz
    qx = w * rx + x * c + y * rz - z * ry
    qy = w * ry - x * rz + y * c + z * rx
    qz = w * rz + x * ry - y * rx + z * c
    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    s[0], s[1], s[2], s[3] = qw * n, qx * n, qy * n, qz * n


class ComplementaryFilter:
    """Roll/pitch estimator; see the module docstring.

    The first :meth:`update` with a non-zero accelerometer reading initialises the tilt
    from the accelerometer (yaw 0) unless ``roll0``/``pitch0`` [rad] are given.
    """

    def __init__(
        self,
        params: ComplementaryParams | None = None,
        roll0: float | None = None,
        pitch0: float | None = None,
    ) -> None:
        self.params = params if params is not None else ComplementaryParams()
        self._roll0 = roll0
        self._pitch0 = pitch0
        self.state = np.zeros(STATE_SIZE)
        """The filter state (``STATE_SIZE``,) that :func:`complementary_update` advances."""
        self.reset()

    def reset(self) -> None:
        """Back to the initial state (bias estimate zero)."""
        s = self.state
        s[:] = 0.0
        if self._roll0 is not None or self._pitch0 is not None:
            set_tilt(s, self._roll0 or 0.0, self._pitch0 or 0.0)
            s[7] = 1.0
        else:
            s[0] = 1.0

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """``q`` (w, x, y, z) of :math:`R_Q^N` (local NED frame, drifting yaw)."""
        s = self.state.tolist()
        return (s[0], s[1], s[2], s[3])

    @property
    def bias(self) -> tuple[float, float, float]:
        """Gyro-bias estimate ``b`` [rad/s] in Q."""
        s = self.state.tolist()
        return (s[4], s[5], s[6])

    @property
    def roll_pitch(self) -> tuple[float, float]:
        """Current roll φ and pitch θ [rad]."""
        return roll_pitch_of(self.state)

    def update(
        self,
        dt: float,
        gyro: tuple[float, float, float],
        accel: tuple[float, float, float],
    ) -> tuple[float, float]:
        """Feed one IMU sample: ``gyro`` [rad/s] and ``accel`` (specific force) [m/s²] in Q,
        ``dt`` [s] since the previous sample. Returns ``(roll, pitch)`` [rad]."""
        p = self.params
        complementary_update(
            self.state,
            p.k_p,
            p.k_i,
            float(dt),
            float(gyro[0]),
            float(gyro[1]),
            float(gyro[2]),
            float(accel[0]),
            float(accel[1]),
            float(accel[2]),
        )
        return roll_pitch_of(self.state)
