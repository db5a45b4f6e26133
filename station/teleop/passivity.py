"""A passive force cue under delay: an energy budget on the haptic port, pure logic.

The cue's mismatch term is computed from the drone's estimate, which arrives late over a
slow link; rendered as it is, it can give energy to the operator's hand that the hand never
put in, and the handle oscillates. The centring spring and the damper of the cue are local
and passive; only the mismatch term goes through this layer. With f the mismatch force the
device applies to the handle [N, D] and v the handle velocity [m/s, D], the power the cue
gives the hand is P = f·v. Each servo cycle of length Δt:

* **observer** (the time-domain passivity observer and controller of Hannaford and Ryu 2002,
  Ryu et al. 2004, docs/references.md [R-TDPA]): the port's energy E starts at 0 and counts
  what the hand put in, E ← E − f·v Δt. When a cycle would take E below 0, the controller adds
  the least damping along v that makes it exactly 0: f ← f − β v, β = (f·v − E/Δt)/|v|².
* **tank** (an energy tank, Lee and Huang 2010; used for aerial teleoperation by Franchi,
  Secchi, Son, Bülthoff and Robuffo Giordano 2012, [R-ENERGY-TANK]): the same rule with a tank
  that starts at ``initial_J``, is also filled by what the cue's local damper dissipates, and is
  capped at ``cap_J``, so a long push cannot store energy to release in a burst later.

Either way the cue never gives the hand more energy than it received (plus the tank's start),
whatever the delay. The force only loses components along v that would release energy; the
push back while the operator pushes (f·v < 0) is never touched.

The rule is compiled (numba, :func:`passive_step`) over the budget's state array
(:attr:`PassiveCue.budget`, layout ``PASSIVE_*``): the haptic loop's per-cycle kernel
(:mod:`station.teleop.cycle_kernel`) calls it, and :meth:`PassiveCue.step` is its thin caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from haptics.vectors import Vec3
from station.errors import StationError
from station.teleop.passivity_mode import PassivityMode

_STILL = 1e-18
"""|v|² [m²/s²] below which the handle is at rest (1 nm/s): no energy can flow."""
PASSIVE_ACTIVE, PASSIVE_ENERGY, PASSIVE_DISSIPATED, PASSIVE_DELIVERED = 0, 1, 2, 3
PASSIVE_FILLED, PASSIVE_CAP, PASSIVE_SIZE = 4, 5, 6
"""Layout of :attr:`PassiveCue.budget` (float64): the layer in use (:data:`LAYER_CODES`), the
energy left [J], the energy the controller took out [J], the net energy given to the hand
[J], the energy the damper put into the tank [J] (before the cap), the tank's cap [J]."""
LAYER_OFF, LAYER_OBSERVER, LAYER_TANK = 0.0, 1.0, 2.0


class PassivityError(StationError, ValueError):
    """Passivity parameters out of range."""


@dataclass(frozen=True)
class PassivityParams:
    """mode; the tank's start and cap [J]; the round trip [s] above which ``auto`` turns the
    tank on (and, with 20 % hysteresis, off again)."""

    mode: PassivityMode = PassivityMode.AUTO
    initial_J: float = 0.05
    cap_J: float = 0.2
    auto_rtt_s: float = 0.05

    def __post_init__(self) -> None:
        if not (math.isfinite(self.initial_J) and 0.0 <= self.initial_J <= self.cap_J):
            raise PassivityError(f"need 0 <= initial_J <= cap_J, got {self}")
        if not (math.isfinite(self.cap_J) and self.cap_J > 0.0):
            raise PassivityError(f"cap_J must be finite and > 0, got {self.cap_J}")
        if not (math.isfinite(self.auto_rtt_s) and self.auto_rtt_s > 0.0):
            raise PassivityError(f"auto_rtt_s must be finite and > 0, got {self.auto_rtt_s}")


@dataclass(frozen=True)
class PassivityState:
    """What the panel and the log show: the active layer, the energy left [J], the energy the
    controller took out [J] and the net energy the mismatch term gave the hand [J] (since the
    start; negative: the hand put energy in)."""

    active: PassivityMode
    energy_J: float
    dissipated_J: float
    delivered_J: float


LAYER_CODES = {
    PassivityMode.OFF: LAYER_OFF,
    PassivityMode.OBSERVER: LAYER_OBSERVER,
    PassivityMode.TANK: LAYER_TANK,
}
"""The code of each concrete layer in ``state[PASSIVE_ACTIVE]``."""


@numba.njit(cache=True)
def passive_step(
    x: np.ndarray,
    fx: float,
    fy: float,
    fz: float,
    vx: float,
    vy: float,
    vz: float,
    dt: float,
    damper_power_W: float,
) -> tuple[float, float, float]:
    """The mismatch force [N, D] to render this cycle of ``dt`` [s] for the force (fx, fy, fz)
    the cue asks for and the handle velocity (vx, vy, vz) [m/s, D]; ``damper_power_W`` ≥ 0 is
    what the cue's local damper dissipates now (fills the tank). Updates the budget ``x``
    (``PASSIVE_*``)."""
    fv = fx * vx + fy * vy + fz * vz
    mode = x[PASSIVE_ACTIVE]
    if mode == LAYER_OFF:
        x[PASSIVE_DELIVERED] += fv * dt
        return fx, fy, fz
    cap = x[PASSIVE_CAP]
    if mode == LAYER_TANK:
        x[PASSIVE_FILLED] += damper_power_W * dt
        x[PASSIVE_ENERGY] = min(x[PASSIVE_ENERGY] + damper_power_W * dt, cap)
    before = x[PASSIVE_ENERGY]
    energy = before - fv * dt
    vv = vx * vx + vy * vy + vz * vz
    if energy < 0.0 and vv > _STILL:  # fv > E/dt ≥ 0 here
        beta = (fv - before / dt) / vv
        fx, fy, fz = fx - beta * vx, fy - beta * vy, fz - beta * vz
        x[PASSIVE_DISSIPATED] += beta * vv * dt
        fv = before / dt
        energy = 0.0
    elif energy < 0.0:  # a handle at rest to float precision: nothing to take out
        energy = 0.0
    if mode == LAYER_TANK:
        energy = min(energy, cap)
    x[PASSIVE_ENERGY] = energy
    x[PASSIVE_DELIVERED] += fv * dt
    return fx, fy, fz


class PassiveCue:
    """The energy budget of the mismatch term; :meth:`step` every servo cycle."""

    def __init__(self, params: PassivityParams) -> None:
        self.params = params
        self._active = PassivityMode.OFF
        self.budget = np.zeros(PASSIVE_SIZE)
        """The budget (``PASSIVE_*``), which :func:`passive_step` updates."""
        self.budget[PASSIVE_CAP] = params.cap_J
        self.set_mode(PassivityMode.OFF if params.mode is PassivityMode.AUTO else params.mode)

    @property
    def active(self) -> PassivityMode:
        """The layer in use now (never AUTO)."""
        return self._active

    @property
    def dissipated_J(self) -> float:
        """Energy the controller took out since the start [J]."""
        return float(self.budget[PASSIVE_DISSIPATED])

    @property
    def delivered_J(self) -> float:
        """Net energy the mismatch term gave the hand since the start [J]."""
        return float(self.budget[PASSIVE_DELIVERED])

    @property
    def filled_J(self) -> float:
        """Energy the cue's damper put into the tank [J] (before the cap)."""
        return float(self.budget[PASSIVE_FILLED])

    def set_mode(self, mode: PassivityMode) -> None:
        """Switch layers; the budget restarts (0 for the observer, ``initial_J`` for the tank)."""
        if mode is PassivityMode.AUTO:
            raise PassivityError("set_mode takes a concrete layer, not auto")
        if mode is not self._active:
            self._active = mode
            self.budget[PASSIVE_ACTIVE] = LAYER_CODES[mode]
            self.budget[PASSIVE_ENERGY] = (
                self.params.initial_J if mode is PassivityMode.TANK else 0.0
            )

    def on_round_trip(self, rtt_s: float) -> None:
        """``auto``: the measured round trip [s] turns the tank on above ``auto_rtt_s`` and
        off below 80 % of it (NaN, not measured: no change)."""
        if self.params.mode is not PassivityMode.AUTO or not math.isfinite(rtt_s):
            return
        if rtt_s > self.params.auto_rtt_s:
            self.set_mode(PassivityMode.TANK)
        elif rtt_s < 0.8 * self.params.auto_rtt_s:
            self.set_mode(PassivityMode.OFF)

    def state(self) -> PassivityState:
        """The budget now."""
        x = self.budget
        return PassivityState(
            self._active,
            float(x[PASSIVE_ENERGY]),
            float(x[PASSIVE_DISSIPATED]),
            float(x[PASSIVE_DELIVERED]),
        )

    def step(self, f_D: Vec3, v_D: Vec3, dt: float, damper_power_W: float = 0.0) -> Vec3:
        """:func:`passive_step` on this budget: the mismatch force to render this cycle of
        ``dt`` [s], given the force ``f_D`` the cue asks for [N] and the handle velocity
        ``v_D`` [m/s]; ``damper_power_W`` ≥ 0 is what the cue's local damper dissipates now."""
        return passive_step(
            self.budget,
            float(f_D[0]),
            float(f_D[1]),
            float(f_D[2]),
            float(v_D[0]),
            float(v_D[1]),
            float(v_D[2]),
            float(dt),
            float(damper_power_W),
        )
