"""The whole flight's plotted series and events, read from a log's small-topic chunks only.

:func:`read_flight_series` gives what the replay's whole-flight plots draw (the series of the
live plots over the whole log: :data:`station.replay.export.PLOTTED_SERIES`) and what its
timeline marks (:mod:`station.replay.markers`): the drone's status (mode, collision count) and
the operator's mode requests.

Reading goes through the summary: only the chunks whose message indexes (in the summary) list
one of :data:`SERIES_TOPICS` are read, with their message index records (right after each
chunk), which give the offset of every message of those topics in the decompressed chunk; the
other records (IMU, haptic state, frames) are never parsed. The messages of a topic are
gathered by numpy (:func:`drone_link.flightlog.scan.read_chunk_payloads`), their numbers found
by one regular expression over all of them and parsed by numpy in one call (``json.loads`` of
them all when one does not match the writer's layout). A log whose frames fill chunks of their
own (``WriterOptions.separate_frame_chunks``, docs/recording.md) is read without decompressing
a single image; an older one (frames and small topics in the same chunks) reads the same, at
the cost of decompressing every chunk.

Times: each message's own ``t`` [s] (the log time, ``round(t·10⁹)`` ns, orders them; ties in
file order), as the live model places them; a command at its log time, the drone time the
station had heard when it sent it (docs/recording.md, *Recorder process*).
"""

from __future__ import annotations

import itertools
import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np
from mcap.summary import Summary

from drone_link.flightlog import DamagedChunkError, RecordingError
from drone_link.flightlog.scan import read_chunk_payloads
from drone_link.messages import (
    Command,
    DroneStatus,
    Estimate,
    GroundTruth,
    ModeRequest,
    Obstacle,
    YawRate,
)

_NUMBER = rb"([^,\]}]+)"
_VECTOR = rb"\[" + rb",".join([_NUMBER] * 3) + rb"\]"


@dataclass(frozen=True)
class _Layout:
    """Where a series' numbers are in one message: ``pattern`` matches the compact JSON the
    writer writes (``schemas.encode_message``: fields in declaration order, ``t`` first) with
    one group per number, ``t`` first; ``fields`` the same numbers from a decoded document,
    for messages the pattern does not match."""

    topic: str
    pattern: re.Pattern[bytes]
    fields: Callable[[dict], Sequence[float]]


def _layout(topic: str, tail: bytes, fields: Callable[[dict], Sequence[float]]) -> _Layout:
    return _Layout(topic, re.compile(rb'\{"t":' + _NUMBER + tail), fields)


SERIES_LAYOUTS: dict[str, _Layout] = {
    "v_est": _layout(Estimate.TOPIC, rb',"v":' + _VECTOR, lambda d: (d["t"], *d["v"])),
    "v_gt": _layout(GroundTruth.TOPIC, rb',"v":' + _VECTOR, lambda d: (d["t"], *d["v"])),
    "v_cmd": _layout(Command.TOPIC, rb',"v_des":' + _VECTOR, lambda d: (d["t"], *d["v_des"])),
    "v_obs": _layout(Obstacle.TOPIC, rb',"v_obs":' + _VECTOR, lambda d: (d["t"], *d["v_obs"])),
    "yaw_rate": _layout(
        YawRate.TOPIC,
        rb',"commanded":' + _NUMBER + rb',"measured":' + _NUMBER,
        lambda d: (d["t"], d["commanded"], d["measured"]),
    ),
}
"""Series name → where its (t, columns…) are in a message, as the live model fills them."""
SERIES_TOPICS = frozenset(
    {layout.topic for layout in SERIES_LAYOUTS.values()} | {DroneStatus.TOPIC, ModeRequest.TOPIC}
)
"""The topics read."""


@dataclass(frozen=True)
class Series:
    """One series: ``t_s`` (n,) times [s], non-decreasing; ``y`` (n, k) its columns."""

    t_s: np.ndarray
    y: np.ndarray


@dataclass(frozen=True)
class StatusTrack:
    """The drone's status over the flight: ``t_s`` (n,) [s], ``modes`` (n,) the flight mode
    values, ``collisions`` (n,) the drone's collision count."""

    t_s: np.ndarray
    modes: tuple[str, ...]
    collisions: np.ndarray


@dataclass(frozen=True)
class FlightSeries:
    """The whole flight (see the module docstring).

    series   : name → :class:`Series`, the names of :data:`SERIES_LAYOUTS` (empty series for
               topics the log lacks).
    status   : the drone's status messages.
    requests : (time [s], request) of the operator's mode requests, in time order.
    skipped_chunks : chunks left out because they are damaged (CRC, decompression, parsing).
    """

    series: dict[str, Series]
    status: StatusTrack
    requests: tuple[tuple[float, str], ...]
    skipped_chunks: int


def _json_documents(joined: bytes, count: int) -> list[dict]:
    docs = json.loads(b"[" + joined + b"]") if count else []
    if len(docs) != count:
        raise ValueError("a message is not one JSON document")
    return docs


def _numbers(joined: bytes, count: int, layout: _Layout) -> np.ndarray:
    """(count, 1 + k) the time and columns of each of the ``count`` messages whose data
    ``joined`` holds (``,``-separated): found by ``layout.pattern`` in all of them at once and
    parsed by numpy, or (a message it does not match) from the decoded JSON documents."""
    width = layout.pattern.groups
    if not count:
        return np.zeros((0, width))
    found = layout.pattern.findall(joined)
    if len(found) == count:
        text = b",".join(itertools.chain.from_iterable(found)).replace(b"null", b"nan")
        values = np.fromstring(text, sep=",")  # C parsing of the numbers only
        if values.size == width * count:
            return values.reshape(count, width)
    rows = [layout.fields(d) for d in _json_documents(joined, count)]
    return np.array(rows, dtype=float).reshape(count, width)


def _log_order(parts: list[tuple[np.ndarray, bytes]]) -> tuple[bytes, int, np.ndarray | None]:
    """The data of one topic's chunks (in file order) joined, its message count and the
    permutation into log-time order (ties in file order), None when it is the identity."""
    times = np.concatenate([t for t, _ in parts]) if parts else np.zeros(0, np.int64)
    order = None
    if np.any(np.diff(times) < 0):  # chunks overlapping in log time (old recorder logs)
        order = np.argsort(times, kind="stable")
    return b",".join(joined for _, joined in parts), len(times), order


def _documents_in_log_order(parts: list[tuple[np.ndarray, bytes]]) -> list[dict]:
    joined, count, order = _log_order(parts)
    docs = _json_documents(joined, count)
    return docs if order is None else [docs[k] for k in order.tolist()]


def read_flight_series(file: IO[bytes], summary: Summary) -> FlightSeries:
    """The whole flight of the indexed log open in ``file`` (its ``summary`` read already)."""
    channels = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in SERIES_TOPICS}
    chunks = sorted(
        (c for c in summary.chunk_indexes if channels.keys() & c.message_index_offsets.keys()),
        key=lambda c: c.chunk_start_offset,
    )
    parts: dict[str, list[tuple[np.ndarray, bytes]]] = {topic: [] for topic in SERIES_TOPICS}
    skipped = 0
    for index in chunks:
        try:
            payloads = read_chunk_payloads(file, summary, index, channels)
        except DamagedChunkError:
            skipped += 1
            continue
        for channel_id, payload in payloads.items():
            parts[channels[channel_id]].append(payload)
    try:
        series = {}
        for name, layout in SERIES_LAYOUTS.items():
            joined, count, order = _log_order(parts[layout.topic])
            numbers = _numbers(joined, count, layout)
            if order is not None:
                numbers = numbers[order]
            series[name] = Series(numbers[:, 0].copy(), numbers[:, 1:].copy())
        status_docs, request_docs = (
            _documents_in_log_order(parts[topic])
            for topic in (DroneStatus.TOPIC, ModeRequest.TOPIC)
        )
        status = StatusTrack(
            t_s=np.fromiter((d["t"] for d in status_docs), float, len(status_docs)),
            modes=tuple(str(d["mode"]) for d in status_docs),
            collisions=np.fromiter(
                (d.get("collisions", 0) for d in status_docs), np.int64, len(status_docs)
            ),
        )
        requests = tuple((float(d["t"]), str(d["request"])) for d in request_docs)
    except (ValueError, KeyError, TypeError) as exc:
        raise RecordingError(f"a plotted message is corrupt: {exc}") from exc
    return FlightSeries(series, status, requests, skipped)
