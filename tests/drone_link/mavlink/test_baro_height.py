"""The bridge's barometric height above the floor (``BaroHeight``)."""

from __future__ import annotations

import pytest

from drone_link.mavlink.baro_height import FLOOR_GAIN, BaroHeight


def test_the_floor_follows_the_pressure_altitude_on_the_ground_and_holds_in_the_air() -> None:
    baro = BaroHeight()
    baro.pressure_alt_m = 120.0
    baro.on_ground()
    assert baro.height_m() == 0.0
    baro.pressure_alt_m = 121.0  # the room's pressure drifts by 1 m of altitude
    for _ in range(50):
        baro.on_ground()
    # a first-order filter: the floor closes (1 − g)^n of the gap's remainder
    assert baro.height_m() == pytest.approx((1.0 - FLOOR_GAIN) ** 50)
    floor = 121.0 - baro.height_m()
    baro.pressure_alt_m = 122.5  # flying: the floor stays
    assert baro.height_m() == pytest.approx(122.5 - floor)


def test_without_a_step_on_the_ground_the_first_altitude_is_the_floor() -> None:
    baro = BaroHeight()
    baro.pressure_alt_m = 80.0
    assert baro.height_m() == 0.0
    baro.pressure_alt_m = 81.0
    assert baro.height_m() == 1.0
