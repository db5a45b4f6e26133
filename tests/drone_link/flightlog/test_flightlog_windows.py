"""Window queries over a log whose chunks overlap in log time: a recorder starved
of CPU wrote the drone's messages late, so chunks overlap and hold interleaved times."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogReader

LATE = frozenset(
    {"/drone/imu", "/drone/estimate", "/drone/ground_truth", "/drone/obstacle",
     "/drone/yaw_rate", "/drone/status", "/camera/depth", "/camera/rgb"}
)  # fmt: skip
"""What reached the starved recorder 0.3 s late: everything from the drone."""


def ns(t: float) -> int:
    return round(t * 1e9)


@pytest.fixture
def overlapping(tmp_path, rng, make_flight, small_frames, write_overlapping_log):
    """A 3 s log of every topic with camera frames, the drone's messages written 0.3 s late, in
    chunks of ≈ 8 kB; and what it holds in log-time order (ties in file order)."""
    path = tmp_path / "overlapping.mcap"
    items = make_flight(rng, 3.0, frames=small_frames)
    in_log_order = write_overlapping_log(
        path, items, late_topics=LATE, lag_s=0.3, chunk_bytes=8 << 10
    )
    return path, in_log_order


def test_the_log_overlaps_as_the_starved_recorder_wrote_it(overlapping) -> None:
    path, items = overlapping
    with open(path, "rb") as f:
        reader = make_reader(f)
        chunks = sorted(reader.get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
        file_times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
    reach = np.maximum.accumulate([c.message_end_time for c in chunks])
    overlapping = sum(c.message_start_time < reach[i - 1] for i, c in enumerate(chunks) if i)
    assert len(chunks) > 40 and overlapping > len(chunks) / 2
    assert np.any(np.diff(file_times) < 0)  # times interleaved in file order
    assert len(file_times) == len(items)


def test_every_message_of_a_window_once_in_log_order(overlapping, same_item) -> None:
    path, items = overlapping
    rng = np.random.default_rng(7)
    times = sorted({round(m.t, 9) for m in items})
    windows = [(None, None), (0.5, 0.9), (times[100], times[101]), (2.9, None), (None, 0.31)]
    windows += [tuple(sorted(rng.uniform(0.0, 3.0, 2))) for _ in range(4)]
    with FlightLogReader(path) as reader:
        for a, b in windows:
            for topics in (None, ["/station/command", "/drone/estimate"], "/camera/depth"):
                wanted = {topics} if isinstance(topics, str) else topics
                want = [
                    m
                    for m in items
                    if (a is None or ns(m.t) >= ns(a))
                    and (b is None or ns(m.t) < ns(b))
                    and (wanted is None or m.TOPIC in wanted)
                ]
                got = list(reader.iter_messages(topics, start_time=a, end_time=b))
                assert len(got) == len(want), (a, b, topics)
                assert all(same_item(e.message, m) for e, m in zip(got, want, strict=True))
                assert [e.log_time_ns for e in got] == [ns(m.t) for m in want]
