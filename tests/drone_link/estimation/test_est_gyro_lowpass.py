"""Gyro low-pass: the lab recursion, the analytic step response and the cutoff."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from drone_link.estimation.gyro_lowpass import (
    LAB_IMU_RATE_HZ,
    GyroLowPass,
    GyroLowPassParams,
)


def test_default_is_the_lab_recursion() -> None:
    """ω̂ ← 0.8 ω̂ + 0.2 ω per sample at 1080 Hz."""
    rng = np.random.default_rng(21)
    omega = rng.normal(size=(3000, 3))
    f = GyroLowPass()
    ref = omega[0].copy()
    f.update(1.0 / LAB_IMU_RATE_HZ, tuple(omega[0]))
    worst = 0.0
    for w in omega[1:]:
        ref = 0.8 * ref + 0.2 * w
        out = f.update(1.0 / LAB_IMU_RATE_HZ, tuple(w))
        worst = max(worst, float(np.max(np.abs(np.array(out) - ref))))
    assert worst < 1e-12


def test_lab_cutoff_value() -> None:
    params = GyroLowPassParams()
    assert params.cutoff_hz == pytest.approx(38.3556, abs=1e-4)
    assert params.time_constant_s == pytest.approx(1.0 / LAB_IMU_RATE_HZ / -math.log(0.8))
    same = GyroLowPassParams.from_sample_weight(0.2, LAB_IMU_RATE_HZ)
    assert same.cutoff_hz == pytest.approx(params.cutoff_hz, rel=1e-15)


def test_step_response_with_variable_dt_is_exact() -> None:
    """For a held step the exact discretisation gives 1 − exp(−t/τ) whatever the steps."""
    rng = np.random.default_rng(22)
    params = GyroLowPassParams(cutoff_hz=5.0)
    f = GyroLowPass(params)
    f.update(0.0, (0.0, 0.0, 0.0))
    t = 0.0
    for dt in rng.uniform(1e-4, 5e-3, size=500):
        t += dt
        out = f.update(float(dt), (1.0, -2.0, 0.5))
        expected = 1.0 - math.exp(-t / params.time_constant_s)
        np.testing.assert_allclose(out, np.array([1.0, -2.0, 0.5]) * expected, atol=1e-12)


def test_gain_at_cutoff_matches_first_order() -> None:
    """The discrete filter at 1080 Hz against a continuous first-order section: |H(f_c)|."""
    params = GyroLowPassParams()
    a = -math.expm1(-2.0 * math.pi * params.cutoff_hz / LAB_IMU_RATE_HZ)
    _, h = signal.freqz([a], [1.0, a - 1.0], worN=[params.cutoff_hz], fs=LAB_IMU_RATE_HZ)
    assert abs(h[0]) == pytest.approx(1.0 / math.sqrt(2.0), rel=0.03)
    f = GyroLowPass(params)
    t = np.arange(4000) / LAB_IMU_RATE_HZ
    x = np.sin(2.0 * math.pi * params.cutoff_hz * t)
    y = np.array([f.update(1.0 / LAB_IMU_RATE_HZ, (xi, 0.0, 0.0))[0] for xi in x])
    steady = y[2000:]
    assert np.max(np.abs(steady)) == pytest.approx(abs(h[0]), rel=0.01)


def test_reset_and_validation() -> None:
    f = GyroLowPass()
    f.update(0.001, (1.0, 1.0, 1.0))
    f.update(0.001, (0.0, 0.0, 0.0))
    f.reset()
    assert f.update(0.001, (3.0, 2.0, 1.0)) == (3.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="cutoff_hz"):
        GyroLowPassParams(cutoff_hz=0.0)
    with pytest.raises(ValueError, match="weight"):
        GyroLowPassParams.from_sample_weight(1.0, 1000.0)
