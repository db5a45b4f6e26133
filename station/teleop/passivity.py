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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from station.errors import StationError

Vec3 = tuple[float, float, float]
_STILL = 1e-18
"""|v|² [m²/s²] below which the handle is at rest (1 nm/s): no energy can flow."""


class PassivityError(StationError, ValueError):
    """Passivity parameters out of range."""


class PassivityMode(StrEnum):
    """Which layer keeps the cue passive (``--passivity``)."""

    OFF = "off"
    OBSERVER = "observer"
    TANK = "tank"
    AUTO = "auto"
    """The tank once the measured round trip exceeds ``PassivityParams.auto_rtt_s``, else off."""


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


class PassiveCue:
    """The energy budget of the mismatch term; :meth:`step` every servo cycle."""

    def __init__(self, params: PassivityParams) -> None:
        self.params = params
        self._active = PassivityMode.OFF
        self._energy = 0.0
        self.dissipated_J = 0.0
        self.delivered_J = 0.0
        self.filled_J = 0.0
        """Energy the cue's damper put into the tank [J] (before the cap)."""
        self.set_mode(PassivityMode.OFF if params.mode is PassivityMode.AUTO else params.mode)

    @property
    def active(self) -> PassivityMode:
        """The layer in use now (never AUTO)."""
        return self._active

    def set_mode(self, mode: PassivityMode) -> None:
        """Switch layers; the budget restarts (0 for the observer, ``initial_J`` for the tank)."""
        if mode is PassivityMode.AUTO:
            raise PassivityError("set_mode takes a concrete layer, not auto")
        if mode is not self._active:
            self._active = mode
            self._energy = self.params.initial_J if mode is PassivityMode.TANK else 0.0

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
        return PassivityState(self._active, self._energy, self.dissipated_J, self.delivered_J)

    def step(self, f_D: Vec3, v_D: Vec3, dt: float, damper_power_W: float = 0.0) -> Vec3:
        """The mismatch force to render this cycle of ``dt`` [s], given the force ``f_D`` the
        cue asks for [N] and the handle velocity ``v_D`` [m/s]; ``damper_power_W`` ≥ 0 is what
        the cue's local damper dissipates now (fills the tank)."""
        fv = f_D[0] * v_D[0] + f_D[1] * v_D[1] + f_D[2] * v_D[2]
        mode = self._active
        if mode is PassivityMode.OFF:
            self.delivered_J += fv * dt
            return f_D
        if mode is PassivityMode.TANK:
            self.filled_J += damper_power_W * dt
            self._energy = min(self._energy + damper_power_W * dt, self.params.cap_J)
        energy = self._energy - fv * dt
        out = f_D
        vv = v_D[0] * v_D[0] + v_D[1] * v_D[1] + v_D[2] * v_D[2]
        if energy < 0.0 and vv > _STILL:  # fv > E/dt ≥ 0 here
            beta = (fv - self._energy / dt) / vv
            out = (f_D[0] - beta * v_D[0], f_D[1] - beta * v_D[1], f_D[2] - beta * v_D[2])
            self.dissipated_J += beta * vv * dt
            fv = self._energy / dt
            energy = 0.0
        elif energy < 0.0:  # a handle at rest to float precision: nothing to take out
            energy = 0.0
        if mode is PassivityMode.TANK:
            energy = min(energy, self.params.cap_J)
        self._energy = energy
        self.delivered_J += fv * dt
        return out
