"""The estimated tilt of the recent control steps, for camera frames that arrive late: the
obstacle avoidance must rotate a frame's points with the roll and pitch it was taken at, not
with today's."""

from __future__ import annotations

from collections import deque

STEPS_KEPT = 100
"""Control steps kept (one second at the bridge's 100 Hz)."""


class TiltHistory:
    """(t, roll, pitch) of the last :data:`STEPS_KEPT` control steps [s of board time, rad]."""

    def __init__(self) -> None:
        self._steps: deque[tuple[float, float, float]] = deque(maxlen=STEPS_KEPT)

    def add(self, t: float, roll: float, pitch: float) -> None:
        """The estimate of the control step at board time ``t`` [s]."""
        self._steps.append((t, roll, pitch))

    def at(self, t: float, roll: float, pitch: float) -> tuple[float, float]:
        """The estimated roll and pitch [rad] of the last control step at or before ``t``
        [s]; ``roll``, ``pitch`` when the history has none."""
        for t_k, roll_k, pitch_k in reversed(self._steps):
            if t_k <= t:
                return roll_k, pitch_k
        return roll, pitch
