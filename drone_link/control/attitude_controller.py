"""Onboard low-level controller like the MK flight controller: thrust, roll, pitch and yaw-rate
set-points in, four rotor-speed commands out.

Roll and pitch are regulated on SO(3) between the measured and desired tilt
``R_QH = Ry(θ) Rx(φ)`` (the yaw is not an attitude here: only its rate is commanded, as on the
MK, whose yaw stick is a gyro rate):

    e_R = ½ vee(R_dᵀ R - Rᵀ R_d),   e_R[2] := 0
    τ_Q = J (-k_R ⊙ e_R - k_ω ⊙ (ω_Q - (0, 0, r_d))) + ω_Q × J ω_Q

The mixer solves ``(T, τ_Q) = A f`` for the rotor thrusts f, clips them to what the motors
give, and returns ``Ω = sqrt(f / k_T)`` (Lee, Leok, McClamroch 2010 for the attitude error).
The measured roll, pitch and body rates come in explicitly (onboard estimate or, in tests,
the truth): this controller never reads ground truth itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drone_link.vehicle.airframe import VehicleParams

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AttitudeSetpoint:
    """What the velocity tracker asks of the low-level controller.

    ``thrust_N`` total thrust along ``-z_Q`` [N]; ``roll``, ``pitch`` [rad] of
    ``R_QW = Rx(π) Rz(ψ) Ry(θ) Rx(φ)``; ``yaw_rate`` [rad/s] about ``z_Q`` (NED: positive
    turns the nose to the right).
    """

    thrust_N: float
    roll: float
    pitch: float
    yaw_rate: float


@dataclass(frozen=True)
class AttitudeGains:
    """Gains of :class:`AttitudeController` (per body axis x, y, z of Q).

    Defaults: tilt loop of 20 rad/s natural frequency and damping 0.875 without motor lag;
    with the 30 ms motor lag of the paper's platform (``assets/vehicles/mk_quadro.json``) they
    give the velocity-step response in docs/simulator.md (chosen from a scan there).
    """

    k_angle: Vec3 = (400.0, 400.0, 0.0)
    """``k_R`` [1/s²]; the z entry is unused (yaw is rate-controlled)."""
    k_rate: Vec3 = (35.0, 35.0, 12.0)
    """``k_ω`` [1/s]."""


class AttitudeController:
    """MK-like attitude and yaw-rate controller with a thrust mixer (stateless; plain floats
    on this 1 kHz path)."""

    def __init__(self, params: VehicleParams, gains: AttitudeGains | None = None) -> None:
        self.params = params
        self.gains = gains or AttitudeGains()
        self._f_min = params.k_thrust * params.rotor_speed_min**2
        self._f_max = params.k_thrust * params.rotor_speed_max**2
        self._mixer = tuple(tuple(r) for r in params.allocation_inv.tolist())

    def torque(
        self,
        setpoint: AttitudeSetpoint,
        roll: float,
        pitch: float,
        omega_Q: Sequence[float] | np.ndarray,
    ) -> tuple[float, float, float]:
        """Desired torque about O_Q in Q [N·m] for the measured ``roll``, ``pitch`` [rad] and
        body rates ``omega_Q`` [rad/s] (3,)."""
        R = _R_QH(roll, pitch)
        Rd = _R_QH(setpoint.roll, setpoint.pitch)
        # e_R = ½ vee(R_dᵀR − RᵀR_d): (M21 − M12)/2, (M02 − M20)/2 with M = R_dᵀ R
        M21 = Rd[0][2] * R[0][1] + Rd[1][2] * R[1][1] + Rd[2][2] * R[2][1]
        M12 = Rd[0][1] * R[0][2] + Rd[1][1] * R[1][2] + Rd[2][1] * R[2][2]
        M02 = Rd[0][0] * R[0][2] + Rd[1][0] * R[1][2] + Rd[2][0] * R[2][2]
        M20 = Rd[0][2] * R[0][0] + Rd[1][2] * R[1][0] + Rd[2][2] * R[2][0]
        kx, ky, _ = self.gains.k_angle
        kwx, kwy, kwz = self.gains.k_rate
        wx, wy, wz = (float(w) for w in omega_Q)
        ax = -kx * 0.5 * (M21 - M12) - kwx * wx
        ay = -ky * 0.5 * (M02 - M20) - kwy * wy
        az = -kwz * (wz - setpoint.yaw_rate)
        _, J, _ = self.params.hot_loop_constants
        Lx = J[0][0] * wx + J[0][1] * wy + J[0][2] * wz
        Ly = J[1][0] * wx + J[1][1] * wy + J[1][2] * wz
        Lz = J[2][0] * wx + J[2][1] * wy + J[2][2] * wz
        return (
            J[0][0] * ax + J[0][1] * ay + J[0][2] * az + wy * Lz - wz * Ly,
            J[1][0] * ax + J[1][1] * ay + J[1][2] * az + wz * Lx - wx * Lz,
            J[2][0] * ax + J[2][1] * ay + J[2][2] * az + wx * Ly - wy * Lx,
        )

    def mix(self, thrust_N: float, torque_Q: Sequence[float]) -> np.ndarray:
        """Rotor-speed command [rad/s] (4,) for total thrust [N] and torque [N·m] (3,), each
        rotor thrust clipped to the motor range."""
        tx, ty, tz = torque_Q
        lo, hi, inv_k = self._f_min, self._f_max, 1.0 / self.params.k_thrust
        return np.array(
            [
                math.sqrt(
                    min(max(r[0] * thrust_N + r[1] * tx + r[2] * ty + r[3] * tz, lo), hi) * inv_k
                )
                for r in self._mixer
            ]
        )

    def update(
        self,
        setpoint: AttitudeSetpoint,
        roll: float,
        pitch: float,
        omega_Q: Sequence[float] | np.ndarray,
    ) -> np.ndarray:
        """Rotor-speed command [rad/s] (4,) for ``setpoint`` given the measured attitude."""
        return self.mix(setpoint.thrust_N, self.torque(setpoint, roll, pitch, omega_Q))

    def idle(self) -> np.ndarray:
        """Rotor-speed command [rad/s] (4,) when armed on the ground: all at idle speed."""
        return np.full(4, self.params.rotor_speed_idle)

    @staticmethod
    def off() -> np.ndarray:
        """Rotor-speed command [rad/s] (4,) with the motors off."""
        return np.zeros(4)


def _R_QH(roll: float, pitch: float) -> tuple[tuple[float, float, float], ...]:
    """Rows of ``R_QH = Ry(θ) Rx(φ)`` (:func:`drone_link.frames.R_QH_from_roll_pitch`)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return ((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr))
