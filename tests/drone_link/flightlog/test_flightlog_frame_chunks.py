"""Camera frames in chunks of their own (``WriterOptions.separate_frame_chunks``), and chunks
read through their message indexes."""

from __future__ import annotations

import io
import itertools
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Message

from drone_link.flightlog import (
    Compression,
    FlightLogWriter,
    ImagePolicy,
    WriterOptions,
    stream_messages,
)
from drone_link.flightlog.scan import (
    read_chunk_messages,
    read_chunk_payloads,
    read_chunk_records,
)
from drone_link.flightlog.writer import FRAME_TOPICS
from drone_link.messages import DepthImage, Estimate

LIMIT_NS = 10**9


def _chunk_topics(path: Path) -> list[tuple[frozenset[str], int, int]]:
    """(topics, first, last log time [ns]) of every chunk in file order, from the index."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    out = []
    for c in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        topics = frozenset(summary.channels[i].topic for i in c.message_index_offsets)
        out.append((topics, c.message_start_time, c.message_end_time))
    return out


def test_frames_and_small_topics_fill_separate_chunks(
    tmp_path, rng, make_flight, write_log, small_frames
) -> None:
    items = make_flight(rng, 3.0, frames=small_frames)
    options = WriterOptions(images=ImagePolicy.lossless())
    chunks = _chunk_topics(write_log(tmp_path / "f.mcap", items, options=options))
    frames = [c for c in chunks if c[0] & FRAME_TOPICS]
    small = [c for c in chunks if not c[0] & FRAME_TOPICS]
    assert len(frames) >= 3 and len(small) >= 3
    assert all(c[0] <= FRAME_TOPICS for c in frames)  # no small topic among the frames
    for group in (frames, small):  # each group: ≈ 1 s chunks one after the other
        assert all(b[1] >= a[2] for a, b in itertools.pairwise(group))
        assert all(end - start < LIMIT_NS for _, start, end in group)
    # the old layout is still written on request: frames and small topics share chunks
    old = WriterOptions(images=ImagePolicy.lossless(), separate_frame_chunks=False)
    shared = _chunk_topics(write_log(tmp_path / "old.mcap", items, options=old))
    assert all(c[0] & FRAME_TOPICS and c[0] - FRAME_TOPICS for c in shared)


def test_a_cut_log_keeps_a_prefix_of_every_topic(
    tmp_path, rng, make_flight, write_log, small_frames, same_item
) -> None:
    items = make_flight(rng, 3.0, frames=small_frames)
    options = WriterOptions(chunk_size_bytes=64 << 10, images=ImagePolicy.lossless())
    data = write_log(tmp_path / "f.mcap", items, options=options).read_bytes()
    for cut in (len(data) // 3, len(data) // 2, len(data) - 40):
        got = [e.message for e in stream_messages(io.BytesIO(data[:cut]))]
        assert len(got) > 100
        for topic in {m.TOPIC for m in items}:
            read = [m for m in got if topic == m.TOPIC]
            written = [m for m in items if topic == m.TOPIC][: len(read)]
            assert all(same_item(a, b) for a, b in zip(read, written, strict=True)), topic


def test_a_group_no_message_comes_to_closes_by_wall_clock(tmp_path, small_frames) -> None:
    """The frames stop (camera unplugged) while telemetry goes on: their open chunk still
    reaches the file after ``max_chunk_duration_s`` of wall time, not at close."""
    wall = [0.0]
    path = tmp_path / "f.mcap"
    with FlightLogWriter(path, clock=lambda: wall[0]) as log:
        log.write_depth(DepthImage(t=0.0, depth_mm=small_frames[0][0]))
        for k in range(30):
            wall[0] = 0.05 * k
            log.write(Estimate(t=0.05 * k))
        topics = {e.topic for e in stream_messages(path)}
        assert DepthImage.TOPIC in topics


def test_indexed_chunk_reads_equal_mcaps_own_parse(
    tmp_path, rng, make_flight, write_log, small_frames
) -> None:
    """``read_chunk_messages`` (through the message indexes) gives the records of the channels
    asked for exactly as ``mcap`` parses the whole chunk, in file order."""
    items = make_flight(rng, 2.0, frames=small_frames)
    for compression in (Compression.ZSTD, Compression.LZ4, Compression.NONE):
        options = WriterOptions(compression=compression, images=ImagePolicy.lossless())
        path = write_log(tmp_path / f"{compression}.mcap", items, options=options)
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
            assert summary is not None
            wanted = {c for c, ch in summary.channels.items() if ch.topic != "/drone/imu"}
            for index in summary.chunk_indexes:
                records = read_chunk_records(f, summary, index)
                expected = [r for r in records if isinstance(r, Message) and r.channel_id in wanted]
                assert read_chunk_messages(f, summary, index, wanted) == expected
                payloads = read_chunk_payloads(f, summary, index, wanted)
                for channel_id, (times, joined) in payloads.items():
                    mine = [r for r in expected if r.channel_id == channel_id]
                    assert times.tolist() == [r.log_time for r in mine]
                    assert joined == b",".join(r.data for r in mine)
                assert sum(len(t) for t, _ in payloads.values()) == len(expected)
                assert expected or not wanted & index.message_index_offsets.keys()
