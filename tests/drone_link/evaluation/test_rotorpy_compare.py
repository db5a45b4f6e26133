"""Our dynamics against RotorPy 3.0.0 flying the same rotor-speed sequence (docs/simulator.md)."""

from __future__ import annotations

from dataclasses import replace

import pytest

pytest.importorskip("rotorpy", reason="rotorpy (test extra, PyPI rotorpy==3.0.0) is not installed")

from drone_link.evaluation.rotorpy_compare import compare_with_rotorpy
from drone_link.vehicle.airframe import params_from_rotorpy

TOLERANCE = {"position_m": 1e-4, "velocity_m_s": 1e-4, "attitude_rad": 1e-5, "rate_rad_s": 1e-4}
"""Stated tolerance over 5 s at 2 ms RK4 steps (measured: 2.2e-6 m, 1.5e-6 m/s, 8.6e-8 rad)."""


def test_trajectories_agree_over_five_seconds():
    r = compare_with_rotorpy(duration_s=5.0, hold_dt=0.01, substeps=5)
    assert r.travel_m > 3.0  # the manoeuvre really flies
    assert r.max_position_error_m < TOLERANCE["position_m"]
    assert r.max_velocity_error_m_s < TOLERANCE["velocity_m_s"]
    assert r.max_attitude_error_rad < TOLERANCE["attitude_rad"]
    assert r.max_rate_error_rad_s < TOLERANCE["rate_rad_s"]


def test_a_wrong_yaw_sign_is_caught():
    from rotorpy.vehicles.px4_sihsim_quadx_params import quad_params

    good = params_from_rotorpy(quad_params)
    wrong = replace(good, rotor_yaw_signs=tuple(-s for s in good.rotor_yaw_signs))
    r = compare_with_rotorpy(duration_s=3.0, params=wrong)
    assert r.max_attitude_error_rad > 0.1
