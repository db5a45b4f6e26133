"""The station's recorder logic: drone telemetry and station messages into one flight log.

Time bases (docs/recording.md). Every message is stamped at its source: drone messages with the
drone's clock (simulated time on the simulator), the haptic process's
:class:`~drone_link.messages.HapticState`, :class:`~drone_link.messages.Command` and
:class:`~drone_link.messages.ModeRequest` with the station's wall clock [s, Unix]. The log's
time axis is the drone's: a drone message is written at its own ``t``; a station message
stamped ``w`` is written at the drone time the station had heard by ``w``,

    t_log = D(w),   D piecewise linear through (t_recv, t_drone) of the drone messages,

``t_recv`` the recorder's wall time at receipt (:class:`DroneClock`). ``D`` never decreases,
follows a simulator slower than real time, and keeps the station's own stamp as MCAP
``publish_time``. Station messages wait until a drone message received after their stamp
gives ``D(w)``; after ``hold_s`` of drone silence they are written at the newest drone time
heard, which is ``D(w)`` then.

Order. Messages wait ``reorder_s`` of drone time (and behind the drone time heard ``reorder_s``
of wall time ago) in a heap and are written in log-time order,
so the writer's chunks are about a second long and do not overlap: a message that comes later
still (a starved haptic process) is written at the log time written last, and one older than
the last one of its topic at that one's time, each with its own stamp as ``publish_time``.
Frames keep their time.

The 1 kHz haptic states of each delivery (one poll of the recorder, ≈ 50 states) are written
as one ``hapteleop.HapticStateBatch`` message (:meth:`FlightLogWriter.write_haptic_batch`). A
recorder without a drone (``drone=False``) writes on the station's wall clock right away; one
whose drone never speaks writes the station messages on the station's wall clock at
:meth:`close`, and its ``recorder`` metadata says so.
"""

from __future__ import annotations

import bisect
import collections
import dataclasses
import functools
import heapq
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from drone_link.flightlog import FlightLogWriter, RecordingError
from drone_link.link.protocol import DRONE_TO_STATION, RawFields
from drone_link.messages import (
    MESSAGE_BY_TOPIC,
    CameraInfo,
    ColorImage,
    DepthImage,
    HapticState,
    Message,
)
from station.link_client import Received


def _loggable(cls: type[Message]) -> bool:
    """True for the flight log's message types (the link heartbeat, on the wall clock, is not)."""
    return MESSAGE_BY_TOPIC.get(cls.TOPIC) is cls


RAW_TOPICS = frozenset(
    topic
    for topic, cls in MESSAGE_BY_TOPIC.items()
    if topic in DRONE_TO_STATION.small and cls is not CameraInfo
)
"""The drone's topics the recorder takes from the link as received
(:class:`~drone_link.link.protocol.RawFields`, ``ClientConfig.raw_topics``) and writes with
:meth:`FlightLogWriter.write_fields`: the same JSON as of the typed message, without
building it. The camera description comes typed (``FlightLogWriter.write`` adds its
Foxglove copy); the link heartbeat is not logged."""


class DroneClock:
    """The drone time heard by the station: samples ``(t_recv, t_drone)`` [s] of the newest
    drone message of each write, kept for ``window_s`` of ``t_recv``, both non-decreasing."""

    def __init__(self, window_s: float = 5.0) -> None:
        self.window_s = window_s
        self._recv: list[float] = []
        self._drone: list[float] = []

    def observe(self, t_drone: float, t_recv: float) -> None:
        """The newest drone message of time ``t_drone``, received at station wall time
        ``t_recv``."""
        if self._recv:
            t_recv = max(t_recv, self._recv[-1])
            t_drone = max(t_drone, self._drone[-1])
        self._recv.append(t_recv)
        self._drone.append(t_drone)
        if self._recv[0] < t_recv - self.window_s and len(self._recv) > 64:
            cut = bisect.bisect_left(self._recv, t_recv - self.window_s)
            del self._recv[:cut], self._drone[:cut]

    @property
    def heard_until(self) -> float | None:
        """Station wall time [s] of the newest sample (None before the first)."""
        return self._recv[-1] if self._recv else None

    @property
    def latest(self) -> float | None:
        """The newest drone time heard [s] (None before the first sample)."""
        return self._drone[-1] if self._drone else None

    def to_drone(self, w: float) -> float:
        """``D(w)``: the drone time heard by station wall time ``w`` [s], interpolated between
        samples, the newest after the last one, extended back at rate 1 before the first one
        (older than the window). Needs one sample."""
        recv, drone = self._recv, self._drone
        i = bisect.bisect_right(recv, w)
        if i == 0:
            return drone[0] - (recv[0] - w)
        if i == len(recv):
            return drone[-1]
        r0, r1 = recv[i - 1], recv[i]
        return drone[i - 1] + (drone[i] - drone[i - 1]) * (w - r0) / (r1 - r0)


@dataclasses.dataclass(frozen=True)
class _Waiting:
    """What waits for the drone clock: one command or mode request (``message``), or the
    haptic states of one delivery (``states``); ``stamps`` their station times [s]."""

    stamps: list[float]
    message: Message | None = None
    states: Sequence[Mapping[str, Any]] | None = None


class Recorder:
    """Writes what the link and the haptic process deliver; call :meth:`write_ready` after each
    delivery and :meth:`close` at the end.

    Counters: ``written`` per topic (messages; haptic states one by one), ``skipped`` per topic
    (messages the flight log has no schema for, e.g. the link heartbeat, or before the drone's
    time 0), ``dropped`` (station messages pushed out of ``pending_limit`` before the first
    drone message), ``reordered`` (drone messages older than their topic's last one),
    ``late`` per topic (messages that came more than ``reorder_s`` late: small ones written
    at the time written last, so the log stays in time order; frames at their own time),
    ``haptic_lost`` (haptic states that never reached the recorder, see :meth:`add_haptic`).
    """

    def __init__(
        self,
        writer: FlightLogWriter,
        clock: DroneClock | None = None,
        *,
        drone: bool = True,
        reorder_s: float = 0.1,
        hold_s: float = 0.5,
        pending_limit: int = 20_000,
    ) -> None:
        self.writer = writer
        self.clock = clock if clock is not None else DroneClock()
        self.drone = drone
        self.reorder_s = reorder_s
        self.hold_s = hold_s
        self.pending_limit = pending_limit
        self._waiting: collections.deque[_Waiting] = collections.deque()
        self._n_waiting = 0
        self._heap: list[tuple[float, int, str, Callable[[float], None], int]] = []
        """(log time, arrival order, topic, writer, messages or states it writes)."""
        self._order = itertools.count()
        self._last_t: dict[str, float] = {}
        self.written: collections.Counter[str] = collections.Counter()
        self.skipped: collections.Counter[str] = collections.Counter()
        self.dropped = 0
        self.reordered = 0
        self.late: collections.Counter[str] = collections.Counter()
        self.haptic_lost = 0
        self._written_t = -math.inf

    # --- input -----------------------------------------------------------------------------
    def add_received(self, items: Iterable[Received]) -> None:
        """Drone messages and frames from :meth:`LinkClient.drain` / ``drain_frames``."""
        newest: Received | None = None
        for item in items:
            message = item.message
            if isinstance(message, DepthImage | ColorImage):
                self._push(message.t, message.TOPIC, functools.partial(self._frame, message))
            else:
                cls = message.cls if isinstance(message, RawFields) else type(message)
                if not _loggable(cls):
                    self.skipped[cls.TOPIC] += 1
                    continue
                t = self._monotonic(cls.TOPIC, message.t)
                self.reordered += t != message.t
                self._push(t, cls.TOPIC, functools.partial(self._write, message))
            if newest is None or message.t >= newest.message.t:
                newest = item
        if newest is not None and self.drone:
            self.clock.observe(newest.message.t, newest.t_recv)

    def add_station(self, messages: Iterable[Message]) -> None:
        """Station messages (commands, mode requests) stamped with the station's wall clock;
        each is written on its own."""
        for message in messages:
            self._wait(_Waiting([message.t], message=message))

    def add_haptic(self, states: Sequence[Mapping[str, Any]], lost: int = 0) -> None:
        """Consecutive haptic states as the haptic process sends them (``HapticState.to_dict``
        layout, stamped with the station's wall clock): written as one batch message;
        ``lost``: states the haptic process sent before them that never arrived (counted)."""
        self.haptic_lost += lost
        try:
            stamps = [float(s["t"]) for s in states]
        except (KeyError, TypeError, ValueError):  # not from the haptic process: never written
            self.skipped[HapticState.TOPIC] += len(states)
            return
        if stamps:
            self._wait(_Waiting(stamps, states=states))

    def _wait(self, item: _Waiting) -> None:
        """Queue ``item`` until :meth:`write_ready` places it. Only before the first drone
        message is the queue bounded (``pending_limit``, the oldest dropped and counted): once
        the drone's time is known every item is placed within ``hold_s``, so a backlog (a
        recorder that was starved for a while) is written in full."""
        self._waiting.append(item)
        self._n_waiting += len(item.stamps)
        if self.clock.heard_until is not None or not self.drone:
            return
        while self._n_waiting > self.pending_limit:
            gone = self._waiting.popleft()
            self._n_waiting -= len(gone.stamps)
            self.dropped += len(gone.stamps)

    # --- output ----------------------------------------------------------------------------
    def write_ready(self, now: float) -> None:
        """Place the station messages whose drone time is known (or that waited ``hold_s``)
        and write, in log-time order, what is older than both ``reorder_s`` before the newest
        drone time heard and the drone time heard ``reorder_s`` of wall time ago (so that
        station messages still on their way are not passed when the drone's time jumps);
        everything up to the newest drone time heard after ``hold_s`` of drone silence."""
        if not self.drone:
            self._place_waiting(lambda w: w, math.inf)
            self._write_heap(math.inf)
            return
        heard = self.clock.heard_until
        if heard is None:
            return
        silent = now - heard > self.hold_s
        self._place_waiting(self.clock.to_drone, math.inf if silent else heard)
        latest = self.clock.latest
        assert latest is not None
        if silent:
            self._write_heap(latest)
        else:  # a jump of the drone's time (a simulator catching up) holds back as well
            recent = self.clock.to_drone(heard - self.reorder_s)
            self._write_heap(min(latest - self.reorder_s, recent))

    def _place_waiting(self, to_log: Callable[[float], float], upto_w: float) -> None:
        while self._waiting and self._waiting[0].stamps[-1] <= upto_w:
            item = self._waiting.popleft()
            self._n_waiting -= len(item.stamps)
            message = item.message
            topic = HapticState.TOPIC if message is None else type(message).TOPIC
            times = [self._monotonic(topic, to_log(w)) for w in item.stamps]
            if message is not None:
                self._push(times[0], topic, functools.partial(self._write, message))
            elif item.states is not None:
                write = functools.partial(self._write_batch, item.states, times)
                self._push(times[0], topic, write, len(times))

    def _monotonic(self, topic: str, t: float) -> float:
        t = max(t, self._last_t.get(topic, -math.inf))
        self._last_t[topic] = t
        return t

    def _push(self, t: float, topic: str, write: Callable[[float], None], n: int = 1) -> None:
        heapq.heappush(self._heap, (t, next(self._order), topic, write, n))

    def _write_heap(self, upto_t: float, out_of_time: Callable[[], bool] | None = None) -> None:
        """Write the heap up to ``upto_t`` (or until ``out_of_time()``, checked every 100
        writes); a message older than what was written already (it came later than
        ``reorder_s``) is written at that time, counted in ``late``."""
        heap = self._heap
        n = 0
        while heap and heap[0][0] <= upto_t:
            n += 1
            if out_of_time is not None and n % 100 == 0 and out_of_time():
                return
            t, _, topic, write, _ = heapq.heappop(heap)
            if t < self._written_t:
                self.late[topic] += 1
                t = self._written_t
            write(t)
            self._written_t = t

    def _write(self, message: Message | RawFields, t: float) -> None:
        publish_t = None if t == message.t else message.t
        try:
            if isinstance(message, RawFields):
                topic = message.cls.TOPIC
                fields = message.fields if publish_t is None else {**message.fields, "t": t}
                self.writer.write_fields(message.cls, fields, publish_t=publish_t)
            else:
                topic = type(message).TOPIC
                moved = message if publish_t is None else dataclasses.replace(message, t=t)
                self.writer.write(moved, publish_t=publish_t)
        except RecordingError:  # before the drone's time 0, a time that is not finite, a value
            # of a raw message that is not JSON
            self.skipped[topic] += 1
            return
        self.written[topic] += 1

    def _write_batch(
        self, states: Sequence[Mapping[str, Any]], times: list[float], t: float
    ) -> None:
        topic = HapticState.TOPIC
        if t > times[0]:
            times = [max(x, t) for x in times]
        if times[0] < 0.0:
            keep = [i for i, t in enumerate(times) if t >= 0.0]
            self.skipped[topic] += len(states) - len(keep)
            states, times = [states[i] for i in keep], [times[i] for i in keep]
            if not states:
                return
        try:
            self.writer.write_haptic_batch(states, times)
        except RecordingError:  # a state the haptic process should not have sent
            self.skipped[topic] += len(states)
            return
        self.written[topic] += len(states)

    def _frame(self, frame: DepthImage | ColorImage, _t_log: float) -> None:
        # a frame keeps its own stamp, whatever time the heap writes it at
        if isinstance(frame, DepthImage):
            kept = self.writer.write_depth(frame)
        else:
            kept = self.writer.write_color(frame)
        if kept:
            self.written[frame.TOPIC] += 1

    def close(
        self,
        link_counts: Mapping[str, int] | None = None,
        *,
        out_of_time: Callable[[], bool] = lambda: False,
    ) -> dict[str, str]:
        """Write what still waits, the ``recorder`` metadata, and close; returns that record.
        ``link_counts``: the drone link's ``lost`` (missing from the drone's sequence: its
        send queue for this subscriber overflowed) and ``overflowed`` (pushed out of the link
        client's buffer undrained) messages, recorded as ``link_lost`` and
        ``link_overflowed``. Once ``out_of_time()`` (checked every 100 writes) the rest is
        left out, counted per topic (haptic states one by one) in ``unwritten_at_close``, so
        that a recorder far behind still closes a complete file before it is killed."""
        time_base = "drone" if self.drone else "station wall clock"
        if self.clock.heard_until is None and self.drone:
            if self._waiting:
                time_base = "station wall clock (no drone message received)"
            self._place_waiting(lambda w: w, math.inf)
        else:
            self._place_waiting(self.clock.to_drone if self.drone else lambda w: w, math.inf)
        self._write_heap(math.inf, out_of_time)
        unwritten: collections.Counter[str] = collections.Counter()
        for _, _, topic, _, n in self._heap:
            unwritten[topic] += n
        record = {
            "time_base": time_base,
            "clock_latest_drone_s": repr(self.clock.latest),
            "written": ",".join(f"{k}={v}" for k, v in sorted(self.written.items())),
            "skipped": ",".join(f"{k}={v}" for k, v in sorted(self.skipped.items())),
            "dropped_before_drone_time": str(self.dropped),
            "reordered": str(self.reordered),
            "late": ",".join(f"{k}={v}" for k, v in sorted(self.late.items())),
            "haptic_lost": str(self.haptic_lost),
            "unwritten_at_close": ",".join(f"{k}={v}" for k, v in sorted(unwritten.items())),
        }
        if link_counts is not None:
            record["link_lost"] = str(link_counts["lost"])
            record["link_overflowed"] = str(link_counts["overflowed"])
        self.writer.add_metadata("recorder", record)
        self.writer.close()
        return record
