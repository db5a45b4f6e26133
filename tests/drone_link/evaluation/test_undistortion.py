"""Benchmark input preparation: undistortion of RGB-D pairs."""

from __future__ import annotations

import cv2
import numpy as np

from drone_link.datasets.tum import TUM_INTRINSICS
from drone_link.evaluation.undistortion import FR1_DISTORTION, undistort_rgbd


def test_undistortion_moves_content_to_its_pinhole_projection():
    K = TUM_INTRINSICS["fr1"]
    points = np.array([[-0.5, -0.35, 1.0], [0.45, 0.3, 1.0], [0.0, 0.0, 1.0]])
    distorted, _ = cv2.projectPoints(
        points, np.zeros(3), np.zeros(3), K.K(), np.asarray(FR1_DISTORTION)
    )
    distorted = distorted.reshape(-1, 2)
    pinhole = points[:, :2] / points[:, 2:] * [K.fx, K.fy] + [K.cx, K.cy]
    assert np.linalg.norm(distorted[0] - pinhole[0]) > 5.0  # the distortion is not negligible
    gray = np.zeros((480, 640), np.float32)
    depth = np.zeros((480, 640), np.float32)
    for n, (u, v) in enumerate(np.round(distorted).astype(int)):
        gray[v - 2 : v + 3, u - 2 : u + 3] = 1.0
        depth[v - 2 : v + 3, u - 2 : u + 3] = 1.0 + n
    [(g, d)] = undistort_rgbd([(gray, depth)], K, FR1_DISTORTION)
    for n, (u, v) in enumerate(pinhole):
        r = 8
        window = g[int(v) - r : int(v) + r + 1, int(u) - r : int(u) + r + 1]
        vv, uu = np.mgrid[-r : r + 1, -r : r + 1]
        centre = np.array([(window * uu).sum(), (window * vv).sum()]) / window.sum()
        # the blob sits at the rounded distorted pixel: undo that rounding before comparing
        found = np.array([int(u), int(v)]) + centre - np.round(distorted[n]) + distorted[n]
        np.testing.assert_allclose(found, pinhole[n], atol=0.6)
        # depth: nearest-neighbour resampled, never mixed, none invented outside the image
        values = np.unique(d[int(v) - r : int(v) + r + 1, int(u) - r : int(u) + r + 1])
        assert set(values.tolist()) == {0.0, 1.0 + n}
    assert d[0, 0] == 0.0 and g[0, 0] == 0.0
