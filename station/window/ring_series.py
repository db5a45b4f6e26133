"""Fixed-capacity time-series ring buffer whose newest samples are always one contiguous view.

Every sample is stored twice, at ``i`` and ``i + capacity`` of arrays of length
``2 · capacity``; the newest ``n ≤ capacity`` samples are then the slice
``[head − n + capacity, head + capacity)`` (head = total samples mod capacity), so a plot gets
plain numpy views with no copy and no allocation per sample. Timestamps must not decrease: a
sample older than the newest is dropped, unless it is more than ``restart_s`` older, which
means the source restarted its clock (a new simulation): the buffer is cleared first.
"""

from __future__ import annotations

import numpy as np


class RingSeries:
    """The last ``capacity`` samples ``(t, y)`` of a series with ``width`` values each.

    Parameters
    ----------
    capacity : number of samples kept (oldest dropped first).
    width : values per sample (3 for a velocity, 2 for commanded/measured yaw rate).
    restart_s : a timestamp this much older than the newest clears the buffer [s].
    """

    def __init__(self, capacity: int, width: int, restart_s: float = 1.0) -> None:
        if capacity < 1 or width < 1:
            raise ValueError(f"capacity and width must be >= 1, got {capacity}, {width}")
        self.capacity = capacity
        self.width = width
        self.restart_s = restart_s
        self._t = np.zeros(2 * capacity)
        self._y = np.zeros((2 * capacity, width))
        self._count = 0

    def __len__(self) -> int:
        return min(self._count, self.capacity)

    def clear(self) -> None:
        """Forget every sample."""
        self._count = 0

    @property
    def t_last(self) -> float:
        """Timestamp of the newest sample [s]; NaN when empty."""
        if self._count == 0:
            return float("nan")
        return float(self._t[(self._count - 1) % self.capacity])

    def append(self, t: float, values: tuple[float, ...]) -> bool:
        """Add one sample at time ``t`` [s]; returns False when it was dropped (out of order)."""
        if self._count:
            last = self.t_last
            if t < last:
                if last - t <= self.restart_s:
                    return False
                self._count = 0
        cap = self.capacity
        i = self._count % cap
        self._t[i] = self._t[i + cap] = t
        self._y[i] = self._y[i + cap] = values
        self._count += 1
        return True

    def view(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t (n,), y (n, width))``: every stored sample, oldest first (views, do not modify)."""
        n = len(self)
        end = self._count % self.capacity + self.capacity if self._count >= self.capacity else n
        return self._t[end - n : end], self._y[end - n : end]

    def since(self, t_from: float) -> tuple[np.ndarray, np.ndarray]:
        """The stored samples with ``t >= t_from`` [s] (views)."""
        t, y = self.view()
        i = int(np.searchsorted(t, t_from, side="left"))
        return t[i:], y[i:]

    def rate_hz(self, window_s: float) -> float:
        """Samples per second over the last ``window_s`` [s] of the series' own timestamps."""
        if self._count == 0:
            return 0.0
        t, _ = self.since(self.t_last - window_s)
        return (len(t) - 1) / window_s if len(t) > 1 else 0.0
