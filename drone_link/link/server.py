"""Drone-side transport: binds ``PORT`` (PULL, station → drone) and ``PORT+1``
(PUB, drone → station) and connects them to any :class:`VehicleBackend`.

Socket choice (docs/protocol.md §Sockets): commands use PUSH → PULL, a point-to-point pipe
with no subscription handshake (the first command after connecting is delivered) and no
fan-out; the station sets ``ZMQ_IMMEDIATE`` and a small send high-water mark so nothing
queues while disconnected, and the drone drains the pipe each time it wakes and acts only on
the newest valid command. Telemetry uses PUB → SUB so the GUI, the recorder and PlotJuggler
can subscribe at once, and a slow subscriber only loses its own messages (PUB never blocks).
The telemetry socket is an XPUB: it sees every subscription, and re-sends the newest message
of each latched topic (``ServerConfig.latched_topics``: the camera and vehicle descriptions)
that a new subscription covers, so a subscriber that connects late has them at once.

The server never acts on a message the codec (:mod:`.protocol`) or the guard
(:mod:`.guard`) rejects; every rejection is counted and reported in the
:class:`~drone_link.link.control.DroneHeartbeat`. A backend exception stops the server
(it is a bug, not bad input) after closing the sockets.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import zmq

from drone_link.link.control import DroneHeartbeat, StationHeartbeat
from drone_link.link.endpoints import Endpoints
from drone_link.link.errors import DropReason, ProtocolError
from drone_link.link.guard import CommandGuard, GuardConfig, Verdict
from drone_link.link.link_delay import LinkDelayEstimator
from drone_link.link.protocol import (
    STATION_TO_DRONE,
    Envelope,
    Image,
    Sequencer,
    decode,
    encode_image,
    encode_message,
)
from drone_link.link.security import ServerSecurity, apply_server, check_bind_policy
from drone_link.link.security import start_authenticator as _start_authenticator
from drone_link.link.watchdog import Watchdog, WatchdogAction, WatchdogConfig
from drone_link.messages import (
    CameraInfo,
    Command,
    DepthImage,
    Message,
    ModeRequest,
    ModeRequestKind,
    VehicleInfo,
)


class VehicleBackend(Protocol):
    """What the transport needs from a vehicle: the simulator or a bridge to a real drone.

    All methods are called from the server's thread, must return quickly (run heavy work in
    the backend's own thread) and must be safe in every flight mode: ``hold_hover()`` and
    ``land()`` on a landed vehicle do nothing; ``apply_command`` moves the vehicle only in
    :attr:`~drone_link.messages.FlightMode.FLYING`.
    """

    def apply_command(self, command: Command) -> None:
        """Track this velocity command (v*_des in H [m/s], yaw rate [rad/s]) from now on."""

    def request_mode(self, request: ModeRequestKind) -> None:
        """Operator mode request (arm, take off, land, emergency stop)."""

    def hold_hover(self, reason: str) -> None:
        """Watchdog: commands are stale; hover in place (zero velocity). ``reason`` says so
        in words; a vehicle reports it in its status (``DroneStatus.reason``) when it was
        flying."""

    def land(self, reason: str) -> None:
        """Watchdog: the station is silent; land. ``reason`` as for :meth:`hold_hover`."""

    def poll_telemetry(self) -> list[Message]:
        """Small messages produced since the last call, oldest first."""

    def poll_frames(self) -> list[Image]:
        """Depth and colour frames produced since the last call, oldest first."""


@dataclass(frozen=True)
class ServerConfig:
    """Rates, limits and policies of :class:`LinkServer`."""

    tick_hz: float = 250.0
    """Rate [Hz] of the watchdog check and the telemetry poll (commands act on arrival)."""
    heartbeat_hz: float = 10.0
    compress_depth: bool = False
    """Send depth frames as one LZ4 block (lossless) instead of raw."""
    guard: GuardConfig = field(default_factory=GuardConfig)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    max_message_bytes: int = 1 << 20
    """``ZMQ_MAXMSGSIZE`` of the command socket: a peer sending more is disconnected by ZeroMQ."""
    telemetry_hwm: int = 1000
    """Send high-water mark [messages] per subscriber of the telemetry socket (≈ 1.7 s of the
    simulated drone's ≈ 600 messages/s, so a station process starved for a second by a loaded
    host loses nothing); beyond it a slow subscriber loses messages, which bounds memory."""
    max_drain: int = 100
    """Most messages read per wake-up, so a flood cannot stall the watchdog or telemetry."""
    drain_budget_s: float = 0.002
    """Most time [s] spent reading messages per wake-up; the rest waits for the next one,
    after the watchdog check and the telemetry of the tick that is due."""
    latency_window: int = 1000
    """Accepted commands over which the heartbeat's latency percentiles are computed."""
    latched_topics: tuple[str, ...] = (CameraInfo.TOPIC, VehicleInfo.TOPIC)
    """Topics whose newest message is re-sent, unchanged (same ``t``, a new ``seq``), when a
    subscription that covers it arrives (docs/protocol.md, *Latched topics*)."""
    command_validity_s: float = 1.0
    """A command older than this when read [s] (its station stamp, on the drone's clock by
    the heartbeat exchange) is not acted on and counted ``rejected_expired``; while the
    clocks are not yet synced the age is unknown and commands are acted on."""

    def __post_init__(self) -> None:
        if not 0.0 < self.command_validity_s <= 10.0:
            raise ValueError(
                f"command_validity_s must be in (0, 10], got {self.command_validity_s}"
            )


@dataclass
class LinkCounters:
    """Cumulative counts of the server (mutable statistics, not configuration)."""

    accepted: int = 0
    dropped_malformed: int = 0
    dropped_oversized: int = 0
    dropped_unknown_topic: int = 0
    dropped_version: int = 0
    rejected_stale: int = 0
    rejected_foreign: int = 0
    rejected_invalid: int = 0
    uplink_lost: int = 0
    rejected_expired: int = 0
    published: int = 0
    frames_published: int = 0

    def count_drop(self, reason: DropReason) -> None:
        """Count one message the codec rejected."""
        name = f"dropped_{reason.value}"
        setattr(self, name, getattr(self, name) + 1)

    def count_verdict(self, verdict: Verdict) -> None:
        """Count one decoded message by the guard's verdict."""
        name = "accepted" if verdict is Verdict.ACCEPT else f"rejected_{verdict.value}"
        setattr(self, name, getattr(self, name) + 1)

    @property
    def dropped(self) -> int:
        """All messages not acted on."""
        return sum(
            getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name.startswith(("dropped_", "rejected_"))
        )


def _random_sender() -> int:
    return int.from_bytes(os.urandom(4), "little")


class LinkServer:
    """The drone's two sockets, the guard and the watchdog around one backend.

    Use :meth:`run` (blocking, until an event is set) or :func:`serve`. ``clock`` is the
    monotonic clock of the timers [s]; ``wall`` the clock of the ``stamp`` fields [s].
    """

    def __init__(
        self,
        backend: VehicleBackend,
        endpoints: Endpoints,
        *,
        config: ServerConfig | None = None,
        security: ServerSecurity | None = None,
        allow_insecure: bool = False,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
    ) -> None:
        check_bind_policy(endpoints, security, allow_insecure=allow_insecure)
        self.backend = backend
        self.endpoints = endpoints
        self.config = config or ServerConfig()
        self.counters = LinkCounters()
        self._clock, self._wall = clock, wall
        self._guard = CommandGuard(self.config.guard)
        self._watchdog = Watchdog(self.config.watchdog, clock())
        self._latencies: collections.deque[float] = collections.deque(
            maxlen=self.config.latency_window
        )
        self._sequencer = Sequencer(_random_sender())
        self._echo = (0.0, 0.0)
        self._clock_sync = LinkDelayEstimator()
        self._offset: float | None = None
        """Station clock − drone clock [s]; None until a heartbeat exchange gave it."""
        self._clock_samples = 0
        self._accepted_seq: tuple[int, int] | None = None
        self._latched: dict[str, Message] = {}
        self._context = zmq.Context()
        self._auth = _start_authenticator(self._context, security) if security else None
        try:
            self._commands = self._context.socket(zmq.PULL)
            self._telemetry = self._context.socket(zmq.XPUB)
            self._telemetry.setsockopt(zmq.XPUB_VERBOSE, 1)  # every subscriber's, not the first
            for sock in (self._commands, self._telemetry):
                sock.linger = 0
                if security:
                    apply_server(sock, security)
            self._commands.maxmsgsize = self.config.max_message_bytes
            self._commands.rcvhwm = 100
            self._telemetry.sndhwm = self.config.telemetry_hwm
            self._commands.bind(endpoints.command_url)
            self._telemetry.bind(endpoints.telemetry_url)
        except zmq.ZMQError as exc:
            self.close()
            raise OSError(f"cannot bind {endpoints.host}:{endpoints.port}/+1: {exc}") from exc

    @property
    def watchdog_action(self) -> WatchdogAction:
        """The watchdog's current action."""
        return self._watchdog.action

    def close(self) -> None:
        """Close the sockets and the context (idempotent)."""
        if self._auth is not None:
            self._auth.stop()
            self._auth = None
        self._context.destroy(linger=0)

    def run(self, stop: threading.Event) -> LinkCounters:
        """Serve until ``stop`` is set; returns the counters. Does not close the server."""
        period = 1.0 / self.config.tick_hz
        next_tick = self._clock()
        next_heartbeat = next_tick
        poller = zmq.Poller()
        poller.register(self._commands, zmq.POLLIN)
        poller.register(self._telemetry, zmq.POLLIN)
        while not stop.is_set():
            wait_ms = max(0.0, next_tick - self._clock()) * 1e3
            ready = dict(poller.poll(math.ceil(wait_ms)))
            if self._telemetry in ready:
                self._answer_subscriptions()
            if self._commands in ready:
                self._drain_commands()
            now = self._clock()
            if now < next_tick:
                continue
            next_tick = max(next_tick + period, now)
            self._update_watchdog()
            self._publish_telemetry()
            if now >= next_heartbeat:
                next_heartbeat = max(next_heartbeat + 1.0 / self.config.heartbeat_hz, now)
                self._send(self.heartbeat())
        return self.counters

    def heartbeat(self) -> DroneHeartbeat:
        """The drone heartbeat for now: watchdog state, counters, command latency."""
        counts = {
            f.name: getattr(self.counters, f.name)
            for f in dataclasses.fields(DroneHeartbeat)
            if hasattr(self.counters, f.name)
        }
        p50 = p99 = 0.0
        if self._latencies:
            p50, p99 = (float(v) for v in np.percentile(self._latencies, [50, 99]))
        return DroneHeartbeat(
            t=self._wall(),
            watchdog=self._watchdog.action.value,
            command_latency_p50=p50,
            command_latency_p99=p99,
            latency_samples=len(self._latencies),
            echo_t=self._echo[0],
            echo_rx=self._echo[1],
            clock_offset=self._offset or 0.0,
            clock_samples=self._clock_samples,
            **counts,
        )

    def _drain_commands(self) -> None:
        """Read what is queued, within ``max_drain`` messages and ``drain_budget_s``.

        Each message is checked at once: a mode request (the emergency stop) acts as soon as
        it is read, a command only updates the newest one, which is forwarded at the end.
        """
        newest: Command | None = None
        deadline = self._clock() + self.config.drain_budget_s
        for _ in range(self.config.max_drain):
            try:
                frames = self._commands.recv_multipart(zmq.NOBLOCK)
            except zmq.Again:
                break
            now = self._clock()
            try:
                envelope = decode(frames, STATION_TO_DRONE)
            except ProtocolError as exc:
                self.counters.count_drop(exc.reason)
            else:
                verdict = self._guard.check(envelope, now)
                self.counters.count_verdict(verdict)
                if verdict is Verdict.ACCEPT:
                    newest = self._accept(envelope, now) or newest
            if now >= deadline:
                break
        self._update_watchdog()
        if newest is not None and self._watchdog.action is WatchdogAction.FLY:
            self.backend.apply_command(newest)

    def _accept(self, envelope: Envelope, now: float) -> Command | None:
        message = envelope.message
        header = envelope.header
        if self._accepted_seq is not None and self._accepted_seq[0] == header.sender:
            self.counters.uplink_lost += max(0, header.seq - self._accepted_seq[1] - 1)
        self._accepted_seq = (header.sender, header.seq)
        if isinstance(message, Command):
            wall = self._wall()
            self._latencies.append(wall - header.stamp)
            if self._age(header.stamp, wall) > self.config.command_validity_s:
                self.counters.rejected_expired += 1
                self._watchdog.on_link(now)  # the station is there; its commands are late
                return None
            self._watchdog.on_command(now)
            return message
        self._watchdog.on_link(now)
        if isinstance(message, StationHeartbeat):
            wall = self._wall()
            self._echo = (message.t, wall)
            self._clock_sync.on_heartbeat(message.echo_t, message.echo_rx, header.stamp, wall)
            sync = self._clock_sync.snapshot()
            self._offset = sync.offset_s if sync.samples else None
            self._clock_samples = sync.samples
        if isinstance(message, ModeRequest):
            self.backend.request_mode(message.kind)
        return None

    def _age(self, station_stamp: float, wall: float) -> float:
        """How old a message stamped ``station_stamp`` is at drone wall time ``wall`` [s]
        (0 while the clocks are not synced: the age is unknown)."""
        if self._offset is None:
            return 0.0
        return wall - (station_stamp - self._offset)

    def _update_watchdog(self) -> None:
        now = self._clock()
        action = self._watchdog.update(now)
        if action is WatchdogAction.HOLD:
            self.backend.hold_hover(self._watchdog.reason(now))
        elif action is WatchdogAction.LAND:
            self.backend.land(self._watchdog.reason(now))

    def _publish_telemetry(self) -> None:
        for message in self.backend.poll_telemetry():
            self._send(message)
        for image in self.backend.poll_frames():
            compress = self.config.compress_depth and isinstance(image, DepthImage)
            header = self._sequencer.next(self._wall())
            self._telemetry.send_multipart(
                encode_image(image, header, compress=compress), copy=False
            )
            self.counters.frames_published += 1

    def _answer_subscriptions(self) -> None:
        """Read the subscriptions that arrived; re-send the latched messages each new one
        covers (a ZeroMQ prefix: ``/drone/``, the exact topic, or everything)."""
        for _ in range(self.config.max_drain):
            try:
                event = self._telemetry.recv(zmq.NOBLOCK)
            except zmq.Again:
                return
            if event[:1] != b"\x01":  # an unsubscription
                continue
            prefix = event[1:]
            for topic, message in self._latched.items():
                if topic.encode().startswith(prefix):
                    self._send(message)

    def _send(self, message: Message) -> None:
        if message.TOPIC in self.config.latched_topics:
            self._latched[message.TOPIC] = message
        header = self._sequencer.next(self._wall())
        topic, payload = encode_message(message, header)
        self._telemetry.send(topic, zmq.SNDMORE)  # ≈ 6 µs less than send_multipart's checks
        self._telemetry.send(payload)
        self.counters.published += 1


def serve(
    backend: VehicleBackend,
    endpoints: Endpoints,
    stop_event: threading.Event,
    *,
    config: ServerConfig | None = None,
    security: ServerSecurity | None = None,
    allow_insecure: bool = False,
) -> LinkCounters:
    """Bind, serve ``backend`` until ``stop_event`` is set, close; returns the counters."""
    server = LinkServer(
        backend, endpoints, config=config, security=security, allow_insecure=allow_insecure
    )
    try:
        return server.run(stop_event)
    finally:
        server.close()


def serve_until_signal(
    backend: VehicleBackend,
    endpoints: Endpoints,
    *,
    config: ServerConfig | None = None,
    security: ServerSecurity | None = None,
    allow_insecure: bool = False,
) -> LinkCounters:
    """:func:`serve` from the main thread until SIGINT or SIGTERM (handlers restored after)."""
    stop = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stop.set())
    try:
        return serve(
            backend,
            endpoints,
            stop,
            config=config,
            security=security,
            allow_insecure=allow_insecure,
        )
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
