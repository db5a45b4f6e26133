"""Wire codec of the link: multipart ``[topic, payload, *buffers]`` (docs/protocol.md).

* ``topic``: the message's ``TOPIC`` in UTF-8 (``/drone/estimate`` …), so ZeroMQ prefix
  subscriptions select streams (``/drone/`` = all small drone messages, ``/camera/`` = frames).
* ``payload``: one MessagePack map, flat: the header keys ``proto`` (int, this module's
  :data:`PROTOCOL_VERSION`), ``seq`` (int, per sender, +1 per message on the socket), ``stamp``
  (float, sender's wall clock at send [s, Unix time]), ``sender`` (int, random per sender
  process start) next to the message's own fields from :meth:`Message.to_dict` (``t`` …).
* images only: one more frame with the raw pixels, row-major, little-endian; the payload adds
  ``dtype`` (``"uint16"`` depth in mm, ``"uint8"`` RGB), ``shape`` and ``encoding`` (``"raw"`` or
  ``"lz4"``: one LZ4 *block*, no size prefix; the size follows from ``shape`` and ``dtype``).

Decoding never trusts the input: every failure is a :class:`ProtocolError` with a
:class:`DropReason`; nothing else escapes :func:`decode` (the fuzz tests check this). A
receiver that writes small messages on as they came (the recorder) asks :func:`decode` for
:class:`RawFields` of some topics: the header is checked in full, of the fields only their
names and ``t``, the values are not converted into a typed message.
Pure: msgpack, lz4 and numpy only, no sockets.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeGuard

import lz4.block
import msgpack
import numpy as np

from drone_link.link.control import DroneHeartbeat, StationHeartbeat
from drone_link.link.errors import DropReason, ProtocolError
from drone_link.messages import (
    CameraInfo,
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    GroundTruth,
    Imu,
    Message,
    MessageError,
    ModeRequest,
    Obstacle,
    VehicleInfo,
    YawRate,
)

PROTOCOL_VERSION = 1
"""Version of the wire format, independent of the package version."""

HEADER_KEYS = ("proto", "seq", "stamp", "sender")
"""Payload keys reserved for the header; no message field may use them."""

IMAGE_KEYS = ("t", "dtype", "shape", "encoding")
"""Payload keys of an image message besides the header."""

MAX_SEQ = 2**63 - 1
MAX_SENDER = 2**32 - 1
MAX_TOPIC_BYTES = 128

Image = DepthImage | ColorImage
_IMAGE_DTYPE = {DepthImage.TOPIC: ("uint16", "<u2", 2), ColorImage.TOPIC: ("uint8", "u1", 3)}


@dataclass(frozen=True)
class Header:
    """Envelope header: protocol version, sender sequence number, send stamp [s], sender id."""

    seq: int
    stamp: float
    sender: int
    proto: int = PROTOCOL_VERSION


@dataclass(frozen=True)
class RawFields:
    """A small message as received, not built into its class ``cls``: ``fields`` is the
    payload without the header keys (``Message.to_dict`` layout: ``t`` and every field of
    ``cls``, exactly those names), ``t`` its source time [s], finite. The values are as the
    sender packed them, unchecked (:func:`decode`, ``raw_topics``)."""

    cls: type[Message]
    t: float
    fields: dict[str, Any]


@dataclass(frozen=True)
class Envelope:
    """A decoded message with its topic and header."""

    topic: str
    header: Header
    message: Message | Image | RawFields


@dataclass(frozen=True)
class TopicTable:
    """What a receiver accepts: small-message classes by topic, image topics, limits.

    The limits are checked *before* the work they bound: the payload size before unpacking,
    the container sizes while unpacking (msgpack stops at the first array, map or string
    beyond its limit), so a hostile payload costs at most a pass over ``max_payload_bytes``.
    """

    small: Mapping[str, type[Message]]
    images: frozenset[str] = field(default_factory=frozenset)
    max_payload_bytes: int = 256 * 1024
    """Largest payload frame [bytes]."""
    max_image_bytes: int = 4096 * 4096 * 3
    """Largest decoded image [bytes]."""
    max_array_len: int = 256 * 1024
    """Largest MessagePack array [elements] in a payload."""
    max_map_len: int = 64
    """Largest MessagePack map [entries] in a payload."""
    max_str_len: int = 1024
    """Largest MessagePack string [bytes] in a payload."""

    def knows(self, topic: str) -> bool:
        """True when ``topic`` is a small-message or an image topic of this table."""
        return topic in self.small or topic in self.images


STATION_TO_DRONE = TopicTable(
    small={m.TOPIC: m for m in (Command, ModeRequest, StationHeartbeat)},
    max_payload_bytes=256,
    max_array_len=3,
    max_map_len=16,
    max_str_len=64,
)
"""Topics the drone accepts on ``PORT``: commands, mode requests, heartbeats; no images.

All three have a fixed shape (the largest, a Command, packs to ≤ 111 bytes; its only array
is ``v_des``), so the limits reject anything costlier before or while unpacking it."""

DRONE_TELEMETRY: tuple[type[Message], ...] = (
    Estimate,
    Obstacle,
    YawRate,
    Imu,
    DroneStatus,
    GroundTruth,
    DroneHeartbeat,
    CameraInfo,
    VehicleInfo,
)
DRONE_TO_STATION = TopicTable(
    small={m.TOPIC: m for m in DRONE_TELEMETRY},
    images=frozenset(_IMAGE_DTYPE),
)
"""Topics the station accepts on ``PORT+1``: telemetry, heartbeat, depth and colour frames."""


class Sequencer:
    """Per-socket sender state: a fixed ``sender`` id and the next sequence number."""

    def __init__(self, sender: int) -> None:
        if not 0 <= sender <= MAX_SENDER:
            raise ValueError(f"sender id must be in [0, {MAX_SENDER}], got {sender}")
        self.sender = sender
        self._seq = 0

    def next(self, stamp: float) -> Header:
        """Header for the next message sent at wall time ``stamp`` [s]."""
        header = Header(seq=self._seq, stamp=stamp, sender=self.sender)
        self._seq += 1
        return header


def _header_dict(header: Header) -> dict[str, object]:
    return {
        "proto": header.proto,
        "seq": header.seq,
        "stamp": header.stamp,
        "sender": header.sender,
    }


def encode_message(message: Message, header: Header) -> list[bytes]:
    """``[topic, payload]`` for a small message.

    Fast path (≈ 570 messages a second leave the drone): the instance ``__dict__`` goes
    straight to MessagePack, which packs tuples as arrays and str-valued enums as their
    values, so the bytes are those of ``message.to_dict()`` (equal by test).
    """
    payload = vars(message).copy()  # never the instance's own dict
    payload.update(_header_dict(header))
    return [message.TOPIC.encode(), msgpack.packb(payload, use_bin_type=True)]


def encode_image(
    image: Image, header: Header, *, compress: bool = False
) -> list[bytes | memoryview]:
    """``[topic, payload, pixels]`` for a depth or colour frame; ``compress`` uses one LZ4 block."""
    name, wire, ndim = _IMAGE_DTYPE[image.TOPIC]
    pixels = image.depth_mm if isinstance(image, DepthImage) else image.rgb
    array = np.ascontiguousarray(pixels, dtype=wire)
    if array.ndim != ndim or (ndim == 3 and array.shape[2] != 3):
        raise ValueError(f"{image.TOPIC}: bad image shape {array.shape}")
    payload = _header_dict(header)
    payload.update(
        t=float(image.t),
        dtype=name,
        shape=list(array.shape),
        encoding="lz4" if compress else "raw",
    )
    data: bytes | memoryview = (
        lz4.block.compress(array, store_size=False) if compress else array.data.cast("B")
    )
    return [image.TOPIC.encode(), msgpack.packb(payload, use_bin_type=True), data]


def _fail(reason: DropReason, detail: str) -> ProtocolError:
    return ProtocolError(reason, detail)


def _int_in(value: object, low: int, high: int) -> TypeGuard[int]:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _finite_float(value: object) -> TypeGuard[float]:
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )


def _unpack_payload(data: bytes | memoryview, table: TopicTable) -> dict:
    limit = table.max_payload_bytes
    if len(data) > limit:
        raise _fail(DropReason.OVERSIZED, f"payload of {len(data)} bytes > {limit}")
    try:
        payload = msgpack.unpackb(
            data,
            raw=False,
            strict_map_key=True,
            max_array_len=table.max_array_len,
            max_map_len=table.max_map_len,
            max_str_len=table.max_str_len,
            max_bin_len=0,
            max_ext_len=0,
        )
    except Exception as exc:  # msgpack raises many types on hostile input; all mean "malformed"
        raise _fail(DropReason.MALFORMED, f"payload is not MessagePack ({exc})") from exc
    if not isinstance(payload, dict):
        raise _fail(DropReason.MALFORMED, f"payload is a {type(payload).__name__}, not a map")
    return payload


def _header(payload: dict) -> Header:
    proto = payload.get("proto")
    if not _int_in(proto, 0, MAX_SEQ):
        raise _fail(DropReason.MALFORMED, f"bad or missing proto {proto!r}")
    if proto != PROTOCOL_VERSION:
        raise _fail(DropReason.VERSION, f"protocol {proto}, expected {PROTOCOL_VERSION}")
    seq, stamp, sender = payload.get("seq"), payload.get("stamp"), payload.get("sender")
    if not _int_in(seq, 0, MAX_SEQ):
        raise _fail(DropReason.MALFORMED, f"bad or missing seq {seq!r}")
    if not _int_in(sender, 0, MAX_SENDER):
        raise _fail(DropReason.MALFORMED, f"bad or missing sender {sender!r}")
    if not _finite_float(stamp):
        raise _fail(DropReason.MALFORMED, f"bad or missing stamp {stamp!r}")
    return Header(seq=seq, stamp=float(stamp), sender=sender, proto=proto)


def _image(topic: str, payload: dict, data: bytes | memoryview, limit: int) -> Image:
    name, wire, ndim = _IMAGE_DTYPE[topic]
    t, dtype, shape, encoding = (payload.get(k) for k in IMAGE_KEYS)
    if not _finite_float(t):
        raise _fail(DropReason.MALFORMED, f"bad image time {t!r}")
    if dtype != name:
        raise _fail(DropReason.MALFORMED, f"{topic} dtype {dtype!r}, expected {name!r}")
    if (
        not isinstance(shape, list)
        or len(shape) != ndim
        or not all(_int_in(s, 1, 1 << 16) for s in shape)
        or (ndim == 3 and shape[2] != 3)
    ):
        raise _fail(DropReason.MALFORMED, f"{topic} bad shape {shape!r}")
    nbytes = math.prod(shape) * np.dtype(wire).itemsize
    if nbytes > limit:
        raise _fail(DropReason.OVERSIZED, f"{topic} image of {nbytes} bytes > {limit}")
    if encoding == "lz4":
        try:
            pixels = lz4.block.decompress(data, uncompressed_size=nbytes)
        except Exception as exc:  # LZ4BlockError or a memory error on hostile input
            raise _fail(DropReason.MALFORMED, f"{topic} bad LZ4 block ({exc})") from exc
    elif encoding == "raw":
        pixels = data
    else:
        raise _fail(DropReason.MALFORMED, f"{topic} unknown encoding {encoding!r}")
    if len(pixels) != nbytes:
        raise _fail(DropReason.MALFORMED, f"{topic} {len(pixels)} pixel bytes, expected {nbytes}")
    array = np.frombuffer(pixels, dtype=wire).reshape(shape)
    if topic == DepthImage.TOPIC:
        return DepthImage(t=float(t), depth_mm=array)
    return ColorImage(t=float(t), rgb=array)


_FIELD_NAMES = {cls: frozenset(f.name for f in dataclasses.fields(cls)) for cls in DRONE_TELEMETRY}
"""The field names of each telemetry class (the payload keys of :class:`RawFields`)."""


def _raw_fields(cls: type[Message], payload: dict) -> RawFields | None:
    """``payload`` as :class:`RawFields` of ``cls`` when its keys are the header's and exactly
    the fields of ``cls`` and its ``t`` is finite; else None (the header keys are removed)."""
    for key in HEADER_KEYS:
        del payload[key]
    t = payload.get("t")
    if payload.keys() != _FIELD_NAMES.get(cls) or not _finite_float(t):
        return None
    return RawFields(cls, float(t), payload)


def decode(
    frames: Sequence[bytes | memoryview],
    table: TopicTable,
    raw_topics: frozenset[str] = frozenset(),
) -> Envelope:
    """Decode one multipart message accepted by ``table``; raises :class:`ProtocolError`.

    Images come back as read-only arrays viewing the received (or decompressed) buffer. A
    small message of ``raw_topics`` whose payload has exactly its class's field names and a
    finite ``t`` comes back as :class:`RawFields` (its values neither converted nor checked:
    the typed message's construction is most of the cost of decoding); any other payload of
    such a topic is decoded (and checked) as usual.
    """
    if len(frames) < 2:
        raise _fail(DropReason.MALFORMED, f"{len(frames)} frame(s), expected at least 2")
    raw_topic = frames[0]
    if len(raw_topic) > MAX_TOPIC_BYTES:
        raise _fail(DropReason.OVERSIZED, f"topic of {len(raw_topic)} bytes")
    try:
        topic = bytes(raw_topic).decode("ascii")
    except UnicodeDecodeError as exc:
        raise _fail(DropReason.MALFORMED, "topic is not ASCII") from exc
    if not table.knows(topic):
        raise _fail(DropReason.UNKNOWN_TOPIC, f"unknown topic {topic!r}")
    is_image = topic in table.images
    if len(frames) != (3 if is_image else 2):
        raise _fail(DropReason.MALFORMED, f"{topic}: {len(frames)} frames")
    payload = _unpack_payload(frames[1], table)
    header = _header(payload)
    if is_image:
        return Envelope(topic, header, _image(topic, payload, frames[2], table.max_image_bytes))
    cls = table.small[topic]
    if topic in raw_topics:
        raw = _raw_fields(cls, payload)
        if raw is not None:
            return Envelope(topic, header, raw)
    try:
        message = cls.from_dict(payload)
    except MessageError as exc:
        raise _fail(DropReason.MALFORMED, str(exc)) from exc
    return Envelope(topic, header, message)
