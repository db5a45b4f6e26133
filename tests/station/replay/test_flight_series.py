"""The whole flight's series read from the small-topic chunks only, against the typed reader."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message

from drone_link.flightlog import FlightLogReader, ImagePolicy, RecordingError, WriterOptions
from drone_link.flightlog.scan import read_chunk_records
from drone_link.flightlog.writer import FRAME_TOPICS
from drone_link.messages import (
    Command,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    ModeRequest,
    ModeRequestKind,
    Obstacle,
    YawRate,
)
from station.replay import flight_series
from station.replay.flight_series import read_flight_series
from station.testdata.synthetic_log import FlightEvents, synthetic_flight, write_synthetic_log

EVENTS = FlightEvents(
    modes=((0.5, FlightMode.TAKING_OFF), (1.0, FlightMode.FLYING), (3.5, FlightMode.LANDING)),
    collisions=(2.2,),
    pushes=((1.5, 0.6),),
    requests=((0.4, ModeRequestKind.TAKE_OFF), (3.4, ModeRequestKind.LAND)),
)


def _frames(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (rng.integers(500, 4000, (24, 32), dtype=np.uint16),
         rng.integers(0, 256, (24, 32, 3), dtype=np.uint8))
        for _ in range(3)
    ]  # fmt: skip


@pytest.fixture(scope="module", params=["separate", "shared", "overlapping"])
def log(request, tmp_path_factory, write_overlapping_log) -> Path:
    """A 4 s log of every topic with frames: frames in chunks of their own, or (as logs
    written before) in the same chunks as the small topics, or as a starved recorder wrote
    them (chunks overlapping in log time, messages out of order within a chunk)."""
    path = tmp_path_factory.mktemp("series") / f"{request.param}.mcap"
    if request.param == "overlapping":
        rng = np.random.default_rng(3)
        items = list(synthetic_flight(4.0, rng, _frames(rng), events=EVENTS))
        late = frozenset({Estimate.TOPIC, Obstacle.TOPIC, DroneStatus.TOPIC})
        write_overlapping_log(path, items, late_topics=late, lag_s=0.3, chunk_bytes=8 << 10)
        return path
    options = WriterOptions(
        max_chunk_duration_s=0.5,
        images=ImagePolicy.lossless(),
        separate_frame_chunks=request.param == "separate",
    )
    rng = np.random.default_rng(3)
    write_synthetic_log(path, synthetic_flight(4.0, rng, _frames(rng), events=EVENTS), options)
    return path


def _typed(path: Path, cls: type) -> list:
    with FlightLogReader(path) as reader:
        return [e.message for e in reader.iter_messages(cls.TOPIC)]


def test_every_series_equals_the_typed_messages(log: Path) -> None:
    with open(log, "rb") as f:
        flight = read_flight_series(f, make_reader(f).get_summary())
    expected = {
        "v_est": [(m.t, *m.v) for m in _typed(log, Estimate)],
        "v_gt": [(m.t, *m.v) for m in _typed(log, GroundTruth)],
        "v_cmd": [(m.t, *m.v_des) for m in _typed(log, Command)],
        "v_obs": [(m.t, *m.v_obs) for m in _typed(log, Obstacle)],
        "yaw_rate": [(m.t, m.commanded, m.measured) for m in _typed(log, YawRate)],
    }
    for name, rows in expected.items():
        series = flight.series[name]
        assert len(rows) > 100, name
        np.testing.assert_array_equal(series.t_s, [r[0] for r in rows])
        np.testing.assert_array_equal(series.y, np.array([r[1:] for r in rows]))
    status = _typed(log, DroneStatus)
    np.testing.assert_array_equal(flight.status.t_s, [m.t for m in status])
    assert flight.status.modes == tuple(m.mode.value for m in status)
    np.testing.assert_array_equal(flight.status.collisions, [m.collisions for m in status])
    assert flight.requests == tuple((m.t, m.request) for m in _typed(log, ModeRequest))
    assert [r for _, r in flight.requests] == ["take_off", "land"]
    assert flight.skipped_chunks == 0


class _Reads(io.FileIO):
    """A file that notes the byte ranges read."""

    def __init__(self, path: Path) -> None:
        super().__init__(path, "rb")
        self.ranges: list[tuple[int, int]] = []

    def read(self, size: int = -1) -> bytes:
        start = self.tell()
        data = super().read(size)
        self.ranges.append((start, start + len(data)))
        return data


def test_no_image_is_read_when_frames_have_chunks_of_their_own(log: Path) -> None:
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    with_frames = [
        (c.chunk_start_offset, c.chunk_start_offset + c.chunk_length)
        for c in summary.chunk_indexes
        if {summary.channels[i].topic for i in c.message_index_offsets} & FRAME_TOPICS
    ]
    f = _Reads(log)
    try:
        read_flight_series(f, summary)
    finally:
        f.close()
    touched = sum(any(a < end and start < b for a, b in f.ranges) for start, end in with_frames)
    if log.name.startswith("separate"):
        assert len(with_frames) >= 4 and touched == 0
    else:  # older layouts: frames share chunks with what is plotted, and are read
        assert touched >= len(with_frames) // 2 > 2


def test_a_damaged_chunk_is_left_out(log: Path, tmp_path: Path) -> None:
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    small = sorted(
        (c for c in summary.chunk_indexes if Estimate.TOPIC in
         {summary.channels[i].topic for i in c.message_index_offsets}),
        key=lambda c: c.chunk_start_offset,
    )  # fmt: skip
    damaged = small[2]
    with open(log, "rb") as f:  # the estimates in it, by mcap's own parse
        lost = {
            r.log_time
            for r in read_chunk_records(f, summary, damaged)
            if isinstance(r, Message) and summary.channels[r.channel_id].topic == Estimate.TOPIC
        }
    data = bytearray(log.read_bytes())
    data[damaged.chunk_start_offset + damaged.chunk_length // 2] ^= 0xFF
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(data))
    with open(path, "rb") as f:
        flight = read_flight_series(f, make_reader(f).get_summary())
    assert flight.skipped_chunks == 1
    every = [round(m.t * 1e9) for m in _typed(log, Estimate)]
    kept = [round(t * 1e9) for t in flight.series["v_est"].t_s]
    assert lost and kept == [t for t in every if t not in lost]


def test_messages_the_fast_pattern_misses_are_decoded_as_json() -> None:
    layout = flight_series.SERIES_LAYOUTS["v_est"]
    data = [
        b'{"t":1.0,"v":[0.1,null,-2e-05],"roll":0.0}',
        b'{"t": 2.5, "v": [1, 2, 3]}',  # spaced: not the writer's layout
    ]
    numbers = flight_series._numbers(b",".join(data), 2, layout)
    np.testing.assert_array_equal(numbers, [[1.0, 0.1, np.nan, -2e-05], [2.5, 1.0, 2.0, 3.0]])
    nested = b'{"t":1.0,"v":[1,2,3],"x":{"t":2.0,"v":[4,5,6]}}'  # two matches in one
    np.testing.assert_array_equal(flight_series._numbers(nested, 1, layout), [[1.0, 1.0, 2.0, 3.0]])


def test_a_corrupt_plotted_message_is_one_error(tmp_path: Path) -> None:
    with open(tmp_path / "bad.mcap", "wb") as f:
        from mcap.writer import Writer

        w = Writer(f)
        w.start()
        schema = w.register_schema("hapteleop.Estimate", "jsonschema", b"{}")
        channel = w.register_channel(Estimate.TOPIC, "json", schema)
        w.add_message(channel, 0, b'{"t":0.0,"v":"fast"}', 0)
        w.finish()
    with open(tmp_path / "bad.mcap", "rb") as f, pytest.raises(RecordingError, match="corrupt"):
        read_flight_series(f, make_reader(f).get_summary())
