"""Depth image (uint16 mm) → colours, through one precomputed 65 536-entry table.

The camera view shows depth through a 256-colour palette: index 0 is reserved for "no
reading" (depth 0, drawn black), indices 1…255 cover ``[min_mm, max_mm]`` linearly and depths
outside are clamped to the ends. Composing :func:`depth_index_table` with the palette gives a
table from millimetres straight to 32-bit pixels, so colouring a 640×480 frame is one
compiled pass of look-ups into a preallocated buffer (:func:`apply_table`: no per-pixel
Python, no temporaries; ``np.take`` first converted the 307 200 indices to 64-bit integers,
a 2.4 MB temporary per frame, and took ≈ 3× as long: docs/gui.md, Performance).
"""

from __future__ import annotations

import numba
import numpy as np

NO_READING_INDEX = 0
"""Palette index of pixels without a depth reading (depth 0)."""


def depth_index_table(min_mm: float, max_mm: float) -> np.ndarray:
    """(65536,) uint8 table: ``table[d]`` is the palette index of a depth of ``d`` mm.

    ``table[0] == 0``; ``table[d] = 1 + round(254 · clip((d − min_mm) / (max_mm − min_mm), 0, 1))``.
    """
    if not 0.0 <= min_mm < max_mm:
        raise ValueError(f"need 0 <= min_mm < max_mm, got {min_mm}, {max_mm}")
    d = np.arange(65536, dtype=np.float64)
    s = np.clip((d - min_mm) / (max_mm - min_mm), 0.0, 1.0)
    table = (1.0 + np.rint(254.0 * s)).astype(np.uint8)
    table[0] = NO_READING_INDEX
    return table


def apply_table(depth_mm: np.ndarray, table: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``table[depth_mm]`` (H×W uint16 → H×W of ``table.dtype``) written into ``out``.

    ``table`` has 65 536 entries; ``out`` has the shape of ``depth_mm``. Unchecked: the camera
    view calls it per frame with buffers it made to fit.
    """
    _look_up(depth_mm, table, out)
    return out


@numba.njit(cache=True, nogil=True)
def _look_up(depth_mm: np.ndarray, table: np.ndarray, out: np.ndarray) -> None:
    rows, cols = depth_mm.shape
    for r in range(rows):
        for c in range(cols):
            out[r, c] = table[depth_mm[r, c]]
