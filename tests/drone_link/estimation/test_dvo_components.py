"""Pyramid, robust weights and geometric term of the dense RGB-D odometry."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import stats

from drone_link.estimation.dvo.geometric import DepthBuffers, depth_gradients, depth_residuals
from drone_link.estimation.dvo.pyramid import build_pyramid, downsample_depth
from drone_link.estimation.dvo.weights import student_t_scale, student_t_weight
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T, se3_exp


def test_depth_downsampling_averages_only_valid_readings():
    depth = np.array([[1.0, 0.0, 2.0, 2.0], [3.0, 0.0, 2.0, 4.0]], np.float32)
    depth = np.vstack([depth, np.zeros((2, 4), np.float32)])
    np.testing.assert_allclose(downsample_depth(depth), [[2.0, 2.5], [0.0, 0.0]])


def test_depth_downsampling_is_the_valid_block_mean_also_for_odd_sizes():
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.5, 4.0, (61, 83)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.3] = 0.0
    blocks = depth[:60, :82].astype(np.float64).reshape(30, 2, 41, 2)
    count = (blocks > 0.0).sum(axis=(1, 3))
    mean = np.divide(blocks.sum(axis=(1, 3)), count, out=np.zeros((30, 41)), where=count > 0)
    out = downsample_depth(depth)
    assert out.shape == (30, 41) and out.dtype == np.float32
    assert (count == 0).any()
    np.testing.assert_allclose(out, mean, rtol=1e-6, atol=0.0)


def test_depth_downsampling_equals_opencvs_area_means_bit_for_bit_on_even_sizes():
    # The reference: INTER_AREA means of the masked depth over those of the valid mask.
    rng = np.random.default_rng(4)
    depth = (np.round(rng.uniform(0.8, 3.5, (240, 320)) * 1000.0) * 0.001).astype(np.float32)
    depth[rng.random(depth.shape) < 0.1] = 0.0
    depth[rng.random(depth.shape) < 0.01] = np.nan
    size = (160, 120)
    valid = depth > 0.0
    area = cv2.INTER_AREA
    mean = cv2.resize(np.where(valid, depth, np.float32(0.0)), size, interpolation=area)
    frac = cv2.resize(valid.astype(np.float32), size, interpolation=area)
    expected = np.zeros_like(mean)
    np.divide(mean, frac, out=expected, where=frac > 0.0)
    np.testing.assert_array_equal(downsample_depth(depth), expected)


def test_scaled_intrinsics_match_the_block_averaged_pyramid():
    K = PinholeIntrinsics(517.3, 516.5, 318.6, 255.3)
    P = np.array([0.31, -0.17, 1.9])
    u0 = K.fx * P[0] / P[2] + K.cx
    for level in range(1, 4):
        Kl = K.scaled(level)
        ul = Kl.fx * P[0] / P[2] + Kl.cx
        # a level-l pixel centre u covers level-0 pixels around (u + 0.5) 2^l - 0.5
        assert (ul + 0.5) * 2**level - 0.5 == pytest.approx(u0)
    grays, _ = build_pyramid(np.zeros((480, 640), np.float32), np.ones((480, 640), np.float32), 4)
    assert [g.shape for g in grays] == [(480, 640), (240, 320), (120, 160), (60, 80)]
    assert (K.scaled(3).width, K.scaled(3).height) == (80, 60)


def test_student_t_weights_are_the_irls_weights_of_the_t_likelihood():
    nu, sigma = 5.0, 0.03
    r = np.linspace(-0.2, 0.2, 41).astype(np.float32)
    # IRLS weight: w(r) r / σ² = -d/dr log p(r)
    h = 1e-7
    r64 = r.astype(float)
    dlogp = (
        stats.t.logpdf(r64 + h, nu, scale=sigma) - stats.t.logpdf(r64 - h, nu, scale=sigma)
    ) / (2 * h)
    nonzero = np.abs(r) > 1e-6
    expected = -dlogp[nonzero] * sigma**2 / r64[nonzero]
    weights = np.array([student_t_weight(float(x) ** 2, sigma**-2, nu) for x in r64])
    np.testing.assert_allclose(weights[nonzero], expected, rtol=1e-5)


def test_student_t_scale_recovers_the_scale_of_t_samples():
    rng = np.random.default_rng(11)
    r = (0.02 * rng.standard_t(5.0, size=200_000)).astype(np.float32)
    padded = np.concatenate([r, np.zeros(5000, np.float32)])  # masked pixels carry r = 0
    sigma = student_t_scale(padded, 5.0, count=r.size, iterations=30)
    assert sigma == pytest.approx(0.02, rel=0.02)


def test_depth_gradients_mask_edges_and_holes():
    depth = np.full((20, 20), 2.0, np.float32)
    depth[:, 10:] = 3.0
    depth[5, 5] = 0.0
    z, zu, zv = np.moveaxis(depth_gradients(depth), -1, 0)
    assert np.isnan(z[5, 5]) and np.isnan(z[5, 4]) and np.isnan(z[10, 9])
    assert zu[15, 3] == 0.0 and zv[15, 3] == 0.0 and z[15, 3] == 2.0


def test_depth_residual_jacobian_matches_finite_differences():
    rng = np.random.default_rng(5)
    K = PinholeIntrinsics(100.0, 100.0, 39.5, 29.5, 80, 60)
    vv, uu = np.mgrid[0:60, 0:80].astype(np.float32)
    depth = (2.0 + 0.01 * uu - 0.006 * vv).astype(np.float32)  # a tilted plane
    zgrad = depth_gradients(depth)
    idx = rng.choice(60 * 80, 300, replace=False)
    z = depth.ravel()[idx]
    P_R = np.stack(
        [(uu.ravel()[idx] - K.cx) / K.fx * z, (vv.ravel()[idx] - K.cy) / K.fy * z, z], axis=1
    ).astype(np.float32)

    def residual(T):
        P = (P_R @ T[:3, :3].T + T[:3, 3]).astype(np.float32)
        u = (K.fx * P[:, 0] / P[:, 2] + K.cx).astype(np.float32)
        v = (K.fy * P[:, 1] / P[:, 2] + K.cy).astype(np.float32)
        valid = (u > 2) & (u < 77) & (v > 2) & (v < 57)
        out = DepthBuffers.empty(len(P))
        depth_residuals(P, P_R, T[:3, :3], u, v, valid, K, zgrad, out)
        return out.r, out.J, out.ok

    T0 = se3_exp(np.array([0.01, -0.02, 0.03, 0.01, 0.005, -0.01]))
    r0, J, ok = residual(T0)
    assert ok.sum() > 200
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1e-4
        r1, _, ok1 = residual(T0 @ invert_T(se3_exp(e)))
        m = ok & ok1
        numeric = -(r1[m] - r0[m]) / 1e-4  # convention r(δ) ≈ r − J δ
        np.testing.assert_allclose(numeric, J[m, k], rtol=0.02, atol=0.01 * np.abs(J[m, k]).max())
