"""No scale bias in the dense RGB-D odometry: the depth pyramid and the travelled distance.

The SUN3D benchmark sequence shows every RGB method travelling less than its ground truth
(docs/estimation.md, "Is the scale deficit ours?"); these tests pin down that the pipeline
itself does not shrink translations.
"""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.rerender import orbit_poses, rerender
from drone_link.estimation.dvo import DenseRgbdOdometry, DvoParams
from drone_link.estimation.dvo.pyramid import build_pyramid
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import invert_T


def test_pyramid_depth_of_a_slanted_plane_is_its_depth_at_the_block_centre():
    # A plane n·P = d seen by a pinhole camera: 1/Z = n·K⁻¹(u, v, 1) / d, affine in (u, v).
    K = PinholeIntrinsics(570.342, 570.342, 320.0, 240.0)
    n = np.array([0.6, -0.3, 1.0])
    n /= np.linalg.norm(n)

    def plane_depth(Kl: PinholeIntrinsics, shape: tuple[int, int]) -> np.ndarray:
        v, u = np.mgrid[: shape[0], : shape[1]].astype(float)
        ray = np.stack([(u - Kl.cx) / Kl.fx, (v - Kl.cy) / Kl.fy, np.ones_like(u)])
        return 1.5 / np.tensordot(n, ray, axes=1)

    depth0 = plane_depth(K, (480, 640))
    assert depth0.min() > 1.2 and depth0.max() < 3.4  # 1.2-3.4 m: a wall 34° off the image plane
    _, depths = build_pyramid(np.zeros((480, 640), np.float32), depth0.astype(np.float32), 4)
    for level in range(1, 4):
        truth = plane_depth(K.scaled(level), depths[level].shape)
        rel = depths[level] / truth - 1.0
        # the block mean overshoots the centre only by the curvature of Z(u): measured
        # 1.2e-6 / 5.9e-6 / 2.5e-5; a half-pixel shift (d[::2, ::2]) would be 4.9e-4 at level 1
        assert np.abs(rel).max() < 1e-6 * 4**level
        assert abs(float(np.median(rel))) < 1e-6 * 4**level


@pytest.mark.dataset
def test_distance_travelled_on_a_rerendered_orbit_matches_the_truth(fr1_frame):
    gray, depth, K = fr1_frame
    truth = orbit_poses(45, period_s=1.5, amplitude_m=0.05, amplitude_rad=0.06)
    odo = DenseRgbdOdometry(K, DvoParams())
    estimate = []
    for k, T in enumerate(truth):
        g, d = rerender(gray, depth, K, invert_T(T))
        result = odo.track(k / 30.0, g, d)
        assert result.ok or k == 0
        estimate.append(result.T_CkC0)

    def travelled(poses, lag: int = 10) -> float:
        steps = [invert_T(poses[k]) @ poses[k + lag] for k in range(len(poses) - lag)]
        return float(sum(np.linalg.norm(T[:3, 3]) for T in steps))

    # measured x 1.003; SUN3D's deficit (x 0.93) is what depth x 0.93 gives here (x 0.933)
    assert travelled(estimate) / travelled(truth) == pytest.approx(1.0, abs=0.015)
