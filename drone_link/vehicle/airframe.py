"""Airframe parameters of a quadrotor (rigid body, rotors, drag, landing gear), SI units.

Conventions: body frame Q is NED (x nose, y right, z down), rotor positions ``p_QR_Q`` are
relative to the centre of mass O_Q, each rotor pushes along ``-z_Q`` with thrust
``k_thrust Ω²`` [N] and puts a reaction torque ``yaw_sign · k_torque Ω²`` [N·m] about ``+z_Q``.
The floor is the plane ``z_W = 0`` of the world W (NWU); standing on it, O_Q is
``rest_height`` above it.

The numbers of a real vehicle live in its description file (``assets/vehicles/*.json``, read by
:mod:`drone_link.vehicle.description`), with their sources.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from drone_link.errors import DroneLinkError
from drone_link.frames import GRAVITY, R_X_PI

Vec3 = tuple[float, float, float]


class VehicleParamsError(DroneLinkError, ValueError):
    """A parameter set asks for an effect this model does not have."""


@dataclass(frozen=True)
class VehicleParams:
    """Rigid body, rotors, drag and landing gear of a quadrotor (SI units, Q = NED body).

    Derived arrays (``inertia_Q``, ``allocation``, …) are computed once and read-only.
    """

    name: str
    mass_kg: float
    inertia_diag_Q: Vec3
    """Principal moments ``(I_xx, I_yy, I_zz)`` [kg·m²] about the axes of Q."""
    inertia_products_Q: Vec3
    """Products ``(I_xy, I_xz, I_yz)`` [kg·m²] in Q (the tensor's off-diagonal entries)."""
    rotor_positions_Q: tuple[Vec3, Vec3, Vec3, Vec3]
    """``p_QR_Q`` of the four rotor hubs [m]."""
    rotor_yaw_signs: tuple[float, float, float, float]
    """Sign of each rotor's reaction torque about ``+z_Q`` (two +1, two −1)."""
    k_thrust: float
    """Thrust coefficient [N/(rad/s)²]."""
    k_torque: float
    """Reaction torque coefficient [N·m/(rad/s)²]."""
    motor_time_constant_s: float
    """First-order lag of rotor speed behind its command [s]."""
    rotor_speed_min: float
    """[rad/s]; 0 lets the motors stop."""
    rotor_speed_max: float
    """[rad/s] at full throttle."""
    rotor_speed_idle: float
    """[rad/s] when armed on the ground: spinning, far below lift-off."""
    drag_linear_Q: Vec3
    """Linear drag ``F = -c ⊙ v_Q`` [N·s/m] (rotor drag, dominant for small quadrotors)."""
    drag_quadratic_Q: Vec3
    """Quadratic drag ``F = -|v_Q| c ⊙ v_Q`` [N·s²/m²] (parasitic drag, as RotorPy)."""
    rest_height_m: float
    """Height of O_Q above the floor when standing on the landing gear [m]."""
    body_radius_m: float
    """Radius of a sphere about O_Q that encloses frame and propellers [m] (collisions)."""
    gravity: float = GRAVITY
    """[m/s²]; RotorPy uses 9.81."""

    @cached_property
    def inertia_Q(self) -> np.ndarray:
        """Inertia tensor about O_Q in Q [kg·m²] (3×3, read-only)."""
        ixx, iyy, izz = self.inertia_diag_Q
        ixy, ixz, iyz = self.inertia_products_Q
        J = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        return _read_only(J)

    @cached_property
    def inertia_inv_Q(self) -> np.ndarray:
        """Inverse of :attr:`inertia_Q` [1/(kg·m²)] (3×3, read-only)."""
        return _read_only(np.linalg.inv(self.inertia_Q))

    @cached_property
    def allocation(self) -> np.ndarray:
        """``A`` (4×4) with ``(T, τ_x, τ_y, τ_z) = A @ f``: rotor thrusts f [N] to the total
        thrust T [N] along ``-z_Q`` and the torque about O_Q in Q [N·m]."""
        p = np.asarray(self.rotor_positions_Q, dtype=float)
        signs = np.asarray(self.rotor_yaw_signs, dtype=float)
        A = np.vstack([np.ones(4), -p[:, 1], p[:, 0], signs * (self.k_torque / self.k_thrust)])
        return _read_only(A)

    @cached_property
    def allocation_inv(self) -> np.ndarray:
        """``A⁻¹``: the mixer from ``(T, τ_x, τ_y, τ_z)`` to the four rotor thrusts [N]."""
        return _read_only(np.linalg.inv(self.allocation))

    @cached_property
    def kernel_constants(self) -> np.ndarray:
        """Flat float array of the constants the compiled 1 kHz kernels read
        (:func:`drone_link.sim.dynamics.derivative_into`, the attitude controller): rows 1–3 of
        :attr:`allocation` (12, row-major), :attr:`inertia_Q` (9), :attr:`inertia_inv_Q` (9),
        ``k_thrust``, ``drag_linear_Q`` (3), ``drag_quadratic_Q`` (3), 1/m, 1/τ_m, g, rotor
        speed min and max, ``rest_height_m``, weight [N]; indices in ``KC_*``."""
        return _read_only(
            np.concatenate(
                [
                    self.allocation[1:].ravel(),
                    self.inertia_Q.ravel(),
                    self.inertia_inv_Q.ravel(),
                    [self.k_thrust],
                    np.asarray(self.drag_linear_Q, dtype=float),
                    np.asarray(self.drag_quadratic_Q, dtype=float),
                    [
                        1.0 / self.mass_kg,
                        1.0 / self.motor_time_constant_s,
                        self.gravity,
                        self.rotor_speed_min,
                        self.rotor_speed_max,
                        self.rest_height_m,
                        self.weight_N,
                    ],
                ]
            ).astype(float)
        )

    @property
    def weight_N(self) -> float:
        """``m g`` [N]."""
        return self.mass_kg * self.gravity

    @property
    def thrust_max_N(self) -> float:
        """Total thrust at full throttle [N]."""
        return 4.0 * self.k_thrust * self.rotor_speed_max**2

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed [rad/s] at which the four rotors carry the weight."""
        return math.sqrt(self.weight_N / (4.0 * self.k_thrust))


KC_A, KC_J, KC_JI, KC_K, KC_CL, KC_CQ = 0, 12, 21, 30, 31, 34
KC_INV_M, KC_INV_TAU, KC_G, KC_RMIN, KC_RMAX, KC_REST, KC_WEIGHT = 37, 38, 39, 40, 41, 42, 43
"""Indices into :attr:`VehicleParams.kernel_constants`."""


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


_FLU_TO_NED = R_X_PI
"""diag(1, −1, −1): RotorPy's FLU body axes to the NED axes of Q (docs/references.md
[R-PKG-ROTORPY])."""


def params_from_rotorpy(quad_params: dict[str, Any], name: str = "rotorpy preset") -> VehicleParams:
    """Our parameters for a RotorPy ``quad_params`` dict (body FLU, z-up world, g = 9.81).

    Rotor positions and products of inertia are converted FLU → NED with diag(1, −1, −1); a
    rotor torque ``dir · k_m Ω²`` about ``+z_FLU`` becomes ``-dir`` about ``+z_Q``. RotorPy's
    parasitic drag ``-|v| c_D v`` maps to ``drag_quadratic_Q``; its rotor drag, inflow,
    translational lift and flapping (``k_d, k_z, k_h, k_flap``) must be zero, since they are
    not modelled here. The landing-gear fields are not in RotorPy and are set to zero.
    """
    for key in ("k_d", "k_z", "k_h", "k_flap"):
        if quad_params.get(key, 0.0) != 0.0:
            raise VehicleParamsError(
                f"rotorpy parameter {key} = {quad_params[key]} is not modelled"
            )
    if quad_params["num_rotors"] != 4:
        raise VehicleParamsError("only quadrotors are modelled")
    positions = tuple(
        tuple(float(c) for c in _FLU_TO_NED @ np.asarray(r, dtype=float))
        for r in quad_params["rotor_pos"].values()
    )
    arm = max(math.hypot(p[0], p[1]) for p in positions)
    return VehicleParams(
        name=name,
        mass_kg=float(quad_params["mass"]),
        inertia_diag_Q=(
            float(quad_params["Ixx"]),
            float(quad_params["Iyy"]),
            float(quad_params["Izz"]),
        ),
        inertia_products_Q=(
            -float(quad_params["Ixy"]),
            -float(quad_params["Ixz"]),
            float(quad_params["Iyz"]),
        ),
        rotor_positions_Q=positions,  # type: ignore[arg-type]
        rotor_yaw_signs=tuple(-float(d) for d in quad_params["rotor_directions"]),  # type: ignore[arg-type]
        k_thrust=float(quad_params["k_eta"]),
        k_torque=float(quad_params["k_m"]),
        motor_time_constant_s=float(quad_params["tau_m"]),
        rotor_speed_min=float(quad_params["rotor_speed_min"]),
        rotor_speed_max=float(quad_params["rotor_speed_max"]),
        rotor_speed_idle=float(quad_params["rotor_speed_min"]),
        drag_linear_Q=(0.0, 0.0, 0.0),
        drag_quadratic_Q=(
            float(quad_params.get("c_Dx", 0.0)),
            float(quad_params.get("c_Dy", 0.0)),
            float(quad_params.get("c_Dz", 0.0)),
        ),
        rest_height_m=0.0,
        body_radius_m=arm,
        gravity=9.81,
    )
