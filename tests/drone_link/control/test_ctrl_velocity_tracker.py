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


def _realised_accel_H(sp) -> np.ndarray:
    """The acceleration [m/s², H] a set-point gives: R_QH (0, 0, −f)/m + g e_z."""
    f_H = R_QH_from_roll_pitch(sp.roll, sp.pitch) @ np.array([0.0, 0.0, -sp.thrust_N])
    return f_H / P.mass_kg + np.array([0.0, 0.0, GRAVITY])


def _command(t: float, wobble: bool) -> np.ndarray:
    """0 before 1 s, then (0.3, −0.2, 0.1) m/s, ± 50 % at 1.3 rad/s with ``wobble``."""
    v_des = np.array([0.3, -0.2, 0.1]) if t >= 1.0 else np.zeros(3)
    return v_des * (1.0 + 0.5 * math.sin(1.3 * t)) if wobble else v_des


def _fly_with_dead_time(
    gains,
    age_s: float,
    lag_s: float,
    lead: bool,
    seconds: float,
    disturbance=(0.0, 0.0, 0.0),
    wobble: bool = True,
):
    """A vehicle whose acceleration is the tracker's ``lag_s`` late (minus a constant
    ``disturbance``), its velocity measured ``age_s`` late, flying :func:`_command`; per step
    (t, v, v flown on)."""
    dt = 0.01
    lag_n, age_n = round(lag_s / dt), round(age_s / dt)
    tracker = VelocityTracker(P, gains, (lag_s, lag_s, lag_s) if lead else (0.0, 0.0, 0.0))
    v = [np.zeros(3)]
    accel: list[np.ndarray] = []
    out = []
    for n in range(round(seconds / dt)):
        t = n * dt
        v_des = _command(t, wobble)
        measured = v[max(n - age_n, 0)]
        sp = tracker.update(v_des, measured, 0.0, dt, age_s if lead else 0.0)
        accel.append(_realised_accel_H(sp))
        a = accel[n - lag_n] if n >= lag_n else np.zeros(3)
        v.append(v[n] + (a - np.asarray(disturbance)) * dt)
        out.append((t, v[n], tracker.v_flown_H.copy()))
    return out


def test_the_lead_predicts_a_dead_time_integrator_exactly():
    """Smith's predictor on its own model: the velocity flown on is the present one."""
    flight = _fly_with_dead_time(P_ONLY, age_s=0.15, lag_s=0.08, lead=True, seconds=8.0)
    error = max(np.max(np.abs(v - flown)) for t, v, flown in flight if t > 0.5)
    assert error < 1e-9
    assert max(np.max(np.abs(v)) for _, v, _ in flight) > 0.25  # it did move


def test_with_a_constant_disturbance_the_lead_leaves_no_velocity_offset():
    """The integral term holds the disturbance and adds no velocity: left out of the lead, the
    truth settles on the command (counted in, it would stay off by age × disturbance)."""
    d = (0.3, -0.25, 0.2)
    flight = _fly_with_dead_time(V.tracker, 0.15, 0.08, True, 60.0, disturbance=d, wobble=False)
    t, v, flown = flight[-1]
    assert np.max(np.abs(v - _command(t, wobble=False))) < 0.002  # 0.15 × 0.3 = 0.045 if counted
    assert np.max(np.abs(flown - v)) < 0.002


def test_the_lead_damps_the_step_response_of_a_late_estimate():
    """The lab's gains on a velocity 0.15 s old ring (the paper pipeline's limit cycle); with
    the lead the same loop settles."""

    def swing(lead: bool) -> float:
        flight = _fly_with_dead_time(V.tracker, 0.15, 0.08, lead=lead, seconds=12.0)
        late = [v[0] for t, v, _ in flight if t > 8.0]
        asked = [_command(t, wobble=True)[0] for t, _, _ in flight if t > 8.0]
        return float(np.ptp(late) / np.ptp(asked))

    assert swing(lead=False) > 2.0
    assert swing(lead=True) < 1.3
