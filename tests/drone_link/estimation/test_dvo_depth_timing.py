"""Depth taken at another time than the image: moved to the image's camera, and what the
tracker gains from being told the depth timestamps."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.rerender import rerender
from drone_link.estimation.dvo import DenseRgbdOdometry, DvoParams
from drone_link.estimation.dvo.depth_timing import depth_in_image_camera, pixel_rays
from drone_link.frames import so3_exp
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T, make_T


def _plane_depth(K: PinholeIntrinsics, n_C: np.ndarray, d_m: float) -> np.ndarray:
    """Depth (H, W) of the plane n_C · P = d_m seen by a camera with intrinsics K."""
    rx, ry = pixel_rays(K)
    return d_m / (n_C[0] * rx + n_C[1] * ry + n_C[2])


def test_moved_depth_of_a_plane_is_the_plane_seen_from_the_other_camera():
    K = PinholeIntrinsics(517.3, 516.5, 318.6, 255.3)
    n_S = np.array([0.3, -0.2, 1.0])
    n_S /= np.linalg.norm(n_S)
    T_SD = make_T(so3_exp(np.array([0.004, -0.006, 0.002])), np.array([0.006, -0.003, 0.004]))
    depth_S = _plane_depth(K, n_S, 1.6).astype(np.float32)
    # the plane in D: n_D = R n_S, d_D = d_S + n_D · t
    n_D = T_SD[:3, :3] @ n_S
    truth = _plane_depth(K, n_D, 1.6 + float(n_D @ T_SD[:3, 3]))
    moved = depth_in_image_camera(depth_S, K, pixel_rays(K), T_SD)
    inner = (slice(20, -20), slice(20, -20))
    assert (moved[inner] > 0.0).all()
    # nearest-pixel lookup: the error is the depth change over half a pixel, ≈ 1e-3 relative;
    # not moving at all would be off by the motion, ≈ 4e-3
    rel = np.abs(moved[inner] / truth[inner] - 1.0)
    assert rel.max() < 2e-3
    assert np.abs(depth_S[inner] / truth[inner] - 1.0).max() > 3e-3
    # and the identity leaves depth alone
    same = depth_in_image_camera(depth_S, K, pixel_rays(K), np.eye(4))
    np.testing.assert_allclose(same[inner], depth_S[inner], rtol=1e-6)


def test_no_reading_stays_no_reading():
    K = PinholeIntrinsics(100.0, 100.0, 31.5, 23.5, 64, 48)
    depth = np.full((48, 64), 2.0, np.float32)
    depth[:, :10] = 0.0
    moved = depth_in_image_camera(depth, K, pixel_rays(K), make_T(np.eye(3), [0.0, 0.0, 0.01]))
    assert (moved[:, :8] == 0.0).all() and (moved[:, 20:44] > 0.0).all()


@pytest.mark.dataset
def test_depth_timestamps_remove_the_error_of_unsynchronised_depth(fr1_frame):
    # a camera moving at 0.5 m/s (0.4 m/s forward) whose depth is taken 15 ms before the
    # image, as on freiburg1; frame 0 synchronised (the tracker knows no velocity yet)
    gray, depth, K = fr1_frame

    def pose(t: float) -> np.ndarray:
        return make_T(so3_exp(np.array([0.1, 0.3, 0.0]) * t), np.array([0.3, 0.1, 0.4]) * t)

    t_image = np.arange(8) / 30.0
    offset = t_image - np.where(np.arange(8) > 0, 0.015, 0.0)

    def mean_error_mm(t_depth: np.ndarray, told: bool) -> float:
        odo = DenseRgbdOdometry(K, DvoParams())
        errors = []
        for k, (ti, td) in enumerate(zip(t_image, t_depth, strict=True)):
            g = rerender(gray, depth, K, invert_T(pose(ti)))[0]
            d = rerender(gray, depth, K, invert_T(pose(td)))[1]
            result = odo.track(ti, g, d, td if told else None)
            assert result.ok or k == 0
            E = invert_T(result.T_CkC0) @ pose(ti)
            errors.append(1000.0 * float(np.linalg.norm(E[:3, 3])))
        return float(np.mean(errors[2:]))  # the velocity is known from frame 2 on

    synchronised = mean_error_mm(t_image, told=False)
    ignored = mean_error_mm(offset, told=False)
    told = mean_error_mm(offset, told=True)
    # measured 0.39 / 1.14 / 0.45 mm
    assert told < 0.6 * ignored
    assert told < synchronised + 0.2


@pytest.mark.dataset
def test_tum_sequences_keep_the_depth_timestamps(fr1_sequence):
    # freiburg1 depth is 12-17 ms older than its colour image (one frame: newer)
    offset_ms = 1000.0 * (fr1_sequence.t - fr1_sequence.t_depth)
    assert offset_ms.shape == (9,)
    assert (np.abs(offset_ms) > 12.0).all() and (np.abs(offset_ms) < 17.0).all()
    assert fr1_sequence.t_depth[0] == pytest.approx(1305031102.160407)
