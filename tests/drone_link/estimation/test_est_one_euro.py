"""1€ filter against the PyPI reference ``OneEuroFilter`` 0.2.1 and the original algorithm."""

from __future__ import annotations

import math

import numpy as np
import pytest
from OneEuroFilter import OneEuroFilter as ReferenceFilter

from drone_link.estimation.one_euro import (
    LAB_ONE_EURO,
    DerivativeSource,
    OneEuroFilter,
    OneEuroParams,
    smoothing_factor,
)

PARAM_SETS = [
    OneEuroParams(freq_hz=30.0, min_cutoff_hz=1.0, beta=0.0, d_cutoff_hz=1.0),
    OneEuroParams(freq_hz=33.0, min_cutoff_hz=0.5, beta=1.0, d_cutoff_hz=1.0),
    OneEuroParams(freq_hz=120.0, min_cutoff_hz=0.1, beta=7.0, d_cutoff_hz=2.5),
]


def noisy_signal(rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.arange(n) / 30.0
    return np.sin(2.0 * t) + 0.3 * np.sin(7.0 * t) + 0.05 * rng.normal(size=n)


def timestamps(rng: np.random.Generator, n: int, variable: bool) -> np.ndarray:
    """Start at t = 1 s: the reference takes t = 0 as "no timestamp"."""
    if not variable:
        return 1.0 + np.arange(n) / 30.0
    return 1.0 + np.cumsum(rng.uniform(0.005, 0.08, size=n))


def reference_run(params: OneEuroParams, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    ref = ReferenceFilter(params.freq_hz, params.min_cutoff_hz, params.beta, params.d_cutoff_hz)
    return np.array([ref(float(xi), float(ti)) for ti, xi in zip(t, x, strict=True)])


def raw_derivative_run(params: OneEuroParams, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Independent transcription of the original 1€ code (derivative from the raw value)."""
    freq, x_prev, x_hat, dx_hat, t_prev = params.freq_hz, None, 0.0, 0.0, None
    out = []
    for ti, xi in zip(t, x, strict=True):
        if t_prev is not None and ti > t_prev:
            freq = 1.0 / (ti - t_prev)
        t_prev = ti
        if x_prev is None:
            x_hat, dx_hat = xi, 0.0
        else:
            te = 1.0 / freq
            a_d = 1.0 / (1.0 + (1.0 / (2 * math.pi * params.d_cutoff_hz)) / te)
            dx_hat = a_d * (xi - x_prev) * freq + (1.0 - a_d) * dx_hat
            cutoff = params.min_cutoff_hz + params.beta * abs(dx_hat)
            a = 1.0 / (1.0 + (1.0 / (2 * math.pi * cutoff)) / te)
            x_hat = a * xi + (1.0 - a) * x_hat
        x_prev = xi
        out.append(x_hat)
    return np.array(out)


@pytest.mark.parametrize("variable", [False, True], ids=["fixed-step", "variable-step"])
@pytest.mark.parametrize("params", PARAM_SETS)
def test_scalar_matches_reference(params: OneEuroParams, variable: bool) -> None:
    rng = np.random.default_rng(7)
    t = timestamps(rng, 400, variable)
    x = noisy_signal(rng, 400)
    f = OneEuroFilter(params)
    ours = np.array([f.update(float(ti), float(xi)) for ti, xi in zip(t, x, strict=True)])
    ref = reference_run(params, t, x)
    print(f"1€ scalar vs PyPI, variable={variable}: max |Δ| = {np.max(np.abs(ours - ref)):.1e}")
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
    assert isinstance(f.update(t[-1] + 0.03, 0.0), float)


@pytest.mark.parametrize("variable", [False, True], ids=["fixed-step", "variable-step"])
def test_vector_is_one_reference_per_component(variable: bool) -> None:
    rng = np.random.default_rng(8)
    params = PARAM_SETS[1]
    t = timestamps(rng, 300, variable)
    X = np.stack([noisy_signal(rng, 300) * s for s in (1.0, -3.0, 0.2)], axis=1)
    f = OneEuroFilter(params)
    ours = np.array([f.update(float(ti), xi) for ti, xi in zip(t, X, strict=True)])
    for k in range(3):
        np.testing.assert_allclose(ours[:, k], reference_run(params, t, X[:, k]), atol=1e-9)


@pytest.mark.parametrize("variable", [False, True], ids=["fixed-step", "variable-step"])
def test_raw_derivative_variant(variable: bool) -> None:
    rng = np.random.default_rng(9)
    t = timestamps(rng, 400, variable)
    x = noisy_signal(rng, 400)
    f = OneEuroFilter(LAB_ONE_EURO)
    ours = np.array([f.update(float(ti), float(xi)) for ti, xi in zip(t, x, strict=True)])
    np.testing.assert_allclose(ours, raw_derivative_run(LAB_ONE_EURO, t, x), atol=1e-12)
    filtered = OneEuroParams(33.0, 0.5, 1.0, 1.0, DerivativeSource.FILTERED)
    other = reference_run(filtered, t, x)
    assert np.max(np.abs(ours - other)) > 1e-3  # the two variants really differ


def test_time_shift_invariant_unlike_reference_at_t0() -> None:
    """Ours depends on time differences only; the reference takes t = 0 as "no timestamp"
    and so keeps its nominal rate for the second sample of a sequence starting at 0."""
    rng = np.random.default_rng(10)
    x = noisy_signal(rng, 50)
    t = np.cumsum(rng.uniform(0.01, 0.08, size=50))
    t -= t[0]
    params = PARAM_SETS[1]
    from_zero = OneEuroFilter(params)
    shifted = OneEuroFilter(params)
    ours0 = np.array([from_zero.update(ti, xi) for ti, xi in zip(t, x, strict=True)])
    ours1 = np.array([shifted.update(ti + 5.0, xi) for ti, xi in zip(t, x, strict=True)])
    np.testing.assert_allclose(ours0, ours1, atol=1e-12)
    np.testing.assert_allclose(ours1, reference_run(params, t + 5.0, x), atol=1e-9)
    assert np.max(np.abs(ours0 - reference_run(params, t, x))) > 1e-6


def test_first_sample_unchanged_and_repeated_timestamp_keeps_rate() -> None:
    f = OneEuroFilter(OneEuroParams(freq_hz=50.0, min_cutoff_hz=1.0))
    assert f.update(0.0, 3.5) == 3.5  # t = 0 is an ordinary time here
    assert f.rate_hz == 50.0
    f.update(0.1, 3.5)
    assert f.rate_hz == pytest.approx(10.0)
    f.update(0.1, 3.6)  # same timestamp: the rate is kept, as in the reference
    assert f.rate_hz == pytest.approx(10.0)


def test_constant_input_and_step_response() -> None:
    """beta = 0 is an exponential smoother with weight a(f_min): the step response after n
    samples is 1 − (1 − a)^n."""
    params = OneEuroParams(freq_hz=100.0, min_cutoff_hz=2.0, beta=0.0)
    f = OneEuroFilter(params)
    f.update(0.0, 0.0)
    a = smoothing_factor(100.0, 2.0)
    for n in range(1, 50):
        y = f.update(n / 100.0, 1.0)
        assert y == pytest.approx(1.0 - (1.0 - a) ** n, abs=1e-12)


def test_beta_reduces_lag_on_a_ramp() -> None:
    t = np.arange(200) / 30.0
    lags = []
    for beta in (0.0, 1.0, 10.0):
        f = OneEuroFilter(OneEuroParams(freq_hz=30.0, min_cutoff_hz=0.5, beta=beta))
        out = [f.update(ti, ti) for ti in t]
        lags.append(t[-1] - out[-1])
    assert lags[0] > lags[1] > lags[2] > 0.0


def test_reset_is_a_fresh_filter() -> None:
    rng = np.random.default_rng(3)
    x = noisy_signal(rng, 100)
    t = 1.0 + np.arange(100) / 30.0
    f = OneEuroFilter(PARAM_SETS[1])
    for ti, xi in zip(t, x, strict=True):
        f.update(ti, xi)
    f.reset()
    fresh = OneEuroFilter(PARAM_SETS[1])
    for ti, xi in zip(t, x[::-1], strict=True):
        assert f.update(ti, xi) == fresh.update(ti, xi)


def test_invalid_params_rejected() -> None:
    with pytest.raises(ValueError, match="min_cutoff_hz"):
        OneEuroParams(min_cutoff_hz=0.0)
    with pytest.raises(ValueError, match="beta"):
        OneEuroParams(beta=-1.0)
    with pytest.raises(ValueError, match="freq_hz"):
        OneEuroParams(freq_hz=float("nan"))
