"""The ziggurat normal draws against the standard normal distribution (scipy.stats)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from drone_link.sim import ziggurat
from drone_link.sim.ziggurat import standard_normal


def test_draws_are_standard_normal_in_the_body_and_the_tails():
    x = standard_normal(2_000_000, np.random.default_rng(2026)).astype(float)
    assert x.dtype == np.float64 and np.isfinite(x).all()
    assert stats.kstest(x, "norm").pvalue > 1e-3
    assert abs(x.mean()) < 5.0 / np.sqrt(x.size)
    assert x.var() == pytest.approx(1.0, abs=5.0 * np.sqrt(2.0 / x.size))
    assert abs(stats.skew(x)) < 5.0 * np.sqrt(6.0 / x.size)
    assert abs(stats.kurtosis(x)) < 5.0 * np.sqrt(24.0 / x.size)
    # The tail beyond the base strip (r = 3.654) and the wedges: counts as the normal's.
    for edge in (1.0, 2.0, 3.0, 3.654, 4.5):
        p = 2.0 * stats.norm.sf(edge)
        count = int((np.abs(x) > edge).sum())
        assert abs(count - x.size * p) < 5.0 * np.sqrt(x.size * p) + 2, edge
    # Both signs, every layer: a histogram over fine bins matches (chi-square).
    edges = np.linspace(-4.0, 4.0, 201)
    observed = np.histogram(x, edges)[0]
    expected = x.size * np.diff(stats.norm.cdf(edges))
    assert stats.chi2.sf(((observed - expected) ** 2 / expected).sum(), edges.size - 2) > 1e-3


def test_a_seed_gives_the_same_draws_and_the_generator_moves_on():
    a = standard_normal(1000, np.random.default_rng(3))
    b = standard_normal(1000, np.random.default_rng(3))
    rng = np.random.default_rng(3)
    c = standard_normal(1000, rng)
    d = standard_normal(1000, rng)
    assert a.dtype == np.float32 and np.array_equal(a, b) and np.array_equal(a, c)
    assert not np.array_equal(c, d)
    assert standard_normal(0, rng).size == 0


def test_a_batch_that_runs_out_of_spare_words_reports_it():
    words = ziggurat._words(20000, np.random.default_rng(4))
    out = np.empty(words.size, np.float32)
    args = (ziggurat._K, ziggurat._W, ziggurat._F, out)
    assert not ziggurat._fill(words, np.empty(0, np.uint32), *args)
    assert ziggurat._fill(words, ziggurat._words(2000, np.random.default_rng(5)), *args)
