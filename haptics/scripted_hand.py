"""A scripted hand: a time-indexed trajectory of the trainee's hand for automated scenarios.

The script is a list of :class:`HandWaypoint` (time [s], target [m, D], buttons, grip). Between
consecutive waypoints the target moves along a minimum-jerk segment (zero velocity and
acceleration at both ends, s(τ) = 10τ³ − 15τ⁴ + 6τ⁵) or a straight line; before the first
waypoint and after the last it holds. Buttons and the grip change at the waypoint times (held
until the next one); a released grip lets the handle go (:meth:`MockDevice.set_hand_target`
with None), so rendered forces move it freely.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from haptics.force_shaping import Vec3
from haptics.mock import MockDevice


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


def min_jerk(tau: float) -> float:
    """Minimum-jerk blend s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for τ in [0, 1]."""
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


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

    @property
    def duration(self) -> float:
        """Time of the last waypoint minus that of the first [s]."""
        return self._times[-1] - self._times[0]

    def _segment(self, t: float) -> int:
        """Index i of the waypoint in force at ``t`` (t_i ≤ t < t_{i+1}; 0 before the first)."""
        return max(0, bisect.bisect_right(self._times, t) - 1)

    def target(self, t: float) -> Vec3:
        """The hand's target [m, D] at time ``t`` [s]."""
        return self._target(self._segment(t), t)

    def _target(self, i: int, t: float) -> Vec3:
        a = self.waypoints[i]
        if t <= a.t or i + 1 == len(self.waypoints):
            return a.p_D
        b = self.waypoints[i + 1]
        tau = (t - a.t) / (b.t - a.t)
        s = min_jerk(tau) if self.interpolation is Interpolation.MIN_JERK else tau
        return (
            a.p_D[0] + s * (b.p_D[0] - a.p_D[0]),
            a.p_D[1] + s * (b.p_D[1] - a.p_D[1]),
            a.p_D[2] + s * (b.p_D[2] - a.p_D[2]),
        )

    def buttons(self, t: float) -> int:
        """Button mask at ``t`` [s]: that of the last waypoint reached."""
        return self.waypoints[self._segment(t)].buttons

    def grip(self, t: float) -> bool:
        """Whether the hand holds the handle at ``t`` [s]."""
        return self.waypoints[self._segment(t)].grip

    def apply(self, device: MockDevice, t: float) -> None:
        """Set the mock's hand target (None when not gripping) and buttons for time ``t``."""
        i = self._segment(t)
        w = self.waypoints[i]
        device.set_hand_target(self._target(i, t) if w.grip else None)
        device.set_buttons(w.buttons)
