"""Station side of the drone link (docs/protocol.md).

One background thread owns both sockets: it streams the newest operator
:class:`~drone_link.messages.Command` at a fixed rate (100 Hz) with a heartbeat (10 Hz) and
the queued mode requests on the PUSH socket, and receives the drone's PUB stream. Consumers on
any thread (the GUI, a plotter) read without blocking:

* :meth:`LinkClient.latest` — the newest message or frame of a topic (frames are kept
  newest-only, never queued);
* :meth:`LinkClient.drain` — every small message received since the previous call, from a
  bounded ring buffer (overflow is counted, oldest lost first), with the drone's timestamps;
  :meth:`LinkClient.drain_frames` the same for frames when ``frame_history`` > 0 (recorder);
* :meth:`LinkClient.stats` — link lost (no telemetry for 0.5 s), per-topic rates, one-way
  latency percentiles, sequence-gap loss and drop counts.

A command not refreshed by :meth:`LinkClient.set_command` within ``command_timeout_s`` stops
being sent, so a dead producer makes the drone hold hover (its 200 ms watchdog) instead of
flying on. With ``send_commands=False`` the client only listens (recorder, monitors).
"""

from __future__ import annotations

import bisect
import collections
import itertools
import math
import os
import queue
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import zmq

from drone_link.link.control import DroneHeartbeat, StationHeartbeat
from drone_link.link.endpoints import Endpoints
from drone_link.link.errors import ProtocolError
from drone_link.link.link_delay import LinkDelay, LinkDelayEstimator
from drone_link.link.protocol import (
    DRONE_TO_STATION,
    Image,
    RawFields,
    Sequencer,
    decode,
    encode_message,
)
from drone_link.link.security import ClientSecurity, apply_client
from drone_link.messages import Command, LinkTiming, Message, ModeRequest, ModeRequestKind
from station.errors import StationError


class LinkClientError(StationError):
    """The client cannot be used as asked (not started, already stopped, bad configuration)."""


def _arrival(entry: tuple[float, float]) -> float:
    return entry[0]


@dataclass(frozen=True)
class ClientConfig:
    """Rates [Hz], timeouts [s] and buffer sizes of :class:`LinkClient`."""

    command_rate_hz: float = 100.0
    heartbeat_hz: float = 10.0
    lost_after_s: float = 0.5
    """No telemetry for this long → ``link_lost``."""
    command_timeout_s: float = 0.2
    """A command older than this (since :meth:`LinkClient.set_command`) is no longer sent."""
    mode_retry_s: float = 1.0
    """A mode request that cannot be sent yet (drone not connected) is retried this long [s]."""
    history: int = 20000
    """Capacity of the :meth:`LinkClient.drain` ring buffer [messages]."""
    frame_history: int = 0
    """Capacity of the :meth:`LinkClient.drain_frames` ring buffer [frames]; 0 (display use):
    frames are kept newest-only. A recorder sets a few seconds' worth (e.g. 90)."""
    stats_window_s: float = 2.0
    """Window of the rates and latency percentiles of :meth:`LinkClient.stats`."""
    send_commands: bool = True
    """False: telemetry only, no command socket (recorder, monitors)."""
    topics: tuple[str, ...] = ("",)
    """Subscription prefixes ("" = everything; loss counting needs everything)."""
    rcvhwm: int = 200
    """Receive high-water mark [messages] (bounds memory if the I/O thread is starved)."""
    receive_budget_s: float = 0.002
    """Most time [s] spent reading telemetry per wake-up of the I/O thread, so a backlog of
    frames to decode never holds up the commands and heartbeats that are due."""
    max_message_bytes: int = 64 << 20
    """``ZMQ_MAXMSGSIZE`` of the telemetry socket (a larger message drops the connection)."""
    raw_topics: frozenset[str] = frozenset()
    """Small-message topics delivered as :class:`~drone_link.link.protocol.RawFields` (the
    fields as received, not built into typed messages: the recorder, which writes them as
    they came; :func:`~drone_link.link.protocol.decode`)."""

    def __post_init__(self) -> None:
        if min(self.command_rate_hz, self.heartbeat_hz, self.lost_after_s) <= 0:
            raise LinkClientError("rates and lost_after_s must be positive")
        if self.receive_budget_s <= 0:
            raise LinkClientError("receive_budget_s must be positive")
        if self.history < 1 or self.frame_history < 0:
            raise LinkClientError("history must be at least 1 and frame_history at least 0")
        unknown = set(self.raw_topics) - DRONE_TO_STATION.small.keys()
        if unknown:
            raise LinkClientError(
                f"raw_topics must be small telemetry topics, not {sorted(unknown)}"
            )


@dataclass(frozen=True)
class Received:
    """One received message with its envelope: ``stamp`` the drone's send wall time [s],
    ``t_recv`` this station's receive wall time [s]; ``message.t`` the drone's source time."""

    topic: str
    message: Message | Image | RawFields
    seq: int
    stamp: float
    t_recv: float

    @property
    def latency_s(self) -> float:
        """One-way latency [s] by wall clocks (meaningful on loopback or with synced clocks)."""
        return self.t_recv - self.stamp


@dataclass(frozen=True)
class LinkStats:
    """Snapshot of the link as seen by the station."""

    link_lost: bool
    age_s: float
    """Time since the last telemetry message [s]; inf before the first."""
    received: int
    lost: int
    """Messages missing from the drone's sequence (gaps)."""
    dropped: int
    """Messages received but not decodable."""
    overflowed: int
    """Messages (and frames, with ``frame_history``) pushed out of a ring buffer undrained."""
    commands_sent: int
    """Commands and mode requests sent."""
    commands_unsent: int
    """Commands and mode requests not sent: the drone was not connected or the queue was full."""
    rates_hz: Mapping[str, float]
    latency_p50_s: float
    latency_p99_s: float
    """Percentiles of :attr:`Received.latency_s` in the window; NaN without messages."""
    drone: DroneHeartbeat | None
    """The newest drone heartbeat (its drop counters and command latency)."""
    delay: LinkDelay
    """Round trip, clock offset, one-way delays and jitter from the heartbeat exchanges
    (:mod:`drone_link.link.link_delay`); valid in any station process on the host whose
    heartbeats the drone echoes (the commanding one)."""

    def timing(self, t: float) -> LinkTiming | None:
        """The figures as a recordable message stamped ``t`` (None before any exchange)."""
        d = self.delay
        if d.samples == 0:
            return None
        return LinkTiming(
            t=t,
            samples=d.samples,
            rtt_p50_s=d.rtt_p50_s,
            rtt_p99_s=d.rtt_p99_s,
            offset_s=d.offset_s,
            uplink_p50_s=d.uplink_p50_s,
            downlink_p50_s=d.downlink_p50_s,
            jitter_s=d.jitter_s,
            uplink_loss=self.uplink_loss,
            downlink_loss=self.downlink_loss,
        )

    @property
    def downlink_loss(self) -> float:
        """Share of the drone's messages that never arrived (0–1)."""
        total = self.received + self.lost
        return self.lost / total if total else 0.0

    @property
    def uplink_loss(self) -> float:
        """Share of the station's messages the drone never received (0–1), from its heartbeat."""
        if self.drone is None:
            return 0.0
        total = self.drone.accepted + self.drone.uplink_lost
        return self.drone.uplink_lost / total if total else 0.0


def _random_sender() -> int:
    return int.from_bytes(os.urandom(4), "little")


class LinkClient:
    """Connection of one station process to one drone; use as a context manager or
    :meth:`start` / :meth:`stop`. ``clock`` is monotonic [s], ``wall`` gives stamps [s]."""

    def __init__(
        self,
        endpoints: Endpoints,
        *,
        config: ClientConfig | None = None,
        security: ClientSecurity | None = None,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self.endpoints = endpoints
        self.config = config or ClientConfig()
        self._security = security
        self._clock, self._wall = clock, wall
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._modes: queue.SimpleQueue[tuple[ModeRequestKind, float]] = queue.SimpleQueue()
        self._unsent_modes: list[tuple[ModeRequestKind, float]] = []
        self._command: tuple[Command, float] | None = None
        self._sequencer = Sequencer(_random_sender())
        self._ring: collections.deque[Received] = collections.deque(maxlen=self.config.history)
        self._frame_ring: collections.deque[Received] = collections.deque(
            maxlen=self.config.frame_history
        )
        self._latest: dict[str, Received] = {}
        self._arrival_flags: dict[str, tuple[np.ndarray, int]] = {}
        self._times: dict[str, collections.deque[float]] = {}
        self._latency: collections.deque[tuple[float, float]] = collections.deque(maxlen=20000)
        """(arrival on the monotonic clock [s], latency [s]) of the newest messages."""
        self._last_rx = -math.inf
        self._last_seq: dict[int, int] = {}
        self._delay = LinkDelayEstimator()
        self._beat_echo = (0.0, 0.0)
        """(t, receive wall time) of the newest drone heartbeat, echoed in ours."""
        self._n = dict.fromkeys(("received", "lost", "dropped", "overflowed", "sent", "unsent"), 0)

    # --- lifecycle -------------------------------------------------------------------------
    def start(self) -> LinkClient:
        """Connect and start the I/O thread."""
        if self._thread is not None:
            raise LinkClientError("the link client was already started")
        ready = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(ready,), name="hapteleop-link", daemon=True
        )
        self._thread.start()
        ready.wait(5.0)
        if self._error is not None:
            raise LinkClientError(f"cannot connect to {self.endpoints.host}: {self._error}")
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the I/O thread and close the sockets (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def __enter__(self) -> LinkClient:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- operator side ---------------------------------------------------------------------
    def set_command(self, command: Command) -> None:
        """Make ``command`` the one streamed at ``command_rate_hz`` (thread-safe)."""
        self._command = (command, self._clock())

    def request_mode(self, request: ModeRequestKind) -> None:
        """Queue a mode request; sent within one command period, retried for
        ``mode_retry_s`` while the drone is not connected (thread-safe)."""
        if not self.config.send_commands:
            raise LinkClientError("this link client was started without a command socket")
        self._modes.put((ModeRequestKind(request), self._clock()))

    # --- consumers -------------------------------------------------------------------------
    def flag_arrivals(self, topic: str, flags: np.ndarray, index: int) -> None:
        """From now on the I/O thread sets ``flags[index]`` to 1.0 after each message on
        ``topic`` is in :meth:`latest` (the consumer clears it before it reads): a compiled
        loop that runs without the GIL polls it (the haptic process)."""
        with self._lock:
            self._arrival_flags[topic] = (flags, index)

    def latest(self, topic: str) -> Received | None:
        """The newest message or frame received on ``topic`` (not removed)."""
        with self._lock:
            return self._latest.get(topic)

    def drain(self) -> list[Received]:
        """Every small message received since the previous call, oldest first."""
        with self._lock:
            out = list(self._ring)
            self._ring.clear()
        return out

    def drain_frames(self) -> list[Received]:
        """The frames received since the previous call, oldest first, at most
        ``frame_history`` of them (always empty with the default 0)."""
        with self._lock:
            out = list(self._frame_ring)
            self._frame_ring.clear()
        return out

    @property
    def thread_id(self) -> int | None:
        """The OS thread id of the I/O thread (None before :meth:`start`), e.g. to give it a
        scheduling class."""
        return self._thread.native_id if self._thread is not None else None

    @property
    def link_lost(self) -> bool:
        """True when no telemetry arrived for ``lost_after_s`` (or none yet)."""
        return self._clock() - self._last_rx > self.config.lost_after_s

    def delay(self) -> LinkDelay:
        """The link's timing from the heartbeat exchanges alone (far cheaper than
        :meth:`stats`, which also goes over every topic's rate and latency window)."""
        with self._lock:
            return self._delay.snapshot()

    def stats(self, *, rates: bool = True) -> LinkStats:
        """A snapshot of the link's health (cheap; call at GUI rate). ``rates=False`` leaves
        out the costly part, the per-topic rates and the latency percentiles (empty and NaN):
        the counters and the timing are there (the recorder's once-a-second timing)."""
        now = self._clock()
        window = self.config.stats_window_s
        rates_hz: dict[str, float] = {}
        recent: list[float] = []
        with self._lock:
            if rates:  # both rings are in arrival order: bisected, not scanned
                for topic, times in self._times.items():
                    rates_hz[topic] = (
                        len(times) - bisect.bisect_left(times, now - window)
                    ) / window
                first = bisect.bisect_left(self._latency, now - window, key=_arrival)
                recent = [lat for _, lat in itertools.islice(self._latency, first, None)]
            counts = dict(self._n)
            beat = self._latest.get(DroneHeartbeat.TOPIC)
            delay = self._delay.snapshot()
        p50 = p99 = math.nan
        if recent:
            p50, p99 = (float(v) for v in np.percentile(recent, [50, 99]))
        return LinkStats(
            link_lost=now - self._last_rx > self.config.lost_after_s,
            age_s=now - self._last_rx,
            received=counts["received"],
            lost=counts["lost"],
            dropped=counts["dropped"],
            overflowed=counts["overflowed"],
            commands_sent=counts["sent"],
            commands_unsent=counts["unsent"],
            rates_hz=rates_hz,
            latency_p50_s=p50,
            latency_p99_s=p99,
            drone=beat.message if beat and isinstance(beat.message, DroneHeartbeat) else None,
            delay=delay,
        )

    # --- I/O thread ------------------------------------------------------------------------
    def _open(self, context: zmq.Context) -> tuple[zmq.Socket, zmq.Socket | None]:
        sub = context.socket(zmq.SUB)
        sub.linger = 0
        sub.rcvhwm = self.config.rcvhwm
        sub.maxmsgsize = self.config.max_message_bytes
        push = None
        if self.config.send_commands:
            push = context.socket(zmq.PUSH)
            push.linger = 0
            push.sndhwm = 10
            push.immediate = True
        for sock in (sub, push):
            if sock is not None and self._security is not None:
                apply_client(sock, self._security)
        for prefix in self.config.topics:
            sub.setsockopt(zmq.SUBSCRIBE, prefix.encode())
        sub.connect(self.endpoints.telemetry_url)
        if push is not None:
            push.connect(self.endpoints.command_url)
        return sub, push

    def _run(self, ready: threading.Event) -> None:
        context = zmq.Context()
        try:
            sub, push = self._open(context)
        except zmq.ZMQError as exc:
            self._error = exc
            ready.set()
            context.destroy(linger=0)
            return
        ready.set()
        poller = zmq.Poller()
        poller.register(sub, zmq.POLLIN)
        period = 1.0 / self.config.command_rate_hz
        next_send = next_beat = self._clock()
        try:
            while not self._stop.is_set():
                wait = max(0.0, next_send - self._clock()) if push is not None else 0.05
                if poller.poll(math.ceil(wait * 1e3)):
                    self._receive(sub)
                if push is None:
                    continue
                now = self._clock()
                if now >= next_send:
                    next_send = max(next_send + period, now)
                    self._send_due(push, now, beat=now >= next_beat)
                    if now >= next_beat:
                        next_beat = max(next_beat + 1.0 / self.config.heartbeat_hz, now)
        finally:
            context.destroy(linger=0)

    def _send(self, push: zmq.Socket, message: Message) -> bool:
        frames = encode_message(message, self._sequencer.next(self._wall()))
        try:
            push.send_multipart(frames, zmq.NOBLOCK)
        except zmq.Again:
            return False
        return True

    def _send_due(self, push: zmq.Socket, now: float, *, beat: bool) -> None:
        while True:
            try:
                self._unsent_modes.append(self._modes.get_nowait())
            except queue.Empty:
                break
        while self._unsent_modes:
            request, t_queued = self._unsent_modes[0]
            if self._send(push, ModeRequest(t=self._wall(), request=request.value)):
                self._count_send(True)
            elif now - t_queued <= self.config.mode_retry_s:
                break
            else:
                self._count_send(False)
            self._unsent_modes.pop(0)
        if beat:
            echo_t, echo_rx = self._beat_echo
            self._send(push, StationHeartbeat(t=self._wall(), echo_t=echo_t, echo_rx=echo_rx))
        current = self._command
        if current is not None and now - current[1] <= self.config.command_timeout_s:
            self._count_send(self._send(push, current[0]))

    def _count_send(self, sent: bool) -> None:
        with self._lock:
            self._n["sent" if sent else "unsent"] += 1

    def _receive(self, sub: zmq.Socket) -> None:
        deadline = self._clock() + self.config.receive_budget_s
        raw_topics = self.config.raw_topics
        while self._clock() < deadline:
            try:
                frames = sub.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                return
            t_recv, now = self._wall(), self._clock()
            try:
                envelope = decode(frames, DRONE_TO_STATION, raw_topics)
            except ProtocolError:
                with self._lock:
                    self._n["dropped"] += 1
                continue
            header = envelope.header
            item = Received(envelope.topic, envelope.message, header.seq, header.stamp, t_recv)
            with self._lock:
                self._account(item, header.sender, now)
            self._last_rx = now

    def _account(self, item: Received, sender: int, now: float) -> None:
        last = self._last_seq.get(sender)
        if last is not None and item.seq > last:
            self._n["lost"] += item.seq - last - 1
        self._last_seq[sender] = max(item.seq, last if last is not None else -1)
        self._n["received"] += 1
        self._latest[item.topic] = item
        flag = self._arrival_flags.get(item.topic)
        if flag is not None:
            flag[0][flag[1]] = 1.0
        times = self._times.get(item.topic)
        if times is None:  # not setdefault: that would build a deque for every message
            times = self._times[item.topic] = collections.deque(maxlen=4096)
        times.append(now)
        self._latency.append((now, item.latency_s))
        self._delay.on_message(item.stamp, item.t_recv)
        if isinstance(item.message, DroneHeartbeat):
            beat = item.message
            self._delay.on_heartbeat(beat.echo_t, beat.echo_rx, item.stamp, item.t_recv)
            self._beat_echo = (beat.t, item.t_recv)
        ring = self._frame_ring if item.topic in DRONE_TO_STATION.images else self._ring
        if ring.maxlen == 0:
            return
        if len(ring) == ring.maxlen:
            self._n["overflowed"] += 1
        ring.append(item)
