"""The scripted trainee of ``train --scenario NAME --demo`` (pure logic).

:class:`DemoPilot` plays a trainee who watches the vehicle in the room: each step it reads the
true pose (``/drone/ground_truth``, as a person sees the vehicle), the drone's flight mode and
the camera heading α, and answers with a mode request (arm, take off, land) and a target for the
hand on the mock handle. It flies the scenario's :class:`~station.training.scenario.DemoPlan`:
after take-off through the waypoints as a pilot of this mapping must, since the handle commands
only along the camera heading (eq. 6–8) and the yaw rate (eq. 10): turn the camera toward the
next waypoint, drive forward along it as the bearing comes right, climb or sink to its height;
at the last waypoint it turns the camera to the plan's look-at point and holds there, or lands.

The command ``(v*_des in H, ψ̇)`` becomes a handle position through the inverse map M⁺
(:func:`~station.teleop.mapping.device_from_command`) and a hand target through the grip
spring (:func:`~station.experiment.hand_reach`), as the experiment's hand does. Everything is
keyed to the drone's time, never to the wall clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drone_link.messages import FlightMode, GroundTruth, ModeRequestKind
from haptics.force_shaping import Vec3
from haptics.mock import MockParams
from station.experiment import hand_reach
from station.teleop.haptic_loop import HapticLoopConfig
from station.teleop.mapping import device_from_command
from station.training.scenario import DemoPlan
from station.training.tasks import bearing, wrap

CENTRE: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PilotParams:
    """Gains of the scripted trainee.

    k_forward_per_s : forward speed per metre to the waypoint along the camera [1/s].
    k_yaw_per_s     : yaw rate per radian of bearing error [1/s].
    k_climb_per_s   : climb rate per metre of height error [1/s].
    max_yaw_rate    : largest yaw rate asked [rad/s].
    max_climb_mps   : largest climb or sink rate asked [m/s].
    reached_m       : a waypoint is reached within this horizontal distance [m].
    land_within_m   : a plan that lands asks for it this close to the last waypoint [m].
    repeat_s        : a mode request not yet answered is repeated after this long [s].
    """

    k_forward_per_s: float = 0.8
    k_yaw_per_s: float = 1.5
    k_climb_per_s: float = 1.0
    max_yaw_rate: float = 0.6
    max_climb_mps: float = 0.3
    reached_m: float = 0.25
    land_within_m: float = 0.12
    repeat_s: float = 1.5


@dataclass(frozen=True)
class PilotStep:
    """What the trainee does now: a mode request (None: none) and the hand target on the
    mock handle in D [m] (None: hand off the handle)."""

    request: ModeRequestKind | None
    hand_target_D: Vec3 | None


class DemoPilot:
    """The scripted trainee of one :class:`DemoPlan` (see the module docstring)."""

    def __init__(
        self,
        plan: DemoPlan,
        loop: HapticLoopConfig,
        mock: MockParams | None = None,
        params: PilotParams | None = None,
    ) -> None:
        self.plan = plan
        self.loop = loop
        self.params = params or PilotParams()
        self.reach = hand_reach(loop, mock or MockParams())
        self.waypoint = 0
        self.landing = False
        self._last_request: tuple[float, ModeRequestKind] | None = None

    def _request(self, t: float, kind: ModeRequestKind) -> ModeRequestKind | None:
        last = self._last_request
        if last is not None and last[1] is kind and t - last[0] < self.params.repeat_s:
            return None
        self._last_request = (t, kind)
        return kind

    def step(
        self, t: float, truth: GroundTruth | None, mode: FlightMode | None, alpha: float
    ) -> PilotStep:
        """The trainee's action at drone time ``t`` [s] given the newest true pose, flight
        mode (None before the first status) and camera heading α [rad]."""
        if mode is None or truth is None:
            return PilotStep(None, CENTRE)
        # On the ground (at the start, or after the drone landed by itself: a watchdog on a
        # starved link) the trainee arms and takes off, unless it landed on purpose.
        if mode is FlightMode.LANDED and not self.landing:
            return PilotStep(self._request(t, ModeRequestKind.ARM), CENTRE)
        if mode is FlightMode.ARMED and not self.landing:
            return PilotStep(self._request(t, ModeRequestKind.TAKE_OFF), CENTRE)
        if mode is not FlightMode.FLYING:
            return PilotStep(None, CENTRE)
        v_H, yaw_rate, distance = self._command(truth, alpha)
        request = None
        if self.plan.land and distance < self.params.land_within_m:
            self.landing = True
            request = self._request(t, ModeRequestKind.LAND)
            v_H, yaw_rate = np.zeros(3), 0.0
        p = self.reach * device_from_command(v_H, yaw_rate, alpha, self.loop.mapping)
        return PilotStep(request, (float(p[0]), float(p[1]), float(p[2])))

    def _command(self, truth: GroundTruth, alpha: float) -> tuple[np.ndarray, float, float]:
        """``(v*_des in H [m/s], ψ̇ [rad/s], horizontal distance to the last waypoint [m],
        inf before it is the current one)`` toward the current waypoint."""
        pr, plan = self.params, self.plan
        last = len(plan.waypoints_m) - 1
        x, y, z = truth.position
        wx, wy, wz = plan.waypoints_m[self.waypoint]
        distance = math.hypot(wx - x, wy - y)
        if self.waypoint < last and distance < pr.reached_m:
            self.waypoint += 1
            wx, wy, wz = plan.waypoints_m[self.waypoint]
            distance = math.hypot(wx - x, wy - y)
        camera = truth.yaw + alpha
        arrived = self.waypoint == last and distance < pr.reached_m
        if arrived:
            aim = camera if plan.look_at_xy_m is None else bearing((x, y), plan.look_at_xy_m)
        else:
            aim = bearing((x, y), (wx, wy))
        error = wrap(aim - camera)
        yaw_rate = float(np.clip(pr.k_yaw_per_s * error, -pr.max_yaw_rate, pr.max_yaw_rate))
        ahead = (wx - x) * math.cos(camera) - (wy - y) * math.sin(camera)
        forward = float(np.clip(pr.k_forward_per_s * ahead, -plan.speed_mps, plan.speed_mps))
        if not arrived:
            forward *= max(0.0, math.cos(error)) ** 4  # drive once the bearing is about right
        climb = float(np.clip(pr.k_climb_per_s * (wz - z), -pr.max_climb_mps, pr.max_climb_mps))
        v_H = np.array([forward * math.cos(alpha), forward * math.sin(alpha), -climb])
        return v_H, yaw_rate, distance if self.waypoint == last else math.inf
