"""Record-by-record scan of an MCAP file that survives a crash-truncated or damaged tail.

The ``mcap`` package's :class:`~mcap.stream_reader.StreamReader` (which its
``NonSeekingReader`` wraps) reads records in file order; here it reads through a stream whose
short reads count as end of file, chunks are checked against their CRC, and the scan stops
cleanly at the first incomplete or damaged record. Every record before it, including every
message of every complete chunk, is yielded.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from typing import IO

import zstandard
from mcap.exceptions import McapError
from mcap.records import Chunk, Footer, Header, McapRecord
from mcap.stream_reader import StreamReader, breakup_chunk

from drone_link.flightlog.errors import NotAFlightLogError

_DAMAGE = (McapError, ValueError, struct.error, RuntimeError, zstandard.ZstdError)
"""What a cut or corrupt record raises inside ``mcap`` (EndOfFile, CRC, codec, UTF-8 errors)."""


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
    scan ended early (empty when complete), ``chunks`` counts the whole chunks and
    ``compression`` is the first chunk's codec.
    """

    def __init__(self, file: IO[bytes]) -> None:
        self._stream = _WholeReads(file)
        self.name = str(getattr(file, "name", "stream"))
        self.complete = False
        self.good_bytes = 0
        self.stop_reason = ""
        self.compression = ""
        self.chunks = 0

    @property
    def position(self) -> int:
        """Bytes consumed so far."""
        return self._stream.position

    def records(self) -> Iterator[McapRecord]:
        """Every whole record in file order, chunks broken up into their records.

        Raises :class:`NotAFlightLogError` when the stream does not start with the MCAP magic
        and a header record.
        """
        reader = StreamReader(self._stream, emit_chunks=True, validate_crcs=True)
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
        while True:
            try:
                record = next(it)
                parts = (
                    breakup_chunk(record, validate_crc=True)
                    if isinstance(record, Chunk)
                    else [record]
                )
            except StopIteration:
                self.complete = True
                return
            except _DAMAGE as exc:
                self.stop_reason = f"{type(exc).__name__}: {exc}".rstrip(": ")
                return
            if isinstance(record, Chunk):
                self.chunks += 1
                self.compression = self.compression or record.compression or "none"
            self.good_bytes = self._stream.position
            yield from parts
            if isinstance(record, Footer):
                self.complete = True
                return
