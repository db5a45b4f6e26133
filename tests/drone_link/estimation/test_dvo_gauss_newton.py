"""The compiled Gauss–Newton of the odometry against references: its pose algebra against
scipy's matrix exponential and :mod:`drone_link.se3`, its small solve against numpy, and one
iteration of a level against the same step assembled from the per-term functions in
numpy (weights, normal equations, prior, solve, update)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from drone_link.estimation.dvo.gauss_newton import (
    LevelBuffers,
    LevelSettings,
    LevelStatus,
    gauss_newton_level,
)
from drone_link.estimation.dvo.geometric import DepthBuffers, depth_gradients, depth_residuals
from drone_link.estimation.dvo.photometric import WarpBuffers, photometric_residuals
from drone_link.estimation.dvo.reference import SelectionParams, prepare_level
from drone_link.estimation.dvo.se3_kernels import (
    invert_T_k,
    se3_exp_k,
    se3_log_k,
    solve_small,
)
from drone_link.estimation.dvo.weights import student_t_scale
from drone_link.se3 import invert_T, se3_exp, se3_log


def twist_matrix(xi):
    v, w = xi[:3], xi[3:]
    return np.array(
        [
            [0.0, -w[2], w[1], v[0]],
            [w[2], 0.0, -w[0], v[1]],
            [-w[1], w[0], 0.0, v[2]],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )


@pytest.mark.parametrize("scale", [0.0, 1e-10, 1e-3, 0.3, 2.5, 3.1])
def test_pose_algebra_matches_the_matrix_exponential_and_the_numpy_version(rng, scale):
    for _ in range(20):
        xi = rng.standard_normal(6)
        xi[3:] *= scale / max(np.linalg.norm(xi[3:]), 1e-300)
        T = se3_exp_k(xi)
        np.testing.assert_allclose(T, scipy.linalg.expm(twist_matrix(xi)), atol=1e-12)
        np.testing.assert_allclose(T, se3_exp(xi), atol=1e-14)
        np.testing.assert_allclose(se3_log_k(T), se3_log(T), atol=1e-12)
        np.testing.assert_allclose(se3_log_k(T), xi, atol=1e-9)
        np.testing.assert_allclose(invert_T_k(T), invert_T(T), atol=1e-15)
        np.testing.assert_allclose(invert_T_k(T) @ T, np.eye(4), atol=1e-12)


def test_small_solve_matches_numpy_and_reports_a_singular_matrix(rng):
    for n in (3, 6, 8):
        A = rng.standard_normal((n, n)) + n * np.eye(n)
        b = rng.standard_normal(n)
        ok, x = solve_small(A, b)
        assert ok
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)
    A = np.array([[1.0, 2.0], [2.0, 4.0]])
    ok, _ = solve_small(A, np.ones(2))
    assert not ok
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(A, np.ones(2))


def one_step_in_numpy(ref, K, cur, zgrad, T, ab, T_pred, prior, sigma, nu, depth_weight):
    """One iteration of the level loop assembled from the per-term functions in numpy."""
    n = ref.count
    warp = WarpBuffers.empty(n)
    n_valid = photometric_residuals(ref.P_R, ref.I_R, cur, T, K, ab[0], ab[1], warp)
    sigma = student_t_scale(warp.r, nu, n_valid, 1 if sigma > 0.0 else 3, sigma)
    m = warp.valid
    J, r = ref.J[m].astype(float), warp.r[m].astype(float)
    w = (nu + 1.0) / (nu + (r / sigma) ** 2) / sigma**2
    H = (J * w[:, None]).T @ J
    g = (J * w[:, None]).T @ r
    g[:6] += prior @ se3_log(invert_T(T_pred) @ T)
    depth = DepthBuffers.empty(n)
    n_z = depth_residuals(warp.P_K, ref.P_R, T[:3, :3], warp.u, warp.v, warp.valid, K, zgrad, depth)
    sigma_z = student_t_scale(depth.r, nu, n_z)
    Jz, rz = depth.J[depth.ok].astype(float), depth.r[depth.ok].astype(float)
    wz = depth_weight * (nu + 1.0) / (nu + (rz / sigma_z) ** 2) / sigma_z**2
    H[:6, :6] += (Jz * wz[:, None]).T @ Jz
    g[:6] += (Jz * wz[:, None]).T @ rz
    full = H.copy()
    full[:6, :6] += prior
    delta = np.linalg.solve(full, g)
    return T @ invert_T(se3_exp(delta[:6])), ab + delta[6:], H, sigma, n_valid


def test_one_iteration_matches_the_step_assembled_in_numpy(fr1_frame):
    gray, depth, K = fr1_frame
    ref = prepare_level(gray, depth, K, SelectionParams(max_pixels=4000))
    zgrad = depth_gradients(depth)
    T_pred = se3_exp(np.array([0.01, -0.005, 0.008, 0.004, -0.006, 0.003]))
    T0 = se3_exp(np.array([0.013, -0.002, 0.005, 0.006, -0.004, 0.001]))
    ab0 = np.array([0.02, -0.01])
    prior = np.diag([4e4, 3e4, 2e4, 5e4, 6e4, 7e4])
    settings = LevelSettings(
        n_params=8, nu=5.0, depth_weight=0.3, max_iterations=1, min_update=1e-4
    )
    T_exp, ab_exp, H_exp, sigma_exp, n_exp = one_step_in_numpy(
        ref, K, gray, zgrad, T0, ab0, T_pred, prior, 0.0, 5.0, 0.3
    )
    T, ab, H = T0.copy(), ab0.copy(), np.zeros((8, 8))
    out = gauss_newton_level(
        ref.P_R,
        ref.I_R,
        ref.J,
        K,
        gray,
        zgrad,
        T,
        ab,
        invert_T(T_pred),
        prior,
        0.0,
        200,
        settings,
        LevelBuffers(10),
        H,
    )
    assert out.status is LevelStatus.CONVERGED_OR_DONE
    assert out.iterations == 1 and out.n_valid == n_exp
    assert out.sigma == pytest.approx(sigma_exp, rel=1e-12)
    np.testing.assert_allclose(H, H_exp, rtol=1e-4, atol=1e-5 * np.abs(H_exp).max())
    np.testing.assert_allclose(ab, ab_exp, atol=1e-6)
    np.testing.assert_allclose(T, T_exp, atol=1e-7)
    # The step is not negligible, so the comparison above says something.
    assert np.abs(T - T0).max() > 1e-4


def test_a_level_stops_with_too_few_pixels_and_when_converged(fr1_frame):
    gray, depth, K = fr1_frame
    ref = prepare_level(gray, depth, K, SelectionParams(max_pixels=4000))
    zgrad = depth_gradients(depth)
    settings = LevelSettings(
        n_params=8, nu=5.0, depth_weight=0.3, max_iterations=10, min_update=1e-4
    )
    args = (ref.P_R, ref.I_R, ref.J, K, gray, zgrad)
    T, ab, H = np.eye(4), np.zeros(2), np.zeros((8, 8))
    out = gauss_newton_level(
        *args,
        T,
        ab,
        np.eye(4),
        np.zeros((6, 6)),
        0.0,
        ref.count + 1,
        settings,
        LevelBuffers(10),
        H,
    )
    assert out.status is LevelStatus.TOO_FEW_PIXELS and out.iterations == 0
    # Aligned with itself from a small offset: converges back to the identity.
    T = se3_exp(np.array([0.004, -0.003, 0.002, 0.003, -0.002, 0.001]))
    out = gauss_newton_level(
        *args, T, ab, np.eye(4), np.zeros((6, 6)), 0.0, 200, settings, LevelBuffers(10), H
    )
    assert out.status is LevelStatus.CONVERGED_OR_DONE and 1 < out.iterations < 10
    assert np.abs(se3_log(T)).max() < 2e-4
