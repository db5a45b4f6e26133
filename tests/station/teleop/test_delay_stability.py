"""The linear analysis of the plain cue under delay, against a time-domain simulation of the
same loop (an independent integrator with a delay line), and the response fit against a
response integrated step by step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from haptics.mock import MockParams
from station.teleop.delay_stability import (
    HeldHandle,
    VelocityResponse,
    delay_margin_s,
    fit_velocity_response,
    loop_gain,
)
from station.teleop.force_cue import ForceCueParams

HANDLE = HeldHandle.of(MockParams(), ForceCueParams())


def _growth(
    k_e: float, rtt_s: float, response: VelocityResponse | None, t_s: float, dt: float = 1e-4
) -> float:
    """max |p| over the last quarter of ``t_s`` / over the third quarter (past the start's
    transient), for the held handle released from 10 mm with the mismatch term
    −K_e p + K_e (G p)(t − T), semi-implicit Euler at ``dt`` [s]."""
    n, lag = int(t_s / dt), round(rtt_s / dt)
    m, b, k = HANDLE.mass_kg, HANDLE.damping_Ns_per_m, HANDLE.stiffness_N_per_m
    p, v, y, dy = 0.01, 0.0, 0.0, 0.0
    ys = np.zeros(n)
    ps = np.zeros(n)
    for i in range(n):
        if response is None:
            y = p
        else:
            w, z = response.omega_rad_s, response.damping_ratio
            dy += dt * (w * w * (p - y) - 2.0 * z * w * dy)
            y += dt * dy
        ys[i] = y
        late = ys[i - lag] if i >= lag else 0.0
        f = -k_e * p + k_e * late
        v += dt * (f - b * v - k * p) / m
        p += dt * v
        ps[i] = p
    quarter = n // 4
    return float(np.abs(ps[-quarter:]).max() / np.abs(ps[-2 * quarter : -quarter]).max())


def test_the_held_handle_adds_the_hand_the_mechanism_and_the_local_terms() -> None:
    assert HeldHandle(0.2, 2.0 + 5.0 + 5.0, 200.0 + 20.0) == HANDLE


@pytest.mark.parametrize(
    ("k_e", "response", "t_s", "dt"),
    [
        (1000.0, None, 4.0, 1e-4),  # the delayed spring: crosses at ≈ 13 Hz, grows fast
        (5000.0, VelocityResponse(7.5, 0.54), 120.0, 1e-3),  # ≈ 1 Hz, grows in ≈ 25 s
    ],
)
def test_the_loop_is_stable_below_the_margin_and_grows_above_it(k_e, response, t_s, dt) -> None:
    margin = delay_margin_s(k_e, HANDLE, response)
    assert 0.0 < margin < 1.0
    assert _growth(k_e, 0.8 * margin, response, t_s, dt) < 0.9
    assert _growth(k_e, 1.25 * margin, response, t_s, dt) > 1.1


def test_below_the_small_gain_bound_no_delay_destabilises() -> None:
    """The delayed-spring case with K_e = 500 N/m: |L| < 1 everywhere, so no margin, and the
    simulated loop settles at short and long delays alike."""
    w = np.logspace(-2, 4, 20001)
    assert np.abs(loop_gain(w, 500.0, HANDLE, None)).max() < 1.0
    assert delay_margin_s(500.0, HANDLE, None) == math.inf
    for rtt in (0.02, 0.3):
        assert _growth(500.0, rtt, None, 3.0) < 0.9


def test_the_response_fit_recovers_omega_and_zeta() -> None:
    """A ramp and a step through ω = 6 rad/s, ζ = 0.5, integrated at 0.1 ms, with noise."""
    rng = np.random.default_rng(1)
    dt = 1e-4
    t_fine = np.arange(0.0, 8.0, dt)
    u = np.clip((t_fine - 0.5) / 0.3, 0.0, 1.0) * 0.1 + np.where(t_fine > 4.0, 0.05, 0.0)
    y, dy = np.zeros_like(t_fine), 0.0
    for i in range(1, t_fine.size):
        dy += dt * (36.0 * (u[i - 1] - y[i - 1]) - 2.0 * 0.5 * 6.0 * dy)
        y[i] = y[i - 1] + dt * dy
    t = t_fine[::100]
    fit = fit_velocity_response(t, u[::100], y[::100] + rng.normal(0.0, 2e-3, t.size))
    assert fit.omega_rad_s == pytest.approx(6.0, rel=0.05)
    assert fit.damping_ratio == pytest.approx(0.5, rel=0.08)


def test_a_response_without_bandwidth_is_refused() -> None:
    with pytest.raises(ValueError, match="omega_rad_s"):
        VelocityResponse(0.0, 0.5)
