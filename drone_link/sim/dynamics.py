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

The hot path works on plain floats (≈ 10× faster than 3-vector numpy at this size).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from drone_link.frames import R_X_PI, euler_from_R_QW, quat_from_matrix, quat_to_matrix, rot_z
from drone_link.messages import GroundTruth
from drone_link.vehicle.airframe import VehicleParams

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
        return rot_z(self.euler[2]).T @ (R_X_PI @ self.v_W)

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


def derivative(x: Sequence[float], rotor_cmd: Sequence[float], params: VehicleParams) -> list:
    """``ẋ`` (17 floats) of the free flight dynamics (module docstring) for the state ``x``
    and the rotor command ``rotor_cmd`` [rad/s] (4,), already clipped to the motor range.
    No ground contact here."""
    (_, _, _, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, r0, r1, r2, r3) = x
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
    A, J, Ji = params.hot_loop_constants
    k = params.k_thrust
    f0, f1, f2, f3 = k * r0 * r0, k * r1 * r1, k * r2 * r2, k * r3 * r3
    tx = A[0][0] * f0 + A[0][1] * f1 + A[0][2] * f2 + A[0][3] * f3
    ty = A[1][0] * f0 + A[1][1] * f1 + A[1][2] * f2 + A[1][3] * f3
    tz = A[2][0] * f0 + A[2][1] * f1 + A[2][2] * f2 + A[2][3] * f3
    ux = R00 * vx + R10 * vy + R20 * vz  # v_Q = R_QWᵀ v_W
    uy = R01 * vx + R11 * vy + R21 * vz
    uz = R02 * vx + R12 * vy + R22 * vz
    speed = math.sqrt(ux * ux + uy * uy + uz * uz)
    cl, cq = params.drag_linear_Q, params.drag_quadratic_Q
    Fx = -(cl[0] + speed * cq[0]) * ux
    Fy = -(cl[1] + speed * cq[1]) * uy
    Fz = -(cl[2] + speed * cq[2]) * uz - (f0 + f1 + f2 + f3)
    Lx = J[0][0] * wx + J[0][1] * wy + J[0][2] * wz
    Ly = J[1][0] * wx + J[1][1] * wy + J[1][2] * wz
    Lz = J[2][0] * wx + J[2][1] * wy + J[2][2] * wz
    mx = tx - (wy * Lz - wz * Ly)
    my = ty - (wz * Lx - wx * Lz)
    mz = tz - (wx * Ly - wy * Lx)
    inv_m = 1.0 / params.mass_kg
    inv_tau = 1.0 / params.motor_time_constant_s
    c0, c1, c2, c3 = rotor_cmd
    return [
        vx,
        vy,
        vz,
        (R00 * Fx + R01 * Fy + R02 * Fz) * inv_m,
        (R10 * Fx + R11 * Fy + R12 * Fz) * inv_m,
        (R20 * Fx + R21 * Fy + R22 * Fz) * inv_m - params.gravity,
        -0.5 * (qx * wx + qy * wy + qz * wz),
        0.5 * (qw * wx + qy * wz - qz * wy),
        0.5 * (qw * wy - qx * wz + qz * wx),
        0.5 * (qw * wz + qx * wy - qy * wx),
        Ji[0][0] * mx + Ji[0][1] * my + Ji[0][2] * mz,
        Ji[1][0] * mx + Ji[1][1] * my + Ji[1][2] * mz,
        Ji[2][0] * mx + Ji[2][1] * my + Ji[2][2] * mz,
        (c0 - r0) * inv_tau,
        (c1 - r1) * inv_tau,
        (c2 - r2) * inv_tau,
        (c3 - r3) * inv_tau,
    ]


def step(
    state: VehicleState, rotor_cmd: Sequence[float] | np.ndarray, dt: float, params: VehicleParams
) -> VehicleState:
    """Advance ``state`` by ``dt`` [s] (≤ 2 ms recommended) under the rotor-speed command
    ``rotor_cmd`` [rad/s] (4,), held constant over the step: one RK4 step of
    :func:`derivative`, quaternion renormalised, then the ground-contact constraint.
    Deterministic: no randomness."""
    lo, hi = params.rotor_speed_min, params.rotor_speed_max
    cmd = [min(max(float(c), lo), hi) for c in rotor_cmd]
    x = state.x.tolist()
    h = 0.5 * dt
    k1 = derivative(x, cmd, params)
    k2 = derivative([a + h * b for a, b in zip(x, k1, strict=True)], cmd, params)
    k3 = derivative([a + h * b for a, b in zip(x, k2, strict=True)], cmd, params)
    k4 = derivative([a + dt * b for a, b in zip(x, k3, strict=True)], cmd, params)
    s = dt / 6.0
    x_new = np.array(
        [
            a + s * (b1 + 2.0 * (b2 + b3) + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
        ]
    )
    x_new[Q] *= 1.0 / math.sqrt(x_new[6:10] @ x_new[6:10])
    apply_ground_contact(x_new, params)
    return VehicleState(x_new, (x_new[V] - state.x[V]) * (1.0 / dt))


def apply_ground_contact(x: np.ndarray, params: VehicleParams) -> bool:
    """Enforce the floor on the state vector ``x`` in place; True when the vehicle stands.

    Below the floor, O_Q is put back at ``rest_height_m`` and any downward velocity removed
    (an inelastic touch-down). If it then touches and the vertical thrust component is at most
    the weight, the landing gear carries it: velocity and angular velocity zero, roll and pitch
    zero, yaw kept (static friction, flat gear).
    """
    floor = params.rest_height_m
    if x[2] > floor:
        return False
    x[2] = floor
    x[5] = max(x[5], 0.0)
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)  # R_QW[2, 2]: thrust (along -z_Q) has z_W part -r22
    lift = -r22 * params.k_thrust * float(x[OMEGA] @ x[OMEGA])
    if lift > params.weight_N:
        return False
    yaw = math.atan2(-2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
    x[V] = 0.0
    x[W] = 0.0
    x[Q] = quat_from_matrix(R_X_PI @ rot_z(yaw))
    return True
