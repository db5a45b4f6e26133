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


@numba.njit(cache=True, inline="always")
def _valid(z: np.float32) -> tuple[np.float32, int]:
    return (z, 1) if z > np.float32(0.0) else (np.float32(0.0), 0)


@numba.njit(cache=True)
def _downsample_depth_into(depth_m: np.ndarray, out: np.ndarray) -> None:
    # Bit for bit the former cv2.resize (INTER_AREA) of the masked depth over that of the
    # valid mask: the two row sums added, times 1/4, over the count times 1/4.
    quarter = np.float32(0.25)
    for i in range(out.shape[0]):
        top, bottom = depth_m[2 * i], depth_m[2 * i + 1]
        for j in range(out.shape[1]):
            z00, n00 = _valid(top[2 * j])
            z01, n01 = _valid(top[2 * j + 1])
            z10, n10 = _valid(bottom[2 * j])
            z11, n11 = _valid(bottom[2 * j + 1])
            count = n00 + n01 + n10 + n11
            if count > 0:
                total = (z00 + z01) + (z10 + z11)
                out[i, j] = (total * quarter) / (np.float32(count) * quarter)
            else:
                out[i, j] = np.float32(0.0)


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
