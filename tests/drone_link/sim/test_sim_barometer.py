"""Barometric height: zeroed at the start, unbiased, noise of the stated σ, on its grid."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.sim.barometer import Barometer, BarometerParams
from drone_link.sim.dynamics import STATE_SIZE, VehicleState
from drone_link.vehicle.description import default_vehicle


def at_height(z_W):
    x = np.zeros(STATE_SIZE)
    x[2] = z_W
    x[6] = 1.0
    return VehicleState.from_vector(x)


def test_reads_height_above_the_start_with_stated_noise():
    start = VehicleState.standing(default_vehicle().airframe)
    params = BarometerParams(drift_std_m_per_sqrt_s=0.0, resolution_m=1e-6)
    baro = Barometer.at_start(start, params)
    rng = np.random.default_rng(2)
    flying = at_height(default_vehicle().airframe.rest_height_m + 1.0)
    h = np.array([baro.sample(0.02, flying, rng) for _ in range(5000)])
    assert h.mean() == pytest.approx(1.0, abs=3 * params.noise_std_m / np.sqrt(5000))
    assert h.std() == pytest.approx(params.noise_std_m, rel=0.05)


def test_readings_are_quantised_and_drift_walks():
    params = BarometerParams(noise_std_m=0.0, drift_std_m_per_sqrt_s=0.1, resolution_m=0.01)
    rng = np.random.default_rng(4)
    finals = []
    for _ in range(400):
        baro = Barometer(0.0, params)
        for _ in range(50):
            h = baro.sample(0.02, at_height(0.5), rng)
        assert h / 0.01 == pytest.approx(round(h / 0.01), abs=1e-9)
        finals.append(baro.drift_m)
    assert np.var(finals) == pytest.approx(0.1**2 * 50 * 0.02, rel=0.2)
