"""The haptic servo loop: one owner of every device call, Qt-free.

Each cycle (1 kHz by default), :meth:`HapticLoop.step` at time ``t`` [s]:

1. reads the device (handle p, ṗ in D and the buttons);
2. maps the handle to the command c of eq. 6–10 (:func:`station.teleop.mapping.command_of_handle`),
   zero while the dead-man button is released;
3. every ``1/command_rate_hz`` (100 Hz) hands the command to ``send_command`` (the link);
4. computes the force cue (:func:`station.teleop.force_cue.force_cue`), saturates it at the device's
   force limit (:func:`haptics.force_shaping.saturate`) and writes it, every cycle, even zero.

The estimate ĉ reaches the loop through :meth:`HapticLoop.update_estimate` with its arrival time
on the loop's clock, so its age is judged on one clock; the vehicle's flight mode
(``DroneStatus.mode``) through :meth:`HapticLoop.update_mode`, which gates the cue's mismatch
term (no pull during the autonomous take-off and landing, :mod:`station.teleop.force_cue`).
Pacing (:class:`Pacer`) sleeps to the next deadline of ``time.perf_counter`` (spinning the
last ``spin_s``, if any); :class:`station.teleop.period_stats.PeriodStats` keeps the measured
periods for p50/p99/p99.9/max and counts gaps above 5 ms.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

from drone_link.messages import Command, Estimate, FlightMode, HapticState
from haptics.device import HapticDevice
from haptics.force_shaping import saturate
from station.errors import StationError
from station.teleop.force_cue import ZERO, CueTerms, ForceCueParams, Vec3, force_cue
from station.teleop.mapping import MappingParams, command_of_handle
from station.teleop.passivity import PassiveCue, PassivityParams, PassivityState


class HapticLoopError(StationError, ValueError):
    """Loop configuration out of range."""


_NO_CUE = CueTerms(ZERO, ZERO, ZERO, ZERO, ZERO, 0.0)


@dataclass(frozen=True)
class HapticLoopConfig:
    """Rates, mapping, cue and the dead-man bit of the servo loop.

    rate_hz         : servo rate [Hz] (omega.6 up to 4 kHz).
    command_rate_hz : rate of the commands handed to the link [Hz].
    alpha_rad       : camera heading α of eq. 9 [rad], from the drone's ``/drone/camera_info``
                      (its R_CQ); None until the drone has described its camera: the loop
                      then commands zero (hover) and renders no cue.
    passivity       : the energy budget that keeps the cue's mismatch term passive under
                      delay (:mod:`station.teleop.passivity`; ``auto`` by default).
    deadman_button  : bit of the device's button mask that is the dead-man switch.
    spin_s          : the pacer busy-waits this last part of every period [s]; each µs of
        it costs up to 0.1 % of a core at 1 kHz, and it does not shorten the period's tail
        (docs/haptics.md), so none by default.
    """

    rate_hz: float = 1000.0
    command_rate_hz: float = 100.0
    alpha_rad: float | None = None
    mapping: MappingParams = field(default_factory=MappingParams)
    cue: ForceCueParams = field(default_factory=ForceCueParams)
    passivity: PassivityParams = field(default_factory=PassivityParams)
    deadman_button: int = 0
    spin_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 10.0 <= self.rate_hz <= 10000.0):
            raise HapticLoopError(f"rate_hz must be in [10, 10000], got {self.rate_hz}")
        if not 0.0 < self.command_rate_hz <= self.rate_hz:
            raise HapticLoopError(f"command_rate_hz must be in (0, rate_hz], got {self}")
        if self.alpha_rad is not None and not math.isfinite(self.alpha_rad):
            raise HapticLoopError("alpha_rad must be finite")
        if not 0 <= self.deadman_button <= 31:
            raise HapticLoopError(f"deadman_button must be in 0..31, got {self.deadman_button}")
        if not 0.0 <= self.spin_s < 1.0 / self.rate_hz:
            raise HapticLoopError(f"spin_s must be in [0, period), got {self.spin_s}")


class CycleOutput(NamedTuple):
    """What one cycle did: the state read, as the link's message (the device's
    :class:`~haptics.device.HandleState` with the force sent, after the device's ramp), the
    command computed, whether it was sent, the cue terms. A named tuple, not a dataclass:
    one is built every cycle (docs/haptics.md, CPU cost)."""

    state: HapticState
    command: Command
    sent: bool
    deadman: bool
    cue: CueTerms


class HapticLoop:
    """The servo loop's logic; the caller passes the time of each cycle.

    ``send_command`` receives a :class:`Command` at ``command_rate_hz`` (e.g.
    ``LinkClient.set_command``); None: commands are computed but not sent.
    """

    def __init__(
        self,
        device: HapticDevice,
        config: HapticLoopConfig,
        send_command: Callable[[Command], None] | None = None,
    ) -> None:
        self.device = device
        self.config = config
        self._passive = PassiveCue(config.passivity)
        self.set_config(config)
        self._send = send_command
        self._max_force = device.capabilities.max_force_N
        self._estimate: Estimate | None = None
        self._estimate_t = -math.inf
        self._mode: FlightMode | None = None
        self._next_send = -math.inf
        self._last_t: float | None = None

    def set_config(self, config: HapticLoopConfig) -> None:
        """Use new gains, α or rates from the next cycle on (new passivity parameters restart
        the energy budget)."""
        if config.passivity != self.config.passivity:
            self._passive = PassiveCue(config.passivity)
        self.config = config
        alpha = 0.0 if config.alpha_rad is None else config.alpha_rad  # None: not used
        self._cos_alpha, self._sin_alpha = math.cos(alpha), math.sin(alpha)
        self._command_period_s = 1.0 / config.command_rate_hz

    def update_estimate(self, estimate: Estimate, t_arrival: float) -> None:
        """A new onboard estimate ĉ that arrived at ``t_arrival`` [s, loop clock]."""
        self._estimate = estimate
        self._estimate_t = t_arrival

    def update_mode(self, mode: FlightMode) -> None:
        """The vehicle's newest flight mode (from ``/drone/status``): the cue's mismatch term
        renders only while it is ``FLYING``."""
        self._mode = mode

    def on_round_trip(self, rtt_s: float) -> None:
        """The link's measured round trip [s] (passivity ``auto`` follows it)."""
        self._passive.on_round_trip(rtt_s)

    def passivity_state(self) -> PassivityState:
        """The passivity layer's energy budget now."""
        return self._passive.state()

    def estimate_age(self, t: float) -> float:
        """Age [s] of the newest estimate at ``t`` (inf before the first)."""
        return t - self._estimate_t

    def step(self, t: float) -> CycleOutput:
        """One cycle at time ``t`` [s]: read, map, send (when due), cue, saturate, write.

        Before the drone has described its camera (``alpha_rad`` None) the command is zero
        and so is the force (still written every cycle, for the device's gravity
        compensation), whatever the dead-man."""
        cfg = self.config
        p_D, v_D, buttons = self.device.read_unchecked(t)
        deadman = bool((buttons >> cfg.deadman_button) & 1)
        alpha = cfg.alpha_rad
        v_cmd: Vec3
        if deadman and alpha is not None:
            v_cmd, r_cmd = command_of_handle(p_D, self._cos_alpha, self._sin_alpha, cfg.mapping)
        else:
            v_cmd, r_cmd = ZERO, 0.0
        command = Command(t=t, v_des=v_cmd, yaw_rate=r_cmd)
        sent = t >= self._next_send
        if sent:
            self._next_send = max(self._next_send + self._command_period_s, t)
            if self._send is not None:
                self._send(command)
        if alpha is None:  # the drone has not described its camera yet
            cue = _NO_CUE
        else:
            cue = force_cue(
                p_D,
                v_D,
                (v_cmd, r_cmd),
                self._estimate,
                t - self._estimate_t,
                deadman,
                alpha,
                cfg.mapping,
                cfg.cue,
                mode=self._mode,
            )
            cue = self._passive_cue(cue, v_D, t)
        self._last_t = t
        f_sent = self.device.set_force(saturate(cue.total, self._max_force), t)
        state = HapticState(t=t, position=p_D, velocity=v_D, force=f_sent, buttons=buttons)
        return CycleOutput(state, command, sent, deadman, cue)

    def _passive_cue(self, cue: CueTerms, v_D: Vec3, t: float) -> CueTerms:
        """The cue with its mismatch term through the passivity layer (the centring spring
        and the damper are local and passive; the damper's dissipation fills the tank)."""
        dt = 1.0 / self.config.rate_hz if self._last_t is None else t - self._last_t
        dt = min(max(dt, 1e-6), 0.05)
        damper_W = -self.config.cue.k_d_Ns_per_m * (v_D[0] ** 2 + v_D[1] ** 2 + v_D[2] ** 2)
        m = self._passive.step(cue.mismatch, v_D, dt, damper_W)
        if m == cue.mismatch:
            return cue
        c, d = cue.centring, cue.damping
        total = (c[0] + d[0] + m[0], c[1] + d[1] + m[1], c[2] + d[2] + m[2])
        return dataclasses.replace(cue, mismatch=m, total=total)


class Pacer:
    """Deadline pacing at ``period_s``: sleep until ``spin_s`` before the deadline, then spin.

    Deadlines are ``t0 + k·period``; a cycle that finds itself more than one period late
    starts a new grid from now (counted in :attr:`overruns`) instead of bursting to catch up.
    """

    def __init__(
        self,
        period_s: float,
        spin_s: float,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.period_s = period_s
        self.spin_s = spin_s
        self._clock, self._sleep = clock, sleep
        self._next: float | None = None
        self.overruns = 0

    def wait(self) -> float:
        """Block until the next deadline; returns the clock at wake-up [s]."""
        clock = self._clock
        if self._next is None:
            self._next = clock()
            return self._next
        self._next += self.period_s
        now = clock()
        if now - self._next > self.period_s:
            self.overruns += 1
            self._next = now
            return now
        coarse = self._next - now - self.spin_s
        if coarse > 0.0:
            self._sleep(coarse)
        while True:
            now = clock()
            if now >= self._next:
                return now
