"""Scripted flights for the simulator: timed mode requests and operator commands.

A scenario is what an operator does, expressed on the drone's side of the link: flight-mode
events and the operator's command ``v*_des`` in H [m/s] with a yaw rate [rad/s] (paper eq. 6–10
output), as piecewise-constant segments. ``paper`` follows the timeline of §4 of the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from drone_link.control.flight_modes import FlightEvent
from drone_link.errors import DroneLinkError
from drone_link.messages import Vec3


class ScenarioError(DroneLinkError, ValueError):
    """Unknown scenario name or an inconsistent scenario."""


@dataclass(frozen=True)
class CommandSegment:
    """Hold ``v_des_H`` [m/s] and ``yaw_rate`` [rad/s] from ``t_start`` to ``t_end`` [s]."""

    t_start: float
    t_end: float
    v_des_H: Vec3 = (0.0, 0.0, 0.0)
    yaw_rate: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A scripted flight: start pose in W, events ``(t, FlightEvent)``, command segments.

    Between segments the command is zero (hover). ``start_xy_W`` [m], ``start_yaw`` [rad]
    (yaw of Q, NED: positive turns the nose clockwise seen from above).
    """

    name: str
    duration_s: float
    start_xy_W: tuple[float, float] = (0.0, 0.0)
    start_yaw: float = 0.0
    events: tuple[tuple[float, FlightEvent], ...] = ()
    segments: tuple[CommandSegment, ...] = field(default_factory=tuple)
    description: str = ""

    def command(self, t: float) -> tuple[Vec3, float]:
        """The operator's ``(v*_des in H, yaw rate)`` at time ``t`` [s]."""
        for seg in self.segments:
            if seg.t_start <= t < seg.t_end:
                return seg.v_des_H, seg.yaw_rate
        return (0.0, 0.0, 0.0), 0.0

    def events_between(self, t0: float, t1: float) -> list[FlightEvent]:
        """Events with ``t0 <= t < t1``, in order."""
        return [e for (te, e) in self.events if t0 <= te < t1]


def _along(heading: float, speed: float) -> Vec3:
    """A horizontal velocity [m/s] in H along the heading [rad] relative to the nose."""
    return (speed * math.cos(heading), speed * math.sin(heading), 0.0)


_PAPER_START = (-2.3, 0.0)
"""2.0 m south of the box face, 0.7 m from the south wall, on the arena's long axis."""
_BOX_BEARING_NED = math.atan2(-(0.0 - _PAPER_START[1]), 0.0 - _PAPER_START[0])
_TURN_S = 3.0


_DRIVE_MPS = 0.08
"""Speed of the 20–28 s drive: the box's potential starts rising at ≈ 28 s ("at time 28 s the
UAV comes close enough to the obstacle", §4), i.e. 0.6 m from the start in 8 s."""


def _paper(alpha: float) -> Scenario:
    """Paper §4: take-off at 15 s, turn the camera toward the box, drive toward it at constant
    speed (20–28 s) until its potential starts rising, push against it two times (28–32 s), then
    again at ≈ 41 s and ≈ 46 s, land at 51 s (docs/references.md [R-TIMELINE])."""
    forward = _along(alpha, _DRIVE_MPS)
    push = _along(alpha, 0.35)
    turn = _BOX_BEARING_NED - alpha
    return Scenario(
        name="paper",
        duration_s=56.0,
        start_xy_W=_PAPER_START,
        start_yaw=0.0,
        events=((12.0, FlightEvent.ARM), (15.0, FlightEvent.TAKE_OFF), (51.0, FlightEvent.LAND)),
        segments=(
            CommandSegment(17.0, 17.0 + _TURN_S, yaw_rate=turn / _TURN_S),
            CommandSegment(20.0, 28.0, v_des_H=forward),
            CommandSegment(28.0, 29.5, v_des_H=push),
            CommandSegment(30.5, 32.0, v_des_H=push),
            CommandSegment(41.0, 42.5, v_des_H=push),
            CommandSegment(46.0, 47.5, v_des_H=push),
        ),
        description=_paper.__doc__ or "",
    )


def _hover(_alpha: float) -> Scenario:
    """Take off at 1 s, hover at 1 m, land at 16 s."""
    return Scenario(
        name="hover",
        duration_s=20.0,
        start_xy_W=(-1.5, 1.0),
        events=((0.5, FlightEvent.ARM), (1.0, FlightEvent.TAKE_OFF), (16.0, FlightEvent.LAND)),
        description=_hover.__doc__ or "",
    )


def _box_approach(alpha: float) -> Scenario:
    """Camera turned at the box, then 0.5 m/s straight at it for 10 s (avoidance must stop it)."""
    return Scenario(
        name="box_approach",
        duration_s=22.0,
        start_xy_W=_PAPER_START,
        start_yaw=_BOX_BEARING_NED - alpha,
        events=((0.5, FlightEvent.ARM), (1.0, FlightEvent.TAKE_OFF), (18.0, FlightEvent.LAND)),
        segments=(CommandSegment(6.0, 16.0, v_des_H=_along(alpha, 0.5)),),
        description=_box_approach.__doc__ or "",
    )


SCENARIOS = {"paper": _paper, "hover": _hover, "box_approach": _box_approach}
"""Scenario factories by name."""


def get_scenario(name: str, camera_heading_rad: float | None = None) -> Scenario:
    """The scenario called ``name`` for a vehicle whose camera looks ``camera_heading_rad``
    (α of eq. 9, right of the nose; None: the default vehicle's); :class:`ScenarioError` lists
    the known ones otherwise."""
    if camera_heading_rad is None:
        from drone_link.vehicle.description import default_vehicle

        camera_heading_rad = default_vehicle().mount.heading_rad
    try:
        return SCENARIOS[name](camera_heading_rad)
    except KeyError:
        known = ", ".join(sorted(SCENARIOS))
        raise ScenarioError(f"unknown scenario {name!r} (known: {known})") from None
