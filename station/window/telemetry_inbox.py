"""The one hand-off from background threads (link, haptic loop, simulator) to the GUI thread.

Producers on any thread call the ``post_*`` methods; they never block on the GUI (one short
lock, no Qt). The GUI thread calls :meth:`TelemetryInbox.take` at its refresh rate (30 Hz)
and applies the batch to :class:`station.window.telemetry_model.TelemetryModel`:

* small messages are queued in order in a bounded deque (``capacity``; on overflow the oldest
  go first and :attr:`Batch.overflowed` counts them), except the latest-only topics
  (:data:`LATEST_ONLY`: haptic state at up to 1 kHz, IMU), of which only the newest is
  kept; the drone's status (10-50 Hz) is queued like the rest, so that every mode change
  reaches the model and its observers (the training score starts at the first status out of
  ``landed``, as the score of the log does) however slowly the window refreshes;
* depth and colour frames, link statistics and the force-enable flag keep only the newest;
* error texts are queued (bounded) and end up in the window's log.

Every item is stamped with the station's monotonic clock on arrival (``clock``, explicit).

:class:`LinkPoller` moves what a :class:`station.link_client.LinkClient` has received into the
inbox; the GUI's bridge calls it once per tick (the client's reads never block).
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from drone_link.messages import (
    SMALL_MESSAGES,
    ColorImage,
    DepthImage,
    HapticState,
    Imu,
    Message,
)
from station.window.telemetry_model import Level, LinkHealth, LoopHealth, TelemetryModel

LATEST_ONLY: tuple[type[Message], ...] = (HapticState, Imu)
"""Message types of which the inbox keeps only the newest between two :meth:`take` calls."""


@dataclass
class Batch:
    """Everything posted since the previous :meth:`TelemetryInbox.take`, with arrival times [s]."""

    messages: list[tuple[float, Message]] = field(default_factory=list)
    depth: tuple[float, DepthImage] | None = None
    depth_skipped: list[float] = field(default_factory=list)
    """Drone timestamps of depth frames replaced by a newer one before being taken."""
    color: tuple[float, ColorImage] | None = None
    link: LinkHealth | None = None
    force_enabled: bool | None = None
    loop: LoopHealth | None = None
    errors: list[tuple[float, str]] = field(default_factory=list)
    overflowed: int = 0

    def apply(self, model: TelemetryModel) -> None:
        """Feed the batch into ``model`` (GUI thread), oldest first."""
        for now_s, message in self.messages:
            model.ingest(message, now_s)
        model.count_depth_frames(self.depth_skipped)
        for item in (self.color, self.depth):
            if item is not None:
                model.ingest_frame(item[1], item[0])
        if self.link is not None:
            model.set_link(self.link)
        if self.force_enabled is not None:
            model.set_force_enabled(self.force_enabled)
        if self.loop is not None:
            model.set_loop(self.loop)
        for now_s, text in self.errors:
            model.report(Level.ERROR, text, now_s)
        if self.overflowed:  # the queue was full, so it is not empty
            text = f"display fell behind: {self.overflowed} messages skipped"
            model.report(Level.WARNING, text, self.messages[-1][0])


class TelemetryInbox:
    """Thread-safe mailbox of the station window (see the module docstring)."""

    def __init__(self, capacity: int = 20000, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._messages: collections.deque[tuple[float, Message]] = collections.deque(
            maxlen=capacity
        )
        self._latest: dict[type, tuple[float, Message]] = {}
        self._errors: collections.deque[tuple[float, str]] = collections.deque(maxlen=100)
        self._batch = Batch()

    def post(self, message: Message) -> None:
        """A small message (drone telemetry, the station's own command, haptic state)."""
        now = self._clock()
        with self._lock:
            if isinstance(message, LATEST_ONLY):
                self._latest[type(message)] = (now, message)
            else:
                if len(self._messages) == self._messages.maxlen:
                    self._batch.overflowed += 1
                self._messages.append((now, message))

    def post_frame(self, frame: DepthImage | ColorImage) -> None:
        """A camera frame; replaces a frame of the same kind not yet taken."""
        now = self._clock()
        with self._lock:
            if isinstance(frame, DepthImage):
                if self._batch.depth is not None:
                    self._batch.depth_skipped.append(self._batch.depth[1].t)
                self._batch.depth = (now, frame)
            else:
                self._batch.color = (now, frame)

    def post_link(self, stats: LinkHealth) -> None:
        """The newest link statistics (e.g. :meth:`station.link_client.LinkClient.stats`)."""
        with self._lock:
            self._batch.link = stats

    def post_force_enabled(self, on: bool) -> None:
        """Whether the haptic loop currently renders forces."""
        with self._lock:
            self._batch.force_enabled = bool(on)

    def post_loop(self, status: LoopHealth) -> None:
        """The newest status of the haptic loop (rate, jitter, real-time)."""
        with self._lock:
            self._batch.loop = status

    def post_error(self, text: str) -> None:
        """An error for the operator (shown in the window's log, never as a traceback)."""
        now = self._clock()
        with self._lock:
            self._errors.append((now, str(text)))

    def take(self) -> Batch:
        """Everything posted since the previous call (the GUI thread's side)."""
        with self._lock:
            batch = self._batch
            self._batch = Batch()
            batch.messages = list(self._messages)
            self._messages.clear()
            latest = sorted(self._latest.values(), key=lambda item: item[0])
            self._latest.clear()
            batch.errors = list(self._errors)
            self._errors.clear()
        batch.messages.extend(latest)
        return batch


class _Received(Protocol):
    @property
    def message(self) -> object: ...


class TelemetrySource(Protocol):
    """The reading side of :class:`station.link_client.LinkClient`."""

    def drain(self) -> Sequence[_Received]: ...

    def latest(self, topic: str) -> _Received | None: ...

    def stats(self) -> LinkHealth: ...


class LinkPoller:
    """Each call: the small messages drained from ``source`` (telemetry only: link-control
    messages such as heartbeats stay out) and its newest depth and colour frames when new,
    posted into the inbox; its statistics every ``stats_every`` calls (the first included),
    since ``LinkClient.stats`` scans its rate and latency windows and the panel showing them
    needs no 30 Hz (the model judges a lost link from message arrival on its own)."""

    def __init__(self, source: TelemetrySource, stats_every: int = 6) -> None:
        if stats_every < 1:
            raise ValueError(f"stats_every must be >= 1, got {stats_every}")
        self.source = source
        self.stats_every = stats_every
        self._calls = 0
        self._frames: dict[str, _Received] = {}

    def __call__(self, inbox: TelemetryInbox) -> None:
        for item in self.source.drain():
            if isinstance(item.message, SMALL_MESSAGES):
                inbox.post(item.message)
        for topic in (DepthImage.TOPIC, ColorImage.TOPIC):
            received = self.source.latest(topic)
            if received is not None and received is not self._frames.get(topic):
                self._frames[topic] = received
                frame = received.message
                if isinstance(frame, DepthImage | ColorImage):
                    inbox.post_frame(frame)
        if self._calls % self.stats_every == 0:
            inbox.post_link(self.source.stats())
        self._calls += 1
