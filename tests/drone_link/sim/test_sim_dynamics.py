"""Rigid-body dynamics against analytic cases: hover, free fall, thrust, motor lag, drag,
torque-free rotation, ground contact."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from drone_link.frames import R_QW_from_euler, quat_from_matrix
from drone_link.sim.dynamics import STATE_SIZE, VehicleState, derivative, step
from drone_link.vehicle.description import default_vehicle

P = default_vehicle().airframe
DT = 0.002


def airborne(z=2.0, rotor=None, v_W=(0.0, 0.0, 0.0), omega_Q=(0.0, 0.0, 0.0), euler=(0, 0, 0)):
    x = np.zeros(STATE_SIZE)
    x[0:3] = (0.0, 0.0, z)
    x[3:6] = v_W
    x[6:10] = quat_from_matrix(R_QW_from_euler(*euler))
    x[10:13] = omega_Q
    x[13:17] = P.hover_rotor_speed if rotor is None else rotor
    return VehicleState.from_vector(x)


def run(state, cmd, seconds, params=P, dt=DT):
    states = [state]
    for _ in range(round(seconds / dt)):
        state = step(state, np.asarray(cmd, dtype=float), dt, params)
        states.append(state)
    return states


def test_hover_is_an_equilibrium():
    s0 = airborne(euler=(0.0, 0.0, 0.7))
    s = run(s0, np.full(4, P.hover_rotor_speed), 3.0)[-1]
    assert np.allclose(s.p_W, s0.p_W, atol=1e-9)
    assert np.allclose(s.v_W, 0.0, atol=1e-9)
    assert np.allclose(s.omega_Q, 0.0, atol=1e-12)
    assert np.allclose(s.a_W, 0.0, atol=1e-9)


def test_free_fall_follows_gravity_then_stops_on_the_floor():
    params = replace(P, drag_linear_Q=(0.0, 0.0, 0.0))
    s0 = airborne(z=3.0, rotor=np.zeros(4))
    states = run(s0, np.zeros(4), 1.5, params)
    t_floor = math.sqrt(2 * (3.0 - P.rest_height_m) / P.gravity)
    for k in (50, 150, 350):
        t = k * DT
        assert t < t_floor
        assert states[k].p_W[2] == pytest.approx(3.0 - 0.5 * P.gravity * t * t, abs=1e-9)
        assert states[k].a_W[2] == pytest.approx(-P.gravity, abs=1e-9)
    z = np.array([s.p_W[2] for s in states])
    assert z.min() >= P.rest_height_m
    assert states[-1].p_W[2] == P.rest_height_m
    assert np.all(states[-1].v_W == 0.0)


def test_constant_thrust_climb_matches_newton():
    params = replace(P, drag_linear_Q=(0.0, 0.0, 0.0))
    omega = 1.1 * P.hover_rotor_speed
    s = run(airborne(z=1.0, rotor=np.full(4, omega)), np.full(4, omega), 1.0, params)[-1]
    a = 4 * P.k_thrust * omega**2 / P.mass_kg - P.gravity
    assert s.p_W[2] == pytest.approx(1.0 + 0.5 * a, rel=1e-9)
    assert s.v_W[2] == pytest.approx(a, rel=1e-9)


def test_motor_lag_is_first_order():
    s0 = airborne(z=50.0, rotor=np.zeros(4))
    cmd = np.full(4, 600.0)
    states = run(s0, cmd, 0.2)
    tau = P.motor_time_constant_s
    for k in (5, 15, 50, 100):
        expected = 600.0 * (1.0 - math.exp(-k * DT / tau))
        assert states[k].rotor_speeds == pytest.approx(np.full(4, expected), rel=1e-6)


def test_rotor_command_is_clipped_to_the_motor_range():
    s = run(airborne(z=50.0, rotor=np.zeros(4)), np.full(4, 5000.0), 1.0)[-1]
    assert s.rotor_speeds == pytest.approx(np.full(4, P.rotor_speed_max), rel=1e-9)


def test_linear_drag_decays_horizontal_velocity_exponentially():
    params = replace(P, drag_linear_Q=(0.3, 0.3, 0.0))
    s0 = airborne(z=1.0, v_W=(2.0, -1.0, 0.0))
    s = run(s0, np.full(4, P.hover_rotor_speed), 2.0, params)[-1]
    decay = math.exp(-0.3 * 2.0 / P.mass_kg)
    assert s.v_W[:2] == pytest.approx([2.0 * decay, -1.0 * decay], rel=1e-7)
    assert s.p_W[2] == pytest.approx(1.0, abs=1e-9)


def test_torque_free_tumbling_conserves_angular_momentum_and_energy():
    s0 = airborne(z=500.0, rotor=np.zeros(4), omega_Q=(3.0, -1.0, 5.0), euler=(0.3, 0.2, 1.0))
    J = P.inertia_Q
    L0 = s0.R_QW @ J @ s0.omega_Q
    E0 = s0.omega_Q @ J @ s0.omega_Q
    s = run(s0, np.zeros(4), 2.0)[-1]
    assert np.allclose(s.R_QW @ J @ s.omega_Q, L0, atol=1e-8)
    assert s.omega_Q @ J @ s.omega_Q == pytest.approx(E0, rel=1e-8)
    assert np.allclose(s.R_QW.T @ s.R_QW, np.eye(3), atol=1e-12)


def test_rotor_torques_have_the_signs_of_the_body_frame():
    """More thrust on the left rotor (y < 0 in NED) rolls right (positive roll)."""
    x = airborne().x.copy()
    left = int(np.argmin([p[1] for p in P.rotor_positions_Q]))
    x[13 + left] *= 1.05
    xdot = derivative(x, x[13:17], P)
    assert xdot[10] > 0.0
    assert abs(xdot[11]) < 1e-12
    front = int(np.argmax([p[0] for p in P.rotor_positions_Q]))
    x = airborne().x.copy()
    x[13 + front] *= 1.05
    assert derivative(x, x[13:17], P)[11] > 0.0  # nose up = positive pitch


def test_standing_vehicle_stays_until_thrust_exceeds_weight():
    s0 = VehicleState.standing(P, 1.0, 2.0, yaw=0.4)
    below = run(s0, np.full(4, 0.98 * P.hover_rotor_speed), 1.0)[-1]
    assert np.array_equal(below.p_W, s0.p_W)
    assert below.euler == pytest.approx(s0.euler, abs=1e-12)
    assert below.a_W == pytest.approx(np.zeros(3), abs=1e-12)
    above = run(s0, np.full(4, 1.05 * P.hover_rotor_speed), 1.0)[-1]
    assert above.p_W[2] > P.rest_height_m + 0.05


def test_tilted_touch_down_ends_level_at_rest_with_the_same_yaw():
    s0 = airborne(z=1.0, rotor=np.zeros(4), v_W=(0.5, 0.0, 0.0), euler=(0.2, -0.1, 0.8))
    states = run(s0, np.zeros(4), 1.0)
    assert min(s.p_W[2] for s in states) >= P.rest_height_m
    end = states[-1]
    roll, pitch, yaw = end.euler
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert math.remainder(yaw - 0.8, 2 * math.pi) == pytest.approx(0.0, abs=1e-3)
    assert np.all(end.v_W == 0.0)


def test_step_is_deterministic():
    cmd = np.array([440.0, 420.0, 435.0, 430.0])
    a = run(airborne(), cmd, 0.5)[-1]
    b = run(airborne(), cmd, 0.5)[-1]
    assert np.array_equal(a.x, b.x)


def test_v_H_is_the_velocity_in_the_horizontal_frame():
    """Yaw 90° (NED under W) puts the nose east: north is -y_H, west is -x_H, down is +z_H."""
    s = airborne(v_W=(1.0, 2.0, -0.5), euler=(0.1, 0.2, math.pi / 2))
    assert s.v_H == pytest.approx([-2.0, -1.0, 0.5], abs=1e-12)


def test_ground_truth_message_carries_v_H_position_and_euler():
    s = airborne(v_W=(1.0, 2.0, -0.5), euler=(0.1, 0.2, 0.3))
    gt = s.ground_truth(4.0)
    assert gt.t == 4.0 and gt.is_finite()
    assert gt.v == pytest.approx(tuple(s.v_H))
    assert gt.position == pytest.approx((0.0, 0.0, 2.0))
    assert (gt.roll, gt.pitch, gt.yaw) == pytest.approx((0.1, 0.2, 0.3))
