"""What fc-sim tells the bridge for evaluation only (``--fc-ground-truth``): its
``LOCAL_POSITION_NED`` (the simulator's truth) as :class:`~drone_link.messages.GroundTruth`, and
its ``Collision N`` status texts as a collision count. A real board's ``LOCAL_POSITION_NED``
is its own estimate (or nothing without GPS or motion capture) and it reports no collisions:
this is never used with one, and nothing here reaches the estimator or the controllers."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from drone_link.frames import rot_z
from drone_link.mavlink.attitude import R_X_PI
from drone_link.messages import GroundTruth

STEP_MATCH_S = 5e-4
"""A truth sample within this of a control step's time [s] is of that step's IMU sample
(``LOCAL_POSITION_NED`` carries milliseconds, ``HIGHRES_IMU`` microseconds)."""


class BoardTruth:
    """The evaluation's view of fc-sim: truth stamped so the score can pair it with the
    estimate of the same time, and the collision count."""

    def __init__(self) -> None:
        self._control_times: deque[float] = deque(maxlen=32)
        """Board times [s] of the last control steps (their estimates are published)."""
        self.collisions = 0
        """fc-sim's collision count (the newest ``Collision N``)."""

    def on_control_step(self, t: float) -> None:
        """A control step ran (and published its estimate) at board time ``t`` [s]."""
        self._control_times.append(t)

    def ground_truth(self, msg: Any, attitude: tuple[float, float, float]) -> GroundTruth:
        """``LOCAL_POSITION_NED`` ``msg`` with the board's roll, pitch, yaw [rad]: position in
        W, velocity in H, stamped with the time of the control step whose IMU sample it is
        of (its own time otherwise)."""
        t = msg.time_boot_ms * 1e-3
        step_t = next((s for s in reversed(self._control_times) if abs(s - t) < STEP_MATCH_S), t)
        roll, pitch, yaw = attitude
        p_W = R_X_PI @ np.array([msg.x, msg.y, msg.z], dtype=float)
        v_H = rot_z(yaw).T @ np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        p, v = p_W.tolist(), v_H.tolist()
        return GroundTruth(
            t=step_t,
            v=(v[0], v[1], v[2]),
            position=(p[0], p[1], p[2]),
            roll=roll,
            pitch=pitch,
            yaw=yaw,
        )

    def on_critical_text(self, text: str) -> None:
        """A critical ``STATUSTEXT``: fc-sim's ``Collision N`` sets the count."""
        count = text.removeprefix("Collision ")
        if count != text and count.isdigit():
            self.collisions = max(self.collisions, int(count))
