"""The flight log: MCAP files of JSON messages and Foxglove images.

Layout, topics, sizes and recovery are documented in docs/recording.md.
"""

from drone_link.flightlog.errors import (
    DamagedChunk,
    DamagedChunkError,
    NotAFlightLogError,
    RecordingError,
    TruncatedLogError,
)
from drone_link.flightlog.images import ColorFormat
from drone_link.flightlog.info import LogInfo, TopicInfo, log_info
from drone_link.flightlog.reader import FlightLogReader, LogEntry, stream_messages
from drone_link.flightlog.recover import RecoveryReport, has_index, recover
from drone_link.flightlog.writer import Compression, FlightLogWriter, ImagePolicy, WriterOptions

__all__ = [
    "ColorFormat",
    "Compression",
    "DamagedChunk",
    "DamagedChunkError",
    "FlightLogReader",
    "FlightLogWriter",
    "ImagePolicy",
    "LogEntry",
    "LogInfo",
    "NotAFlightLogError",
    "RecordingError",
    "RecoveryReport",
    "TopicInfo",
    "TruncatedLogError",
    "WriterOptions",
    "has_index",
    "log_info",
    "recover",
    "stream_messages",
]
