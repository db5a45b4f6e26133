"""One MCAP chunk of a flight log, decoded for replay (:mod:`station.replay.replay_model`).

A flight log's chunks hold about one second of log time each: the small topics in some, the
camera frames in others (``WriterOptions.separate_frame_chunks``; logs written before hold
every topic interleaved in the same chunks). A chunk is the unit of reading: decompressing it
is most of the cost; the records of the topics read are located through its message indexes
(:func:`drone_link.flightlog.scan.read_chunk_messages`). :func:`read_chunk` keeps

* the messages the station window ingests in order (:data:`ORDERED_TOPICS`), typed, with their
  times ``t`` [s] in an array for bisection;
* the haptic state (1 kHz) and the camera frames as times plus undecoded records, decoded only
  when one is shown (:meth:`ChunkData.haptic`, :func:`decode_frame`); the IMU is never parsed
  (the window does not show it). Haptic states come one per record (format 1) or in
  ``hapteleop.HapticStateBatch`` records (format 2, the recorder's), whose per-state times
  are read when the chunk is.

Frame records are large (≈ 0.8 MB per 640×480 depth frame), so :class:`ChunkData` keeps only
their times; :class:`FrameCache` keeps the records of the few chunks read last.
"""

from __future__ import annotations

import bisect
import collections
import json
from dataclasses import dataclass, field
from typing import IO

import numpy as np
from mcap.records import ChunkIndex, Message
from mcap.summary import Summary

from drone_link.flightlog import RecordingError, images, schemas
from drone_link.flightlog.scan import read_chunk_messages
from drone_link.messages import (
    CameraInfo,
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    GroundTruth,
    HapticState,
    ModeRequest,
    Obstacle,
    VehicleInfo,
    YawRate,
)
from drone_link.messages import Message as SmallMessage

ORDERED_TOPICS: dict[str, type[SmallMessage]] = {
    c.TOPIC: c
    for c in (
        CameraInfo,
        VehicleInfo,
        Estimate,
        GroundTruth,
        Command,
        Obstacle,
        YawRate,
        DroneStatus,
        ModeRequest,
    )
}
"""Topics fed to the telemetry model message by message, in log order (plots, status, and
the operator's mode requests for the log panel)."""
FRAME_TOPICS = (DepthImage.TOPIC, ColorImage.TOPIC)
READ_TOPICS = frozenset({*ORDERED_TOPICS, HapticState.TOPIC, *FRAME_TOPICS})
"""The topics replay reads of a chunk (the others, the IMU's 1 kHz, are never parsed)."""


@dataclass
class ChunkData:
    """What replay keeps of one chunk (see the module docstring).

    index      : position of the chunk in time order.
    start_ns, end_ns : log times of its first and last message [ns].
    t_ns       : (n,) int64 log times [ns] of ``messages`` (non-decreasing).
    messages   : the typed messages of :data:`ORDERED_TOPICS`, in log order.
    haptic_ns  : (m,) log times [ns] of the haptic states (non-decreasing).
    haptic_data: the JSON bytes of their records (one state each, or a batch);
                 ``haptic_record`` (m,) which record holds each state, ``haptic_slot`` (m,)
                 its place in that record.
    frame_ns   : per frame topic, (k,) log times [ns] of its frames (non-decreasing).

    Times are MCAP log times, ``round(t · 10⁹)`` of the source times: integer comparisons
    are exact where float seconds would disagree in the last bit. A chunk may hold its
    messages in any log-time order (old logs of a starved recorder do): each topic's times are
    sorted here, ties kept in file order.
    """

    index: int
    start_ns: int
    end_ns: int
    t_ns: np.ndarray
    messages: list[SmallMessage]
    haptic_ns: np.ndarray
    haptic_data: list[bytes]
    haptic_record: np.ndarray
    haptic_slot: np.ndarray
    frame_ns: dict[str, np.ndarray]
    _haptic: dict[int, list[HapticState]] = field(default_factory=dict)

    def between(self, after_ns: int, upto_ns: int) -> tuple[np.ndarray, list[SmallMessage]]:
        """Log times [ns] and ordered messages with ``after_ns < log time ≤ upto_ns``."""
        i = int(np.searchsorted(self.t_ns, after_ns, side="right"))
        j = int(np.searchsorted(self.t_ns, upto_ns, side="right"))
        return self.t_ns[i:j], self.messages[i:j]

    def times(self, topic: str) -> np.ndarray | None:
        """Log times [ns] of the haptic states or of the frames of ``topic`` (None if none)."""
        return self.haptic_ns if topic == HapticState.TOPIC else self.frame_ns.get(topic)

    def haptic(self, k: int) -> HapticState:
        """The haptic state ``k`` in log-time order (its record decoded once)."""
        r = int(self.haptic_record[k])
        states = self._haptic.get(r)
        if states is None:
            states = self._haptic[r] = _haptic_states(self.haptic_data[r])
        return states[int(self.haptic_slot[k])]


def _haptic_states(data: bytes) -> list[HapticState]:
    raw = _json(data)
    if "t_station" in raw:
        return schemas.decode_haptic_batch(raw)
    message, _ = schemas.decode_message(HapticState, data)
    assert isinstance(message, HapticState)
    return [message]


def _batch_ns(data: bytes) -> list[int]:
    try:
        return [to_ns(t) for t in _json(data)["t"]]
    except (KeyError, TypeError) as exc:
        raise RecordingError(f"bad haptic state batch: {exc}") from exc


def newest_at(times: np.ndarray | None, t_ns: int) -> int:
    """Index of the newest of the sorted ``times`` [ns] that is ``≤ t_ns`` (−1 if none)."""
    if times is None:
        return -1
    return int(np.searchsorted(times, t_ns, side="right")) - 1


def chunk_table(summary: Summary) -> list[ChunkIndex]:
    """The chunk indexes of a log, in time order."""
    return sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))


def chunk_topics(summary: Summary, index: ChunkIndex) -> frozenset[str]:
    """Topics with messages in a chunk, from its message indexes (nothing is read)."""
    return frozenset(summary.channels[cid].topic for cid in index.message_index_offsets)


def read_chunk(
    file: IO[bytes], summary: Summary, index: ChunkIndex, position: int
) -> tuple[ChunkData, dict[str, list[Message]]]:
    """Decode the chunk ``index`` (``position`` in time order) of a log: its
    :class:`ChunkData` and the raw frame records per frame topic (for :class:`FrameCache`).

    Raises :class:`~drone_link.flightlog.DamagedChunkError` when the chunk fails its CRC (or
    cannot be decompressed) and :class:`RecordingError` when one of its messages is corrupt.
    """
    t: list[int] = []
    messages: list[SmallMessage] = []
    haptic_t: list[int] = []
    haptic_data: list[bytes] = []
    haptic_record: list[int] = []
    haptic_slot: list[int] = []
    frames: dict[str, list[Message]] = {topic: [] for topic in FRAME_TOPICS}
    topics = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in READ_TOPICS}
    batched = {
        cid
        for cid, ch in summary.channels.items()
        if getattr(summary.schemas.get(ch.schema_id), "name", "") == schemas.HAPTIC_BATCH
    }
    for record in read_chunk_messages(file, summary, index, topics):
        topic = topics.get(record.channel_id)
        cls = ORDERED_TOPICS.get(topic or "")
        if cls is not None:
            message, _ = schemas.decode_message(cls, record.data)
            t.append(record.log_time)
            messages.append(message)
        elif topic == HapticState.TOPIC:
            times = _batch_ns(record.data) if record.channel_id in batched else [record.log_time]
            haptic_t.extend(times)
            haptic_record.extend([len(haptic_data)] * len(times))
            haptic_slot.extend(range(len(times)))
            haptic_data.append(record.data)
        elif topic in frames:
            frames[topic].append(record)
    t_ns, order = _sorted(t)
    haptic_ns, haptic_order = _sorted(haptic_t)
    frames = {
        k: [v[i] for i in _sorted([r.log_time for r in v])[1]] for k, v in frames.items() if v
    }
    data = ChunkData(
        index=position,
        start_ns=index.message_start_time,
        end_ns=index.message_end_time,
        t_ns=t_ns,
        messages=[messages[i] for i in order],
        haptic_ns=haptic_ns,
        haptic_data=haptic_data,
        haptic_record=np.asarray(haptic_record, dtype=np.int64)[haptic_order],
        haptic_slot=np.asarray(haptic_slot, dtype=np.int64)[haptic_order],
        frame_ns={k: np.array([r.log_time for r in v], dtype=np.int64) for k, v in frames.items()},
    )
    return data, frames


def _sorted(times: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """``times`` [ns] sorted (ties in their order) and the permutation that sorts them."""
    t_ns = np.asarray(times, dtype=np.int64)
    order = np.argsort(t_ns, kind="stable")
    return t_ns[order], order


def decode_frame(summary: Summary, record: Message) -> DepthImage | ColorImage:
    """The typed camera frame of one raw frame record."""
    channel = summary.channels[record.channel_id]
    schema = summary.schemas.get(channel.schema_id)
    name = schema.name if schema is not None else ""
    return images.decode_image(channel.topic, name, _json(record.data))


def _json(data: bytes) -> dict:
    try:
        return json.loads(data)
    except ValueError as exc:
        raise RecordingError(f"frame message is not JSON: {exc}") from exc


class FrameCache:
    """The frame records of the ``capacity`` chunks read last (least recently used first out)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._chunks: collections.OrderedDict[int, dict[str, list[Message]]] = (
            collections.OrderedDict()
        )

    def put(self, position: int, frames: dict[str, list[Message]]) -> None:
        """Keep the frame records of chunk ``position``."""
        self._chunks[position] = frames
        self._chunks.move_to_end(position)
        while len(self._chunks) > self.capacity:
            self._chunks.popitem(last=False)

    def get(self, position: int) -> dict[str, list[Message]] | None:
        """The frame records of chunk ``position``, or None when not kept."""
        frames = self._chunks.get(position)
        if frames is not None:
            self._chunks.move_to_end(position)
        return frames


def newest_before(starts_ns: list[int], t_ns: int) -> int:
    """Index of the last chunk starting at or before ``t_ns`` (0 when all start later)."""
    return max(0, bisect.bisect_right(starts_ns, t_ns) - 1)


def first_reaching(reach_ns: list[int], t_ns: int) -> int:
    """Index of the first chunk at or after which a chunk can hold a message at ``t_ns`` or
    later; ``reach_ns[i]`` is the latest end time of the chunks ``0…i`` in time order (so
    non-decreasing), and no chunk before the one returned ends at or after ``t_ns``."""
    return min(bisect.bisect_left(reach_ns, t_ns), len(reach_ns) - 1)


def to_ns(t_s: float) -> int:
    """Log time [ns] of a time [s], rounded as the writer rounds ``t``."""
    return round(t_s * 1e9)
