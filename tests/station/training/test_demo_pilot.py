"""The scripted trainee of ``train --scenario --demo``: its mode requests and what its hand
asks of the handle, read back through the forward map (eq. 6–10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.messages import FlightMode, GroundTruth, ModeRequestKind
from station.teleop.haptic_loop import HapticLoopConfig
from station.teleop.mapping import command_from_device
from station.training.pilot import DemoPilot
from station.training.scenario import DemoPlan

LOOP = HapticLoopConfig()


def _command(pilot: DemoPilot, p_D, alpha: float) -> tuple[np.ndarray, float]:
    """The command the handle makes at rest under the hand target (p = target / reach)."""
    v_H, yaw_rate = command_from_device(np.asarray(p_D) / pilot.reach, alpha, LOOP.mapping)
    return np.asarray(v_H), float(yaw_rate)


def test_it_arms_takes_off_and_rearms_after_the_drone_landed_by_itself() -> None:
    pilot = DemoPilot(DemoPlan(((1.0, 0.0, 1.0),), 0.3), LOOP)
    truth = GroundTruth(t=0.0, position=(0.0, 0.0, 0.0))
    assert pilot.step(0.0, None, None, 0.0).request is None  # nothing heard yet
    assert pilot.step(0.0, truth, FlightMode.LANDED, 0.0).request is ModeRequestKind.ARM
    assert pilot.step(0.5, truth, FlightMode.LANDED, 0.0).request is None  # not again at once
    assert pilot.step(2.0, truth, FlightMode.LANDED, 0.0).request is ModeRequestKind.ARM
    assert pilot.step(2.5, truth, FlightMode.ARMED, 0.0).request is ModeRequestKind.TAKE_OFF
    assert pilot.step(5.0, truth, FlightMode.FLYING, 0.0).request is None
    assert pilot.step(9.0, truth, FlightMode.LANDED, 0.0).request is ModeRequestKind.ARM


def test_it_lands_at_the_last_waypoint_of_a_landing_plan_and_stays_down() -> None:
    pilot = DemoPilot(DemoPlan(((1.0, 0.0, 1.0),), 0.3, land=True), LOOP)
    far = GroundTruth(t=0.0, position=(0.0, 0.0, 1.0))
    near = GroundTruth(t=0.0, position=(0.95, 0.0, 1.0))
    assert pilot.step(1.0, far, FlightMode.FLYING, 0.0).request is None
    step = pilot.step(2.0, near, FlightMode.FLYING, 0.0)
    assert step.request is ModeRequestKind.LAND
    assert step.hand_target_D is not None
    assert _command(pilot, step.hand_target_D, 0.0)[0] == pytest.approx(np.zeros(3), abs=1e-9)
    assert pilot.step(9.0, near, FlightMode.LANDED, 0.0).request is None


@pytest.mark.parametrize("alpha_deg", [0.0, 47.0])
def test_it_drives_along_the_camera_toward_a_waypoint_ahead(alpha_deg: float) -> None:
    alpha = math.radians(alpha_deg)
    pilot = DemoPilot(DemoPlan(((2.0, 0.0, 1.0), (5.0, 0.0, 1.0)), 0.3), LOOP)
    # the camera (yaw + α) faces north, +x of W, where the waypoint is: full speed, no turn
    truth = GroundTruth(t=0.0, position=(0.0, 0.0, 1.0), yaw=-alpha)
    step = pilot.step(1.0, truth, FlightMode.FLYING, alpha)
    assert step.hand_target_D is not None
    v_H, yaw_rate = _command(pilot, step.hand_target_D, alpha)
    assert v_H == pytest.approx([0.3 * math.cos(alpha), 0.3 * math.sin(alpha), 0.0], abs=1e-9)
    assert yaw_rate == pytest.approx(0.0, abs=1e-9)


def test_it_turns_toward_a_waypoint_to_the_side_before_driving() -> None:
    pilot = DemoPilot(DemoPlan(((0.0, -2.0, 1.0),), 0.3), LOOP)
    # heading north, the waypoint due east (−y of W): turn clockwise (ψ̇ > 0), not forward
    step = pilot.step(1.0, GroundTruth(t=0.0, position=(0.0, 0.0, 1.0)), FlightMode.FLYING, 0.0)
    assert step.hand_target_D is not None
    v_H, yaw_rate = _command(pilot, step.hand_target_D, 0.0)
    assert yaw_rate == pytest.approx(pilot.params.max_yaw_rate)
    assert abs(v_H[0]) < 1e-9
