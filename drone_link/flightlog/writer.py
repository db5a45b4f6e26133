"""Flight-log writer: typed messages and camera frames into a chunked, compressed MCAP file.

MCAP ``log_time`` is the message's time ``t`` in integer nanoseconds, on the log's time axis
(simulated time on the simulator, drone time in flight), so a log replays on the clock it was
recorded with; ``publish_time`` is the source's own stamp when the caller gives it (the
station's wall clock for station messages), else ``t`` too; ``sequence`` counts the messages
of each channel from 0.

Chunks and crash safety: the writer closes the open chunk (and flushes it to the OS) when it
holds ``chunk_size_bytes`` of messages, when the next message would make it span
``max_chunk_duration_s`` of log time, or when it is that old by the wall clock. Messages written
in log-time order (the recorder sorts them) so give chunks of about a second, and a crash loses
at most about a second; :mod:`drone_link.flightlog.recover` rebuilds the index of such a file.
Session metadata are MCAP metadata records.

With ``WriterOptions.separate_frame_chunks`` (the default) the camera frames (``/camera/depth``,
``/camera/rgb``) and the small topics fill chunks of their own, each group under the limits
above: a reader of the small topics (replay's whole-flight plots) then never decompresses an
image. The two groups' chunks overlap in log time; within a group they follow each other. Off,
every topic shares one chunk (format 2 before this option: such logs read the same, only
slower for the small topics).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.well_known import MessageEncoding, SchemaEncoding

from drone_link.flightlog import images, schemas
from drone_link.flightlog.errors import RecordingError
from drone_link.flightlog.images import ColorFormat
from drone_link.flightlog.mcap_file import ChunkRecord, McapFile
from drone_link.messages import (
    MESSAGE_BY_TOPIC,
    CameraInfo,
    ColorImage,
    DepthImage,
    HapticState,
    Message,
)

FORMAT_VERSION = "2"
"""Version of the layout in docs/recording.md, stored as metadata ``hapteleop/format_version``."""
SESSION_METADATA = "session"
"""Name of the metadata record that holds the caller's session dictionary."""
FORMAT_METADATA = "hapteleop"
"""Name of the metadata record with the format and software versions."""

_RECORD_OVERHEAD = 31
"""Bytes of an MCAP message record besides its data (opcode, length, ids, times)."""
FRAME_TOPICS = frozenset({DepthImage.TOPIC, ColorImage.TOPIC})
"""Topics that fill chunks of their own with ``WriterOptions.separate_frame_chunks``."""


@dataclass
class _ChunkGroup:
    """The messages of one open chunk, held until it is closed (MCAP's writer builds one chunk
    at a time, so each group's chunk is handed to it whole)."""

    records: list[ChunkRecord] = field(default_factory=list)
    """(channel id, log time [ns], data, publish time [ns], sequence) in write order."""
    size_bytes: int = 0
    t0_ns: int = 0
    wall0_s: float = 0.0


class Compression(StrEnum):
    """Chunk compression: ``ZSTD`` (smaller, default; level
    :data:`~drone_link.flightlog.mcap_file.ZSTD_LEVEL`), ``LZ4`` (faster), ``NONE``."""

    ZSTD = "zstd"
    LZ4 = "lz4"
    NONE = "none"


_MCAP_COMPRESSION = {Compression.ZSTD: "zstd", Compression.LZ4: "lz4", Compression.NONE: ""}
"""The chunk records' ``compression`` field of each."""


@dataclass(frozen=True)
class ImagePolicy:
    """How camera frames are recorded.

    ``color``: :class:`ColorFormat` (JPEG of ``jpeg_quality`` 1–100, or raw ``rgb8``); depth is
    always raw ``16UC1`` (lossless). ``max_rate_hz``: frames of a stream closer than
    ``0.9 / max_rate_hz`` [s] to its last kept frame are skipped; ``None`` keeps every frame.
    """

    color: ColorFormat = ColorFormat.JPEG
    jpeg_quality: int = 90
    max_rate_hz: float | None = 15.0

    def __post_init__(self) -> None:
        if not 1 <= self.jpeg_quality <= 100:
            raise RecordingError(f"jpeg_quality must be 1–100, got {self.jpeg_quality}")
        if self.max_rate_hz is not None and not self.max_rate_hz > 0:
            raise RecordingError(f"max_rate_hz must be positive or None, got {self.max_rate_hz}")

    @classmethod
    def lossless(cls) -> ImagePolicy:
        """Every frame, colour as raw ``rgb8`` (≈ 8× the default size with zstd)."""
        return cls(color=ColorFormat.RAW, max_rate_hz=None)


@dataclass(frozen=True)
class WriterOptions:
    """Chunking and compression of a flight log (defaults: docs/recording.md)."""

    compression: Compression = Compression.ZSTD
    chunk_size_bytes: int = 32 << 20
    max_chunk_duration_s: float = 1.0
    images: ImagePolicy = field(default_factory=ImagePolicy)
    separate_frame_chunks: bool = True
    """Camera frames in chunks of their own, apart from the small topics (module docstring)."""

    @classmethod
    def lossless(cls) -> WriterOptions:
        """Every camera frame losslessly, in lz4 chunks (faster than zstd for ≈ 46 MB/s of raw
        pixels, 1.6× the size; docs/recording.md)."""
        return cls(compression=Compression.LZ4, images=ImagePolicy.lossless())

    def __post_init__(self) -> None:
        if self.chunk_size_bytes < 1024:
            raise RecordingError(f"chunk_size_bytes must be ≥ 1024, got {self.chunk_size_bytes}")
        if not self.max_chunk_duration_s > 0:
            raise RecordingError("max_chunk_duration_s must be positive")


def _publish_ns(t: float) -> int:
    if not (isinstance(t, int | float) and 0 <= t <= 1.8e10):
        raise RecordingError(f"publish time must be finite and ≥ 0 s, got {t!r}")
    return round(t * 1e9)


def software_version() -> str:
    """Installed version of hapteleop (``unknown`` when run from an uninstalled tree)."""
    try:
        return version("hapteleop")
    except PackageNotFoundError:
        return "unknown"


def _check_metadata(name: str, data: Mapping[str, str]) -> dict[str, str]:
    if not isinstance(name, str) or not name:
        raise RecordingError("metadata name must be a non-empty string")
    out = dict(data)
    for k, v in out.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise RecordingError(
                f"metadata {name!r}: keys and values must be strings, got {k!r}: {v!r}"
            )
    return out


class FlightLogWriter:
    """Writes one flight log. Use as a context manager, or call :meth:`close`.

    Parameters
    ----------
    output : path or binary file
        Destination. A path is created (``overwrite=False`` refuses an existing file).
    options : WriterOptions, optional
        Chunking, compression and image policy.
    metadata : mapping of str to str, optional
        Session metadata (config, gains, extrinsics, ...) stored as the ``session`` record.
    clock : callable, optional
        Wall clock [s] for the chunk age limit (default :func:`time.monotonic`).
    """

    def __init__(
        self,
        output: str | os.PathLike[str] | IO[bytes],
        *,
        options: WriterOptions | None = None,
        metadata: Mapping[str, str] | None = None,
        overwrite: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.options = options or WriterOptions()
        session = _check_metadata(SESSION_METADATA, metadata or {})
        if isinstance(output, str | os.PathLike):
            self._file: IO[bytes] = open(Path(output), "wb" if overwrite else "xb")  # noqa: SIM115
            self._owns_file = True
        else:
            self._file = output
            self._owns_file = False
        self._mcap = McapFile(
            self._file,
            _MCAP_COMPRESSION[self.options.compression],
            library=f"hapteleop/{software_version()}",
        )
        self._mcap.add_metadata(
            FORMAT_METADATA,
            {"format_version": FORMAT_VERSION, "software_version": software_version()},
        )
        if session:
            self._mcap.add_metadata(SESSION_METADATA, session)
        self._clock = clock
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, str] = {}
        self._sequence: dict[int, int] = {}
        self._last_image_t: dict[str, float] = {}
        self._small = _ChunkGroup()
        self._frames = _ChunkGroup() if self.options.separate_frame_chunks else self._small
        self._groups = (
            (self._small, self._frames) if self._frames is not self._small else (self._small,)
        )
        self._frame_channels: set[int] = set()
        self._closed = False
        self.messages_written = 0
        self.frames_skipped = 0
        """Camera frames dropped by ``ImagePolicy.max_rate_hz``."""

    def _channel(self, topic: str, schema: str, schema_data: bytes) -> int:
        channel_id = self._channels.get(topic)
        if channel_id is not None and self._schemas[topic] != schema:
            raise RecordingError(f"{topic} is recorded as {self._schemas[topic]}, not {schema}")
        if channel_id is None:
            schema_id = self._mcap.register_schema(schema, SchemaEncoding.JSONSchema, schema_data)
            channel_id = self._mcap.register_channel(topic, MessageEncoding.JSON, schema_id)
            self._channels[topic] = channel_id
            self._schemas[topic] = schema
            self._sequence[channel_id] = 0
            if topic in FRAME_TOPICS:
                self._frame_channels.add(channel_id)
        return channel_id

    def _check_open(self) -> None:
        if self._closed:
            raise RecordingError("the flight log is closed")

    def _add(self, channel_id: int, t: float, data: bytes, publish_t: float | None = None) -> None:
        if not t >= 0 or t > 1.8e10:
            raise RecordingError(f"message time t must be finite and ≥ 0 s, got {t!r}")
        ns = round(t * 1e9)
        publish_ns = ns if publish_t is None else _publish_ns(publish_t)
        limit_s = self.options.max_chunk_duration_s
        group = self._frames if channel_id in self._frame_channels else self._small
        if group.size_bytes and abs(ns - group.t0_ns) >= limit_s * 1e9:
            self._close_chunk(group)
        now = self._clock()
        if group.size_bytes == 0:
            group.t0_ns = ns
            group.wall0_s = now
        seq = self._sequence[channel_id]
        self._sequence[channel_id] = seq + 1
        group.records.append((channel_id, ns, data, publish_ns, seq))
        self.messages_written += 1
        group.size_bytes += len(data) + _RECORD_OVERHEAD
        if group.size_bytes >= self.options.chunk_size_bytes:
            self._close_chunk(group)
        for open_group in self._groups:  # a group no message comes to closes by age too
            if open_group.size_bytes and now - open_group.wall0_s >= limit_s:
                self._close_chunk(open_group)

    def _close_chunk(self, group: _ChunkGroup) -> None:
        """Write the chunk of ``group`` and hand it to the OS."""
        self._mcap.write_chunk(group.records)
        group.records.clear()
        group.size_bytes = 0

    def _small_channel(self, cls: type[Message]) -> int:
        channel_id = self._channels.get(cls.TOPIC)
        if channel_id is None or self._schemas[cls.TOPIC] == schemas.HAPTIC_BATCH:
            if MESSAGE_BY_TOPIC.get(cls.TOPIC) is not cls:
                raise RecordingError(f"not a flight-log message: {cls.__name__}")
            name, data = schemas.schema_name(cls), schemas.schema_bytes(cls)
            channel_id = self._channel(cls.TOPIC, name, data)
        return channel_id

    def write(self, msg: Message, *, publish_t: float | None = None) -> None:
        """Record one small message on its topic (``type(msg).TOPIC``) at log time ``msg.t``;
        ``publish_t`` [s]: the source's own stamp when it differs (MCAP ``publish_time``)."""
        self._check_open()
        self._add(self._small_channel(type(msg)), msg.t, schemas.encode_message(msg), publish_t)
        if isinstance(msg, CameraInfo):
            self._write_calibration(msg, publish_t)

    def write_fields(
        self, cls: type[Message], fields: Mapping[str, Any], *, publish_t: float | None = None
    ) -> None:
        """Record one small message of class ``cls`` given as its fields, in the
        :meth:`Message.to_dict` layout (e.g. as the link received them), at log time
        ``fields["t"]``: the fast path of the recorder, the values written as they are,
        unchecked (:meth:`write` writes a typed, checked message; a
        :class:`~drone_link.messages.CameraInfo` goes there, for its ``/camera/calibration``
        copy). Raises :class:`RecordingError` when ``t`` is not a time of the log or a value
        is not JSON."""
        self._check_open()
        if cls is CameraInfo:
            raise RecordingError("a CameraInfo is written with write(), not write_fields()")
        channel_id = self._small_channel(cls)
        t = fields.get("t")
        if not isinstance(t, int | float):
            raise RecordingError(f"{cls.__name__}: message time t must be a number, got {t!r}")
        self._add(channel_id, t, schemas.encode_fields(fields), publish_t)

    def _write_calibration(self, info: CameraInfo, publish_t: float | None) -> None:
        """The camera description again in Foxglove's layout, on ``/camera/calibration``,
        which Foxglove's image panel pairs with the images by ``frame_id``."""
        channel_id = self._channels.get(images.CALIBRATION_TOPIC)
        if channel_id is None:
            schema = json.dumps(images.CAMERA_CALIBRATION_SCHEMA).encode()
            channel_id = self._channel(images.CALIBRATION_TOPIC, images.CAMERA_CALIBRATION, schema)
        self._add(channel_id, info.t, images.encode_calibration(info), publish_t)

    def write_haptic_batch(self, states: Sequence[Mapping[str, Any]], t_s: list[float]) -> None:
        """Record consecutive haptic states (:meth:`HapticState.to_dict` layout) as one
        ``hapteleop.HapticStateBatch`` message on ``/haptic/state``: log times ``t_s`` [s]
        (non-decreasing, one per state), the states' own ``t`` (the station's clock) kept as
        ``t_station``; MCAP ``log_time`` is ``t_s[0]``, ``publish_time`` the first state's
        ``t``."""
        self._check_open()
        if not states or len(states) != len(t_s):
            raise RecordingError("a haptic batch needs one log time per state, and a state")
        channel_id = self._channels.get(HapticState.TOPIC)
        if channel_id is None or self._schemas[HapticState.TOPIC] != schemas.HAPTIC_BATCH:
            schema = json.dumps(schemas.haptic_batch_schema(), indent=1).encode()
            channel_id = self._channel(HapticState.TOPIC, schemas.HAPTIC_BATCH, schema)
        data = schemas.encode_haptic_batch(states, t_s)
        self._add(channel_id, t_s[0], data, states[0]["t"])

    def _keep_frame(self, topic: str, t: float) -> bool:
        rate = self.options.images.max_rate_hz
        last = self._last_image_t.get(topic)
        if rate is not None and last is not None and t - last < 0.9 / rate:
            self.frames_skipped += 1
            return False
        self._last_image_t[topic] = t
        return True

    def write_item(self, item: object) -> None:
        """Record whatever a flight's sink gives: a depth or colour frame (:meth:`write_depth`,
        :meth:`write_color`) or a small message (:meth:`write`); anything else is ignored."""
        if isinstance(item, DepthImage):
            self.write_depth(item)
        elif isinstance(item, ColorImage):
            self.write_color(item)
        elif isinstance(item, Message):
            self.write(item)

    def write_depth(self, img: DepthImage) -> bool:
        """Record a depth frame as ``foxglove.RawImage`` ``16UC1``; False if rate-skipped."""
        self._check_open()
        images.check_depth(img)
        if not self._keep_frame(DepthImage.TOPIC, img.t):
            return False
        channel_id = self._channels.get(DepthImage.TOPIC)
        if channel_id is None:
            channel_id = self._image_channel(DepthImage.TOPIC, images.RAW_IMAGE)
        self._add(channel_id, img.t, images.encode_depth(img))
        return True

    def write_color(self, img: ColorImage) -> bool:
        """Record a colour frame (JPEG or ``rgb8`` per the policy); False if rate-skipped."""
        self._check_open()
        images.check_color(img)
        if not self._keep_frame(ColorImage.TOPIC, img.t):
            return False
        policy = self.options.images
        channel_id = self._channels.get(ColorImage.TOPIC)
        if channel_id is None:
            raw = policy.color is ColorFormat.RAW
            schema = images.RAW_IMAGE if raw else images.COMPRESSED_IMAGE
            channel_id = self._image_channel(ColorImage.TOPIC, schema)
        self._add(channel_id, img.t, images.encode_color(img, policy.color, policy.jpeg_quality))
        return True

    def _image_channel(self, topic: str, schema: str) -> int:
        return self._channel(topic, schema, json.dumps(images.IMAGE_SCHEMAS[schema]).encode())

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Add one more MCAP metadata record (string keys and values)."""
        self._check_open()
        self._mcap.add_metadata(name, _check_metadata(name, data))

    def flush(self) -> None:
        """Close the open chunks and hand everything written so far to the OS."""
        for group in self._groups:
            if group.size_bytes:
                self._close_chunk(group)

    def close(self) -> None:
        """Write the last chunk, the index and the summary; close the file if we opened it."""
        if self._closed:
            return
        self._closed = True
        self.flush()
        self._mcap.finish()
        self._file.flush()
        if self._owns_file:
            self._file.close()

    def __enter__(self) -> FlightLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def topics(self) -> tuple[str, ...]:
        """Topics that have a channel so far, in registration order."""
        return tuple(self._channels)

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<FlightLogWriter {state}, {self.messages_written} messages>"
