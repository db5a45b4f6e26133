"""Flight-log reader: typed messages and raw dicts back out of a log written by the writer.

:class:`FlightLogReader` opens an indexed (complete or recovered) log and seeks through the
MCAP chunk index for topic and time-range queries, yielding in log-time order even where
chunks overlap in log time; every chunk read is CRC-checked.
:func:`stream_messages` reads a crash-truncated log in file order and returns every message
of every complete chunk. Times in the API are seconds; MCAP ``log_time`` is ``t`` in ns.
"""

from __future__ import annotations

import heapq
import io
import json
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.reader import SeekingReader, make_reader
from mcap.records import Channel, ChunkIndex, Message, Schema
from mcap.summary import Summary

from drone_link.flightlog import images, schemas
from drone_link.flightlog.errors import (
    DamagedChunk,
    DamagedChunkError,
    RecordingError,
    TruncatedLogError,
)
from drone_link.flightlog.recover import has_index
from drone_link.flightlog.scan import RecordScanner, check_chunks, read_chunk_records
from drone_link.messages import ColorImage, DepthImage
from drone_link.messages import Message as SmallMessage

Typed = SmallMessage | DepthImage | ColorImage


@dataclass(frozen=True)
class LogEntry:
    """One recorded message: MCAP ``topic``, ``log_time_ns`` and per-channel ``sequence``, the
    decoded JSON ``raw`` dict and the typed ``message`` (None for schemas hapteleop does not
    know)."""

    topic: str
    log_time_ns: int
    sequence: int
    raw: dict[str, Any]
    message: Typed | None


def decode_entry(schema: Schema | None, channel: Channel, record: Message) -> LogEntry:
    """Decode one MCAP message of a flight log into a :class:`LogEntry`."""
    name = schema.name if schema is not None else ""
    message: Typed | None = None
    if channel.message_encoding != "json":
        raw: dict[str, Any] = {}
    elif name in schemas.CLASS_BY_SCHEMA:
        message, raw = schemas.decode_message(schemas.CLASS_BY_SCHEMA[name], record.data)
    else:
        try:
            raw = json.loads(record.data)
        except ValueError as exc:
            raise RecordingError(f"{channel.topic}: message is not JSON: {exc}") from exc
        if name in images.IMAGE_SCHEMAS:
            message = images.decode_image(channel.topic, name, raw)
    return LogEntry(channel.topic, record.log_time, record.sequence, raw, message)


def _ns(t: float | None) -> int | None:
    return None if t is None else max(0, round(t * 1e9))


def _may_match(
    summary: Summary, index: ChunkIndex, wanted: list[str] | None, lo: int | None, hi: int | None
) -> bool:
    """Whether the chunk ``index`` can hold a message of ``wanted`` with ``lo ≤ t < hi`` [ns]
    (from its time span and message indexes)."""
    if (lo is not None and index.message_end_time < lo) or (
        hi is not None and index.message_start_time >= hi
    ):
        return False
    if wanted is None or not index.message_index_offsets:
        return True
    return any(summary.channels[c].topic in wanted for c in index.message_index_offsets)


def _topic_list(topics: str | Iterable[str] | None) -> list[str] | None:
    if topics is None:
        return None
    return [topics] if isinstance(topics, str) else list(topics)


class FlightLogReader:
    """Reads an indexed flight log (a path or a seekable binary file).

    Raises :class:`TruncatedLogError` when the file has no index (run ``hapteleop recover``)
    and :class:`~drone_link.flightlog.errors.NotAFlightLogError` when it is not MCAP.
    """

    def __init__(self, source: str | os.PathLike[str] | IO[bytes]) -> None:
        if isinstance(source, str | os.PathLike):
            self._file: IO[bytes] = open(Path(source), "rb")  # noqa: SIM115
            self._owns_file = True
            self.name = str(source)
        else:
            # mcap wraps raw files in a BufferedReader that closes them when collected
            self._file = io.BufferedReader(source) if isinstance(source, io.RawIOBase) else source
            self._owns_file = False
            self.name = str(getattr(source, "name", "<stream>"))
        try:
            if not has_index(self._file):
                raise TruncatedLogError(
                    f"{self.name} has no index (the recording was cut short); "
                    f"run `hapteleop recover {self.name}`"
                )
            self._reader = make_reader(self._file, validate_crcs=True)
            if not isinstance(self._reader, SeekingReader):
                raise RecordingError(f"{self.name}: the stream is not seekable")
            summary = self._reader.get_summary()
            assert summary is not None  # has_index read it
            self._summary = summary
        except BaseException:
            self.close()
            raise

    def iter_messages(
        self,
        topics: str | Iterable[str] | None = None,
        start_time: float | None = None,
        end_time: float | None = None,
    ) -> Iterator[LogEntry]:
        """Messages of ``topics`` (all if None) with ``start_time ≤ t < end_time`` [s], in
        log-time order (ties in file order), each once; only the chunks that can match are
        read, each CRC-checked.

        Chunks may overlap in log time and hold their messages in any order (a recorder
        starved of CPU wrote such logs): a chunk is read once the merge reaches its start
        time, and its messages wait in a heap until no unread chunk can hold an earlier one.
        Raises :class:`DamagedChunkError` at a damaged chunk (``hapteleop recover`` rebuilds the
        log without it).
        """
        summary = self._summary
        wanted = _topic_list(topics)
        lo, hi = _ns(start_time), _ns(end_time)
        chunks = sorted(
            (c for c in summary.chunk_indexes if _may_match(summary, c, wanted, lo, hi)),
            key=lambda c: (c.message_start_time, c.chunk_start_offset),
        )
        pending: list[tuple[int, int, int, Message]] = []
        k = 0
        while k < len(chunks) or pending:
            if k < len(chunks) and (not pending or chunks[k].message_start_time <= pending[0][0]):
                self._push(chunks[k], wanted, lo, hi, pending)
                k += 1
                continue
            *_, record = heapq.heappop(pending)
            channel = summary.channels[record.channel_id]
            yield decode_entry(summary.schemas.get(channel.schema_id), channel, record)

    def _push(
        self,
        index: ChunkIndex,
        wanted: list[str] | None,
        lo: int | None,
        hi: int | None,
        pending: list[tuple[int, int, int, Message]],
    ) -> None:
        """Put the matching messages of one chunk on the heap, keyed (log time, file order)."""
        channels = self._summary.channels
        try:
            records = read_chunk_records(self._file, self._summary, index)
        except DamagedChunkError as exc:
            raise DamagedChunkError(
                f"{self.name}: {exc}; `hapteleop recover {self.name}` rebuilds the log without it",
                exc.damage,
            ) from exc
        for n, record in enumerate(records):
            if not isinstance(record, Message):
                continue
            t = record.log_time
            if (lo is not None and t < lo) or (hi is not None and t >= hi):
                continue
            if wanted is None or channels[record.channel_id].topic in wanted:
                heapq.heappush(pending, (t, index.chunk_start_offset, n, record))

    def damaged_chunks(
        self, progress: Callable[[int, int], None] | None = None
    ) -> tuple[DamagedChunk, ...]:
        """Every chunk that fails its CRC or cannot be read, in file order (reads them all;
        ``progress(chunks_done, chunks_total)`` after each)."""
        return check_chunks(self._file, self._summary, progress)

    def metadata(self) -> dict[str, dict[str, str]]:
        """Every metadata record by name (a later record of the same name wins)."""
        return {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}

    def summary(self) -> Summary:
        """The MCAP summary (statistics, channels, schemas, chunk indexes)."""
        return self._summary

    def close(self) -> None:
        """Close the file if this reader opened it."""
        if self._owns_file:
            self._file.close()

    def __enter__(self) -> FlightLogReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def stream_messages(
    source: str | os.PathLike[str] | IO[bytes],
    topics: str | Iterable[str] | None = None,
) -> Iterator[LogEntry]:
    """Every message of every complete chunk of a possibly truncated log, in file order.

    Works on complete logs too, and on non-seekable streams. Metadata are skipped (see
    :func:`drone_link.flightlog.recover.recover` to keep them).
    """
    wanted = None if topics is None else set(_topic_list(topics) or ())
    if isinstance(source, str | os.PathLike):
        with open(Path(source), "rb") as f:
            yield from stream_messages(f, topics)
        return
    schemas_by_id: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in RecordScanner(source).records():
        if isinstance(record, Schema):
            schemas_by_id[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise RecordingError(f"message on unknown channel {record.channel_id}")
            if wanted is None or channel.topic in wanted:
                yield decode_entry(schemas_by_id.get(channel.schema_id), channel, record)
