"""Errors of the flight log (all subclasses of :class:`~drone_link.errors.DroneLinkError`)."""

from __future__ import annotations

from drone_link.errors import DroneLinkError


class RecordingError(DroneLinkError):
    """Root of flight-log errors: bad input to the writer, unreadable or foreign files."""


class TruncatedLogError(RecordingError):
    """The file has no summary/index (the recorder crashed); ``hapteleop recover`` rebuilds it."""


class NotAFlightLogError(RecordingError):
    """The file is not an MCAP file, or is cut before its header."""
