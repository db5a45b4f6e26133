"""Coarse-to-fine image pyramids of an RGB-D frame (Kerl et al. 2013).

Every level halves the image by averaging 2×2 blocks: intensities with ``cv2.resize``
(``INTER_AREA``, exact 2×2 means for even sizes), depth as the mean of the *valid* samples of
each block (0 = no reading stays 0 only where the whole block is invalid). A level-``l`` pixel
centre ``u`` lies at ``(u + 0.5) 2**l − 0.5`` at level 0, which is what
:meth:`drone_link.intrinsics.PinholeIntrinsics.scaled` assumes.
"""

from __future__ import annotations

import cv2
import numpy as np


def downsample_gray(gray: np.ndarray) -> np.ndarray:
    """Half-size float32 intensity image by 2×2 block means."""
    h, w = gray.shape
    return cv2.resize(gray, (w // 2, h // 2), interpolation=cv2.INTER_AREA)


def downsample_depth(depth_m: np.ndarray) -> np.ndarray:
    """Half-size depth [m] (float32), mean of the valid (> 0) samples of each 2×2 block."""
    h, w = depth_m.shape
    size = (w // 2, h // 2)
    valid = (depth_m > 0.0).astype(np.float32)
    mean = cv2.resize(
        np.where(depth_m > 0.0, depth_m, np.float32(0.0)), size, interpolation=cv2.INTER_AREA
    )
    frac = cv2.resize(valid, size, interpolation=cv2.INTER_AREA)
    out = np.zeros_like(mean)
    np.divide(mean, frac, out=out, where=frac > 0.0)
    return out


def build_pyramid(
    gray: np.ndarray, depth_m: np.ndarray, n_levels: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``(grays, depths)``, level 0 first, each a list of ``n_levels`` float32 images."""
    grays = [gray]
    depths = [depth_m]
    for _ in range(n_levels - 1):
        grays.append(downsample_gray(grays[-1]))
        depths.append(downsample_depth(depths[-1]))
    return grays, depths
