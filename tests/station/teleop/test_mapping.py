"""Operator mapping (eq. 6–10): every row of the sign table in docs/mapping.md, limits, M⁺."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drone_link.frames import camera_heading, camera_R_CQ
from drone_link.messages import Command
from haptics.device import OMEGA6_CAPABILITIES
from haptics.frames import position_sdk_to_D, vector_D_to_sdk
from station.errors import StationError
from station.teleop.mapping import (
    MappingError,
    MappingParams,
    command_from_device,
    command_message,
    device_from_command,
)

ALPHA = math.radians(45.0)
NO_SHAPING = MappingParams(
    k_v=10.0, k_psi=12.0, deadband_m=0.0, v_forward_max=1e9, v_vertical_max=1e9, yaw_rate_max=1e9
)
D = 0.03  # handle deflection [m]

# Operator action, p_D, expected (v_H along the camera heading, v_z sign, yaw-rate sign).
SIGN_TABLE = [
    ("push away", (D, 0.0, 0.0), +1, 0, 0),
    ("pull toward", (-D, 0.0, 0.0), -1, 0, 0),
    ("lift up", (0.0, 0.0, D), 0, -1, 0),  # NED: v_z < 0 is climbing
    ("press down", (0.0, 0.0, -D), 0, +1, 0),
    ("move right", (0.0, -D, 0.0), 0, 0, +1),  # ψ̇ > 0: clockwise seen from above
    ("move left", (0.0, D, 0.0), 0, 0, -1),
]


@pytest.mark.parametrize(("action", "p_D", "forward", "vz", "yaw"), SIGN_TABLE)
def test_sign_table(action: str, p_D: tuple, forward: int, vz: int, yaw: int) -> None:
    v_H, yaw_rate = command_from_device(np.array(p_D), ALPHA, NO_SHAPING)
    heading = np.array([math.cos(ALPHA), math.sin(ALPHA), 0.0])
    along = v_H @ heading
    across = np.linalg.norm(v_H[:2] - along * heading[:2])
    assert across < 1e-15, action
    assert np.sign(round(along, 12)) == forward, action
    assert np.sign(round(v_H[2], 12)) == vz, action
    assert np.sign(round(yaw_rate, 12)) == yaw, action
    # Magnitudes are the paper's: k_v·|p| and k_ψ·|p|.
    assert abs(along) + abs(v_H[2]) == pytest.approx(NO_SHAPING.k_v * D * (abs(forward) + abs(vz)))
    assert abs(yaw_rate) == pytest.approx(NO_SHAPING.k_psi * D * abs(yaw))


# The same actions as the SDK reports them (+x toward the operator, +y right, +z up).
SDK_ROWS = [
    ("push away", (-D, 0.0, 0.0), (D, 0.0, 0.0)),
    ("pull toward", (D, 0.0, 0.0), (-D, 0.0, 0.0)),
    ("lift up", (0.0, 0.0, D), (0.0, 0.0, D)),
    ("move right", (0.0, D, 0.0), (0.0, -D, 0.0)),
    ("move left", (0.0, -D, 0.0), (0.0, D, 0.0)),
]


@pytest.mark.parametrize(("action", "p_S", "p_D"), SDK_ROWS)
def test_sdk_frame_conversion(action: str, p_S: tuple, p_D: tuple) -> None:
    """The drivers' SDK → D conversion (haptics.frames) gives the D rows of the sign table."""
    np.testing.assert_allclose(position_sdk_to_D(*p_S), p_D, atol=1e-15, err_msg=action)
    np.testing.assert_allclose(vector_D_to_sdk(*p_D), p_S, atol=1e-15, err_msg=action)


def test_heading_follows_the_camera_mount() -> None:
    """With the paper's mount (45° right, 30° down) a push away flies along the optical
    axis projected on the horizontal plane: 45° right of the nose, i.e. +x and +y of H."""
    R_CQ = camera_R_CQ(math.radians(45.0), math.radians(30.0))
    alpha = camera_heading(R_CQ)
    v_H, _ = command_from_device(np.array([D, 0.0, 0.0]), alpha, NO_SHAPING)
    axis = R_CQ @ [0.0, 0.0, 1.0]
    horizontal = axis[:2] / np.linalg.norm(axis[:2])
    np.testing.assert_allclose(v_H[:2] / np.linalg.norm(v_H[:2]), horizontal, atol=1e-12)
    assert v_H[0] > 0.0 and v_H[1] > 0.0


def test_equations_6_to_10_literally() -> None:
    rng = np.random.default_rng(41)
    p = rng.uniform(-0.07, 0.07, size=(100, 3))
    alpha = 0.7
    v_H, yaw_rate = command_from_device(p, alpha, NO_SHAPING)
    k_v, k_psi = NO_SHAPING.k_v, NO_SHAPING.k_psi
    np.testing.assert_allclose(v_H[:, 0], k_v * p[:, 0] * math.cos(alpha), atol=1e-15)
    np.testing.assert_allclose(v_H[:, 1], k_v * p[:, 0] * math.sin(alpha), atol=1e-15)
    np.testing.assert_allclose(v_H[:, 2], -k_v * p[:, 2], atol=1e-15)
    np.testing.assert_allclose(yaw_rate, -k_psi * p[:, 1], atol=1e-15)


def test_defaults_give_intuitive_full_deflection() -> None:
    params = MappingParams()
    full = OMEGA6_CAPABILITIES.workspace_radius_m
    v_H, _ = command_from_device(np.array([full, 0.0, 0.0]), 0.0, params)
    assert 0.5 <= v_H[0] <= 1.0
    _, yaw_rate = command_from_device(np.array([0.0, -full, 0.0]), 0.0, params)
    assert math.radians(45.0) <= yaw_rate <= math.radians(60.0)
    v_H, _ = command_from_device(np.array([0.0, 0.0, full]), 0.0, params)
    assert -params.v_vertical_max <= v_H[2] < -0.3


def test_deadband_is_continuous_and_zero_inside() -> None:
    params = MappingParams(deadband_m=0.005)
    x = np.linspace(-0.02, 0.02, 4001)
    p = np.zeros((x.size, 3))
    p[:, 0] = x
    v_H, _ = command_from_device(p, 0.0, params)
    inside = np.abs(x) <= 0.005
    assert np.all(v_H[inside] == 0.0)
    np.testing.assert_allclose(
        v_H[~inside, 0], params.k_v * np.sign(x[~inside]) * (np.abs(x[~inside]) - 0.005)
    )
    assert np.max(np.abs(np.diff(v_H[:, 0]))) <= params.k_v * (x[1] - x[0]) + 1e-12


def test_saturation() -> None:
    params = MappingParams(k_v=20.0, k_psi=40.0, deadband_m=0.0)
    v_H, yaw_rate = command_from_device(np.array([0.07, -0.07, 0.07]), 0.3, params)
    assert np.linalg.norm(v_H[:2]) == pytest.approx(params.v_forward_max)
    assert v_H[2] == pytest.approx(-params.v_vertical_max)
    assert yaw_rate == pytest.approx(params.yaw_rate_max)


def test_inverse_map_round_trips() -> None:
    rng = np.random.default_rng(42)
    params = MappingParams()
    alpha = 0.8
    p = rng.uniform(-0.05, 0.05, size=(500, 3))
    p[np.abs(p) < params.deadband_m] = 0.0
    v_H, yaw_rate = command_from_device(p, alpha, params)
    np.testing.assert_allclose(device_from_command(v_H, yaw_rate, alpha, params), p, atol=1e-15)
    # M∘M⁺ is the identity on commands M can produce, and a least-squares projection otherwise.
    v_any = rng.uniform(-0.4, 0.4, size=(500, 3))
    r_any = rng.uniform(-0.8, 0.8, size=500)
    v_back, r_back = command_from_device(
        device_from_command(v_any, r_any, alpha, params), alpha, params
    )
    heading = np.array([math.cos(alpha), math.sin(alpha)])
    np.testing.assert_allclose(v_back[:, :2], np.outer(v_any[:, :2] @ heading, heading), atol=1e-14)
    np.testing.assert_allclose(v_back[:, 2], v_any[:, 2], atol=1e-14)
    np.testing.assert_allclose(r_back, r_any, atol=1e-14)


@settings(max_examples=300, deadline=None)
@given(
    p=st.tuples(*[st.floats(-0.2, 0.2, allow_nan=False)] * 3),
    alpha=st.floats(-math.pi, math.pi),
)
def test_m_of_m_plus_of_m_is_m(p: tuple[float, float, float], alpha: float) -> None:
    """M∘M⁺∘M = M everywhere, including the deadband and saturated regions."""
    params = MappingParams()
    v, r = command_from_device(np.array(p), alpha, params)
    v2, r2 = command_from_device(device_from_command(v, r, alpha, params), alpha, params)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    assert r2 == pytest.approx(r, abs=1e-12)


def test_inverse_of_saturated_command_is_onset_of_saturation() -> None:
    params = MappingParams()
    p = device_from_command(np.array([5.0, 0.0, -5.0]), -5.0, 0.0, params)
    assert p[0] == pytest.approx(params.v_forward_max / params.k_v + params.deadband_m)
    assert p[2] == pytest.approx(params.v_vertical_max / params.k_v + params.deadband_m)
    assert p[1] == pytest.approx(params.yaw_rate_max / params.k_psi + params.deadband_m)


def test_command_message() -> None:
    msg = command_message(2.5, np.array([0.03, -0.02, 0.01]), 0.0, MappingParams())
    assert isinstance(msg, Command)
    assert msg.t == 2.5
    assert msg.v_des[0] == pytest.approx(0.25)
    assert msg.v_des[2] == pytest.approx(-0.05)
    assert msg.yaw_rate == pytest.approx(0.18)


def test_bad_params_are_station_errors() -> None:
    with pytest.raises(MappingError, match="k_v"):
        MappingParams(k_v=0.0)
    with pytest.raises(StationError, match="deadband"):
        MappingParams(deadband_m=-0.001)
