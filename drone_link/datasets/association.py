"""Association of two timestamp lists, as the TUM RGB-D benchmark's ``associate.py``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def associate(
    t_a: Sequence[float] | np.ndarray, t_b: Sequence[float] | np.ndarray, max_difference: float
) -> list[tuple[int, int]]:
    """Index pairs ``(i, j)`` matching ``t_a[i]`` to ``t_b[j]``, ``|Δt| < max_difference``.

    Greedy by increasing ``|Δt|``, each index used once (``associate.py`` of the benchmark);
    returned in increasing ``i``.
    """
    a = np.asarray(t_a, dtype=float)
    b = np.asarray(t_b, dtype=float)
    order_b = np.argsort(b)
    b_sorted = b[order_b]
    lo = np.searchsorted(b_sorted, a - max_difference, side="left")
    hi = np.searchsorted(b_sorted, a + max_difference, side="right")
    candidates = [
        (abs(a[i] - b_sorted[k]), i, int(order_b[k]))
        for i in range(a.size)
        for k in range(lo[i], hi[i])
        if abs(a[i] - b_sorted[k]) < max_difference
    ]
    candidates.sort()
    used_a: set[int] = set()
    used_b: set[int] = set()
    pairs = []
    for _, i, j in candidates:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            pairs.append((i, j))
    pairs.sort()
    return pairs
