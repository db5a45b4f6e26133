"""Record-by-record scan of an MCAP file that survives a crash-truncated or damaged tail, and
the CRC check of the chunks of an indexed one.

The ``mcap`` package's :class:`~mcap.stream_reader.StreamReader` (which its
``NonSeekingReader`` wraps) reads records in file order; here it reads through a stream whose
short reads count as end of file, and every chunk is checked against its CRC. A chunk record
that is whole but whose content is damaged (CRC mismatch, codec or parse error) is skipped and
noted (:class:`~drone_link.flightlog.errors.DamagedChunk`); the scan stops cleanly at the first
incomplete or unparsable record. Every record before it, including every message of every good
chunk, is yielded.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable, Collection, Iterator
from dataclasses import replace
from typing import IO

import lz4.frame
import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Chunk, ChunkIndex, Footer, Header, McapRecord, Message, MessageIndex
from mcap.stream_reader import (
    CRCValidationError,
    StreamReader,
    breakup_chunk,
    get_chunk_data_stream,
)
from mcap.summary import Summary

from drone_link.flightlog.errors import DamagedChunk, DamagedChunkError, NotAFlightLogError

_DAMAGE = (McapError, ValueError, struct.error, RuntimeError, EOFError, zstandard.ZstdError)
"""What a cut or corrupt record raises inside ``mcap`` (EndOfFile, CRC, codec, UTF-8 errors)."""


def _reason(exc: BaseException) -> str:
    if isinstance(exc, CRCValidationError):
        return "CRC mismatch"
    return f"{type(exc).__name__}: {exc}".rstrip(": ")


def _indexed_messages(file: IO[bytes], index: ChunkIndex) -> int:
    """Messages of one chunk, counted from its message index records (0 for unreadable ones)."""
    count = 0
    for offset in index.message_index_offsets.values():
        try:
            file.seek(offset + 1 + 8, io.SEEK_SET)  # opcode + record length
            count += len(MessageIndex.read(ReadDataStream(file)).records)
        except _DAMAGE:
            continue
    return count


def _read_chunk(file: IO[bytes], index: ChunkIndex) -> Chunk:
    file.seek(index.chunk_start_offset + 1 + 8, io.SEEK_SET)  # opcode + record length
    return Chunk.read(ReadDataStream(file))


def _damage(
    file: IO[bytes], summary: Summary, index: ChunkIndex, exc: BaseException
) -> DamagedChunk:
    offsets = sorted(c.chunk_start_offset for c in summary.chunk_indexes)
    return DamagedChunk(
        number=offsets.index(index.chunk_start_offset) + 1,
        offset_bytes=index.chunk_start_offset,
        start_ns=index.message_start_time,
        end_ns=index.message_end_time,
        messages=_indexed_messages(file, index),
        reason=_reason(exc),
    )


def read_chunk_records(file: IO[bytes], summary: Summary, index: ChunkIndex) -> list[McapRecord]:
    """The records of the chunk ``index`` of an indexed log, CRC-checked.

    Raises :class:`DamagedChunkError` (its ``damage`` says which chunk, which time range, how
    many messages) when the chunk cannot be read whole and intact.
    """
    try:
        return breakup_chunk(_read_chunk(file, index), validate_crc=True)
    except _DAMAGE as exc:
        raise _damaged(file, summary, index, exc) from exc


_CHUNK_HEAD = struct.Struct("<BQQQQI")
"""Opcode, record length, message start and end time, uncompressed size, uncompressed CRC."""
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""Opcode, record length, channel id, sequence, log time, publish time: then the data."""
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        return zstandard.decompress(data, size)
    if compression == "lz4":
        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise ValueError(f"unknown chunk compression {compression!r}")


def _indexed_chunk(
    file: IO[bytes], index: ChunkIndex, channel_ids: Collection[int]
) -> tuple[bytes, dict[int, np.ndarray]]:
    """The decompressed, CRC-checked records of one chunk and, per channel of ``channel_ids``
    it holds, the (log time, offset) pairs of its message index, in file order."""
    file.seek(index.chunk_start_offset)
    raw = file.read(index.chunk_length + index.message_index_length)
    _, _, _, _, size, crc = _CHUNK_HEAD.unpack_from(raw, 0)
    at = _CHUNK_HEAD.size
    (name_length,) = _U32.unpack_from(raw, at)
    compression = raw[at + 4 : at + 4 + name_length].decode()
    at += 4 + name_length
    (records_length,) = _U64.unpack_from(raw, at)
    data = _decompress(compression, raw[at + 8 : at + 8 + records_length], size)
    if len(data) != size:
        raise ValueError(f"chunk decompressed to {len(data)} bytes, not {size}")
    if crc and zlib.crc32(data) != crc:
        raise CRCValidationError(expected=crc, actual=zlib.crc32(data), record=index)
    entries: dict[int, np.ndarray] = {}
    for channel_id in channel_ids:
        offset = index.message_index_offsets.get(channel_id)
        if offset is None:
            continue
        at = offset - index.chunk_start_offset + 1 + 8 + 2  # opcode, length, channel id
        (entries_length,) = _U32.unpack_from(raw, at)
        pairs = np.frombuffer(raw, "<u8", entries_length // 8, at + 4).reshape(-1, 2)
        entries[channel_id] = pairs[np.argsort(pairs[:, 1], kind="stable")]
    return data, entries


def _damaged(
    file: IO[bytes], summary: Summary, index: ChunkIndex, exc: BaseException
) -> DamagedChunkError:
    damage = _damage(file, summary, index, exc)
    return DamagedChunkError(f"damaged {damage.describe()}", damage)


def read_chunk_messages(
    file: IO[bytes], summary: Summary, index: ChunkIndex, channel_ids: Collection[int]
) -> list[Message]:
    """The message records of ``channel_ids`` in the chunk ``index`` of an indexed log, in file
    order, CRC-checked: located through the chunk's message index records (which follow it),
    so the records of other channels are never parsed.

    Raises :class:`DamagedChunkError` as :func:`read_chunk_records` does.
    """
    try:
        data, entries = _indexed_chunk(file, index, channel_ids)
        offsets = sorted(o for pairs in entries.values() for o in pairs[:, 1].tolist())
        out = []
        for start in offsets:
            _, length, channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(
                data, start
            )
            body = data[start + _MESSAGE_HEAD.size : start + 9 + length]
            out.append(Message(channel_id=channel_id, log_time=log_time, data=body,
                               publish_time=publish_time, sequence=sequence))  # fmt: skip
    except _DAMAGE as exc:
        raise _damaged(file, summary, index, exc) from exc
    return out


def read_chunk_payloads(
    file: IO[bytes], summary: Summary, index: ChunkIndex, channel_ids: Collection[int]
) -> dict[int, tuple[np.ndarray, bytes]]:
    """Per channel of ``channel_ids`` in the chunk ``index``: the log times [ns] (n,) of its
    messages in file order and their data joined by ``,`` (so ``b"[" + joined + b"]"`` is the
    JSON array of JSON messages), gathered by numpy in one pass (no Python work per message).
    CRC-checked; raises :class:`DamagedChunkError` as :func:`read_chunk_records` does."""
    try:
        data, entries = _indexed_chunk(file, index, channel_ids)
        buffer = np.frombuffer(data, np.uint8)
        out = {}
        for channel_id, pairs in entries.items():
            if not len(pairs):
                continue
            offsets = pairs[:, 1].astype(np.int64)
            length_bytes = buffer[offsets[:, None] + 1 + np.arange(8)]  # the record length
            length = np.ascontiguousarray(length_bytes).view("<u8").ravel().astype(np.int64)
            sizes = length - (_MESSAGE_HEAD.size - 9) + 1  # the data and a separator
            ends = np.cumsum(sizes)
            where = np.arange(int(ends[-1])) + np.repeat(
                offsets + _MESSAGE_HEAD.size - ends + sizes, sizes
            )
            joined = buffer[np.minimum(where, len(buffer) - 1)]
            joined[ends - 1] = ord(",")
            out[channel_id] = (pairs[:, 0].astype(np.int64), joined[:-1].tobytes())
    except _DAMAGE as exc:
        raise _damaged(file, summary, index, exc) from exc
    return out


def check_chunks(
    file: IO[bytes],
    summary: Summary,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[DamagedChunk, ...]:
    """Every damaged chunk of an indexed log, in file order.

    Reads every chunk: decompresses it and compares its CRC (chunks written without one are
    parsed instead). ``progress(chunks_done, chunks_total)`` is called after each chunk.
    """
    damaged = []
    indexes = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    for n, index in enumerate(indexes, 1):
        try:
            chunk = _read_chunk(file, index)
            if chunk.uncompressed_crc:
                get_chunk_data_stream(chunk, validate_crc=True)
            else:
                breakup_chunk(chunk)
        except _DAMAGE as exc:
            damaged.append(_damage(file, summary, index, exc))
        if progress is not None:
            progress(n, len(indexes))
    return tuple(damaged)


class _WholeReads:
    """File wrapper: ``read(n)`` returns exactly ``n`` bytes or ``b""`` (cut record)."""

    def __init__(self, file: IO[bytes]) -> None:
        self._file = file
        self.position = 0

    def read(self, n: int) -> bytes:
        data = self._file.read(n)
        while len(data) < n:
            more = self._file.read(n - len(data))
            if not more:
                return b""
            data += more
        self.position += n
        return data


class RecordScanner:
    """Scan the records of one MCAP stream, positioned at its start.

    After iterating :meth:`records`: ``complete`` is True when the footer was reached,
    ``good_bytes`` is the end offset of the last whole record, ``stop_reason`` says why the
    scan ended early (empty when complete), ``chunks`` counts the good chunks, ``damaged``
    lists the skipped ones and ``compression`` is the first chunk's codec.
    """

    def __init__(self, file: IO[bytes]) -> None:
        self._stream = _WholeReads(file)
        self.name = str(getattr(file, "name", "stream"))
        self.complete = False
        self.good_bytes = 0
        self.stop_reason = ""
        self.compression = ""
        self.chunks = 0
        self.damaged: list[DamagedChunk] = []

    @property
    def position(self) -> int:
        """Bytes consumed so far."""
        return self._stream.position

    def records(self) -> Iterator[McapRecord]:
        """Every whole record in file order, good chunks broken up into their records
        (damaged ones are left out and noted in ``damaged``).

        Raises :class:`NotAFlightLogError` when the stream does not start with the MCAP magic
        and a header record.
        """
        # chunks are CRC-checked one by one; the data-section CRC would fail for any of them
        # mcap's annotation asks for a whole IO[bytes]; its ReadDataStream only calls read(n)
        reader = StreamReader(self._stream, emit_chunks=True, validate_crcs=False)  # type: ignore[arg-type]
        it = reader.records
        try:
            first = next(it)
        except _DAMAGE as exc:
            raise NotAFlightLogError(
                f"{self.name}: not an MCAP file, or cut before the end of its header"
            ) from exc
        if not isinstance(first, Header):
            raise NotAFlightLogError(f"{self.name}: not an MCAP file (no header record)")
        self.good_bytes = self._stream.position
        yield first
        after_damage = False  # the message indexes of a damaged chunk follow it
        while True:
            start = self.good_bytes
            try:
                record = next(it)
            except StopIteration:
                self.complete = True
                return
            except _DAMAGE as exc:
                self.stop_reason = _reason(exc)
                return
            self.good_bytes = self._stream.position
            parts: list[McapRecord] = [record]
            if isinstance(record, Chunk):
                self.compression = self.compression or record.compression or "none"
                after_damage = False
                try:
                    parts = breakup_chunk(record, validate_crc=True)
                    self.chunks += 1
                except _DAMAGE as exc:
                    parts, after_damage = [], True
                    self.damaged.append(self._damage(record, start, exc))
            elif isinstance(record, MessageIndex) and after_damage:
                last = self.damaged[-1]
                self.damaged[-1] = replace(last, messages=last.messages + len(record.records))
            else:
                after_damage = False
            yield from parts
            if isinstance(record, Footer):
                self.complete = True
                return

    def _damage(self, chunk: Chunk, offset: int, exc: BaseException) -> DamagedChunk:
        return DamagedChunk(
            number=self.chunks + len(self.damaged) + 1,
            offset_bytes=offset,
            start_ns=chunk.message_start_time,
            end_ns=chunk.message_end_time,
            messages=0,
            reason=_reason(exc),
        )
