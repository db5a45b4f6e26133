"""Rigid-body quadrotor dynamics in W (NWU) with the NED body frame Q: a pure derivative and a
fixed-step RK4 integrator with first-order motor lag, drag and ground contact.

State vector ``x`` (17,): ``p_W`` [m] (O_Q in W), ``v_W`` [m/s], ``q_QW`` (scalar-first
quaternion of ``R_QW``), ``omega_Q`` [rad/s] (angular velocity of Q in Q), rotor speeds Ω
[rad/s]. With rotor thrusts ``f_i = k_T Ω_i²`` and the allocation ``A`` of
:class:`~drone_link.vehicle.airframe.VehicleParams`::

    ṗ_W = v_W
    v̇_W = g_W + R_QW F_Q / m,   F_Q = (0, 0, -Σ f_i) - c_lin ⊙ v_Q - |v_Q| c_quad ⊙ v_Q
    q̇   = ½ q ⊗ (0, ω_Q)
    ω̇_Q = J⁻¹ (τ_Q - ω_Q × J ω_Q),   τ_Q = A[1:] f
    Ω̇   = (clip(Ω_cmd) - Ω) / τ_m

with ``g_W = (0, 0, -g)`` and ``v_Q = R_QWᵀ v_W``. Ground contact (floor ``z_W = 0``) is a
constraint applied after each step: O_Q never goes below ``rest_height_m``; when the vehicle
touches the floor and its thrust does not lift it, it stands (level, same yaw, at rest).

The hot path is compiled (numba, no allocation): :func:`derivative_into`, :func:`rk4_step_into`
and :func:`ground_contact` work on flat arrays with the constants of
:attr:`~drone_link.vehicle.airframe.VehicleParams.kernel_constants`; :func:`derivative`
and :func:`step` are their Python entry points (speed: docs/simulator.md, Speed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from drone_link.frames import R_X_PI, euler_from_R_QW, quat_from_matrix, quat_to_matrix, rot_z
from drone_link.messages import GroundTruth
from drone_link.vehicle.airframe import (
    KC_A,
    KC_CL,
    KC_CQ,
    KC_G,
    KC_INV_M,
    KC_INV_TAU,
    KC_J,
    KC_JI,
    KC_K,
    KC_REST,
    KC_RMAX,
    KC_RMIN,
    KC_WEIGHT,
    VehicleParams,
)

STATE_SIZE = 17
P, V, Q, W, OMEGA = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13), slice(13, 17)
"""Slices of the state vector: position, velocity, quaternion, angular velocity, rotor speeds."""


@dataclass(frozen=True, eq=False)
class VehicleState:
    """True state of the vehicle: the state vector ``x`` (17,, read-only) and ``a_W``, the
    mean acceleration of O_Q in W over the step that produced it (``Δv_W / dt``, contact
    included), which is what an accelerometer at O_Q integrates."""

    x: np.ndarray
    a_W: np.ndarray

    def __post_init__(self) -> None:
        self.x.setflags(write=False)
        self.a_W.setflags(write=False)

    @property
    def p_W(self) -> np.ndarray:
        """Position of O_Q in W [m] (3,)."""
        return self.x[P]

    @property
    def v_W(self) -> np.ndarray:
        """Velocity of O_Q in W [m/s] (3,)."""
        return self.x[V]

    @property
    def q_QW(self) -> np.ndarray:
        """Unit quaternion (w, x, y, z) of ``R_QW`` (4,)."""
        return self.x[Q]

    @property
    def omega_Q(self) -> np.ndarray:
        """Angular velocity of Q in Q [rad/s] (3,): what the gyros measure."""
        return self.x[W]

    @property
    def rotor_speeds(self) -> np.ndarray:
        """Rotor speeds Ω [rad/s] (4,)."""
        return self.x[OMEGA]

    @cached_property
    def R_QW(self) -> np.ndarray:
        """Rotation from Q (NED body) to W (NWU) coordinates (3×3)."""
        return quat_to_matrix(self.q_QW)

    @cached_property
    def euler(self) -> tuple[float, float, float]:
        """``(roll, pitch, yaw)`` [rad] with ``R_QW = Rx(π) Rz(ψ) Ry(θ) Rx(φ)`` (paper §3)."""
        return euler_from_R_QW(self.R_QW)

    @property
    def v_H(self) -> np.ndarray:
        """Velocity of O_Q in the horizontal frame H (NED, yaw of Q) [m/s]: eq. 5's ``v_H``."""
        # rot_z(ψ)ᵀ R_X_PI v_W in scalars (per telemetry message; numpy's per-call cost).
        vx, vy, vz = self.v_W.tolist()
        yaw = self.euler[2]
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([c * vx - s * vy, -s * vx - c * vy, -vz])

    def ground_truth(self, t: float) -> GroundTruth:
        """The simulation-only :class:`~drone_link.messages.GroundTruth` message at ``t`` [s]."""
        roll, pitch, yaw = self.euler
        v, p = self.v_H.tolist(), self.p_W.tolist()
        return GroundTruth(
            t=t, v=(v[0], v[1], v[2]), position=(p[0], p[1], p[2]), roll=roll, pitch=pitch, yaw=yaw
        )

    @classmethod
    def from_vector(cls, x: np.ndarray, a_W: np.ndarray | None = None) -> VehicleState:
        """State of (a copy of) the vector ``x`` (17,); ``a_W`` defaults to zero."""
        return cls(np.array(x, dtype=float), np.zeros(3) if a_W is None else np.array(a_W))

    @classmethod
    def standing(
        cls, params: VehicleParams, x_W: float = 0.0, y_W: float = 0.0, yaw: float = 0.0
    ) -> VehicleState:
        """At rest on the floor at ``(x_W, y_W)`` [m], level, heading ``yaw`` [rad], motors off."""
        x = np.zeros(STATE_SIZE)
        x[P] = (x_W, y_W, params.rest_height_m)
        x[Q] = quat_from_matrix(R_X_PI @ rot_z(yaw))
        return cls(x, np.zeros(3))


@numba.njit(cache=True)
def derivative_into(x: np.ndarray, cmd: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    """``ẋ`` (17,) into ``out`` of the free flight dynamics (module docstring) for the state
    ``x`` (17,) and the rotor command ``cmd`` [rad/s] (4,), already clipped to the motor
    range; ``c`` are the vehicle's ``kernel_constants``. No ground contact here."""
    vx, vy, vz = x[3], x[4], x[5]
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw * n, qx * n, qy * n, qz * n
    R00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    R01 = 2.0 * (qx * qy - qw * qz)
    R02 = 2.0 * (qx * qz + qw * qy)
    R10 = 2.0 * (qx * qy + qw * qz)
    R11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    R12 = 2.0 * (qy * qz - qw * qx)
    R20 = 2.0 * (qx * qz - qw * qy)
    R21 = 2.0 * (qy * qz + qw * qx)
    R22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    k = c[KC_K]
    f0, f1, f2, f3 = k * x[13] * x[13], k * x[14] * x[14], k * x[15] * x[15], k * x[16] * x[16]
    A = KC_A
    tx = c[A + 0] * f0 + c[A + 1] * f1 + c[A + 2] * f2 + c[A + 3] * f3
    ty = c[A + 4] * f0 + c[A + 5] * f1 + c[A + 6] * f2 + c[A + 7] * f3
    tz = c[A + 8] * f0 + c[A + 9] * f1 + c[A + 10] * f2 + c[A + 11] * f3
    ux = R00 * vx + R10 * vy + R20 * vz  # v_Q = R_QWᵀ v_W
    uy = R01 * vx + R11 * vy + R21 * vz
    uz = R02 * vx + R12 * vy + R22 * vz
    speed = math.sqrt(ux * ux + uy * uy + uz * uz)
    Fx = -(c[KC_CL] + speed * c[KC_CQ]) * ux
    Fy = -(c[KC_CL + 1] + speed * c[KC_CQ + 1]) * uy
    Fz = -(c[KC_CL + 2] + speed * c[KC_CQ + 2]) * uz - (f0 + f1 + f2 + f3)
    J = KC_J
    Lx = c[J + 0] * wx + c[J + 1] * wy + c[J + 2] * wz
    Ly = c[J + 3] * wx + c[J + 4] * wy + c[J + 5] * wz
    Lz = c[J + 6] * wx + c[J + 7] * wy + c[J + 8] * wz
    mx = tx - (wy * Lz - wz * Ly)
    my = ty - (wz * Lx - wx * Lz)
    mz = tz - (wx * Ly - wy * Lx)
    inv_m, inv_tau = c[KC_INV_M], c[KC_INV_TAU]
    Ji = KC_JI
    out[0], out[1], out[2] = vx, vy, vz
    out[3] = (R00 * Fx + R01 * Fy + R02 * Fz) * inv_m
    out[4] = (R10 * Fx + R11 * Fy + R12 * Fz) * inv_m
    out[5] = (R20 * Fx + R21 * Fy + R22 * Fz) * inv_m - c[KC_G]
    out[6] = -0.5 * (qx * wx + qy * wy + qz * wz)
    out[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    out[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    out[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    out[10] = c[Ji + 0] * mx + c[Ji + 1] * my + c[Ji + 2] * mz
    out[11] = c[Ji + 3] * mx + c[Ji + 4] * my + c[Ji + 5] * mz
    out[12] = c[Ji + 6] * mx + c[Ji + 7] * my + c[Ji + 8] * mz
    for i in range(4):
        out[13 + i] = (cmd[i] - x[13 + i]) * inv_tau


@numba.njit(cache=True)
def ground_contact(x: np.ndarray, c: np.ndarray) -> bool:
    """Enforce the floor on the state vector ``x`` in place; True when the vehicle stands.

    Below the floor, O_Q is put back at ``rest_height_m`` and any downward velocity removed
    (an inelastic touch-down). If it then touches and the vertical thrust component is at most
    the weight, the landing gear carries it: velocity and angular velocity zero, roll and pitch
    zero, yaw kept (static friction, flat gear).
    """
    floor = c[KC_REST]
    if x[2] > floor:
        return False
    x[2] = floor
    x[5] = max(x[5], 0.0)
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)  # R_QW[2, 2]: thrust (along -z_Q) has z_W part -r22
    omega2 = x[13] * x[13] + x[14] * x[14] + x[15] * x[15] + x[16] * x[16]
    if -r22 * c[KC_K] * omega2 > c[KC_WEIGHT]:
        return False
    yaw = math.atan2(-2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[3:6] = 0.0
    x[10:13] = 0.0
    # q of R_QW = Rx(π) Rz(ψ): (0, 1, 0, 0) ⊗ (cos ψ/2, 0, 0, sin ψ/2)
    x[6], x[7], x[8], x[9] = 0.0, math.cos(0.5 * yaw), -math.sin(0.5 * yaw), 0.0
    return True


@numba.njit(cache=True)
def rk4_step_into(
    x: np.ndarray, rotor_cmd: np.ndarray, dt: float, c: np.ndarray, work: np.ndarray
) -> None:
    """Advance the state vector ``x`` (17,) in place by ``dt`` [s] under ``rotor_cmd`` [rad/s]
    (4,), held over the step: clipped to the motor range, one RK4 step of
    :func:`derivative_into`, quaternion renormalised, then :func:`ground_contact`. ``work`` is
    scratch space (7, 17)."""
    cmd = work[6, 0:4]
    for i in range(4):
        cmd[i] = min(max(rotor_cmd[i], c[KC_RMIN]), c[KC_RMAX])
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    h = 0.5 * dt
    derivative_into(x, cmd, c, k1)
    for i in range(17):
        xt[i] = x[i] + h * k1[i]
    derivative_into(xt, cmd, c, k2)
    for i in range(17):
        xt[i] = x[i] + h * k2[i]
    derivative_into(xt, cmd, c, k3)
    for i in range(17):
        xt[i] = x[i] + dt * k3[i]
    derivative_into(xt, cmd, c, k4)
    s = dt / 6.0
    for i in range(17):
        x[i] = x[i] + s * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    n = 1.0 / math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    for i in range(6, 10):
        x[i] *= n
    ground_contact(x, c)


def derivative(x: Sequence[float], rotor_cmd: Sequence[float], params: VehicleParams) -> list:
    """``ẋ`` (17 floats) of :func:`derivative_into` for the state ``x`` and the rotor
    command ``rotor_cmd`` [rad/s] (4,), already clipped to the motor range."""
    out = np.empty(STATE_SIZE)
    derivative_into(
        np.asarray(x, dtype=float), np.asarray(rotor_cmd, dtype=float), params.kernel_constants, out
    )
    return out.tolist()


def step(
    state: VehicleState, rotor_cmd: Sequence[float] | np.ndarray, dt: float, params: VehicleParams
) -> VehicleState:
    """Advance ``state`` by ``dt`` [s] (≤ 2 ms recommended) under the rotor-speed command
    ``rotor_cmd`` [rad/s] (4,), held constant over the step (:func:`rk4_step_into`).
    Deterministic: no randomness."""
    x_new = np.array(state.x, dtype=float)
    rk4_step_into(
        x_new,
        np.asarray(rotor_cmd, dtype=float),
        float(dt),
        params.kernel_constants,
        np.empty((7, STATE_SIZE)),
    )
    return VehicleState(x_new, (x_new[V] - state.x[V]) * (1.0 / dt))
