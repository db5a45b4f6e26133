"""The board's clock on the companion, as the bridge keeps it (docs/real_vehicle.md, Clocks:
TIMESYNC): the ``TIMESYNC`` requests it sent, the answers that echo one of them fed to
:class:`~.timesync.ClockSync`, and camera frames stamped on the companion's clock restamped
onto the board's. A frame is skipped (counted in :attr:`BoardClock.unmapped_frames`) before
the first exchange, and when the estimate moved so that it would not follow the previous
frame: the estimator needs frames in time order."""

from __future__ import annotations

import dataclasses
import math
from collections import deque

from drone_link.mavlink.timesync import ClockMap, ClockSync
from drone_link.messages import ColorImage, DepthImage

REQUESTS_KEPT = 64
"""Recent requests whose answers are accepted (10 Hz: 6.4 s of round trip)."""


class BoardClock:
    """``TIMESYNC`` bookkeeping and frame restamping around :attr:`sync`."""

    def __init__(self) -> None:
        self.sync = ClockSync()
        """The board's clock from the exchanges (companion clock → board time)."""
        self.unmapped_frames = 0
        """Camera frames skipped before the first exchange, or mapped to a board time not
        after the previous frame's (the estimate moved between them)."""
        self._requests_ns: deque[int] = deque(maxlen=REQUESTS_KEPT)
        """``ts1`` [ns, companion clock] of the recent requests (an answer must echo one)."""
        self._t_last_mapped_s = -math.inf

    def requested(self, ts1_ns: int) -> None:
        """A request stamped ``ts1_ns`` [ns, companion clock] was sent."""
        self._requests_ns.append(ts1_ns)

    def on_answer(self, ts1_ns: int, tc1_ns: int, t_received_s: float) -> None:
        """The board's answer ``tc1_ns`` [ns, board clock] to request ``ts1_ns``, received at
        ``t_received_s`` [s, companion clock]; ignored unless it echoes one of ours."""
        if ts1_ns in self._requests_ns:
            self._requests_ns.remove(ts1_ns)
            self.sync.on_exchange(ts1_ns * 1e-9, tc1_ns * 1e-9, t_received_s)

    def restamp(
        self, depth: DepthImage, color: ColorImage, clock_map: ClockMap | None
    ) -> tuple[DepthImage, ColorImage] | None:
        """The frame stamped on the board's clock by ``clock_map`` (:attr:`sync`'s map when
        it was read); None when it is skipped (module docstring)."""
        t_board_s = -math.inf if clock_map is None else clock_map.to_board(color.t)
        if t_board_s <= self._t_last_mapped_s:
            self.unmapped_frames += 1
            return None
        self._t_last_mapped_s = t_board_s
        return dataclasses.replace(depth, t=t_board_s), dataclasses.replace(color, t=t_board_s)
