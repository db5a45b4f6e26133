"""A chunked MCAP file written one whole chunk at a time: the flight-log writer's output.

The ``mcap`` package's ``Writer`` builds a chunk message by message in Python (a record object
and a handful of ``struct`` calls and buffer writes each) and compresses zstd chunks at its
fixed level 3. :class:`~drone_link.flightlog.writer.FlightLogWriter` holds the messages of a
chunk until it closes it anyway, so :meth:`McapFile.write_chunk` packs them in one pass and
compresses at :data:`ZSTD_LEVEL` (docs/recording.md, *CPU*).

The layout is the one ``mcap``'s ``Writer`` writes (the MCAP specification [R-MCAP]): magic,
header, metadata records, chunks (each starts with the schema and channel records registered
since the chunk before, and is followed by its message indexes), data end, then the summary
(schemas, channels, statistics, chunk indexes, attachment and metadata indexes, summary offsets)
and the footer with the summary's CRC. Chunk CRCs are written; the data section's is 0, as
``mcap``'s ``Writer`` leaves it by default. The records other than the messages and their
indexes are ``mcap.records`` objects, written by their own code.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Sequence
from typing import IO

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

ZSTD_LEVEL = 1
"""zstd level of the chunks, below ``mcap``'s fixed 3: cheaper to compress for about the same
size (the figures: docs/recording.md, *CPU*)."""

ChunkRecord = tuple[int, int, bytes, int, int]
"""One message of a chunk: (channel id, log time [ns], data, publish time [ns], sequence)."""

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""Message record up to its data: opcode, record length, channel, sequence, log and publish
time."""
_MESSAGE_FIXED = _MESSAGE_HEAD.size - 9
"""Bytes of a message record's content besides its data."""


def _codec(compression: str) -> Callable[[bytes], bytes]:
    if compression == "zstd":
        return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress
    if compression == "lz4":
        return lz4.frame.compress
    if compression == "":
        return bytes
    raise ValueError(f"unknown chunk compression {compression!r}")


def _message_index(channel_id: int, entries: list[int]) -> bytes:
    """MessageIndex record of one channel: ``entries`` flat (log time, offset) pairs."""
    n = len(entries)
    head = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + 8 * n, channel_id, 8 * n)
    return head + struct.pack(f"<{n}Q", *entries)


class McapFile:
    """Writes one MCAP file to ``stream`` (binary, written at its current position, which must
    be its start): chunks compressed with ``compression`` (``"zstd"``, ``"lz4"`` or ``""``)."""

    def __init__(
        self, stream: IO[bytes], compression: str, *, library: str, profile: str = ""
    ) -> None:
        self._stream = stream
        self._compression = compression
        self._compress = _codec(compression)
        self._offset = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._pending = RecordBuilder()
        """Schema and channel records for the next chunk."""
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._counts: dict[int, int] = {}
        self._message_count = 0
        self._chunk_count = 0
        self._start_ns = 0
        self._end_ns = 0
        self._write(MCAP0_MAGIC)
        self._write_record(Header(profile=profile, library=library))

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._offset += len(data)

    def _write_record(self, record: McapRecord) -> int:
        """Write ``record`` at the end of the file; returns its length [bytes]."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        self._write(data)
        return len(data)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A new schema (written into the next chunk); returns its id."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        schema.write(self._pending)
        return schema.id

    def register_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_id: int,
        metadata: dict[str, str] | None = None,
    ) -> int:
        """A new channel (written into the next chunk); returns its id."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata or {},
        )
        self._channels.append(channel)
        channel.write(self._pending)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record, written now (outside the chunks)."""
        offset = self._offset
        length = self._write_record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_attachment(
        self, create_time_ns: int, log_time_ns: int, name: str, media_type: str, data: bytes
    ) -> None:
        """An attachment record (with its CRC), written now (outside the chunks)."""
        offset = self._offset
        length = self._write_record(
            Attachment(
                create_time=create_time_ns,
                log_time=log_time_ns,
                name=name,
                media_type=media_type,
                data=data,
            )
        )
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                log_time=log_time_ns,
                create_time=create_time_ns,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )

    def write_chunk(self, records: Sequence[ChunkRecord]) -> None:
        """One chunk of ``records`` (in file order), its message indexes, handed to the OS."""
        if not records:
            return
        prefix = self._pending.end()
        parts = [prefix]
        offset = len(prefix)
        index: dict[int, list[int]] = {}
        counts = self._counts
        pack = _MESSAGE_HEAD.pack
        for channel_id, log_ns, data, publish_ns, seq in records:
            entries = index.get(channel_id)
            if entries is None:
                entries = index[channel_id] = []
            entries += (log_ns, offset)
            head = pack(
                Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, seq, log_ns, publish_ns
            )
            parts += (head, data)
            offset += len(head) + len(data)
            counts[channel_id] = counts.get(channel_id, 0) + 1
        log_times = [r[1] for r in records]
        start_ns, end_ns = min(log_times), max(log_times)
        if self._message_count == 0:
            self._start_ns, self._end_ns = start_ns, end_ns
        self._start_ns, self._end_ns = min(self._start_ns, start_ns), max(self._end_ns, end_ns)
        self._message_count += len(records)
        self._chunk_count += 1
        data = b"".join(parts)
        compressed = self._compress(data)
        chunk_offset = self._offset
        chunk_length = self._write_record(
            Chunk(
                message_start_time=start_ns,
                message_end_time=end_ns,
                uncompressed_size=len(data),
                uncompressed_crc=zlib.crc32(data),
                compression=self._compression,
                data=compressed,
            )
        )
        index_start = self._offset
        index_offsets = {}
        for channel_id, entries in index.items():
            index_offsets[channel_id] = self._offset
            self._write(_message_index(channel_id, entries))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start_ns,
                message_end_time=end_ns,
                chunk_start_offset=chunk_offset,
                chunk_length=chunk_length,
                message_index_offsets=index_offsets,
                message_index_length=self._offset - index_start,
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )
        self._stream.flush()

    def finish(self) -> None:
        """Data end, summary and footer (the stream is flushed, not closed)."""
        self._write_record(DataEnd(data_section_crc=0))
        summary_start = self._offset
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []
        statistics = Statistics(
            message_count=self._message_count,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes),
            chunk_count=self._chunk_count,
            message_start_time=self._start_ns,
            message_end_time=self._end_ns,
            channel_message_counts=dict(self._counts),
        )
        groups: tuple[tuple[Opcode, Sequence[McapRecord]], ...] = (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        for opcode, group in groups:
            group_start = summary.count
            for record in group:
                record.write(summary)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + group_start,
                    group_length=summary.count - group_start,
                )
            )
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        footer_head = struct.pack(
            "<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start
        )
        self._write(data)
        self._write_record(
            Footer(
                summary_start=summary_start,
                summary_offset_start=summary_offset_start,
                summary_crc=zlib.crc32(footer_head, zlib.crc32(data)),
            )
        )
        self._write(MCAP0_MAGIC)
        self._stream.flush()
