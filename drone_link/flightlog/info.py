"""What a flight log holds (``hapteleop log-info``): topics, counts, rates, time span, metadata.

Complete logs are summarised from their MCAP summary section, and every chunk is read and
checked against its CRC; truncated ones by a linear scan of their complete chunks. Damaged
chunks are listed (which chunk, which time range, how many messages).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.reader import make_reader
from mcap.records import Channel, Header, Message, Metadata, Schema

from drone_link.flightlog.errors import DamagedChunk
from drone_link.flightlog.recover import has_index
from drone_link.flightlog.scan import RecordScanner, check_chunks


@dataclass(frozen=True)
class TopicInfo:
    """One channel: topic, schema name, message encoding and message count."""

    topic: str
    schema: str
    encoding: str
    count: int


@dataclass(frozen=True)
class LogInfo:
    """Summary of one log. Times are MCAP log times [ns] (= source ``t``·10⁹); ``indexed`` is
    False for a truncated file; ``damaged`` lists the chunks that fail their CRC (``hapteleop
    recover`` rebuilds the file without them). Counts include the messages of damaged chunks
    in an indexed file (its summary counted them), not in a truncated one."""

    path: str
    size_bytes: int
    indexed: bool
    library: str
    compression: str
    chunk_count: int
    start_ns: int
    end_ns: int
    topics: tuple[TopicInfo, ...]
    metadata: dict[str, dict[str, str]]
    damaged: tuple[DamagedChunk, ...]

    @property
    def message_count(self) -> int:
        """Messages on all topics."""
        return sum(t.count for t in self.topics)

    @property
    def duration_s(self) -> float:
        """Log time from the first to the last message [s]."""
        return (self.end_ns - self.start_ns) * 1e-9


def _topics(
    channels: dict[int, Channel], schemas: dict[int, Schema], counts: dict[int, int]
) -> tuple[TopicInfo, ...]:
    out = []
    for cid, ch in channels.items():
        schema = schemas.get(ch.schema_id)
        name = schema.name if schema is not None else ""
        out.append(TopicInfo(ch.topic, name, ch.message_encoding, counts.get(cid, 0)))
    return tuple(sorted(out, key=lambda t: t.topic))


def log_info(
    path: str | os.PathLike[str], progress: Callable[[int, int], None] | None = None
) -> LogInfo:
    """Summarise the flight log at ``path`` (complete or truncated); ``progress(done, total)``
    follows the check of a complete file's chunks."""
    p = Path(path)
    size = p.stat().st_size
    with open(p, "rb") as f:
        if has_index(f):
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None  # has_index() read it
            stats = summary.statistics
            codecs = sorted({c.compression or "none" for c in summary.chunk_indexes})
            return LogInfo(
                path=str(p),
                size_bytes=size,
                indexed=True,
                library=reader.get_header().library,
                compression=",".join(codecs),
                chunk_count=len(summary.chunk_indexes),
                start_ns=stats.message_start_time if stats else 0,
                end_ns=stats.message_end_time if stats else 0,
                topics=_topics(
                    summary.channels,
                    summary.schemas,
                    dict(stats.channel_message_counts) if stats else {},
                ),
                metadata={m.name: dict(m.metadata) for m in reader.iter_metadata()},
                damaged=check_chunks(f, summary, progress),
            )
        return _scan_info(p, f, size)


def _scan_info(p: Path, f: IO[bytes], size: int) -> LogInfo:
    scanner = RecordScanner(f)
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    counts: dict[int, int] = {}
    metadata: dict[str, dict[str, str]] = {}
    library = ""
    start, end = None, 0
    for record in scanner.records():
        if isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            start = record.log_time if start is None else min(start, record.log_time)
            end = max(end, record.log_time)
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Header):
            library = record.library
    return LogInfo(
        path=str(p),
        size_bytes=size,
        indexed=False,
        library=library,
        compression=scanner.compression or "none",
        chunk_count=scanner.chunks,
        start_ns=start or 0,
        end_ns=end,
        topics=_topics(channels, schemas, counts),
        metadata=metadata,
        damaged=tuple(scanner.damaged),
    )
