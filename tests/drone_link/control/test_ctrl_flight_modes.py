"""Flight-mode machine: the transition table, take-off/landing logic on a height signal and
collisions (a whole flight is in test_ctrl_whole_flight.py)."""

from __future__ import annotations

import pytest

from drone_link.control.flight_modes import (
    FlightEvent,
    FlightModeConfig,
    FlightModeMachine,
    MotorMode,
)
from drone_link.messages import FlightMode, Health

M = FlightMode
E = FlightEvent
DT = 0.002


def machine_in(mode: FlightMode) -> FlightModeMachine:
    fm = FlightModeMachine()
    path = {
        M.LANDED: [],
        M.ARMED: [E.ARM],
        M.TAKING_OFF: [E.ARM, E.TAKE_OFF],
        M.LANDING: [E.ARM, E.TAKE_OFF, E.LAND],
        M.EMERGENCY: [E.ARM, E.EMERGENCY_STOP],
    }
    if mode is M.FLYING:
        fm.handle(E.ARM)
        fm.handle(E.TAKE_OFF)
        for _ in range(2000):
            fm.update(DT, 1.0, (0.0, 0.0, 0.0), 0.0)
    for event in path.get(mode, []):
        assert fm.handle(event)
    assert fm.mode is mode
    return fm


ALLOWED = {
    (M.LANDED, E.ARM): M.ARMED,
    (M.ARMED, E.DISARM): M.LANDED,
    (M.ARMED, E.TAKE_OFF): M.TAKING_OFF,
    (M.TAKING_OFF, E.LAND): M.LANDING,
    (M.FLYING, E.LAND): M.LANDING,
    (M.ARMED, E.EMERGENCY_STOP): M.EMERGENCY,
    (M.TAKING_OFF, E.EMERGENCY_STOP): M.EMERGENCY,
    (M.FLYING, E.EMERGENCY_STOP): M.EMERGENCY,
    (M.LANDING, E.EMERGENCY_STOP): M.EMERGENCY,
    (M.EMERGENCY, E.RESET): M.LANDED,
    (M.FLYING, E.HOLD): M.FLYING,
}


@pytest.mark.parametrize("mode", list(M))
@pytest.mark.parametrize("event", list(E))
def test_transition_table(mode, event):
    fm = machine_in(mode)
    detail = fm.detail
    accepted = fm.handle(event)
    expected = ALLOWED.get((mode, event))
    assert accepted == (expected is not None)
    assert fm.mode is (expected or mode)
    if not accepted and event is E.HOLD:
        assert fm.detail == detail  # nothing to hold: not worth a detail
    elif not accepted:
        assert "refused" in fm.detail


def test_autonomous_events_latch_their_reason_in_the_status():
    """Regression: a watchdog hold or landing carries its reason to the station and log."""
    fm = machine_in(M.FLYING)
    assert (fm.status(0.0).reason, fm.status(0.0).autonomous_changes) == ("", 0)
    assert fm.handle(E.HOLD, "watchdog hold: no valid command for 0.20 s")
    assert fm.mode is M.FLYING
    assert fm.handle(E.LAND, "link lost: no valid message from the station for 2.00 s")
    status = fm.status(1.0)
    assert status.mode is M.LANDING and status.autonomous_changes == 2
    assert status.reason == "link lost: no valid message from the station for 2.00 s"
    assert status.reason in status.detail
    assert not fm.handle(E.LAND, "link lost again")  # refused: nothing changed, nothing latched
    assert (fm.reason, fm.autonomous_changes) == (status.reason, 2)


def test_operator_events_are_not_autonomous():
    fm = machine_in(M.FLYING)
    fm.handle(E.LAND)
    assert (fm.reason, fm.autonomous_changes) == ("", 0)


def test_each_mode_drives_the_motors_as_documented():
    motors = {}
    for mode in M:
        fm = machine_in(mode)
        motors[mode] = fm.update(DT, 1.0 if mode is M.FLYING else 0.0, (0.3, 0, 0), 0.2).motors
    assert motors == {
        M.LANDED: MotorMode.OFF,
        M.ARMED: MotorMode.IDLE,
        M.TAKING_OFF: MotorMode.CONTROL,
        M.FLYING: MotorMode.CONTROL,
        M.LANDING: MotorMode.CONTROL,
        M.EMERGENCY: MotorMode.OFF,
    }


def test_take_off_climbs_then_hands_over_to_the_operator():
    fm = machine_in(M.ARMED)
    fm.handle(E.TAKE_OFF)
    out = fm.update(DT, 0.0, (0.3, 0.1, 0.0), 0.5)
    assert out.reset_tracker
    assert out.v_des_H == pytest.approx((0.0, 0.0, -0.5))  # climb at the limit, no xy/yaw
    assert out.yaw_rate == 0.0
    h = 0.0
    for _ in range(5000):  # height rising at the commanded rate
        out = fm.update(DT, h, (0.3, 0.1, 0.0), 0.5)
        assert not out.reset_tracker
        h -= out.v_des_H[2] * DT
        if fm.mode is M.FLYING:
            break
    assert fm.mode is M.FLYING
    assert abs(fm.height_m - 1.0) <= 0.05
    out = fm.update(DT, h, (0.3, 0.1, 0.0), 0.5)
    assert out.v_des_H == (0.3, 0.1, 0.0) and out.yaw_rate == 0.5


def test_landing_descends_until_touch_down_held():
    cfg = FlightModeConfig()
    fm = machine_in(M.FLYING)
    fm.handle(E.LAND)
    h, t, touched = 1.0, 0.0, None
    while fm.mode is M.LANDING and t < 10.0:
        out = fm.update(DT, h, (0.5, 0.0, 0.0), 0.3)
        if out.mode is M.LANDING:
            assert out.v_des_H == (0.0, 0.0, cfg.descent_speed) and out.yaw_rate == 0.0
        h = max(0.0, h - cfg.descent_speed * DT)
        if h == 0.0 and touched is None:
            touched = t
        t += DT
    assert fm.mode is M.LANDED
    assert touched is not None and t > touched  # motors cut only after touch-down
    assert fm.update(DT, 0.0, (0, 0, 0), 0).motors is MotorMode.OFF


def test_collision_is_counted_once_and_stops_the_motors():
    fm = machine_in(M.FLYING)
    for _ in range(10):
        out = fm.update(DT, 1.0, (0.5, 0.0, 0.0), 0.0, collision=True)
    assert fm.collisions == 1
    assert out.mode is M.EMERGENCY and out.motors is MotorMode.OFF
    status = fm.status(3.0, Health.DEGRADED)
    assert (status.mode, status.collisions, status.health) == (M.EMERGENCY, 1, Health.DEGRADED)
    assert "collision" in status.detail
    assert status.autonomous_changes == 1 and status.reason.startswith("collision 1")
    assert not fm.handle(E.RESET)  # still 1 m up
    for _ in range(2000):
        fm.update(DT, 0.0, (0.0, 0.0, 0.0), 0.0)
    assert fm.handle(E.RESET) and fm.mode is M.LANDED


def test_collision_can_be_reported_without_stopping():
    fm = FlightModeMachine(FlightModeConfig(stop_on_collision=False))
    fm.handle(E.ARM)
    fm.update(DT, 0.0, (0, 0, 0), 0.0, collision=True)
    fm.update(DT, 0.0, (0, 0, 0), 0.0, collision=False)
    fm.update(DT, 0.0, (0, 0, 0), 0.0, collision=True)
    assert fm.collisions == 2 and fm.mode is M.ARMED


def test_touching_down_only_while_landing_on_the_floor() -> None:
    machine = FlightModeMachine()
    for event in (FlightEvent.ARM, FlightEvent.TAKE_OFF):
        machine.handle(event)
    for _ in range(400):
        machine.update(0.01, 1.0, (0.0, 0.0, 0.0), 0.0)
    assert machine.mode is FlightMode.FLYING and not machine.touching_down
    machine.handle(FlightEvent.LAND)
    machine.update(0.01, 1.0, (0.0, 0.0, 0.0), 0.0)
    assert not machine.touching_down
    for _ in range(300):
        machine.update(0.01, 0.0, (0.0, 0.0, 0.0), 0.0)
        if machine.touching_down:
            break
    assert machine.touching_down and machine.mode is FlightMode.LANDING
