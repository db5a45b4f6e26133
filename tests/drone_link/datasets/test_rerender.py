"""Re-rendering a real RGB-D frame from another pose: identity, pure shifts, z-buffer, holes."""

from __future__ import annotations

import numpy as np

from drone_link.datasets.rerender import orbit_poses, rerender
from drone_link.intrinsics import PinholeIntrinsics
from drone_link.se3 import make_T

K = PinholeIntrinsics(100.0, 100.0, 31.5, 23.5, 64, 48)


def test_identity_reproduces_the_frame():
    rng = np.random.default_rng(2)
    gray = rng.random((48, 64)).astype(np.float32)
    depth = rng.uniform(1.0, 3.0, (48, 64)).astype(np.float32)
    depth[10:12, 10:20] = 0.0
    g, d = rerender(gray, depth, K, np.eye(4), crack_neighbours=9)
    np.testing.assert_array_equal(d, depth)
    np.testing.assert_array_equal(g[depth > 0], gray[depth > 0])


def test_sideways_motion_shifts_a_plane_by_f_t_over_z():
    gray = np.tile(np.arange(64, dtype=np.float32), (48, 1))
    depth = np.full((48, 64), 2.0, np.float32)
    # the camera moves 0.1 m to the right: points move 0.1 m left in its frame -> 5 px
    g, d = rerender(gray, depth, K, make_T(np.eye(3), np.array([-0.1, 0.0, 0.0])))
    np.testing.assert_array_equal(g[:, 0:59], gray[:, 5:64])
    assert (d[:, 59:] == 0.0).all()  # nothing is seen there: a hole


def test_zbuffer_keeps_the_nearest_surface():
    gray = np.zeros((48, 64), np.float32)
    depth = np.full((48, 64), 4.0, np.float32)
    gray[:, 40:44] = 1.0
    depth[:, 40:44] = 1.0  # a near bar
    # move right by 0.2 m: the bar shifts 20 px left, the far wall 5 px: the bar occludes
    g, d = rerender(gray, depth, K, make_T(np.eye(3), np.array([-0.2, 0.0, 0.0])))
    assert (g[:, 20:24] == 1.0).all()
    assert (d[:, 20:24] == 1.0).all()


def test_orbit_starts_at_the_origin_and_stays_small():
    poses = orbit_poses(45)
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-12)
    assert np.abs(poses[:, :3, 3]).max() <= 0.03 + 1e-12
