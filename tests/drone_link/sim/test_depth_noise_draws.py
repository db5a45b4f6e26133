"""The depth-noise draws of the simulated camera against the model they sample: normal noise
drawn only where a reading can fall in the valid range, dropouts drawn as geometric gaps.
References: the normal and binomial distributions (scipy.stats) and the model evaluated with
one draw per pixel in plain numpy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from drone_link.sim.camera import (
    DepthNoise,
    Quantisation,
    dropout_pixels,
    measure_depth_mm,
)


def every_pixel_in_numpy(depth_m, noise, rng):
    """The noise model with one normal and one uniform draw for every pixel, in numpy."""
    z = depth_m.astype(np.float64)
    noisy = z + noise.sigma_m(z) * rng.standard_normal(z.shape)
    if noise.quantisation is Quantisation.DISPARITY:
        fb = noise.disparity_focal_px * noise.baseline_m * noise.disparity_subpixel
        noisy = fb / np.rint(fb / noisy)
    valid = (z > 0) & (noisy >= noise.z_min_m) & (noisy <= noise.z_max_m)
    valid &= rng.random(z.shape) >= noise.dropout
    return np.where(valid, np.rint(noisy * 1000.0), 0).astype(np.uint16)


def test_readings_near_the_range_limits_follow_the_normal_model():
    noise = dataclasses.replace(DepthNoise(), dropout=0.0, quantisation=Quantisation.MILLIMETRE)
    n = 40000
    for z_true, limit, above in ((0.7985, noise.z_min_m, True), (3.49, noise.z_max_m, False)):
        depth = np.full((1, n), z_true, np.float32)
        readings = measure_depth_mm(depth, noise, np.random.default_rng(7))
        sigma = noise.sigma_m(float(np.float32(z_true)))
        p_valid = stats.norm.sf((limit - float(np.float32(z_true))) / sigma)
        p_valid = p_valid if above else 1.0 - p_valid
        count = int((readings > 0).sum())
        spread = 5.0 * np.sqrt(n * p_valid * (1.0 - p_valid))
        assert 0.05 < p_valid < 0.95 and abs(count - n * p_valid) < spread
        # Readings in range keep the model's bias-free noise (truncated at the limit).
        kept = readings[readings > 0].astype(float) / 1000.0
        assert np.all(kept >= limit - 5e-4) if above else np.all(kept <= limit + 5e-4)


def test_far_out_of_range_pixels_read_zero_and_take_no_draw():
    noise = DepthNoise()
    depth = np.array([[0.0, 0.3, 0.6, 5.0, 9.0]], np.float32)
    rng = np.random.default_rng(1)
    assert not measure_depth_mm(depth, noise, rng).any()
    # Only the dropout draws were made: the generator is where dropout_pixels alone leaves it.
    fresh = np.random.default_rng(1)
    dropout_pixels(depth.size, noise.dropout, fresh)
    assert rng.standard_normal() == fresh.standard_normal()


@pytest.mark.parametrize("quantisation", list(Quantisation))
def test_the_readings_have_the_distribution_of_one_draw_per_pixel(quantisation):
    noise = dataclasses.replace(DepthNoise(), quantisation=quantisation)
    depth = np.linspace(0.6, 3.8, 300000, dtype=np.float32).reshape(300, 1000)
    depth[:20] = 0.0  # no surface
    ours = measure_depth_mm(depth, noise, np.random.default_rng(11)).astype(float)
    ref = every_pixel_in_numpy(depth, noise, np.random.default_rng(12)).astype(float)
    assert abs((ours == 0).mean() - (ref == 0).mean()) < 0.004
    assert stats.ks_2samp(ours[ours > 0], ref[ref > 0]).pvalue > 1e-3
    # Errors per depth band: the same mean and spread as the reference's.
    err, err_ref = ours / 1000.0 - depth, ref / 1000.0 - depth
    for lo in (1.0, 2.0, 3.0):
        band = (depth >= lo) & (depth < lo + 0.3)
        a, b = err[band & (ours > 0)], err_ref[band & (ref > 0)]
        assert abs(a.mean() - b.mean()) < 4.0 * np.sqrt(a.var() / a.size + b.var() / b.size)
        assert a.std() == pytest.approx(b.std(), rel=0.03)


def test_dropout_gaps_are_independent_per_pixel_at_the_rate():
    rng = np.random.default_rng(5)
    n, rate = 2_000_000, 0.015
    dropped = dropout_pixels(n, rate, rng)
    assert np.all(np.diff(dropped) > 0) and dropped[0] >= 0 and dropped[-1] < n
    assert abs(dropped.size - n * rate) < 5.0 * np.sqrt(n * rate * (1 - rate))
    # Counts per block of 1000 pixels are binomial(1000, rate).
    counts = np.bincount(dropped // 1000, minlength=n // 1000)
    expected = stats.binom.pmf(np.arange(40), 1000, rate) * counts.size
    observed = np.bincount(counts, minlength=40)[:40]
    keep = expected > 5
    chi2 = (((observed[keep] - expected[keep]) ** 2) / expected[keep]).sum()
    assert stats.chi2.sf(chi2, keep.sum() - 1) > 1e-3
    # A pixel after a dropout drops with the same rate (no memory).
    assert np.mean(np.isin(dropped + 1, dropped)) == pytest.approx(rate, abs=0.004)


def test_dropout_edge_rates():
    rng = np.random.default_rng(0)
    assert dropout_pixels(1000, 0.0, rng).size == 0
    assert np.array_equal(dropout_pixels(7, 1.0, rng), np.arange(7))
    assert dropout_pixels(0, 0.5, rng).size == 0
    many = dropout_pixels(100, 0.9, rng)  # more dropouts than the first batch holds
    assert np.all(np.diff(many) > 0) and many[-1] < 100 and many.size > 70


def test_dropouts_zero_their_pixels_and_leave_every_other_reading_alone():
    # The normal draws come before the dropout draws, so the same seed with and without
    # dropouts gives the same noisy readings; the dropped pixels are those dropout_pixels
    # draws from the generator after the normals.
    depth = np.linspace(0.7, 3.6, 60000, dtype=np.float32).reshape(200, 300)
    depth[:5] = 0.0
    noise = DepthNoise()
    with_dropouts = measure_depth_mm(depth, noise, np.random.default_rng(3)).ravel()
    rng = np.random.default_rng(3)
    without = measure_depth_mm(depth, dataclasses.replace(noise, dropout=0.0), rng).ravel()
    dropped = dropout_pixels(depth.size, noise.dropout, rng)
    assert 0.5 * noise.dropout * depth.size < dropped.size < 2.0 * noise.dropout * depth.size
    assert not with_dropouts[dropped].any() and without[dropped].any()
    kept = np.ones(depth.size, bool)
    kept[dropped] = False
    assert np.array_equal(with_dropouts[kept], without[kept])
