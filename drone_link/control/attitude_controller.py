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
the truth): this controller never reads ground truth itself. The law is compiled
(:func:`rotor_command`, numba) so that the simulator's 1 kHz loop runs it without the
interpreter; :class:`AttitudeController` is its Python entry point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from drone_link.vehicle.airframe import KC_J, VehicleParams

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
    """Gains of :class:`AttitudeController` (per body axis x, y, z of Q). No defaults: they
    belong to the vehicle (``gains.attitude`` of its description; the MK-Quadro's give the
    velocity-step response in docs/simulator.md, chosen from a scan there).
    """

    k_angle: Vec3
    """``k_R`` [1/s²]; the z entry is unused (yaw is rate-controlled)."""
    k_rate: Vec3
    """``k_ω`` [1/s]."""


AC_SIZE = 24
"""Controller constants (:meth:`AttitudeController.constants`): k_R x, y, k_ω x, y, z, rotor
thrust min and max [N], 1/k_T, the mixer A⁻¹ (16, row-major)."""


@numba.njit(cache=True)
def _R_QH(roll: float, pitch: float) -> tuple:
    """Rows of ``R_QH = Ry(θ) Rx(φ)`` (:func:`drone_link.frames.R_QH_from_roll_pitch`)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return ((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr))


@numba.njit(cache=True)
def attitude_torque(
    ac: np.ndarray,
    c: np.ndarray,
    sp_roll: float,
    sp_pitch: float,
    sp_yaw_rate: float,
    roll: float,
    pitch: float,
    wx: float,
    wy: float,
    wz: float,
) -> tuple[float, float, float]:
    """Desired torque about O_Q in Q [N·m] (module docstring) for the set-point tilt and yaw
    rate and the measured ``roll``, ``pitch`` [rad] and body rates [rad/s]; ``ac`` the
    controller's constants, ``c`` the vehicle's ``kernel_constants``."""
    R = _R_QH(roll, pitch)
    Rd = _R_QH(sp_roll, sp_pitch)
    # e_R = ½ vee(R_dᵀR − RᵀR_d): (M21 − M12)/2, (M02 − M20)/2 with M = R_dᵀ R
    M21 = Rd[0][2] * R[0][1] + Rd[1][2] * R[1][1] + Rd[2][2] * R[2][1]
    M12 = Rd[0][1] * R[0][2] + Rd[1][1] * R[1][2] + Rd[2][1] * R[2][2]
    M02 = Rd[0][0] * R[0][2] + Rd[1][0] * R[1][2] + Rd[2][0] * R[2][2]
    M20 = Rd[0][2] * R[0][0] + Rd[1][2] * R[1][0] + Rd[2][2] * R[2][0]
    ax = -ac[0] * 0.5 * (M21 - M12) - ac[2] * wx
    ay = -ac[1] * 0.5 * (M02 - M20) - ac[3] * wy
    az = -ac[4] * (wz - sp_yaw_rate)
    J = KC_J
    Lx = c[J + 0] * wx + c[J + 1] * wy + c[J + 2] * wz
    Ly = c[J + 3] * wx + c[J + 4] * wy + c[J + 5] * wz
    Lz = c[J + 6] * wx + c[J + 7] * wy + c[J + 8] * wz
    return (
        c[J + 0] * ax + c[J + 1] * ay + c[J + 2] * az + wy * Lz - wz * Ly,
        c[J + 3] * ax + c[J + 4] * ay + c[J + 5] * az + wz * Lx - wx * Lz,
        c[J + 6] * ax + c[J + 7] * ay + c[J + 8] * az + wx * Ly - wy * Lx,
    )


@numba.njit(cache=True)
def mix_into(
    ac: np.ndarray, thrust_N: float, tx: float, ty: float, tz: float, out: np.ndarray
) -> None:
    """Rotor-speed command [rad/s] (4,) into ``out`` for total thrust [N] and torque [N·m],
    each rotor thrust clipped to the motor range."""
    lo, hi, inv_k = ac[5], ac[6], ac[7]
    for i in range(4):
        r = 8 + 4 * i
        f = ac[r] * thrust_N + ac[r + 1] * tx + ac[r + 2] * ty + ac[r + 3] * tz
        out[i] = math.sqrt(min(max(f, lo), hi) * inv_k)


@numba.njit(cache=True)
def rotor_command(
    ac: np.ndarray,
    c: np.ndarray,
    setpoint: np.ndarray,
    roll: float,
    pitch: float,
    wx: float,
    wy: float,
    wz: float,
    out: np.ndarray,
) -> None:
    """Rotor-speed command [rad/s] (4,) into ``out`` for ``setpoint`` (thrust [N], roll, pitch
    [rad], yaw rate [rad/s]) given the measured attitude and body rates."""
    tx, ty, tz = attitude_torque(
        ac, c, setpoint[1], setpoint[2], setpoint[3], roll, pitch, wx, wy, wz
    )
    mix_into(ac, setpoint[0], tx, ty, tz, out)


class AttitudeController:
    """MK-like attitude and yaw-rate controller with a thrust mixer (stateless; compiled on
    this 1 kHz path)."""

    def __init__(self, params: VehicleParams, gains: AttitudeGains) -> None:
        self.params = params
        self.gains = gains
        g = self.gains
        self.constants = np.concatenate(
            [
                [g.k_angle[0], g.k_angle[1], g.k_rate[0], g.k_rate[1], g.k_rate[2]],
                [
                    params.k_thrust * params.rotor_speed_min**2,
                    params.k_thrust * params.rotor_speed_max**2,
                    1.0 / params.k_thrust,
                ],
                params.allocation_inv.ravel(),
            ]
        ).astype(float)
        """The controller's constants (``AC_SIZE``,) for :func:`rotor_command`."""

    def torque(
        self,
        setpoint: AttitudeSetpoint,
        roll: float,
        pitch: float,
        omega_Q: Sequence[float] | np.ndarray,
    ) -> tuple[float, float, float]:
        """Desired torque about O_Q in Q [N·m] for the measured ``roll``, ``pitch`` [rad] and
        body rates ``omega_Q`` [rad/s] (3,)."""
        wx, wy, wz = (float(w) for w in omega_Q)
        return attitude_torque(
            self.constants,
            self.params.kernel_constants,
            float(setpoint.roll),
            float(setpoint.pitch),
            float(setpoint.yaw_rate),
            float(roll),
            float(pitch),
            wx,
            wy,
            wz,
        )

    def mix(self, thrust_N: float, torque_Q: Sequence[float]) -> np.ndarray:
        """Rotor-speed command [rad/s] (4,) for total thrust [N] and torque [N·m] (3,), each
        rotor thrust clipped to the motor range."""
        out = np.empty(4)
        tx, ty, tz = (float(v) for v in torque_Q)
        mix_into(self.constants, float(thrust_N), tx, ty, tz, out)
        return out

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
