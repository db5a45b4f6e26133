"""The haptic servo loop: one owner of every device call, Qt-free.

Each cycle (1 kHz by default), :meth:`HapticLoop.step_into` at time ``t`` [s], one compiled
call (:mod:`station.teleop.cycle_kernel`) but for the SDK's read and write of a real device:

1. reads the device (handle p, ṗ in D and the buttons; the mock is integrated in the call,
   with the scripted hand when one runs, :meth:`HapticLoop.start_script`);
2. maps the handle to the command c of eq. 6–10 (:func:`station.teleop.mapping.command_xyz`),
   zero while the dead-man button is released;
3. every ``1/command_rate_hz`` (100 Hz) hands the command to ``send_command`` (the link);
4. computes the force cue (:func:`station.teleop.force_cue.cue_into`) with the passivity layer
   on its mismatch term, saturates it at the device's force limit
   (:func:`haptics.force_shaping.saturate_xyz`) and writes it, every cycle, even zero.

The estimate ĉ reaches the loop through :meth:`HapticLoop.update_estimate` with its arrival time
on the loop's clock, so its age is judged on one clock; the vehicle's flight mode
(``DroneStatus.mode``) through :meth:`HapticLoop.update_mode`, which gates the cue's mismatch
term (no pull during the autonomous take-off and landing, :mod:`station.teleop.force_cue`).
Pacing (:class:`Pacer`) sleeps to the next deadline of ``time.perf_counter`` (spinning the
last ``spin_s``, if any); :class:`station.teleop.period_stats.PeriodStats` keeps the measured
periods for p50/p99/p99.9/max and counts gaps above 5 ms. The haptic process paces on the same
grid inside compiled batches of cycles (:mod:`station.processes.haptic_batch`), through
:meth:`HapticLoop.mock_arguments` and :meth:`HapticLoop.deliver`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from drone_link.messages import Command, Estimate, FlightMode, HapticState
from haptics.device import HapticDevice
from haptics.mock import MockDevice
from haptics.scripted_hand import ScriptArrays, ScriptedHand
from station.errors import StationError
from station.teleop.cycle_kernel import (
    PRM_ALPHA_KNOWN,
    PRM_COMMAND_PERIOD,
    PRM_COS,
    PRM_DEADMAN_BIT,
    PRM_DT_NOMINAL,
    PRM_GAINS,
    PRM_MAPPING,
    PRM_MAX_FORCE,
    PRM_SIN,
    PRM_SIZE,
    ROW_BUTTONS,
    ROW_CMD,
    ROW_CUE,
    ROW_DEADMAN,
    ROW_F,
    ROW_P,
    ROW_SENT,
    ROW_SIZE,
    ROW_T,
    ROW_V,
    ST_ESTIMATE_OK,
    ST_ESTIMATE_T,
    ST_EXEC,
    ST_OPERATED,
    ST_SCRIPT_T0,
    device_cycle,
    mock_cycle,
    new_state,
)
from station.teleop.force_cue import (
    CueTerms,
    ForceCueParams,
    cue_gains,
    cue_terms,
    estimate_usable,
    executed_command,
    operated,
)
from station.teleop.mapping import MappingParams
from station.teleop.passivity import PassiveCue, PassivityParams, PassivityState


class HapticLoopError(StationError, ValueError):
    """Loop configuration out of range."""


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


class MockArguments(NamedTuple):
    """The arrays of :func:`~station.teleop.cycle_kernel.mock_cycle` after ``t`` and the row
    (:meth:`HapticLoop.mock_arguments`)."""

    prm: np.ndarray
    st: np.ndarray
    passive: np.ndarray
    shaper: np.ndarray
    x: np.ndarray
    mock_par: np.ndarray
    times: np.ndarray
    points: np.ndarray
    buttons: np.ndarray
    grips: np.ndarray
    linear: bool


_NO_SCRIPT = ScriptArrays(np.zeros(0), np.zeros((0, 3)), np.zeros(0), np.zeros(0), False)


class HapticLoop:
    """The servo loop's logic; the caller passes the time of each cycle.

    ``send_command`` receives a :class:`Command` at ``command_rate_hz`` (e.g.
    ``LinkClient.set_command``); None: commands are computed but not sent. Each cycle is one
    compiled call (:mod:`station.teleop.cycle_kernel`); the kernels are compiled (or loaded
    from numba's cache) when the loop is built, so the first cycles are not late.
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
        self._mock = device if isinstance(device, MockDevice) else None
        self._script = _NO_SCRIPT
        self._mock_args: MockArguments | None = None
        self._prm = np.zeros(PRM_SIZE)
        self._st = new_state()
        self._row = np.zeros(ROW_SIZE)
        self._prm[PRM_MAX_FORCE] = device.capabilities.max_force_N
        self.set_config(config)
        self._send = send_command
        warm_up()

    def set_config(self, config: HapticLoopConfig) -> None:
        """Use new gains, α or rates from the next cycle on (new passivity parameters restart
        the energy budget)."""
        if config.passivity != self.config.passivity:
            self._passive = PassiveCue(config.passivity)
        self.config = config
        prm = self._prm
        alpha = 0.0 if config.alpha_rad is None else config.alpha_rad  # None: not used
        prm[PRM_MAPPING : PRM_MAPPING + 6] = config.mapping.as_tuple()
        prm[PRM_COS], prm[PRM_SIN] = math.cos(alpha), math.sin(alpha)
        prm[PRM_ALPHA_KNOWN] = 0.0 if config.alpha_rad is None else 1.0
        prm[PRM_GAINS : PRM_GAINS + 5] = cue_gains(config.cue)
        prm[PRM_DEADMAN_BIT] = config.deadman_button
        prm[PRM_COMMAND_PERIOD] = 1.0 / config.command_rate_hz
        prm[PRM_DT_NOMINAL] = 1.0 / config.rate_hz
        self._update_mock_arguments()

    def update_estimate(self, estimate: Estimate, t_arrival: float) -> None:
        """A new onboard estimate ĉ that arrived at ``t_arrival`` [s, loop clock]."""
        st = self._st
        v, r = executed_command(estimate)
        st[ST_EXEC : ST_EXEC + 4] = (v[0], v[1], v[2], r)
        st[ST_ESTIMATE_OK] = 1.0 if estimate_usable(estimate) else 0.0
        st[ST_ESTIMATE_T] = t_arrival

    def update_mode(self, mode: FlightMode) -> None:
        """The vehicle's newest flight mode (from ``/drone/status``): the cue's mismatch term
        renders only while it is ``FLYING``."""
        self._st[ST_OPERATED] = 1.0 if operated(mode) else 0.0

    def start_script(self, hand: ScriptedHand, t0: float) -> None:
        """Drive the mock with ``hand`` from time ``t0`` [s] on (its time 0), in every cycle
        before the device is read (:meth:`ScriptedHand.apply`, compiled into the cycle)."""
        if self._mock is None:
            raise HapticLoopError("a scripted hand drives the mock device only")
        self._script = hand.arrays()
        self._st[ST_SCRIPT_T0] = t0
        self._update_mock_arguments()

    def on_round_trip(self, rtt_s: float) -> None:
        """The link's measured round trip [s] (passivity ``auto`` follows it)."""
        self._passive.on_round_trip(rtt_s)

    def passivity_state(self) -> PassivityState:
        """The passivity layer's energy budget now."""
        return self._passive.state()

    def estimate_age(self, t: float) -> float:
        """Age [s] of the newest estimate at ``t`` (inf before the first)."""
        return t - float(self._st[ST_ESTIMATE_T])

    def step_into(self, t: float, row: np.ndarray) -> Command | None:
        """One cycle at time ``t`` [s] into ``row`` (``ROW_*`` of
        :mod:`station.teleop.cycle_kernel`): read, map, cue, saturate, write; returns the
        command when it was due (and handed to ``send_command``), else None.

        Before the drone has described its camera (``alpha_rad`` None) the command is zero
        and so is the force (still written every cycle, for the device's gravity
        compensation), whatever the dead-man."""
        return self.deliver(row) if self.cycle_into(t, row) else None

    def cycle_into(self, t: float, row: np.ndarray) -> bool:
        """:meth:`step_into` without handing the command on: True when it is due (then
        :meth:`deliver` the row)."""
        if self._mock_args is not None:
            return mock_cycle(t, row, *self._mock_args)
        p_D, v_D, buttons = self.device.read_unchecked(t)
        row[ROW_P : ROW_P + 3] = p_D
        row[ROW_V : ROW_V + 3] = v_D
        row[ROW_BUTTONS] = buttons
        f = device_cycle(t, row, self._prm, self._st, self._passive.budget)
        row[ROW_F : ROW_F + 3] = self.device.set_force(f, t)
        return row[ROW_SENT] != 0.0

    def deliver(self, row: np.ndarray) -> Command:
        """The command of a cycle's ``row`` whose command was due, handed to ``send_command``."""
        command = command_of_row(row)
        if self._send is not None:
            self._send(command)
        return command

    def mock_arguments(self) -> MockArguments:
        """What :func:`~station.teleop.cycle_kernel.mock_cycle` takes after ``t`` and the
        row, as they are now (a compiled loop over several cycles passes them on; fetch them
        again after :meth:`set_config` or :meth:`start_script`). Mock only."""
        if self._mock_args is None:
            raise HapticLoopError("the compiled cycles with the device inside are the mock's")
        return self._mock_args

    def _update_mock_arguments(self) -> None:
        mock = self._mock
        if mock is None:
            return
        a = self._script
        self._mock_args = MockArguments(
            self._prm,
            self._st,
            self._passive.budget,
            mock.shaper_state,
            mock.state,
            mock.param_array,
            a.times,
            a.points,
            a.buttons,
            a.grips,
            a.linear,
        )

    @property
    def is_mock(self) -> bool:
        """Whether the device is the mock (whose whole cycle is compiled)."""
        return self._mock is not None

    def step(self, t: float) -> CycleOutput:
        """:meth:`step_into` as a :class:`CycleOutput` (tests and tools; the haptic process
        keeps the rows)."""
        row = self._row
        self.step_into(t, row)
        return CycleOutput(
            state_of_row(row),
            command_of_row(row),
            bool(row[ROW_SENT]),
            bool(row[ROW_DEADMAN]),
            cue_terms(row, ROW_CUE),
        )


def command_of_row(row: np.ndarray) -> Command:
    """The :class:`Command` of a cycle's row."""
    vx, vy, vz, r = (float(c) for c in row[ROW_CMD : ROW_CMD + 4])
    return Command(t=float(row[ROW_T]), v_des=(vx, vy, vz), yaw_rate=r)


def state_of_row(row: np.ndarray) -> HapticState:
    """The :class:`HapticState` of a cycle's row (the force after the device's shaping)."""
    v = [float(c) for c in row[: ROW_BUTTONS + 1]]
    return HapticState(
        t=v[ROW_T],
        position=(v[ROW_P], v[ROW_P + 1], v[ROW_P + 2]),
        velocity=(v[ROW_V], v[ROW_V + 1], v[ROW_V + 2]),
        force=(v[ROW_F], v[ROW_F + 1], v[ROW_F + 2]),
        buttons=int(v[ROW_BUTTONS]),
    )


def warm_up() -> None:
    """Run both cycle kernels once on scratch arrays: numba compiles them, or loads them from
    its cache (``cache=True``), here rather than in the first cycles of the loop."""
    device = MockDevice()
    loop_prm = np.zeros(PRM_SIZE)
    loop_prm[PRM_COMMAND_PERIOD] = loop_prm[PRM_DT_NOMINAL] = loop_prm[PRM_ALPHA_KNOWN] = 1.0
    loop_prm[PRM_MAPPING : PRM_MAPPING + 6] = MappingParams().as_tuple()
    loop_prm[PRM_GAINS : PRM_GAINS + 5] = cue_gains(ForceCueParams())
    passive = PassiveCue(PassivityParams()).budget
    row, st = np.zeros(ROW_SIZE), new_state()
    device_cycle(0.0, row, loop_prm, st, passive)
    a = _NO_SCRIPT
    args = (device.shaper_state, device.state, device.param_array)
    mock_cycle(0.0, row, loop_prm, st, passive, *args, a.times, a.points, a.buttons, a.grips, False)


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
