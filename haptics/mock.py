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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from haptics.device import (
    OMEGA6_CAPABILITIES,
    DeviceCapabilities,
    DeviceIdentity,
    DeviceKind,
    HapticDevice,
)
from haptics.force_shaping import ZERO, ForceLimits, Vec3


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


class MockDevice(HapticDevice):
    """The virtual handle behind the :class:`HapticDevice` interface (no hardware, no clock)."""

    def __init__(self, params: MockParams | None = None) -> None:
        self.params = params if params is not None else MockParams()
        super().__init__(self.params.limits)
        self._p = [0.0, 0.0, 0.0]
        self._v = [0.0, 0.0, 0.0]
        self._t: float | None = None
        self._hand: Vec3 | None = None
        self._k_hand = self.params.hand_stiffness_N_per_m
        self._b_hand = self.params.hand_damping_Ns_per_m
        self._buttons = 0
        self._f_render: Vec3 = ZERO

    # -- inputs of the trainee (pad widget, keyboard, gamepad, scripted hand) ----------------
    def set_hand_target(self, p_D: Vec3 | None) -> None:
        """Where the hand pulls the handle [m, D]; None: the hand lets go."""
        self._hand = None if p_D is None else (float(p_D[0]), float(p_D[1]), float(p_D[2]))

    def set_hand_stiffness(self, stiffness_N_per_m: float, damping_Ns_per_m: float) -> None:
        """Grip stiffness k_h [N/m] and damping b_h [N·s/m] of the hand (firm vs light grip)."""
        if not (stiffness_N_per_m >= 0.0 and damping_Ns_per_m >= 0.0):
            raise ValueError("hand stiffness and damping must be >= 0")
        self._k_hand = float(stiffness_N_per_m)
        self._b_hand = float(damping_Ns_per_m)

    def set_buttons(self, mask: int) -> None:
        """Button bit mask reported by :meth:`read` (bit i = button i pressed)."""
        self._buttons = int(mask)

    @property
    def hand_target(self) -> Vec3 | None:
        """The hand's current target [m, D] (None when released)."""
        return self._hand

    # -- dynamics ------------------------------------------------------------------------------
    @property
    def time(self) -> float | None:
        """Time [s] the handle state refers to (None before the first :meth:`advance_to`)."""
        return self._t

    @property
    def position_D(self) -> Vec3:
        """Handle position [m, D]."""
        return (self._p[0], self._p[1], self._p[2])

    @property
    def velocity_D(self) -> Vec3:
        """Handle velocity [m/s, D]."""
        return (self._v[0], self._v[1], self._v[2])

    def reset(self, p_D: Vec3 = ZERO, v_D: Vec3 = ZERO) -> None:
        """Put the handle at ``p_D`` [m] with velocity ``v_D`` [m/s]; the clock restarts."""
        self._p = [float(c) for c in p_D]
        self._v = [float(c) for c in v_D]
        self._t = None

    def advance_to(self, t: float) -> None:
        """Integrate up to time ``t`` [s]; the first call only sets the clock; ``t`` in the past
        is ignored (a late caller)."""
        if self._t is None:
            self._t = t
        elif t > self._t:
            self.step(t - self._t)

    def step(self, dt: float) -> None:
        """Integrate the handle over ``dt`` [s] (semi-implicit Euler, steps ≤ ``max_step_s``)."""
        par = self.params
        n = max(1, math.ceil(dt / par.max_step_s - 1e-9))
        h = dt / n
        inv_m = 1.0 / par.mass_kg
        R, k_w, b = par.workspace_radius_m, par.wall_stiffness_N_per_m, par.damping_Ns_per_m
        p, v, f_r, hand = self._p, self._v, self._f_render, self._hand
        k_h, b_h = (self._k_hand, self._b_hand) if hand is not None else (0.0, 0.0)
        target = hand if hand is not None else ZERO
        px, py, pz = p
        vx, vy, vz = v
        fx, fy, fz = f_r
        tx, ty, tz = target
        b_total = b + b_h
        for _ in range(n):  # unrolled over x, y, z: this runs every servo cycle
            r = math.sqrt(px * px + py * py + pz * pz)
            wall = -k_w * (r - R) / r if r > R else 0.0
            vx += h * (fx + k_h * (tx - px) - b_total * vx + wall * px) * inv_m
            vy += h * (fy + k_h * (ty - py) - b_total * vy + wall * py) * inv_m
            vz += h * (fz + k_h * (tz - pz) - b_total * vz + wall * pz) * inv_m
            px += h * vx
            py += h * vy
            pz += h * vz
        p[0], p[1], p[2] = px, py, pz
        v[0], v[1], v[2] = vx, vy, vz
        if self._t is not None:
            self._t += dt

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
        self._f_render = ZERO
        self.reset()

    def _close(self) -> None:
        self._f_render = ZERO

    def _read(self, t: float) -> tuple[Vec3, Vec3, int]:
        self.advance_to(t)
        p, v = self._p, self._v
        return (p[0], p[1], p[2]), (v[0], v[1], v[2]), self._buttons

    def _write_enable(self, on: bool) -> None:
        """No motors to switch: ``enable_force(False)`` has already sent the zero force."""

    def _write_force(self, f_D: Vec3) -> None:
        self._f_render = f_D
