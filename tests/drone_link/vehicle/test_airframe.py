"""Vehicle parameters: the MK preset's derived numbers and the RotorPy conversion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drone_link.vehicle.airframe import VehicleParamsError, params_from_rotorpy
from drone_link.vehicle.description import default_vehicle


def test_mk_preset_matches_the_paper_platform():
    p = default_vehicle().airframe
    assert p.mass_kg == pytest.approx(1.0)
    spans = [math.hypot(x, y) for x, y, _ in p.rotor_positions_Q]
    assert 2 * max(spans) == pytest.approx(0.5)
    assert p.body_radius_m == pytest.approx(0.25 + 0.254 / 2)
    assert sorted(p.rotor_yaw_signs) == [-1.0, -1.0, 1.0, 1.0]
    assert 2.5 < p.thrust_max_N / p.weight_N < 4.0
    assert p.rotor_speed_idle < 0.5 * p.hover_rotor_speed


def test_hover_speed_carries_the_weight():
    p = default_vehicle().airframe
    f = np.full(4, p.k_thrust * p.hover_rotor_speed**2)
    wrench = p.allocation @ f
    assert wrench == pytest.approx([p.weight_N, 0.0, 0.0, 0.0], abs=1e-12)
    assert p.allocation_inv @ p.allocation == pytest.approx(np.eye(4), abs=1e-12)


def test_derived_arrays_are_read_only():
    with pytest.raises(ValueError):
        default_vehicle().airframe.inertia_Q[0, 0] = 1.0


def test_conversion_reproduces_rotorpy_allocation():
    """RotorPy's own f_to_TM maps rotor forces to (T, M_FLU); ours to (T, τ_Q) = (T, D M_FLU)."""
    multirotor = pytest.importorskip(
        "rotorpy.vehicles.multirotor", reason="rotorpy (test extra) is not installed"
    )
    from rotorpy.vehicles.px4_sihsim_quadx_params import quad_params

    ours = params_from_rotorpy(quad_params)
    theirs = multirotor.Multirotor(quad_params, control_abstraction="cmd_motor_speeds")
    assert ours.allocation == pytest.approx(np.diag([1.0, 1.0, -1.0, -1.0]) @ theirs.f_to_TM)
    assert ours.inertia_Q == pytest.approx(theirs.inertia)
    assert ours.mass_kg == theirs.mass and ours.gravity == theirs.g


def test_conversion_refuses_unmodelled_aerodynamics():
    quad = {"k_d": 1e-3, "num_rotors": 4}
    with pytest.raises(VehicleParamsError, match="k_d"):
        params_from_rotorpy(quad)
