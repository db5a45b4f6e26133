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

Plain Python floats (no array allocation): one :meth:`ComplementaryFilter.update` per IMU
sample at ≈ 1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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


def tilt_from_accel(accel: tuple[float, float, float]) -> tuple[float, float]:
    """Roll and pitch [rad] of a body at rest whose accelerometer reads ``accel`` [m/s²]
    (specific force in Q, NED: ≈ (0, 0, −g) when level)."""
    fx, fy, fz = accel
    return math.atan2(-fy, -fz), math.atan2(fx, math.hypot(fy, fz))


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
        self.reset()

    def reset(self) -> None:
        """Back to the initial state (bias estimate zero)."""
        self._bx = self._by = self._bz = 0.0
        self._initialised = False
        if self._roll0 is not None or self._pitch0 is not None:
            self._set_tilt(self._roll0 or 0.0, self._pitch0 or 0.0)
            self._initialised = True
        else:
            self._qw, self._qx, self._qy, self._qz = 1.0, 0.0, 0.0, 0.0

    def _set_tilt(self, roll: float, pitch: float) -> None:
        cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
        cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
        self._qw, self._qx, self._qy, self._qz = cp * cr, cp * sr, sp * cr, -sp * sr

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """``q`` (w, x, y, z) of :math:`R_Q^N` (local NED frame, drifting yaw)."""
        return (self._qw, self._qx, self._qy, self._qz)

    @property
    def bias(self) -> tuple[float, float, float]:
        """Gyro-bias estimate ``b`` [rad/s] in Q."""
        return (self._bx, self._by, self._bz)

    @property
    def roll_pitch(self) -> tuple[float, float]:
        """Current roll φ and pitch θ [rad]."""
        w, x, y, z = self._qw, self._qx, self._qy, self._qz
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        s = 2.0 * (w * y - x * z)
        pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        return roll, pitch

    def update(
        self,
        dt: float,
        gyro: tuple[float, float, float],
        accel: tuple[float, float, float],
    ) -> tuple[float, float]:
        """Feed one IMU sample: ``gyro`` [rad/s] and ``accel`` (specific force) [m/s²] in Q,
        ``dt`` [s] since the previous sample. Returns ``(roll, pitch)`` [rad]."""
        fx, fy, fz = accel
        norm_f = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not self._initialised and norm_f > 0.0:
            self._set_tilt(*tilt_from_accel(accel))
            self._initialised = True
            return self.roll_pitch
        wx, wy, wz = gyro
        w, x, y, z = self._qw, self._qx, self._qy, self._qz
        if norm_f > 0.0:
            dx, dy, dz = -fx / norm_f, -fy / norm_f, -fz / norm_f
            ex = 2.0 * (x * z - w * y)
            ey = 2.0 * (y * z + w * x)
            ez = 1.0 - 2.0 * (x * x + y * y)
            mx = dy * ez - dz * ey
            my = dz * ex - dx * ez
            mz = dx * ey - dy * ex
            k_i_dt = self.params.k_i * dt
            self._bx -= k_i_dt * mx
            self._by -= k_i_dt * my
            self._bz -= k_i_dt * mz
            k_p = self.params.k_p
            wx += k_p * mx
            wy += k_p * my
            wz += k_p * mz
        wx -= self._bx
        wy -= self._by
        wz -= self._bz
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
        self._qw, self._qx, self._qy, self._qz = qw * n, qx * n, qy * n, qz * n
        return self.roll_pitch
