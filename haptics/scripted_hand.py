"""A scripted hand: a time-indexed trajectory of the trainee's hand for automated scenarios.

The script is a list of :class:`HandWaypoint` (time [s], target [m, D], buttons, grip). Between
consecutive waypoints the target moves along a minimum-jerk segment (zero velocity and
acceleration at both ends, s(τ) = 10τ³ − 15τ⁴ + 6τ⁵) or a straight line; before the first
waypoint and after the last it holds. Buttons and the grip change at the waypoint times (held
until the next one); a released grip lets the handle go (:meth:`MockDevice.set_hand_target`
with None), so rendered forces move it freely.

The trajectory is compiled (numba, :func:`hand_at` over the script's arrays,
:meth:`ScriptedHand.arrays`): the haptic loop's per-cycle kernel
(:mod:`station.teleop.cycle_kernel`) drives the mock with it in the same call as the rest of
the cycle; :meth:`ScriptedHand.target`, :meth:`~ScriptedHand.buttons`,
:meth:`~ScriptedHand.grip` and :meth:`~ScriptedHand.apply` are its thin Python callers.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple

import numba
import numpy as np

from haptics.force_shaping import Vec3
from haptics.mock import MOCK_BUTTONS, MOCK_HAND, MOCK_HOLD, MockDevice


class Interpolation(StrEnum):
    """Shape of the segments between waypoints."""

    MIN_JERK = "min_jerk"
    LINEAR = "linear"


@dataclass(frozen=True)
class HandWaypoint:
    """The hand at time ``t`` [s]: target ``p_D`` [m, D], ``buttons`` bit mask, ``grip``."""

    t: float
    p_D: Vec3
    buttons: int = 0
    grip: bool = True


class ScriptArrays(NamedTuple):
    """A script as the compiled trajectory reads it: waypoint times [s] (n,), targets [m, D]
    (n, 3), button masks (n,), grips (n, 1.0 gripping) and whether segments are linear."""

    times: np.ndarray
    points: np.ndarray
    buttons: np.ndarray
    grips: np.ndarray
    linear: bool


@numba.njit(cache=True)
def min_jerk(tau: float) -> float:
    """Minimum-jerk blend s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ in [0, 1]."""
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


@numba.njit(cache=True)
def hand_at(
    times: np.ndarray, points: np.ndarray, linear: bool, t: float
) -> tuple[int, float, float, float]:
    """(index i of the waypoint in force at ``t`` [s], t_i ≤ t < t_{i+1}, 0 before the first;
    the target [m, D] at ``t``): the waypoint's target before the first, after the last and at
    its own time; between two, the blend of the segment."""
    i = max(0, int(np.searchsorted(times, t, side="right")) - 1)
    ax, ay, az = points[i, 0], points[i, 1], points[i, 2]
    if t <= times[i] or i + 1 == times.size:
        return i, ax, ay, az
    tau = (t - times[i]) / (times[i + 1] - times[i])
    s = tau if linear else min_jerk(tau)
    return (
        i,
        ax + s * (points[i + 1, 0] - ax),
        ay + s * (points[i + 1, 1] - ay),
        az + s * (points[i + 1, 2] - az),
    )


@numba.njit(cache=True)
def apply_into(
    x: np.ndarray,
    times: np.ndarray,
    points: np.ndarray,
    buttons: np.ndarray,
    grips: np.ndarray,
    linear: bool,
    t: float,
) -> None:
    """The mock's state ``x`` (:data:`haptics.mock.MOCK_HAND` …) with the script's hand at
    ``t`` [s]: target and grip (not gripping: the hand lets go, the target is kept) and
    buttons."""
    i, tx, ty, tz = hand_at(times, points, linear, t)
    if grips[i] != 0.0:
        x[MOCK_HAND], x[MOCK_HAND + 1], x[MOCK_HAND + 2] = tx, ty, tz
        x[MOCK_HOLD] = 1.0
    else:
        x[MOCK_HOLD] = 0.0
    x[MOCK_BUTTONS] = buttons[i]


class ScriptedHand:
    """Time-indexed hand trajectory; :meth:`apply` drives a :class:`MockDevice`.

    Raises ``ValueError`` for an empty script, times not strictly increasing or non-finite
    values.
    """

    def __init__(
        self,
        waypoints: Sequence[HandWaypoint],
        interpolation: Interpolation = Interpolation.MIN_JERK,
    ) -> None:
        if not waypoints:
            raise ValueError("a scripted hand needs at least one waypoint")
        for w in waypoints:
            if not all(math.isfinite(c) for c in (w.t, *w.p_D)):
                raise ValueError(f"waypoint {w} is not finite")
        times = [w.t for w in waypoints]
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ValueError(f"waypoint times must increase strictly, got {times}")
        self.waypoints = tuple(waypoints)
        self.interpolation = interpolation
        self._times = times
        self._arrays = self.arrays()

    def arrays(self) -> ScriptArrays:
        """The script as :func:`hand_at` and :func:`apply_into` read it."""
        w = self.waypoints
        return ScriptArrays(
            times=np.array(self._times, dtype=float),
            points=np.array([p.p_D for p in w], dtype=float).reshape(-1, 3),
            buttons=np.array([p.buttons for p in w], dtype=float),
            grips=np.array([1.0 if p.grip else 0.0 for p in w]),
            linear=self.interpolation is Interpolation.LINEAR,
        )

    @property
    def duration(self) -> float:
        """Time of the last waypoint minus that of the first [s]."""
        return self._times[-1] - self._times[0]

    def _at(self, t: float) -> tuple[int, float, float, float]:
        a = self._arrays
        return hand_at(a.times, a.points, a.linear, float(t))

    def target(self, t: float) -> Vec3:
        """The hand's target [m, D] at time ``t`` [s]."""
        _, x, y, z = self._at(t)
        return (x, y, z)

    def buttons(self, t: float) -> int:
        """Button mask at ``t`` [s]: that of the last waypoint reached."""
        return self.waypoints[self._at(t)[0]].buttons

    def grip(self, t: float) -> bool:
        """Whether the hand holds the handle at ``t`` [s]."""
        return self.waypoints[self._at(t)[0]].grip

    def apply(self, device: MockDevice, t: float) -> None:
        """Set the mock's hand target (None when not gripping) and buttons for time ``t``."""
        a = self._arrays
        apply_into(device.state, a.times, a.points, a.buttons, a.grips, a.linear, float(t))
