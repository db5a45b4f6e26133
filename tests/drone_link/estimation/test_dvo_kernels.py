"""The compiled kernels of the dense RGB-D odometry against straightforward numpy / OpenCV
references: the normal equations, the photometric and the depth residuals, the pixel
selection."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from drone_link.estimation.dvo.geometric import DepthBuffers, depth_gradients, depth_residuals
from drone_link.estimation.dvo.normal_equations import (
    accumulate_normal_equations,
    normal_equations_scratch,
)
from drone_link.estimation.dvo.photometric import WarpBuffers, photometric_residuals
from drone_link.estimation.dvo.reference import SelectionParams, prepare_level, select_pixels
from drone_link.se3 import se3_exp


def reference_system(J, r, mask, sigma, nu, scale):
    """H, g of the weighted least squares in float64, by numpy."""
    J = J[mask].astype(float)
    r = r[mask].astype(float)
    w = scale * (nu + 1.0) / (nu + (r / sigma) ** 2) / sigma**2
    return (J * w[:, None]).T @ J, (J * w[:, None]).T @ r


def test_normal_equations_match_a_numpy_reference(rng):
    n_points = 5000
    J = (rng.standard_normal((n_points, 8)) * [300, 300, 200, 50, 50, 80, 0.5, 1]).astype(
        np.float32
    )
    r = (0.03 * rng.standard_t(5.0, n_points)).astype(np.float32)
    mask = rng.random(n_points) < 0.8
    Jz = rng.standard_normal((n_points, 6)).astype(np.float32)
    rz = (0.01 * rng.standard_normal(n_points)).astype(np.float32)
    mask_z = rng.random(n_points) < 0.6
    H = np.zeros((8, 8))
    g = np.zeros(8)
    scratch = np.full_like(normal_equations_scratch(), np.nan)
    accumulate_normal_equations(J, r, mask, 0.025, 5.0, 1.0, 8, H, g, scratch)
    accumulate_normal_equations(Jz, rz, mask_z, 0.012, 5.0, 0.3, 6, H, g, scratch)
    H_ref, g_ref = reference_system(J, r, mask, 0.025, 5.0, 1.0)
    Hz, gz = reference_system(Jz, rz, mask_z, 0.012, 5.0, 0.3)
    H_ref[:6, :6] += Hz
    g_ref[:6] += gz
    np.testing.assert_allclose(H, H_ref, rtol=1e-4, atol=1e-5 * np.abs(H_ref).max())
    np.testing.assert_allclose(g, g_ref, rtol=1e-4, atol=1e-5 * np.abs(g_ref).max())
    assert np.array_equal(H, H.T)
    # The solution, what the tracker uses, agrees as closely.
    delta = np.linalg.solve(H, g)
    np.testing.assert_allclose(delta, np.linalg.solve(H_ref, g_ref), rtol=1e-3, atol=1e-9)


def test_normal_equations_of_six_of_eight_columns(rng):
    J = rng.standard_normal((300, 8)).astype(np.float32)
    r = rng.standard_normal(300).astype(np.float32)
    mask = np.ones(300, bool)
    H, g = np.zeros((6, 6)), np.zeros(6)
    accumulate_normal_equations(J, r, mask, 1.0, 5.0, 1.0, 6, H, g, normal_equations_scratch())
    H_ref, g_ref = reference_system(J[:, :6], r, mask, 1.0, 5.0, 1.0)
    np.testing.assert_allclose(H, H_ref, rtol=1e-4, atol=1e-5 * np.abs(H_ref).max())
    np.testing.assert_allclose(g, g_ref, rtol=1e-4, atol=1e-5 * np.abs(g_ref).max())


def remap(image, u, v):
    return cv2.remap(
        image, u.reshape(-1, 1), v.reshape(-1, 1), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


def test_photometric_residuals_match_numpy_and_remap(fr1_frame):
    gray, depth, K = fr1_frame
    ref = prepare_level(gray, depth, K, SelectionParams(max_pixels=4000))
    T = se3_exp(np.array([0.03, -0.02, 0.01, 0.02, -0.03, 0.01]))
    out = WarpBuffers.empty(ref.count + 7)
    n_valid = photometric_residuals(ref.P_R, ref.I_R, gray, T, K, 0.05, -0.02, out)
    out = out.head(ref.count)
    P = ref.P_R.astype(float) @ T[:3, :3].T + T[:3, 3]
    u = K.fx * P[:, 0] / P[:, 2] + K.cx
    v = K.fy * P[:, 1] / P[:, 2] + K.cy
    np.testing.assert_allclose(out.P_K, P, atol=1e-5)
    np.testing.assert_allclose(out.u, u, atol=1e-3)
    np.testing.assert_allclose(out.v, v, atol=1e-3)
    inside = (u >= 0) & (u <= K.width - 1) & (v >= 0) & (v <= K.height - 1)
    assert np.array_equal(out.valid, inside)  # no point within 1e-3 px of the border here
    assert n_valid == inside.sum() > 0.8 * ref.count
    sampled = remap(gray, out.u, out.v).ravel()
    expected = np.where(out.valid, sampled - 1.05 * ref.I_R + 0.02, 0.0)
    np.testing.assert_allclose(out.r, expected, atol=2e-6)


def test_depth_residuals_match_numpy_and_remap(fr1_frame):
    gray, depth, K = fr1_frame
    ref = prepare_level(gray, depth, K, SelectionParams(max_pixels=4000))
    T = se3_exp(np.array([0.02, 0.01, -0.02, -0.01, 0.02, 0.015]))
    warp = WarpBuffers.empty(ref.count)
    photometric_residuals(ref.P_R, ref.I_R, gray, T, K, 0.0, 0.0, warp)
    zgrad = depth_gradients(depth)
    out = DepthBuffers.empty(ref.count)
    R = T[:3, :3]
    n_ok = depth_residuals(warp.P_K, ref.P_R, R, warp.u, warp.v, warp.valid, K, zgrad, out)
    s = remap(zgrad, warp.u, warp.v).reshape(-1, 3).astype(float)
    ok = warp.valid & np.isfinite(s.sum(axis=1))
    assert np.array_equal(out.ok, ok) and n_ok == ok.sum() > 0.5 * ref.count
    P = warp.P_K.astype(float)
    a = np.stack([s[:, 1] * K.fx / P[:, 2], s[:, 2] * K.fy / P[:, 2], np.zeros(len(P))], axis=1)
    a[:, 2] = -(a[:, 0] * P[:, 0] + a[:, 1] * P[:, 1]) / P[:, 2] - 1.0
    b = a @ R
    J = np.concatenate([b, np.cross(ref.P_R.astype(float), b)], axis=1)
    np.testing.assert_allclose(out.r[ok], s[ok, 0] - P[ok, 2], atol=1e-6)
    np.testing.assert_allclose(out.J[ok], J[ok], rtol=1e-4, atol=1e-4 * np.abs(J[ok]).max())
    assert not out.r[~ok].any() and not out.J[~ok].any()


def select_in_numpy(gray, depth_m, params, radius_px):
    """The pixel selection by numpy and OpenCV (gradients, dilate / erode, argpartition)."""
    grad = dict(ksize=1, scale=0.5, borderType=cv2.BORDER_REPLICATE)
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, **grad)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, **grad)
    mag2 = gx * gx + gy * gy
    valid = (depth_m > params.depth_min_m) & (depth_m < params.depth_max_m)
    valid &= mag2 > np.float32(params.min_gradient**2)
    kernel = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    d_max = cv2.dilate(np.where(depth_m > 0.0, depth_m, np.float32(0.0)), kernel)
    d_min = cv2.erode(np.where(depth_m > 0.0, depth_m, np.float32(1e6)), kernel)
    valid &= d_max - d_min < np.float32(params.max_depth_step) * depth_m
    valid[0, :] = valid[-1, :] = False
    valid[:, 0] = valid[:, -1] = False
    idx = np.flatnonzero(valid)
    if idx.size > params.max_pixels:
        keep = np.argpartition(mag2.ravel()[idx], idx.size - params.max_pixels)
        idx = np.sort(idx[keep[idx.size - params.max_pixels :]])
    return idx, gx.ravel()[idx], gy.ravel()[idx], mag2.ravel()


@pytest.mark.parametrize("radius", [1, 2, 4])
@pytest.mark.parametrize("max_pixels", [10**6, 4000])
def test_pixel_selection_matches_numpy_and_opencv(fr1_frame, radius, max_pixels):
    gray, depth, _ = fr1_frame
    params = SelectionParams(max_pixels=max_pixels)
    idx, gx, gy = select_pixels(gray, depth, params, radius)
    idx_ref, _, _, mag2 = select_in_numpy(gray, depth, params, radius)
    assert idx_ref.size > 4000 if max_pixels == 10**6 else idx_ref.size == 4000
    assert idx.size == idx_ref.size and np.all(np.diff(idx) > 0)
    # Equal but for the pixels tied at the threshold (8-bit images: many equal gradients),
    # where numpy's argpartition picks any of them and ours the first ones.
    threshold = mag2[idx_ref].min()
    strong = mag2[idx] > threshold
    assert np.array_equal(idx[strong], idx_ref[mag2[idx_ref] > threshold])
    assert np.all(mag2[idx[~strong]] == threshold)
    all_idx = select_in_numpy(gray, depth, SelectionParams(max_pixels=10**6), radius)[0]
    tied = all_idx[mag2[all_idx] == threshold] if max_pixels < 10**6 else idx[~strong]
    assert np.array_equal(idx[~strong], tied[: (~strong).sum()])
    grad = select_in_numpy(gray, depth, SelectionParams(max_pixels=10**6), radius)
    where = np.searchsorted(grad[0], idx)
    assert np.array_equal(gx, grad[1][where]) and np.array_equal(gy, grad[2][where])


def test_pixel_selection_keeps_ties_at_the_threshold_in_index_order():
    # A ramp of equal gradients with a few stronger pixels: the cap falls inside the tie.
    gray = np.tile(np.arange(64, dtype=np.float32) * np.float32(0.02), (48, 1))
    gray[10, 20] += 0.5
    gray[30, 40] += 0.5
    depth = np.full((48, 64), 2.0, np.float32)
    params = SelectionParams(max_pixels=500)
    idx, _, _ = select_pixels(gray, depth, params, 1)
    _, _, _, mag2 = select_in_numpy(gray, depth, SelectionParams(max_pixels=10**6), 1)
    all_idx = select_in_numpy(gray, depth, SelectionParams(max_pixels=10**6), 1)[0]
    threshold = np.sort(mag2[all_idx])[::-1][params.max_pixels - 1]
    above = all_idx[mag2[all_idx] > threshold]
    tied = all_idx[mag2[all_idx] == threshold]
    expected = np.sort(np.concatenate([above, tied[: params.max_pixels - above.size]]))
    assert above.size > 0 and tied.size > params.max_pixels - above.size > 0
    assert np.array_equal(idx, expected)


def test_pixel_selection_of_a_frame_without_readings_in_range(fr1_frame):
    gray, depth, _ = fr1_frame
    idx, gx, gy = select_pixels(gray, np.where(depth > 0, 9.0, 0.0), SelectionParams(), 2)
    assert idx.size == gx.size == gy.size == 0 and idx.dtype == np.int64
