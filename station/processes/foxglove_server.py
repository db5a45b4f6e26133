"""Live view in Foxglove: the station's live topics served over Foxglove's WebSocket protocol.

:class:`FoxgloveProcess` spawns a process that, like the recorder
(:mod:`station.processes.recorder_process`), listens to the drone with a listen-only
:class:`~station.link_client.LinkClient` and to the haptic process's state stream with a
listen-only :class:`~station.processes.haptic_client.HapticClient`, and publishes what arrives
through a ``foxglove-sdk`` WebSocket server (loopback by default). Neither the GUI thread nor
the haptic loop does any of this work.

Every topic has the channel, schema name, JSON schema and JSON encoding of the flight log
(``drone_link.flightlog``, docs/recording.md): ``hapteleop.*`` schemas for the small messages,
``hapteleop.HapticStateBatch`` on ``/haptic/state``, Foxglove's ``RawImage`` /
``CompressedImage`` / ``CameraCalibration`` for the camera. All channels are advertised at
start; a message is encoded only while a client subscribes to its topic. Message times are
the log's: a drone message at its own ``t``, a station message stamped ``w`` at the drone
time heard by ``w`` (:class:`~station.processes.recorder.DroneClock`); a drone whose time
goes back by more than a second (a training reset) starts a new clock.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

from drone_link.flightlog import ImagePolicy, RecordingError
from drone_link.flightlog import images as log_images
from drone_link.flightlog import schemas as log_schemas
from drone_link.flightlog.images import ColorFormat
from drone_link.link.endpoints import Endpoints
from drone_link.link.protocol import RawFields
from drone_link.link.security import ClientSecurity
from drone_link.messages import (
    MESSAGE_BY_TOPIC,
    SMALL_MESSAGES,
    CameraInfo,
    ColorImage,
    DepthImage,
    HapticState,
    Message,
)
from station.errors import StationError
from station.link_client import Received
from station.processes.child_process import ChildProcess, ParentWatch, install_child_signals
from station.processes.recorder import RAW_TOPICS, DroneClock

if TYPE_CHECKING:
    from foxglove.websocket import ServerListener

INSTALL_HINT = "pip install 'hapteleop[foxglove]'"


class FoxgloveError(StationError):
    """The Foxglove live view could not start (package missing, port busy, ...)."""


@dataclass(frozen=True)
class FoxgloveConfig:
    """What to serve where (picklable: it crosses the spawn).

    port            : TCP port of the WebSocket server (0: any free port).
    host            : address to bind (loopback by default; ``0.0.0.0`` serves the network).
    link, security  : the drone's telemetry (None: station topics only).
    haptic_state_url: the haptic process's state stream (None: drone topics only).
    images          : colour format and JPEG quality of ``/camera/rgb``, as in the log.
    poll_s          : publishing period [s].
    """

    port: int
    host: str = "127.0.0.1"
    link: Endpoints | None = None
    security: ClientSecurity | None = None
    haptic_state_url: str | None = None
    images: ImagePolicy = field(default_factory=ImagePolicy)
    poll_s: float = 0.02

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise FoxgloveError(f"--foxglove port must be 0–65535, got {self.port}")
        if not self.poll_s > 0:
            raise FoxgloveError(f"poll_s must be positive, got {self.poll_s}")


def check_available() -> None:
    """Raise :class:`FoxgloveError` with the install command when ``foxglove-sdk`` is missing."""
    if importlib.util.find_spec("foxglove") is None:
        raise FoxgloveError(f"--foxglove needs the foxglove-sdk package: {INSTALL_HINT}")


def log_channels(images: ImagePolicy) -> dict[str, tuple[str, bytes]]:
    """Topic → (schema name, JSON schema bytes) of every topic the flight log writes."""
    out = {
        cls.TOPIC: (log_schemas.schema_name(cls), log_schemas.schema_bytes(cls))
        for cls in SMALL_MESSAGES
        if cls is not HapticState
    }
    batch = json.dumps(log_schemas.haptic_batch_schema(), indent=1).encode()
    out[HapticState.TOPIC] = (log_schemas.HAPTIC_BATCH, batch)
    calibration = json.dumps(log_images.CAMERA_CALIBRATION_SCHEMA).encode()
    out[log_images.CALIBRATION_TOPIC] = (log_images.CAMERA_CALIBRATION, calibration)
    color = log_images.RAW_IMAGE if images.color is ColorFormat.RAW else log_images.COMPRESSED_IMAGE
    for topic, name in ((DepthImage.TOPIC, log_images.RAW_IMAGE), (ColorImage.TOPIC, color)):
        out[topic] = (name, json.dumps(log_images.IMAGE_SCHEMAS[name]).encode())
    return out


def _depth(img: DepthImage) -> bytes:
    log_images.check_depth(img)
    return log_images.encode_depth(img)


def _color(img: ColorImage, policy: ImagePolicy) -> bytes:
    log_images.check_color(img)
    return log_images.encode_color(img, policy.color, policy.jpeg_quality)


def _ns(t: float) -> int | None:
    return round(t * 1e9) if math.isfinite(t) and 0.0 <= t <= 1.8e10 else None


class _Subscriptions:
    """The server's listener (``foxglove.websocket.ServerListener``, whose other callbacks the
    SDK does without): how many clients subscribe to each topic (called on the SDK's own
    thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._count: Counter[str] = Counter()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._count[channel.topic] += 1

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._count[channel.topic] -= 1

    def topics(self) -> frozenset[str]:
        """The topics at least one client subscribes to now."""
        with self._lock:
            return frozenset(t for t, n in self._count.items() if n > 0)


class LivePublisher:
    """Encodes messages as the flight log does and logs them on the Foxglove channels.

    ``channels``: topic → ``foxglove.Channel`` (JSON encoding, the log's schemas);
    ``subscribed``: the topics to encode now; ``drone``: a drone is listened to, so station
    messages wait for its clock (those before its first message are skipped) instead of
    going out on the station's wall clock. Counters ``sent`` and ``skipped`` per topic
    (skipped: not a log topic, data the log's encoders refuse, or no drone time yet).
    """

    def __init__(self, channels: Mapping[str, Any], images: ImagePolicy, *, drone: bool) -> None:
        self._channels = channels
        self._drone_expected = drone
        self._images = images
        self.clock = DroneClock()
        self.subscribed: frozenset[str] = frozenset()
        self.sent: Counter[str] = Counter()
        self.skipped: Counter[str] = Counter()

    def _log(self, topic: str, t: float, encode: Callable[..., bytes], *args: Any) -> None:
        ns = _ns(t)
        if ns is None:
            self.skipped[topic] += 1
            return
        try:
            data = encode(*args)
        except RecordingError:
            self.skipped[topic] += 1
            return
        self._channels[topic].log(data, log_time=ns)
        self.sent[topic] += 1

    def add_received(self, items: Iterable[Received]) -> None:
        """Drone messages and frames from :meth:`LinkClient.drain` / ``drain_frames``."""
        newest: Received | None = None
        for item in items:
            self._drone(item.message)
            if newest is None or item.message.t >= newest.message.t:
                newest = item
        if newest is not None:
            latest = self.clock.latest
            if latest is not None and newest.message.t < latest - 1.0:
                self.clock = DroneClock()
            self.clock.observe(newest.message.t, newest.t_recv)

    def _drone(self, message: Message | DepthImage | ColorImage | RawFields) -> None:
        if isinstance(message, RawFields):  # the recorder's topics, as received
            topic = message.cls.TOPIC
            if topic in self.subscribed:
                self._log(topic, message.t, log_schemas.encode_fields, message.fields)
            return
        topic = type(message).TOPIC
        wanted = topic in self.subscribed
        if isinstance(message, DepthImage):
            if wanted:
                self._log(topic, message.t, _depth, message)
        elif isinstance(message, ColorImage):
            if wanted:
                self._log(topic, message.t, _color, message, self._images)
        elif MESSAGE_BY_TOPIC.get(topic) is type(message):
            if wanted:
                self._log(topic, message.t, log_schemas.encode_message, message)
            calibration = log_images.CALIBRATION_TOPIC
            if isinstance(message, CameraInfo) and calibration in self.subscribed:
                self._log(calibration, message.t, log_images.encode_calibration, message)
        else:
            self.skipped[topic] += 1

    def _to_log(self, w: float) -> float:
        """Log time [s] of station stamp ``w``: the drone time heard by then (NaN, so
        skipped, before the drone's first message), or ``w`` without a drone."""
        if not self._drone_expected:
            return w
        return math.nan if self.clock.latest is None else self.clock.to_drone(w)

    def add_station(self, messages: Iterable[Message]) -> None:
        """Station messages (commands, mode requests, link timing) on the station's clock."""
        for message in messages:
            topic = type(message).TOPIC
            if topic in self.subscribed:
                t = self._to_log(message.t)
                self._log(topic, t, log_schemas.encode_message, message)

    def add_haptic(self, states: Sequence[Mapping[str, Any]]) -> None:
        """The haptic states of one poll (``HapticState.to_dict`` layout) as one batch."""
        topic = HapticState.TOPIC
        if not states or topic not in self.subscribed:
            return
        try:
            t_s = [self._to_log(float(s["t"])) for s in states]
        except (KeyError, TypeError, ValueError):
            self.skipped[topic] += len(states)
            return
        self._log(topic, t_s[0], log_schemas.encode_haptic_batch, states, t_s)


def _start_server(config: FoxgloveConfig) -> tuple[Any, Any, LivePublisher, _Subscriptions]:
    """The server, its context (which must outlive it: the channels reach the server through
    it), the publisher and the subscription listener."""
    try:
        import foxglove
    except ImportError as exc:
        raise FoxgloveError(f"--foxglove needs the foxglove-sdk package: {INSTALL_HINT}") from exc
    context = foxglove.Context()
    listener = _Subscriptions()
    try:
        server = foxglove.start_server(
            name="hapteleop", host=config.host, port=config.port, context=context,
            server_listener=cast("ServerListener", listener),
        )  # fmt: skip
    except RuntimeError as exc:
        raise FoxgloveError(
            f"cannot serve Foxglove on {config.host}:{config.port} ({exc}); "
            "choose another port with --foxglove PORT"
        ) from None
    channels = {
        topic: foxglove.Channel(
            topic,
            schema=foxglove.Schema(name=name, encoding="jsonschema", data=data),
            message_encoding="json",
            context=context,
        )
        for topic, (name, data) in log_channels(config.images).items()
    }
    publisher = LivePublisher(channels, config.images, drone=config.link is not None)
    return server, context, publisher, listener


def _serve(config: FoxgloveConfig, ready, stop: threading.Event, watch: ParentWatch) -> None:
    from station.link_client import ClientConfig, LinkClient
    from station.processes.haptic_client import HapticClient

    server, _context, publisher, listener = _start_server(config)
    link = haptic = None
    try:
        if config.link is not None:
            client_config = ClientConfig(
                send_commands=False, frame_history=30, raw_topics=RAW_TOPICS
            )
            link = LinkClient(config.link, config=client_config, security=config.security)
            link.start()
        if config.haptic_state_url is not None:
            haptic = HapticClient(
                "", config.haptic_state_url, send_control=False, typed_states=False
            )
        ready.send(("ok", (os.getpid(), server.port)))
        next_timing = time.monotonic() + 1.0
        while not (stop.wait(config.poll_s) or watch.gone(time.monotonic())):
            publisher.subscribed = listener.topics()
            if link is not None:
                publisher.add_received(link.drain())
                publisher.add_received(link.drain_frames())
                if time.monotonic() >= next_timing:
                    next_timing += 1.0
                    timing = link.stats().timing(time.time())
                    if timing is not None:
                        publisher.add_station([timing])
            if haptic is not None:
                update = haptic.poll()
                publisher.add_haptic(update.raw_states)
                publisher.add_station(update.commands)
                publisher.add_station(update.modes)
    finally:
        if link is not None:
            link.stop()
        if haptic is not None:
            haptic.close()
        server.stop()


def _child_main(config: FoxgloveConfig, ready, parent_pid: int) -> None:
    stop = threading.Event()
    install_child_signals(stop)
    try:
        _serve(config, ready, stop, ParentWatch(parent_pid))
    except FoxgloveError as exc:  # reported to the parent as one line
        with contextlib.suppress(OSError):
            ready.send(("error", str(exc)))
    except Exception as exc:
        with contextlib.suppress(OSError):
            ready.send(("error", f"{type(exc).__name__}: {exc}"))
        raise


class FoxgloveProcess(ChildProcess):
    """The live-view process: :meth:`start` returns once the server listens (:attr:`port`);
    ``stop`` (SIGTERM) closes it."""

    error = FoxgloveError
    what = "Foxglove live view"

    def __init__(self, config: FoxgloveConfig) -> None:
        super().__init__(_child_main, config, "hapteleop-foxglove")
        self.port: int | None = None

    def start(self, timeout_s: float = 20.0) -> FoxgloveProcess:
        """Check the package here (one line, before any spawn), then start the server."""
        check_available()
        super().start(timeout_s)
        _pid, self.port = self.ready_detail  # type: ignore[misc]
        return self
