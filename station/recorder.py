"""The station's recorder logic: drone telemetry and station messages into one flight log.

Drone messages carry the drone's clock (simulated time on the simulator); the haptic process
stamps :class:`~drone_link.messages.HapticState` and :class:`~drone_link.messages.Command` with
the station's wall clock. A flight log has one time base (docs/recording.md), the drone's, so
station times are mapped by :class:`DroneClock`:

    t_drone ≈ t_station + offset,   offset = max over the last ``window_s`` of (t − t_recv)

over the drone messages of the flight log's types (``t`` their drone time, ``t_recv`` the
recorder's wall time at receipt; the link heartbeat carries the drone's wall clock and is left
out): the least-delayed message bounds the offset best, and the window follows a
simulator that runs slower than real time. Station messages that arrive before the first drone
message wait (bounded); if no drone message ever arrives they are written on the station's
wall clock and the ``recorder`` metadata says so. A recorder without a drone
(``drone=False``) writes station messages on the station's wall clock [s, Unix] right away.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Iterable

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import MESSAGE_BY_TOPIC, ColorImage, DepthImage, Message
from station.link_client import Received


def _loggable(message: Message) -> bool:
    """True for the flight log's message types (the link heartbeat, on the wall clock, is not)."""
    return MESSAGE_BY_TOPIC.get(type(message).TOPIC) is type(message)


class DroneClock:
    """Sliding-window maximum of ``t_drone − t_recv`` [s] (a monotonic deque, O(1) amortised)."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._max: collections.deque[tuple[float, float]] = collections.deque()

    def observe(self, t_drone: float, t_recv: float) -> None:
        """One drone message of time ``t_drone`` received at station wall time ``t_recv``."""
        value = t_drone - t_recv
        q = self._max
        while q and q[-1][1] <= value:
            q.pop()
        q.append((t_recv, value))
        while q[0][0] < t_recv - self.window_s:
            q.popleft()

    @property
    def offset(self) -> float | None:
        """Drone time − station wall time [s] (None before the first observation)."""
        return self._max[0][1] if self._max else None


class Recorder:
    """Writes what the link and the haptic process deliver; call :meth:`close` at the end.

    Counters: ``written`` per topic, ``skipped`` per topic (messages the flight log has no
    schema for, e.g. the link heartbeat, or mapped before the drone's time 0), ``dropped``
    (station messages pushed out of the pre-drone buffer of ``pending_limit``).
    """

    def __init__(
        self,
        writer: FlightLogWriter,
        clock: DroneClock | None = None,
        pending_limit: int = 20_000,
        drone: bool = True,
    ) -> None:
        self.writer = writer
        self.clock = clock if clock is not None else DroneClock()
        self.drone = drone
        self._pending: collections.deque[Message] = collections.deque(maxlen=pending_limit)
        self.written: collections.Counter[str] = collections.Counter()
        self.skipped: collections.Counter[str] = collections.Counter()
        self.dropped = 0

    def add_received(self, items: Iterable[Received]) -> None:
        """Drone messages and frames from :meth:`LinkClient.drain` / ``drain_frames``."""
        for item in items:
            message = item.message
            if isinstance(message, DepthImage | ColorImage) or _loggable(message):
                self.clock.observe(message.t, item.t_recv)
            if isinstance(message, DepthImage):
                if self.writer.write_depth(message):
                    self.written[item.topic] += 1
            elif isinstance(message, ColorImage):
                if self.writer.write_color(message):
                    self.written[item.topic] += 1
            else:
                self._write(message, message.t)
        if self._pending and self.clock.offset is not None:
            self._flush_pending(self.clock.offset)

    def add_station(self, messages: Iterable[Message]) -> None:
        """Station messages stamped with the station's wall clock (haptic state, commands)."""
        offset = self.clock.offset if self.drone else 0.0
        for message in messages:
            if offset is None:
                if len(self._pending) == self._pending.maxlen:
                    self.dropped += 1
                self._pending.append(message)
            else:
                self._write(message, message.t + offset)

    def _flush_pending(self, offset: float) -> None:
        pending, self._pending = self._pending, collections.deque(maxlen=self._pending.maxlen)
        for message in pending:
            self._write(message, message.t + offset)

    def _write(self, message: Message, t: float) -> None:
        if not (_loggable(message) and t >= 0.0):
            self.skipped[type(message).TOPIC] += 1
            return
        self.writer.write(message if t == message.t else dataclasses.replace(message, t=t))
        self.written[type(message).TOPIC] += 1

    def close(self) -> dict[str, str]:
        """Write what still waits, the ``recorder`` metadata, and close; returns that record."""
        time_base = "drone" if self.drone else "station wall clock"
        if self._pending:
            time_base = "station wall clock (no drone message received)"
            self._flush_pending(0.0)
        record = {
            "time_base": time_base,
            "clock_offset_s": repr(self.clock.offset),
            "written": ",".join(f"{k}={v}" for k, v in sorted(self.written.items())),
            "skipped": ",".join(f"{k}={v}" for k, v in sorted(self.skipped.items())),
            "dropped_before_drone_time": str(self.dropped),
        }
        self.writer.add_metadata("recorder", record)
        self.writer.close()
        return record
