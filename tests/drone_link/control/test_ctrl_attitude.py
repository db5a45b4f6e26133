"""MK-like attitude controller: mixer inverse, torque signs, closed-loop tilt and yaw rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.control.attitude_controller import AttitudeController, AttitudeSetpoint
from drone_link.frames import R_QH_from_roll_pitch, R_QW_from_euler, quat_from_matrix
from drone_link.sim.dynamics import STATE_SIZE, VehicleState, step
from drone_link.vehicle.description import default_vehicle

V = default_vehicle()
P = V.airframe
DT = 0.001


def hovering(yaw=0.0):
    x = np.zeros(STATE_SIZE)
    x[2] = 2.0
    x[6:10] = quat_from_matrix(R_QW_from_euler(0.0, 0.0, yaw))
    x[13:17] = P.hover_rotor_speed
    return VehicleState.from_vector(x)


def fly(setpoint, seconds, state=None):
    ctrl = AttitudeController(P, V.attitude)
    s = state or hovering()
    log = []
    for _ in range(round(seconds / DT)):
        roll, pitch, _ = s.euler
        s = step(s, ctrl.update(setpoint, roll, pitch, s.omega_Q), DT, P)
        log.append((*s.euler, *s.omega_Q))
    return s, np.array(log)


def test_torque_is_the_so3_law_on_the_tilt():
    """τ = J(−k_R e_R − k_ω (ω − r_d e_z)) + ω × Jω, e_R = ½ vee(R_dᵀR − RᵀR_d) without z,
    written here with frames.R_QH_from_roll_pitch and numpy."""
    ctrl = AttitudeController(P, V.attitude)
    k_R = np.array([400.0, 400.0, 0.0])
    k_w = np.array([35.0, 35.0, 12.0])
    J = P.inertia_Q
    rng = np.random.default_rng(9)
    for _ in range(50):
        roll, pitch, roll_d, pitch_d = rng.uniform(-0.6, 0.6, 4)
        w = rng.normal(0.0, 1.0, 3)
        sp = AttitudeSetpoint(P.weight_N, roll_d, pitch_d, rng.normal())
        R, R_d = R_QH_from_roll_pitch(roll, pitch), R_QH_from_roll_pitch(roll_d, pitch_d)
        E = 0.5 * (R_d.T @ R - R.T @ R_d)
        e_R = np.array([E[2, 1], E[0, 2], E[1, 0]])
        e_w = w - [0.0, 0.0, sp.yaw_rate]
        expected = J @ (-k_R * e_R - k_w * e_w) + np.cross(w, J @ w)
        assert ctrl.torque(sp, roll, pitch, w) == pytest.approx(expected, abs=1e-12)


def test_mixer_inverts_the_allocation():
    ctrl = AttitudeController(P, V.attitude)
    wrench = np.array([P.weight_N * 1.1, 0.05, -0.08, 0.01])
    rotor = ctrl.mix(wrench[0], wrench[1:])
    assert P.allocation @ (P.k_thrust * rotor**2) == pytest.approx(wrench, abs=1e-12)


def test_mixer_clips_to_the_motor_range():
    rotor = AttitudeController(P, V.attitude).mix(10 * P.thrust_max_N, np.zeros(3))
    assert rotor == pytest.approx(np.full(4, P.rotor_speed_max))
    assert np.all(AttitudeController(P, V.attitude).mix(0.0, np.array([0.0, 0.0, 5.0])) >= 0.0)


def test_level_hover_setpoint_gives_hover_speeds():
    ctrl = AttitudeController(P, V.attitude)
    rotor = ctrl.update(AttitudeSetpoint(P.weight_N, 0.0, 0.0, 0.0), 0.0, 0.0, np.zeros(3))
    assert rotor == pytest.approx(np.full(4, P.hover_rotor_speed), rel=1e-12)


def test_roll_right_speeds_up_the_left_rotor():
    ctrl = AttitudeController(P, V.attitude)
    rotor = ctrl.update(AttitudeSetpoint(P.weight_N, 0.1, 0.0, 0.0), 0.0, 0.0, np.zeros(3))
    left = int(np.argmin([p[1] for p in P.rotor_positions_Q]))
    right = int(np.argmax([p[1] for p in P.rotor_positions_Q]))
    assert rotor[left] > P.hover_rotor_speed > rotor[right]


@pytest.mark.parametrize("roll, pitch", [(math.radians(10), 0.0), (0.0, math.radians(-15))])
def test_tilt_step_settles(roll, pitch):
    _, log = fly(AttitudeSetpoint(P.weight_N, roll, pitch, 0.0), 1.0)
    target = np.array([roll, pitch])
    after = log[int(0.4 / DT) :, :2]
    assert np.abs(after - target).max() < math.radians(0.5)
    peak = np.abs(log[:, :2]).max()
    assert peak < 1.3 * max(abs(roll), abs(pitch))


def test_yaw_rate_is_tracked_on_the_gyro_axis():
    s, log = fly(AttitudeSetpoint(P.weight_N, 0.0, 0.0, 0.5), 2.0)
    assert s.omega_Q[2] == pytest.approx(0.5, rel=0.02)
    assert np.abs(log[:, 3:5]).max() < 1e-6
