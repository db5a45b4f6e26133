"""Modes → tracker → attitude flying the simulated vehicle on its barometer: a whole flight
from the floor back to the floor (truth fed back as the estimate)."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.control.attitude_controller import AttitudeController
from drone_link.control.flight_modes import FlightEvent, FlightModeMachine, MotorMode
from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.messages import FlightMode
from drone_link.sim.barometer import Barometer
from drone_link.sim.dynamics import VehicleState, step
from drone_link.vehicle.description import default_vehicle

V = default_vehicle()
P = V.airframe
DT = 0.002


def test_whole_flight_on_the_simulated_vehicle():
    """Arm, take off to 1 m, fly 0.3 m/s forward for 2 s, land: ends standing, motors off."""
    rng = np.random.default_rng(0)
    s = VehicleState.standing(P, yaw=0.5)
    baro = Barometer.at_start(s)
    fm = FlightModeMachine()
    tracker, attitude = VelocityTracker(P, V.tracker), AttitudeController(P, V.attitude)
    h, z_min, z_max, t_flying, modes = 0.0, np.inf, -np.inf, None, []
    for k in range(round(14.0 / DT)):
        t = k * DT
        if k == 50:
            assert fm.handle(FlightEvent.ARM)
        if k == round(1.0 / DT):
            assert fm.handle(FlightEvent.TAKE_OFF)
        if k == round(8.0 / DT):
            assert fm.handle(FlightEvent.LAND)
        if k % 10 == 0:
            h = baro.sample(10 * DT, s, rng)
        out = fm.update(DT, h, (0.3 if 5.0 <= t < 7.0 else 0.0, 0.0, 0.0), 0.0)
        if out.reset_tracker:
            tracker.reset()
        if out.motors is MotorMode.CONTROL:
            roll, pitch, _ = s.euler
            sp = tracker.update(np.array(out.v_des_H), s.v_H, out.yaw_rate, DT)
            cmd = attitude.update(sp, roll, pitch, s.omega_Q)
        else:
            cmd = attitude.idle() if out.motors is MotorMode.IDLE else attitude.off()
        s = step(s, cmd, DT, P)
        z_min, z_max = min(z_min, s.p_W[2]), max(z_max, s.p_W[2])
        if t_flying is None and fm.mode is FlightMode.FLYING:
            t_flying = t
        if not modes or modes[-1] is not fm.mode:
            modes.append(fm.mode)
    assert modes == [
        FlightMode.LANDED,
        FlightMode.ARMED,
        FlightMode.TAKING_OFF,
        FlightMode.FLYING,
        FlightMode.LANDING,
        FlightMode.LANDED,
    ]
    assert t_flying is not None and t_flying < 5.0
    assert z_min >= P.rest_height_m
    assert 0.85 < z_max - P.rest_height_m < 1.15
    assert s.p_W[2] == P.rest_height_m and np.all(s.v_W == 0.0)
    assert s.p_W[0] == pytest.approx(0.3 * 2.0 * np.cos(0.5), abs=0.1)  # 2 s at 0.3 m/s
    assert s.rotor_speeds.max() < 1.0
