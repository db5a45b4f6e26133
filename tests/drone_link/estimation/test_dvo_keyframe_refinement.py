"""Keyframe refinement (two-edge pose graph) and the angular depth-edge margin of the dense
RGB-D odometry."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.rerender import orbit_poses, rerender
from drone_link.estimation.dvo import DenseRgbdOdometry, DvoParams
from drone_link.estimation.dvo.pose_fusion import adjoint, chained_information, pose_information
from drone_link.estimation.dvo.reference import SelectionParams, edge_radius_px, select_pixels
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T, se3_exp, se3_log


def _random_T(rng: np.random.Generator, scale: float = 0.5) -> np.ndarray:
    return se3_exp(rng.normal(0.0, scale, 6))


def _random_spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.normal(0.0, 1.0, (n, n))
    return scale * (A @ A.T + n * np.eye(n))


def test_adjoint_moves_a_twist_through_a_transform(rng):
    for _ in range(5):
        T, xi = _random_T(rng), rng.normal(0.0, 0.3, 6)
        np.testing.assert_allclose(
            T @ se3_exp(xi) @ invert_T(T), se3_exp(adjoint(T) @ xi), atol=1e-12
        )


def test_pose_information_is_the_inverse_of_the_marginal_covariance(rng):
    H = _random_spd(rng, 8, 1.0)
    expected = np.linalg.inv(np.linalg.inv(H)[:6, :6])
    np.testing.assert_allclose(pose_information(H), expected, rtol=1e-9)
    np.testing.assert_array_equal(pose_information(H[:6, :6]), H[:6, :6])


def test_chained_information_matches_monte_carlo_compounding(rng):
    """Sample ``T_AB = T̂_AB exp(ε_AB)`` and ``T_BC = T̂_BC exp(ε_BC)`` (right perturbations,
    the solver's convention), compose ``T_AC = T_BC T_AB`` and compare the covariance of
    ``log(T̂_AC⁻¹ T_AC)`` with the inverse of :func:`chained_information`."""
    T_AB, T_BC = _random_T(rng), _random_T(rng)
    cov_AB = np.linalg.inv(_random_spd(rng, 6, 1e5))
    cov_BC = np.linalg.inv(_random_spd(rng, 6, 1e5))
    n = 4000
    e_AB = rng.multivariate_normal(np.zeros(6), cov_AB, n)
    e_BC = rng.multivariate_normal(np.zeros(6), cov_BC, n)
    T_AC_inv = invert_T(T_BC @ T_AB)
    samples = np.array(
        [
            se3_log(T_AC_inv @ T_BC @ se3_exp(b) @ T_AB @ se3_exp(a))
            for a, b in zip(e_AB, e_BC, strict=True)
        ]
    )
    info_AC = chained_information(T_AB, np.linalg.inv(cov_AB), np.linalg.inv(cov_BC))
    expected = np.linalg.inv(info_AC)
    empirical = np.cov(samples.T)
    scale = np.sqrt(np.outer(np.diag(expected), np.diag(expected)))
    assert np.max(np.abs(empirical - expected) / scale) < 0.08  # 4000 samples: ≈ 2 % noise
    # the naive sum of covariances (no adjoint) is measurably wrong for this pair
    assert np.max(np.abs(empirical - (cov_AB + cov_BC)) / scale) > 0.15


@pytest.fixture(scope="module")
def fast_orbit(fr1_frame):
    gray, depth, K = fr1_frame
    poses = orbit_poses(45, period_s=1.5, amplitude_m=0.05, amplitude_rad=0.06)
    return [(T, *rerender(gray, depth, K, invert_T(T))) for T in poses]


def _orbit_errors(K, frames, params):
    odo = DenseRgbdOdometry(K, params)
    errors, keyframes = [], 0
    for k, (T_C0Ck, g, d) in enumerate(frames):
        result = odo.track(k / 30.0, g, d)
        assert result.ok or k == 0, (k, result.reason)
        keyframes += result.keyframe
        errors.append(np.linalg.norm((invert_T(result.T_CkC0) @ T_C0Ck)[:3, 3]))
    return np.array(errors), keyframes


@pytest.mark.dataset
def test_keyframe_refinement_lowers_the_drift_on_a_rerendered_orbit(fr1_frame, fast_orbit):
    K = fr1_frame[2]
    plain, keys_plain = _orbit_errors(K, fast_orbit, DvoParams(refine_keyframes=False))
    refined, keys_refined = _orbit_errors(K, fast_orbit, DvoParams(refine_keyframes=True))
    assert keys_refined == keys_plain >= 4  # several refinements happened
    assert refined.mean() < 0.85 * plain.mean()  # measured 0.62 vs 0.83 mm
    assert refined.max() < plain.max()
    assert refined.max() < 2e-3


@pytest.mark.dataset
def test_a_refinement_that_fits_worse_than_the_tracking_is_discarded(fr1_frame, fast_orbit):
    K = fr1_frame[2]
    frames = fast_orbit[:20]
    plain, _ = _orbit_errors(K, frames, DvoParams(refine_keyframes=False))
    gated, _ = _orbit_errors(
        K, frames, DvoParams(refine_keyframes=True, refine_max_residual_ratio=0.0)
    )
    np.testing.assert_array_equal(gated, plain)


def test_depth_edge_window_is_a_fixed_angle_at_every_resolution():
    params = SelectionParams()  # 0.007 rad
    K = PinholeIntrinsics(570.0, 570.0, 319.5, 239.5)
    assert [edge_radius_px(params, K.scaled(level)) for level in range(4)] == [4, 2, 1, 1]
    assert edge_radius_px(SelectionParams(depth_edge_margin_rad=0.0), K) == 1


@pytest.mark.parametrize("radius", [1, 2, 4])
def test_pixels_within_the_window_of_a_depth_edge_are_rejected(radius):
    """Textured plane with a depth step between columns 39 and 40: no selected pixel has
    the step within ``radius`` columns, and the first columns beyond that are selected."""
    rng = np.random.default_rng(3)
    gray = rng.uniform(0.0, 1.0, (60, 80)).astype(np.float32)
    depth = np.full((60, 80), 1.0, np.float32)
    depth[:, 40:] = 1.5
    idx, _, _ = select_pixels(gray, depth, SelectionParams(max_pixels=10**6), radius)
    cols = idx % 80
    assert np.all((cols < 40 - radius) | (cols >= 40 + radius))
    assert np.any(cols == 40 - radius - 1) and np.any(cols == 40 + radius)
