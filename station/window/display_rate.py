"""Graceful degradation of the station window: the display's refresh rates by level, and the
policy that lowers them while a simulated drone falls behind real time on a starved host and
restores them once it keeps up again (Qt-free; the window applies the rates, docs/gui.md
*Display rates under load*).

The signal is the drone's ``DroneStatus.realtime_factor`` (its clock over the wall clock in
the last second; a real vehicle reports 1.0, so on a real flight the display stays at full
rate). One level down after ``step_down_after_s`` below ``slow_below``; one level up after
``step_up_after_s`` without a factor below ``slow_below`` and with their mean at or above
``recovered_at``. The mean, not every sample: the simulator's factor moves in steps of its
10 ms physics step per second, so at real time it reads 0.99 and 1.01 by turns.
A recovery that fails (a step down within ``relapse_s`` of a step up) doubles the wait before
the next step up, up to ``max_step_up_after_s``, so a host that keeps up only at the lower
rates settles there instead of oscillating.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import IntEnum


class DisplayLevel(IntEnum):
    """How much of the display's refresh rate the host can afford (higher: more)."""

    MINIMAL = 0
    REDUCED = 1
    FULL = 2


@dataclass(frozen=True)
class DisplayRates:
    """Most redraws per second [Hz] of the window's views; the banner, the link state, the
    flight mode, the STALE badge, the recording alarm and the keys are not in it: they follow
    every tick at every level."""

    camera_hz: float
    """Newest depth/colour frame and its obstacle minima."""
    maps_hz: float
    """Top-down and 3-D arena maps (only when their model changed)."""
    plots_hz: float
    """Live plots."""
    text_hz: float
    """Numbers of the panels and the status bar."""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{field.name} must be a finite rate > 0 Hz, got {value}")


DISPLAY_RATES: dict[DisplayLevel, DisplayRates] = {
    DisplayLevel.FULL: DisplayRates(camera_hz=30.0, maps_hz=20.0, plots_hz=10.0, text_hz=10.0),
    DisplayLevel.REDUCED: DisplayRates(camera_hz=15.0, maps_hz=10.0, plots_hz=5.0, text_hz=5.0),
    DisplayLevel.MINIMAL: DisplayRates(camera_hz=10.0, maps_hz=5.0, plots_hz=2.0, text_hz=2.0),
}
"""The rates of each level (FULL: the camera at the drone's 30 Hz frame rate, the maps at
their 20 Hz limit, plots and text at 10 Hz)."""


@dataclass(frozen=True)
class DisplayRatePolicy:
    """Thresholds (realtime factor, drone clock / wall clock) and durations [s, station clock]."""

    slow_below: float = 0.97
    recovered_at: float = 0.995
    step_down_after_s: float = 1.0
    step_up_after_s: float = 5.0
    relapse_s: float = 10.0
    max_step_up_after_s: float = 60.0

    def __post_init__(self) -> None:
        if not 0.0 < self.slow_below < self.recovered_at:
            raise ValueError(
                f"need 0 < slow_below < recovered_at, got {self.slow_below}, {self.recovered_at}"
            )
        durations = (self.step_down_after_s, self.step_up_after_s, self.relapse_s)
        if not all(d > 0.0 for d in durations):
            raise ValueError(f"durations must be > 0 s, got {durations}")
        if self.max_step_up_after_s < self.step_up_after_s:
            raise ValueError("max_step_up_after_s must be >= step_up_after_s")


@dataclass(frozen=True)
class DisplayRateState:
    """Where the policy stands: the level, since when [s] the factor has been slow or
    recovered (None: it is not), the sum and number of the factors seen since it recovered,
    the current wait before a step up [s] and when the level last went up [s]."""

    level: DisplayLevel = DisplayLevel.FULL
    slow_since_s: float | None = None
    recovered_since_s: float | None = None
    recovered_sum: float = 0.0
    recovered_n: int = 0
    step_up_after_s: float = DisplayRatePolicy.step_up_after_s
    stepped_up_at_s: float = -math.inf


def next_display_state(
    state: DisplayRateState,
    now_s: float,
    realtime_factor: float | None,
    policy: DisplayRatePolicy = DisplayRatePolicy(),
) -> DisplayRateState:
    """The state after observing ``realtime_factor`` at the station time ``now_s`` [s].

    ``realtime_factor`` None (no status, or the link is not up): no evidence, the level holds
    and both durations start again.
    """
    if realtime_factor is None:
        return dataclasses.replace(
            state, slow_since_s=None, recovered_since_s=None, recovered_sum=0.0, recovered_n=0
        )
    if realtime_factor < policy.slow_below:
        since = state.slow_since_s if state.slow_since_s is not None else now_s
        slow = dataclasses.replace(
            state, slow_since_s=since, recovered_since_s=None, recovered_sum=0.0, recovered_n=0
        )
        if now_s - since < policy.step_down_after_s or state.level is DisplayLevel.MINIMAL:
            return slow
        relapse = now_s - state.stepped_up_at_s < policy.relapse_s
        wait_s = (
            min(2.0 * state.step_up_after_s, policy.max_step_up_after_s)
            if relapse
            else state.step_up_after_s
        )
        return dataclasses.replace(
            slow, level=DisplayLevel(state.level - 1), slow_since_s=now_s, step_up_after_s=wait_s
        )
    since = state.recovered_since_s if state.recovered_since_s is not None else now_s
    total, n = state.recovered_sum + realtime_factor, state.recovered_n + 1
    recovering = dataclasses.replace(
        state, slow_since_s=None, recovered_since_s=since, recovered_sum=total, recovered_n=n
    )
    if (
        now_s - since < state.step_up_after_s
        or total / n < policy.recovered_at
        or state.level is DisplayLevel.FULL
    ):
        return recovering
    return dataclasses.replace(
        recovering,
        level=DisplayLevel(state.level + 1),
        recovered_since_s=now_s,
        recovered_sum=0.0,
        recovered_n=0,
        stepped_up_at_s=now_s,
    )
