"""Rebuild the index and summary of a crash-truncated flight log (``hapteleop recover``).

A recorder that dies leaves a file without its summary: ``mcap``'s seeking reader cannot open
it. :func:`recover` scans it (:class:`~drone_link.flightlog.scan.RecordScanner`), keeps every
schema, channel, metadata record, attachment and every message of every complete, intact
chunk, in file order, and writes them to a new, fully indexed MCAP file with the same header
and chunk compression, by the writer of every flight log
(:class:`~drone_link.flightlog.mcap_file.McapFile`: zstd at its level, chunks of about 4 MiB
of messages). Chunks that fail their CRC are left out (and reported); the schemas and
channels of a complete file's summary are copied first, so that losing the chunk where a
channel first appeared loses no later message. The source file is never modified.
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import FOOTER_SIZE, make_reader
from mcap.records import Attachment, Channel, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import MAGIC_SIZE
from mcap.writer import MCAP0_MAGIC

from drone_link.flightlog.errors import DamagedChunk, RecordingError
from drone_link.flightlog.mcap_file import ChunkRecord, McapFile
from drone_link.flightlog.scan import RecordScanner

_COMPRESSIONS = frozenset({"zstd", "lz4"})
"""Chunk compressions the copy keeps (any other: uncompressed chunks)."""
_CHUNK_SIZE = 4 << 20
"""Message bytes per chunk of the copy."""


def has_index(file: IO[bytes]) -> bool:
    """True when a seekable MCAP file ends with a valid footer that points at a summary.

    Leaves the file position at 0.
    """
    try:
        size = file.seek(0, io.SEEK_END)
        tail = FOOTER_SIZE + MAGIC_SIZE
        if size < 2 * MAGIC_SIZE + tail:
            return False
        file.seek(-tail, io.SEEK_END)
        end = file.read(tail)
        if end[-MAGIC_SIZE:] != MCAP0_MAGIC or end[0] != Opcode.FOOTER:
            return False
        file.seek(0)
        return make_reader(file).get_summary() is not None
    except (McapError, ValueError, OSError, struct.error):
        return False
    finally:
        file.seek(0)


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover` kept: ``messages`` per ``topics``, metadata records and
    attachments, the bytes of the source that were whole (``good_bytes`` of ``source_bytes``),
    ``was_complete`` (the source already had its footer) and why the scan stopped; what it left
    out: the ``damaged`` chunks and ``orphaned_messages``, messages on a channel whose
    definition was in a damaged chunk of a truncated file."""

    source_bytes: int
    good_bytes: int
    messages: int
    topics: dict[str, int]
    metadata_records: int
    attachments: int
    was_complete: bool
    stop_reason: str
    damaged: tuple[DamagedChunk, ...]
    orphaned_messages: int


class _Copier:
    """Writes the records of one source log into a new :class:`McapFile` (the flight-log
    writer's), renumbering ids; messages are packed into chunks of about ``_CHUNK_SIZE``."""

    def __init__(self, out: IO[bytes], header: Header, compression: str) -> None:
        self.file = McapFile(out, compression, library=header.library, profile=header.profile)
        self.schema_ids: dict[int, int] = {}
        self.channel_ids: dict[int, int] = {}
        self.channel_topic: dict[int, str] = {}
        self.topics: dict[str, int] = {}
        self.metadata_records = 0
        self.attachments = 0
        self.orphaned_messages = 0
        self._chunk: list[ChunkRecord] = []
        self._chunk_bytes = 0

    def copy(self, record: McapRecord) -> None:
        """Copy one record: schemas and channels once, metadata, attachments, messages."""
        f = self.file
        if isinstance(record, Message):
            new_id = self.channel_ids.get(record.channel_id)
            if new_id is None:
                self.orphaned_messages += 1
                return
            self._chunk.append(
                (new_id, record.log_time, record.data, record.publish_time, record.sequence)
            )
            self._chunk_bytes += len(record.data)
            if self._chunk_bytes >= _CHUNK_SIZE:
                self._flush()
            topic = self.channel_topic[record.channel_id]
            self.topics[topic] = self.topics.get(topic, 0) + 1
        elif isinstance(record, Schema):
            if record.id not in self.schema_ids:
                self.schema_ids[record.id] = f.register_schema(
                    record.name, record.encoding, record.data
                )
        elif isinstance(record, Channel):
            if record.id not in self.channel_ids:
                schema_id = self.schema_ids.get(record.schema_id, 0)
                self.channel_ids[record.id] = f.register_channel(
                    record.topic, record.message_encoding, schema_id, dict(record.metadata)
                )
                self.channel_topic[record.id] = record.topic
        elif isinstance(record, Metadata):
            f.add_metadata(record.name, dict(record.metadata))
            self.metadata_records += 1
        elif isinstance(record, Attachment):
            f.add_attachment(
                record.create_time, record.log_time, record.name, record.media_type, record.data
            )
            self.attachments += 1

    def _flush(self) -> None:
        self.file.write_chunk(self._chunk)
        self._chunk = []
        self._chunk_bytes = 0

    def finish(self) -> None:
        """The last chunk, the index and the summary."""
        self._flush()
        self.file.finish()


def recover(
    source: str | os.PathLike[str],
    destination: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> RecoveryReport:
    """Write a fully indexed copy of every whole record of ``source`` to ``destination``.

    ``progress(bytes_done, bytes_total)`` is called as the scan advances. Raises
    :class:`~drone_link.flightlog.errors.NotAFlightLogError` when ``source`` is not MCAP,
    :class:`RecordingError` when ``destination`` is ``source``, and ``FileExistsError`` when
    ``destination`` exists and ``overwrite`` is False. On error no destination file is left.
    """
    src, dst = Path(source), Path(destination)
    if dst.exists() and src.resolve() == dst.resolve():
        raise RecordingError("the recovered file must not replace the damaged one")
    total = src.stat().st_size
    with open(src, "rb") as f_in:
        summary = make_reader(f_in).get_summary() if has_index(f_in) else None
        f_in.seek(0)
        known: list[Schema | Channel] = (
            [] if summary is None else [*summary.schemas.values(), *summary.channels.values()]
        )
        scanner = RecordScanner(f_in)
        records = scanner.records()
        header = next(records)
        assert isinstance(header, Header)  # records() yields the header first or raises
        with open(dst, "wb" if overwrite else "xb") as f_out:
            try:
                copier = _copy_all(scanner, records, header, known, f_out, total, progress)
            except BaseException:
                f_out.close()
                dst.unlink()
                raise
    if progress is not None:
        progress(total, total)
    return RecoveryReport(
        source_bytes=total,
        good_bytes=scanner.good_bytes,
        messages=sum(copier.topics.values()),
        topics=copier.topics,
        metadata_records=copier.metadata_records,
        attachments=copier.attachments,
        was_complete=scanner.complete,
        stop_reason=scanner.stop_reason,
        damaged=tuple(scanner.damaged),
        orphaned_messages=copier.orphaned_messages,
    )


def _copy_all(
    scanner: RecordScanner,
    records: Iterator[McapRecord],
    header: Header,
    known: list[Schema | Channel],
    out: IO[bytes],
    total: int,
    progress: Callable[[int, int], None] | None,
) -> _Copier:
    """Copy every record after the header; the writer starts at the first chunked record so
    that it takes the source's chunk compression, and copies the ``known`` schemas and
    channels (a complete source's summary) first."""
    copier: _Copier | None = None
    held: list[McapRecord] = [*known]
    for record in records:
        if progress is not None:
            progress(scanner.position, total)
        if copier is None and isinstance(record, Message | Schema | Channel):
            compression = scanner.compression if scanner.compression in _COMPRESSIONS else ""
            copier = _Copier(out, header, compression)
            for h in held:
                copier.copy(h)
        if copier is None:
            held.append(record)
        else:
            copier.copy(record)
    if copier is None:
        copier = _Copier(out, header, "zstd")
        for h in held:
            copier.copy(h)
    copier.finish()
    return copier
