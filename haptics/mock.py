"""A virtual omega.6 for training and tests: a mass–spring–damper handle driven by a hand.

The handle (point mass m at ``p_D``, velocity ``v_D``, frame D) obeys

    m dv/dt = f_render + f_hand + f_wall − b v
    f_hand  = k_h (p_hand − p) − b_h v          while the hand holds it (target set)
    f_wall  = −k_w (|p| − R) p/|p|               outside the workspace sphere of radius R

``f_render`` is the force last sent through :meth:`HapticDevice.set_force` (held until the next
one, as on the device), so rendered forces push the handle away from the hand's target and the
trainee sees it. The hand is the mouse on a pad, the keyboard, a gamepad
(:meth:`MockDevice.set_hand_target`) or a :class:`haptics.scripted_hand.ScriptedHand`. Time is
explicit: :meth:`MockDevice.read` (or :meth:`advance_to`) integrates up to the caller's ``t``
with semi-implicit Euler steps of at most ``max_step_s``, so a test is deterministic and a
real-time loop only passes its clock.

The integrator is compiled (numba, :func:`advance_into`) over the handle's state array
(:attr:`MockDevice.state`, layout ``MOCK_*``): the haptic loop's per-cycle kernel
(:mod:`station.teleop.cycle_kernel`) calls it in the same call as the rest of the cycle, and
:class:`MockDevice` is its thin Python caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from haptics.device import (
    OMEGA6_CAPABILITIES,
    DeviceCapabilities,
    DeviceIdentity,
    DeviceKind,
    HapticDevice,
)
from haptics.force_shaping import ZERO, ForceLimits, Vec3

MOCK_P, MOCK_V, MOCK_F, MOCK_HAND, MOCK_HOLD, MOCK_K_HAND, MOCK_B_HAND = 0, 3, 6, 9, 12, 13, 14
MOCK_T, MOCK_BUTTONS, MOCK_SIZE = 15, 16, 17
"""Layout of :attr:`MockDevice.state` (float64): handle position [m, D] (3), velocity [m/s, D]
(3), the force rendered [N, D] (3), the hand's target [m, D] (3), 1.0 while the hand holds the
handle, the grip's stiffness [N/m] and damping [N·s/m], the time of the state [s] (NaN before
the first), the button mask."""
MOCK_PAR_MASS, MOCK_PAR_DAMPING, MOCK_PAR_RADIUS, MOCK_PAR_WALL, MOCK_PAR_STEP = 0, 1, 2, 3, 4
"""Layout of :attr:`MockDevice.param_array`: :class:`MockParams` m, b, R, k_w, max step."""


@dataclass(frozen=True)
class MockParams:
    """Parameters of the virtual handle (SI units).

    mass_kg                : moving mass of the handle (omega.6 order of magnitude).
    damping_Ns_per_m       : viscous friction of the mechanism b.
    hand_stiffness_N_per_m : default grip stiffness k_h of the hand on the handle.
    hand_damping_Ns_per_m  : damping b_h of the gripping hand.
    workspace_radius_m     : R, radius of the workspace sphere around the rest position.
    wall_stiffness_N_per_m : k_w, stiffness of the workspace boundary.
    max_step_s             : largest integration step.
    limits                 : software force limit and ramp-in (as the omega.6 driver).
    """

    mass_kg: float = 0.2
    damping_Ns_per_m: float = 2.0
    hand_stiffness_N_per_m: float = 200.0
    hand_damping_Ns_per_m: float = 5.0
    workspace_radius_m: float = OMEGA6_CAPABILITIES.workspace_radius_m
    wall_stiffness_N_per_m: float = 3000.0
    max_step_s: float = 5e-4
    limits: ForceLimits = field(default_factory=ForceLimits)

    def __post_init__(self) -> None:
        for name in ("mass_kg", "workspace_radius_m", "max_step_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"MockParams.{name} must be finite and > 0, got {value}")
        for name in (
            "damping_Ns_per_m",
            "hand_stiffness_N_per_m",
            "hand_damping_Ns_per_m",
            "wall_stiffness_N_per_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"MockParams.{name} must be finite and >= 0, got {value}")


@numba.njit(cache=True)
def step_into(x: np.ndarray, par: np.ndarray, dt: float) -> None:
    """Integrate the handle state ``x`` (``MOCK_*``) over ``dt`` [s]: semi-implicit Euler,
    steps ≤ ``par[MOCK_PAR_STEP]``, of m dv/dt = f_render + f_hand + f_wall − b v."""
    n = max(1, math.ceil(dt / par[MOCK_PAR_STEP] - 1e-9))
    h = dt / n
    inv_m = 1.0 / par[MOCK_PAR_MASS]
    R, k_w = par[MOCK_PAR_RADIUS], par[MOCK_PAR_WALL]
    held = x[MOCK_HOLD] != 0.0
    k_h = x[MOCK_K_HAND] if held else 0.0
    b_total = par[MOCK_PAR_DAMPING] + (x[MOCK_B_HAND] if held else 0.0)
    tx, ty, tz = (x[MOCK_HAND], x[MOCK_HAND + 1], x[MOCK_HAND + 2]) if held else (0.0, 0.0, 0.0)
    px, py, pz = x[MOCK_P], x[MOCK_P + 1], x[MOCK_P + 2]
    vx, vy, vz = x[MOCK_V], x[MOCK_V + 1], x[MOCK_V + 2]
    fx, fy, fz = x[MOCK_F], x[MOCK_F + 1], x[MOCK_F + 2]
    for _ in range(n):
        r = math.sqrt(px * px + py * py + pz * pz)
        wall = -k_w * (r - R) / r if r > R else 0.0
        vx += h * (fx + k_h * (tx - px) - b_total * vx + wall * px) * inv_m
        vy += h * (fy + k_h * (ty - py) - b_total * vy + wall * py) * inv_m
        vz += h * (fz + k_h * (tz - pz) - b_total * vz + wall * pz) * inv_m
        px += h * vx
        py += h * vy
        pz += h * vz
    x[MOCK_P], x[MOCK_P + 1], x[MOCK_P + 2] = px, py, pz
    x[MOCK_V], x[MOCK_V + 1], x[MOCK_V + 2] = vx, vy, vz
    if not math.isnan(x[MOCK_T]):
        x[MOCK_T] += dt


@numba.njit(cache=True)
def advance_into(x: np.ndarray, par: np.ndarray, t: float) -> None:
    """Integrate ``x`` up to time ``t`` [s]; the first call only sets the clock; ``t`` in the
    past is ignored (a late caller)."""
    if math.isnan(x[MOCK_T]):
        x[MOCK_T] = t
    elif t > x[MOCK_T]:
        step_into(x, par, t - x[MOCK_T])


class MockDevice(HapticDevice):
    """The virtual handle behind the :class:`HapticDevice` interface (no hardware, no clock)."""

    def __init__(self, params: MockParams | None = None) -> None:
        self.params = params if params is not None else MockParams()
        super().__init__(self.params.limits)
        par = self.params
        self.param_array = np.array(
            [
                par.mass_kg,
                par.damping_Ns_per_m,
                par.workspace_radius_m,
                par.wall_stiffness_N_per_m,
                par.max_step_s,
            ]
        )
        """:class:`MockParams` as the compiled integrator reads them (``MOCK_PAR_*``)."""
        self.state = np.zeros(MOCK_SIZE)
        """The handle, the hand and the buttons (``MOCK_*``); compiled loops advance it."""
        self.state[MOCK_T] = math.nan
        self.state[MOCK_K_HAND] = par.hand_stiffness_N_per_m
        self.state[MOCK_B_HAND] = par.hand_damping_Ns_per_m

    # -- inputs of the trainee (pad widget, keyboard, gamepad, scripted hand) ----------------
    def set_hand_target(self, p_D: Vec3 | None) -> None:
        """Where the hand pulls the handle [m, D]; None: the hand lets go."""
        x = self.state
        if p_D is None:
            x[MOCK_HOLD] = 0.0
            return
        x[MOCK_HAND : MOCK_HAND + 3] = (float(p_D[0]), float(p_D[1]), float(p_D[2]))
        x[MOCK_HOLD] = 1.0

    def set_hand_stiffness(self, stiffness_N_per_m: float, damping_Ns_per_m: float) -> None:
        """Grip stiffness k_h [N/m] and damping b_h [N·s/m] of the hand (firm vs light grip)."""
        if not (stiffness_N_per_m >= 0.0 and damping_Ns_per_m >= 0.0):
            raise ValueError("hand stiffness and damping must be >= 0")
        self.state[MOCK_K_HAND] = float(stiffness_N_per_m)
        self.state[MOCK_B_HAND] = float(damping_Ns_per_m)

    def set_buttons(self, mask: int) -> None:
        """Button bit mask reported by :meth:`read` (bit i = button i pressed)."""
        self.state[MOCK_BUTTONS] = int(mask)

    @property
    def hand_target(self) -> Vec3 | None:
        """The hand's current target [m, D] (None when released)."""
        return self._vec(MOCK_HAND) if self.state[MOCK_HOLD] != 0.0 else None

    # -- dynamics ------------------------------------------------------------------------------
    def _vec(self, i: int) -> Vec3:
        x = self.state
        return (float(x[i]), float(x[i + 1]), float(x[i + 2]))

    @property
    def time(self) -> float | None:
        """Time [s] the handle state refers to (None before the first :meth:`advance_to`)."""
        t = float(self.state[MOCK_T])
        return None if math.isnan(t) else t

    @property
    def position_D(self) -> Vec3:
        """Handle position [m, D]."""
        return self._vec(MOCK_P)

    @property
    def velocity_D(self) -> Vec3:
        """Handle velocity [m/s, D]."""
        return self._vec(MOCK_V)

    def reset(self, p_D: Vec3 = ZERO, v_D: Vec3 = ZERO) -> None:
        """Put the handle at ``p_D`` [m] with velocity ``v_D`` [m/s]; the clock restarts."""
        x = self.state
        x[MOCK_P : MOCK_P + 3] = [float(c) for c in p_D]
        x[MOCK_V : MOCK_V + 3] = [float(c) for c in v_D]
        x[MOCK_T] = math.nan

    def advance_to(self, t: float) -> None:
        """Integrate up to time ``t`` [s]; the first call only sets the clock; ``t`` in the past
        is ignored (a late caller)."""
        advance_into(self.state, self.param_array, float(t))

    def step(self, dt: float) -> None:
        """Integrate the handle over ``dt`` [s] (semi-implicit Euler, steps ≤ ``max_step_s``)."""
        step_into(self.state, self.param_array, float(dt))

    # -- HapticDevice --------------------------------------------------------------------------
    @property
    def identity(self) -> DeviceIdentity:
        return DeviceIdentity(kind=DeviceKind.MOCK, name="mock omega.6 (virtual handle)")

    @property
    def capabilities(self) -> DeviceCapabilities:
        return DeviceCapabilities(
            max_force_N=self.params.limits.max_force_N,
            workspace_radius_m=self.params.workspace_radius_m,
            max_stiffness_N_per_m=OMEGA6_CAPABILITIES.max_stiffness_N_per_m,
            max_damping_Ns_per_m=OMEGA6_CAPABILITIES.max_damping_Ns_per_m,
        )

    def _open(self) -> None:
        self.state[MOCK_F : MOCK_F + 3] = 0.0
        self.reset()
        self.advance_to(math.nan)  # no change: compiles (or loads) the integrator before a loop

    def _close(self) -> None:
        self.state[MOCK_F : MOCK_F + 3] = 0.0

    def _read(self, t: float) -> tuple[Vec3, Vec3, int]:
        self.advance_to(t)
        return self._vec(MOCK_P), self._vec(MOCK_V), int(self.state[MOCK_BUTTONS])

    def _write_enable(self, on: bool) -> None:
        """No motors to switch: ``enable_force(False)`` has already sent the zero force."""

    def _write_force(self, f_D: Vec3) -> None:
        self.state[MOCK_F : MOCK_F + 3] = f_D
