"""Software force limit and ramp-in."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from haptics.force_shaping import ForceLimits, ForceShaper, ramp_gain, saturate

finite = st.floats(-1e6, 1e6, allow_nan=False)


def test_saturate_keeps_direction_and_caps_the_norm() -> None:
    assert saturate((3.0, 4.0, 0.0), 12.0) == (3.0, 4.0, 0.0)
    f = saturate((30.0, 40.0, 0.0), 12.0)
    assert math.hypot(*f) == pytest.approx(12.0)
    assert f[0] / f[1] == pytest.approx(0.75)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_requests_send_zero(bad: float) -> None:
    assert saturate((1.0, bad, 0.0), 12.0) == (0.0, 0.0, 0.0)


def test_ramp_is_linear_from_enable_to_ramp_time() -> None:
    assert ramp_gain(10.0, 10.0, 0.5) == 0.0
    assert ramp_gain(10.25, 10.0, 0.5) == pytest.approx(0.5)
    assert ramp_gain(11.0, 10.0, 0.5) == 1.0
    assert ramp_gain(9.0, 10.0, 0.5) == 0.0
    assert ramp_gain(10.0, 10.0, 0.0) == 1.0


def test_shaper_zero_when_disabled_and_ramps_after_enable() -> None:
    shaper = ForceShaper(ForceLimits(max_force_N=12.0, ramp_time_s=0.5))
    assert shaper.shape((5.0, 0.0, 0.0), 0.0) == (0.0, 0.0, 0.0)
    shaper.enable(1.0)
    shaper.enable(1.2)  # already enabled: the ramp keeps its start
    assert shaper.shape((4.0, 0.0, 0.0), 1.25)[0] == pytest.approx(2.0)
    assert shaper.shape((40.0, 0.0, 0.0), 2.0)[0] == pytest.approx(12.0)
    shaper.disable()
    assert shaper.shape((4.0, 0.0, 0.0), 3.0) == (0.0, 0.0, 0.0)


@given(st.tuples(finite, finite, finite), st.floats(0.0, 10.0), st.floats(0.1, 50.0))
def test_sent_force_never_exceeds_the_limit(f: tuple[float, float, float], t: float, fmax: float):
    shaper = ForceShaper(ForceLimits(max_force_N=fmax, ramp_time_s=0.3))
    shaper.enable(0.0)
    assert math.sqrt(sum(c * c for c in shaper.shape(f, t))) <= fmax * (1 + 1e-12)


@pytest.mark.parametrize(
    "kwargs", [{"max_force_N": 0.0}, {"ramp_time_s": -1.0}, {"max_force_N": math.nan}]
)
def test_limits_reject_bad_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        ForceLimits(**kwargs)
