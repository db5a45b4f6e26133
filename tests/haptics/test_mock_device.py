"""The virtual handle against analytic solutions of its mass–spring–damper model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from haptics.device import DeviceKind
from haptics.errors import DeviceStateError
from haptics.force_shaping import ForceLimits
from haptics.mock import MockDevice, MockParams

NO_RAMP = ForceLimits(max_force_N=12.0, ramp_time_s=0.0)


def _mock(**kwargs: float) -> MockDevice:
    dev = MockDevice(MockParams(limits=NO_RAMP, **kwargs))
    dev.open()
    return dev


def test_free_handle_under_constant_force_follows_newton() -> None:
    m, F, T = 0.2, 1.5, 0.1
    dev = _mock(mass_kg=m, damping_Ns_per_m=0.0)
    dev.set_hand_target(None)
    dev.read(0.0)
    dev.enable_force(True, 0.0)
    dev.set_force((0.0, F, 0.0), 0.0)
    state = dev.read(T)
    assert state.velocity[1] == pytest.approx(F * T / m, rel=1e-12)
    assert state.position[1] == pytest.approx(F * T**2 / (2 * m), rel=5e-3)
    assert state.position[0] == 0.0 and state.position[2] == 0.0


def _oscillator_error(max_step_s: float) -> float:
    """Largest |x − x_ref| over 1 s of a released spring (k 200 N/m, m 0.2 kg, b 2 N·s/m)."""
    m, k, b, x0 = 0.2, 200.0, 2.0, 0.02
    dev = _mock(
        mass_kg=m,
        damping_Ns_per_m=b,
        hand_stiffness_N_per_m=k,
        hand_damping_Ns_per_m=0.0,
        max_step_s=max_step_s,
    )
    dev.reset(p_D=(x0, 0.0, 0.0))
    dev.set_hand_target((0.0, 0.0, 0.0))
    omega_n = math.sqrt(k / m)
    zeta = b / (2.0 * math.sqrt(k * m))
    omega_d = omega_n * math.sqrt(1.0 - zeta**2)
    errors = []
    for t in np.arange(0.0, 1.0, 1e-3):
        x = dev.read(float(t)).position[0]
        ref = math.exp(-zeta * omega_n * t) * (
            x0 * math.cos(omega_d * t) + zeta * omega_n * x0 / omega_d * math.sin(omega_d * t)
        )
        errors.append(abs(x - ref))
    return max(errors)


def test_released_spring_matches_the_damped_oscillator() -> None:
    # Semi-implicit Euler is first order: error ≈ ω h / 2 · x0 (0.8 % at h = 0.5 ms).
    coarse, fine = _oscillator_error(5e-4), _oscillator_error(2.5e-4)
    assert coarse < 1e-2 * 0.02
    assert fine / coarse == pytest.approx(0.5, abs=0.05)


def test_rendered_force_pushes_the_handle_back_against_the_hand() -> None:
    k = 200.0
    dev = _mock(hand_stiffness_N_per_m=k)
    dev.set_hand_target((0.0, 0.0, 0.0))
    dev.read(0.0)
    dev.enable_force(True, 0.0)
    for t in np.arange(1e-3, 2.0, 1e-3):
        dev.read(float(t))
        dev.set_force((-3.0, 0.0, 0.0), float(t))
    assert dev.position_D[0] == pytest.approx(-3.0 / k, rel=1e-4)


def test_workspace_wall_equilibrium() -> None:
    k_h, k_w, R, x_hand = 200.0, 3000.0, 0.075, 0.2
    dev = _mock(hand_stiffness_N_per_m=k_h, wall_stiffness_N_per_m=k_w, workspace_radius_m=R)
    dev.set_hand_target((0.0, 0.0, x_hand))
    dev.read(0.0)
    state = dev.read(3.0)
    assert state.position[2] == pytest.approx((k_h * x_hand + k_w * R) / (k_h + k_w), rel=1e-6)


def test_undamped_oscillation_keeps_its_amplitude() -> None:
    dev = _mock(damping_Ns_per_m=0.0, hand_damping_Ns_per_m=0.0, hand_stiffness_N_per_m=200.0)
    dev.reset(p_D=(0.01, 0.0, 0.0))
    dev.set_hand_target((0.0, 0.0, 0.0))
    dev.read(0.0)
    peaks = [abs(dev.read(float(t)).position[0]) for t in np.arange(9.0, 10.0, 2e-4)]
    assert max(peaks) == pytest.approx(0.01, rel=1e-2)


def test_integration_does_not_depend_on_how_the_caller_slices_time() -> None:
    a, b = _mock(), _mock()
    for dev in (a, b):
        dev.set_hand_target((0.01, -0.02, 0.005))
        dev.read(0.0)
    for t in np.arange(1e-3, 0.5 + 1e-9, 1e-3):
        a.read(float(t))
    b.read(0.5)
    np.testing.assert_allclose(a.position_D, b.position_D, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.velocity_D, b.velocity_D, rtol=0, atol=1e-10)


def test_inputs_identity_and_state_errors() -> None:
    dev = MockDevice()
    with pytest.raises(DeviceStateError):
        dev.read(0.0)
    dev.open()
    dev.set_buttons(0b10)
    assert dev.read(0.0).buttons == 0b10
    assert dev.identity.kind is DeviceKind.MOCK and dev.identity.sdk_version is None
    assert dev.capabilities.max_force_N == 12.0
    assert dev.capabilities.workspace_radius_m == 0.075
    dev.read(0.5)
    dev.read(0.2)  # a late caller: no integration backwards
    assert dev.time == 0.5
    with pytest.raises(ValueError):
        dev.set_hand_stiffness(-1.0, 0.0)
    with pytest.raises(ValueError):
        MockParams(mass_kg=0.0)


def test_disabling_forces_stops_rendering() -> None:
    dev = _mock(damping_Ns_per_m=0.0)
    dev.read(0.0)
    dev.enable_force(True, 0.0)
    dev.set_force((1.0, 0.0, 0.0), 0.0)
    dev.enable_force(False, 0.0)
    state = dev.read(0.1)
    assert state.position == (0.0, 0.0, 0.0) and state.force == (0.0, 0.0, 0.0)


def test_the_unchecked_read_is_the_checked_one_as_a_tuple() -> None:
    """The servo loop's fast path reads what :meth:`read` reports (two identical handles,
    one read each way, the same hand and force)."""
    checked, fast = MockDevice(), MockDevice()
    for dev in (checked, fast):
        dev.open()
        dev.enable_force(True, 0.0)
        dev.set_hand_target((0.02, -0.01, 0.005))
        dev.set_buttons(0b101)
    for k in range(1, 50):
        t = 1e-3 * k
        state = checked.read(t)
        p_D, v_D, buttons = fast.read_unchecked(t)
        assert (p_D, v_D, buttons) == (state.position, state.velocity, state.buttons)
        assert isinstance(p_D, tuple) and isinstance(v_D, tuple)
        for dev in (checked, fast):
            dev.set_force((-20.0 * p_D[0], 0.0, 1.0), t)
    assert p_D[0] > 0.005  # the hand moved the handle
