"""Velocity tracker (paper §3.1): the lab's formulas, limits, anti-windup, closed-loop hover and
the 0 → 0.5 m/s step (targets: settles in ≤ 2 s, ≤ 20 % overshoot, oracle velocity)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.evaluation.step_response import StepResponse, fly_velocity_step
from drone_link.frames import GRAVITY, R_QH_from_roll_pitch
from drone_link.vehicle.description import default_vehicle

V = default_vehicle()
P = V.airframe
DT = 0.002
P_ONLY = dataclasses.replace(V.tracker, k_i=(0.0, 0.0, 0.0))


def test_output_realises_the_desired_acceleration():
    """m a = R_QH (0, 0, −f) + m g e_z in H (NED), and the lab's forms hold
    (docs/references.md [R-TRACKER-LAB])."""
    rng = np.random.default_rng(1)
    tracker = VelocityTracker(P, P_ONLY)
    for _ in range(50):
        e = rng.uniform(-0.4, 0.4, 3)
        sp = tracker.update(e, np.zeros(3), 0.0, DT)
        a = 7.5 * e
        F_H = R_QH_from_roll_pitch(sp.roll, sp.pitch) @ np.array([0.0, 0.0, -sp.thrust_N])
        assert F_H / P.mass_kg + [0.0, 0.0, GRAVITY] == pytest.approx(a, abs=1e-9)
        f, phi, theta = sp.thrust_N, sp.roll, sp.pitch
        m = P.mass_kg
        assert f == pytest.approx(m * (GRAVITY - a[2]) / (math.cos(phi) * math.cos(theta)))
        assert phi == pytest.approx(math.asin(m * a[1] / f))
        assert theta == pytest.approx(-math.asin(m * a[0] / (f * math.cos(phi))))


def test_zero_error_is_level_hover_thrust():
    sp = VelocityTracker(P, V.tracker).update(np.zeros(3), np.zeros(3), 0.0, DT)
    assert (sp.thrust_N, sp.roll, sp.pitch, sp.yaw_rate) == pytest.approx((P.weight_N, 0, 0, 0))


def test_north_is_nose_down_and_east_is_roll_right():
    sp = VelocityTracker(P, V.tracker).update(np.array([0.3, 0.0, 0.0]), np.zeros(3), 0.0, DT)
    assert sp.pitch < 0.0 and sp.roll == pytest.approx(0.0)
    sp = VelocityTracker(P, V.tracker).update(np.array([0.0, 0.3, 0.0]), np.zeros(3), 0.0, DT)
    assert sp.roll > 0.0 and sp.pitch == pytest.approx(0.0)


def test_tilt_thrust_and_yaw_rate_limits():
    tracker = VelocityTracker(P, V.tracker)
    sp = tracker.update(np.array([20.0, 20.0, 0.0]), np.zeros(3), 10.0, DT)
    tilt = math.acos(math.cos(sp.roll) * math.cos(sp.pitch))
    assert tilt == pytest.approx(math.radians(30.0), abs=1e-9)
    assert sp.thrust_N * math.cos(tilt) == pytest.approx(P.weight_N)
    assert sp.yaw_rate == pytest.approx(math.radians(90.0))
    sp = tracker.update(np.array([0.0, 0.0, -50.0]), np.zeros(3), 0.0, DT)
    assert sp.thrust_N <= 0.9 * P.thrust_max_N
    sp = VelocityTracker(P, V.tracker).update(np.array([0.0, 0.0, 50.0]), np.zeros(3), 0.0, DT)
    assert sp.thrust_N == pytest.approx(0.1 * P.weight_N)


def test_integral_is_the_time_integral_of_the_error():
    tracker = VelocityTracker(P, V.tracker)
    for _ in range(100):
        tracker.update(np.array([0.1, -0.05, 0.02]), np.zeros(3), 0.0, 0.01)
    assert tracker.integral == pytest.approx([0.1, -0.05, 0.02], rel=1e-9)
    tracker.reset()
    assert np.all(tracker.integral == 0.0)


def test_anti_windup_holds_the_integral_while_saturated():
    tracker = VelocityTracker(P, V.tracker)
    for _ in range(1000):  # 2 s of a huge error: tilt-limited the whole time
        tracker.update(np.array([5.0, 0.0, 0.0]), np.zeros(3), 0.0, DT)
    assert tracker.integral[0] == pytest.approx(0.0)
    for _ in range(5000):  # small error, not saturated: integrates up to the clamp
        tracker.update(np.array([0.3, 0.0, 0.0]), np.zeros(3), 0.0, DT)
    assert tracker.integral[0] == pytest.approx(V.tracker.integral_limit[0])


def test_derivative_term_acts_on_the_error_rate():
    gains = dataclasses.replace(
        V.tracker, k_p=(0.0, 0.0, 0.0), k_i=(0.0, 0.0, 0.0), k_d=(0.1, 0.0, 0.0)
    )
    tracker = VelocityTracker(P, gains)
    tracker.update(np.zeros(3), np.zeros(3), 0.0, 0.01)
    sp = tracker.update(np.array([0.02, 0.0, 0.0]), np.zeros(3), 0.0, 0.01)  # ė = 2 m/s²
    assert -math.tan(sp.pitch) * GRAVITY == pytest.approx(0.2, rel=1e-9)


def test_hover_holds():
    r = fly_velocity_step(P, V.tracker, V.attitude, step_m_s=0.0, duration_s=5.0)
    assert np.abs(r.p_W - [0.0, 0.0, 1.0]).max() < 1e-6
    assert np.abs(r.v_H).max() < 1e-6


def test_velocity_step_settles_within_two_seconds_with_little_overshoot():
    r = fly_velocity_step(P, V.tracker, V.attitude, step_m_s=0.5, duration_s=4.0)
    assert r.overshoot() <= 0.20
    assert r.settling_time(0.05) <= 2.0
    assert np.abs(r.v_H[:, 1]).max() < 5e-3  # little cross-axis motion (motor-lag yaw transient)
    assert np.abs(r.v_H[:, 2]).max() < 0.05  # small vertical dip while pitching


def test_step_metrics_on_a_known_signal():
    """First-order response 1 − e^(−t/τ) with τ = 0.2 s: no overshoot, 5 % band at 3τ."""
    t = np.arange(1, 2001) * 1e-3
    v = np.zeros((2000, 3))
    v[:, 0] = 0.5 * (1.0 - np.exp(-t / 0.2))
    r = StepResponse(t, v, np.zeros((2000, 3)), 0.5, 0.0)
    assert r.overshoot() == pytest.approx(-np.exp(-10.0), abs=1e-9)
    assert r.settling_time(0.05) == pytest.approx(0.2 * np.log(20.0), abs=1e-3)
