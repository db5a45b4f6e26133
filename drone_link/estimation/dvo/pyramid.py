"""Coarse-to-fine image pyramids of an RGB-D frame (Kerl et al. 2013).

Every level halves the image by averaging 2×2 blocks: intensities with ``cv2.resize``
(``INTER_AREA``, exact 2×2 means for even sizes), depth as the mean of the *valid* samples of
each block (0 = no reading stays 0 only where the whole block is invalid; compiled, one pass).
A level-``l`` pixel centre ``u`` lies at ``(u + 0.5) 2**l − 0.5`` at level 0, which is what
:meth:`drone_link.intrinsics.PinholeIntrinsics.scaled` assumes; an odd last row or column
of depth belongs to no block and is left out.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np


def downsample_gray(gray: np.ndarray) -> np.ndarray:
    """Half-size float32 intensity image by 2×2 block means."""
    h, w = gray.shape
    return cv2.resize(gray, (w // 2, h // 2), interpolation=cv2.INTER_AREA)


def downsample_depth(depth_m: np.ndarray) -> np.ndarray:
    """Half-size depth [m] (float32, (H // 2, W // 2)), mean of the valid (> 0) samples of
    each 2×2 block, 0 where the block has none."""
    h, w = depth_m.shape
    out = np.empty((h // 2, w // 2), np.float32)
    _downsample_depth_into(np.ascontiguousarray(depth_m, np.float32), out)
    return out


@numba.njit(cache=True)
def _downsample_depth_into(depth_m: np.ndarray, out: np.ndarray) -> None:
    zero = np.float32(0.0)
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            total = zero
            count = 0
            for a in range(2):
                for b in range(2):
                    z = depth_m[2 * i + a, 2 * j + b]
                    if z > zero:
                        total += z
                        count += 1
            out[i, j] = total / np.float32(count) if count > 0 else zero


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
