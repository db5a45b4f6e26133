"""Errors of the flight log (all subclasses of :class:`~drone_link.errors.DroneLinkError`)."""

from __future__ import annotations

from dataclasses import dataclass

from drone_link.errors import DroneLinkError


class RecordingError(DroneLinkError):
    """Root of flight-log errors: bad input to the writer, unreadable or foreign files."""


class TruncatedLogError(RecordingError):
    """The file has no summary/index (the recorder crashed); ``hapteleop recover`` rebuilds it."""


class NotAFlightLogError(RecordingError):
    """The file is not an MCAP file, or is cut before its header."""


@dataclass(frozen=True)
class DamagedChunk:
    """A whole chunk record whose content fails its CRC, decompression or parsing.

    number       : position of the chunk in the file (1 = first), counting damaged ones.
    offset_bytes : where its record starts in the file.
    start_ns, end_ns : log times of its first and last message [ns], from its (uncompressed)
                   chunk header.
    messages     : messages it held, from its message indexes (which lie outside the chunk).
    reason       : what failed.
    """

    number: int
    offset_bytes: int
    start_ns: int
    end_ns: int
    messages: int
    reason: str

    def describe(self) -> str:
        """Which chunk, which time range, how many messages, why (for "damaged …")."""
        return (
            f"chunk {self.number} at byte {self.offset_bytes:,} "
            f"(t = {self.start_ns * 1e-9:.3f} – {self.end_ns * 1e-9:.3f} s, "
            f"{self.messages:,} messages): {self.reason}"
        )


class DamagedChunkError(RecordingError):
    """Reading met a damaged chunk (:attr:`damage`); ``hapteleop recover`` rebuilds the log
    without it."""

    def __init__(self, message: str, damage: DamagedChunk) -> None:
        super().__init__(message)
        self.damage = damage
