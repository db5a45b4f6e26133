"""Rigid-transform helpers of :mod:`drone_link.se3` against scipy."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from drone_link.se3 import poses_at


def test_poses_at_matches_scipy_slerp_and_linear_position():
    rng = np.random.default_rng(3)
    t_gt = np.cumsum(rng.uniform(0.008, 0.012, 40))
    rotations = Rotation.from_rotvec(np.cumsum(rng.normal(0.0, 0.05, (40, 3)), axis=0))
    T_gt = np.tile(np.eye(4), (40, 1, 1))
    T_gt[:, :3, :3] = rotations.as_matrix()
    T_gt[:, :3, 3] = np.cumsum(rng.normal(0.0, 0.01, (40, 3)), axis=0)
    t = np.sort(rng.uniform(t_gt[0], t_gt[-1], 25))
    out = poses_at(t_gt, T_gt, t)
    expected_R = Slerp(t_gt, rotations)(t).as_matrix()
    np.testing.assert_allclose(out[:, :3, :3], expected_R, atol=1e-9)
    for k in range(3):
        np.testing.assert_allclose(out[:, k, 3], np.interp(t, t_gt, T_gt[:, k, 3]), atol=1e-12)
    np.testing.assert_allclose(poses_at(t_gt, T_gt, t_gt[[0, 7, -1]]), T_gt[[0, 7, -1]], atol=1e-12)
