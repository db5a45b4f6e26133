"""Crash-truncated and damaged logs: the streaming reader and ``recover``."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from drone_link.flightlog import (
    FlightLogReader,
    ImagePolicy,
    NotAFlightLogError,
    RecordingError,
    TruncatedLogError,
    WriterOptions,
    has_index,
    log_info,
    recover,
    stream_messages,
)
from drone_link.flightlog.writer import software_version


def _chunk_ends_and_counts(path: Path) -> list[tuple[int, int]]:
    """(end offset, message count) of every chunk, from the complete file's own index."""
    out = []
    with open(path, "rb") as f:
        for ci in make_reader(f).get_summary().chunk_indexes:
            f.seek(ci.chunk_start_offset + 9)  # opcode + record length
            chunk = Chunk.read(ReadDataStream(f))
            n = sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))
            out.append((ci.chunk_start_offset + ci.chunk_length, n))
    return out


@pytest.fixture
def flight_log(tmp_path, rng, make_flight, write_log, small_frames):
    """A 3 s log with every topic and small lossless camera frames, chunks of ≈ 64 kB, and what was
    written, in write order."""
    items = make_flight(rng, 3.0, frames=small_frames)
    opts = WriterOptions(
        chunk_size_bytes=64 << 10, images=ImagePolicy.lossless(), separate_frame_chunks=False
    )
    path = write_log(tmp_path / "flight.mcap", items, options=opts, metadata={"run": "7"})
    return path, items  # one chunk group: file order is write order


def _cuts(path: Path, n: int, seed: int) -> list[int]:
    size = path.stat().st_size
    rng = np.random.default_rng(seed)
    fixed = [30, 200, size // 2, size - 1, size - 8, size - 30]
    return sorted({*fixed, *rng.integers(300, size - 1, n).tolist()})


def test_stream_returns_every_complete_chunk_at_each_cut(flight_log, same_item) -> None:
    path, written = flight_log
    data = path.read_bytes()
    chunks = _chunk_ends_and_counts(path)
    assert len(chunks) > 10
    header_end = 8 + 9 + 4 + 4 + len(f"hapteleop/{software_version()}")  # magic + header
    for cut in sorted({header_end - 1, header_end, *_cuts(path, 12, seed=1)}):
        if cut < header_end:
            with pytest.raises(NotAFlightLogError):
                list(stream_messages(io.BytesIO(data[:cut])))
            continue
        got = [e.message for e in stream_messages(io.BytesIO(data[:cut]))]
        expected = sum(n for end, n in chunks if end <= cut)
        assert len(got) == expected, cut
        assert all(same_item(a, b) for a, b in zip(got, written, strict=False)), cut


def test_recover_rebuilds_an_index_that_mcap_opens(tmp_path, flight_log, same_item) -> None:
    path, written = flight_log
    data = path.read_bytes()
    chunks = _chunk_ends_and_counts(path)
    for i, cut in enumerate(_cuts(path, 5, seed=2)[2:]):
        cut_path = tmp_path / f"cut{i}.mcap"
        cut_path.write_bytes(data[:cut])
        with open(cut_path, "rb") as f:
            assert not has_index(f)
        with pytest.raises(TruncatedLogError, match="hapteleop recover"):
            FlightLogReader(cut_path)
        out = tmp_path / f"rec{i}.mcap"
        calls: list[tuple[int, int]] = []
        report = recover(cut_path, out, progress=lambda d, t, calls=calls: calls.append((d, t)))
        expected = sum(n for end, n in chunks if end <= cut)
        assert report.messages == expected
        assert report.was_complete == (cut >= len(data) - 8)  # only the end magic is missing
        assert report.metadata_records == 2 and report.good_bytes <= cut
        assert calls[-1] == (cut, cut)
        assert cut_path.read_bytes() == data[:cut]  # the source is never modified
        with open(out, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            assert summary is not None and summary.chunk_indexes
            assert summary.statistics.message_count == expected
            assert {m.name: m.metadata for m in reader.iter_metadata()}["session"] == {"run": "7"}
        with FlightLogReader(out) as r:
            back = sorted((e.message for e in r.iter_messages()), key=lambda m: round(m.t * 1e9))
        kept = sorted(written[:expected], key=lambda m: round(m.t * 1e9))
        assert all(same_item(a, b) for a, b in zip(back, kept, strict=True))


def test_recover_of_a_complete_file_copies_it(tmp_path, flight_log) -> None:
    path, written = flight_log
    report = recover(path, tmp_path / "copy.mcap")
    assert report.was_complete and report.messages == len(written)
    assert log_info(tmp_path / "copy.mcap").message_count == len(written)


def test_recover_refuses_unsafe_destinations(tmp_path, flight_log) -> None:
    path, _ = flight_log
    with pytest.raises(RecordingError, match="replace"):
        recover(path, path, overwrite=True)
    (tmp_path / "taken.mcap").write_bytes(b"x")
    with pytest.raises(FileExistsError):
        recover(path, tmp_path / "taken.mcap")
    assert (tmp_path / "taken.mcap").read_bytes() == b"x"


def test_not_mcap_leaves_no_output(tmp_path, flight_log) -> None:
    path, _ = flight_log
    head = tmp_path / "head.mcap"
    head.write_bytes(path.read_bytes()[:20])
    for bad in (head, Path(__file__)):
        with pytest.raises(NotAFlightLogError):
            recover(bad, tmp_path / "out.mcap")
        assert not (tmp_path / "out.mcap").exists()


@pytest.mark.parametrize("tail", [b"\0" * 4096, b"garbage", bytes(range(256)) * 50])
def test_garbage_after_a_cut_is_ignored(flight_log, tail, same_item) -> None:
    path, written = flight_log
    data = path.read_bytes()
    cut = len(data) // 2
    plain = [e.message for e in stream_messages(io.BytesIO(data[:cut]))]
    dirty = [e.message for e in stream_messages(io.BytesIO(data[:cut] + tail))]
    assert plain and len(dirty) == len(plain)
    assert all(same_item(a, b) for a, b in zip(dirty, written, strict=False))


def test_a_corrupt_chunk_is_skipped_by_the_scan(tmp_path, flight_log) -> None:
    path, _ = flight_log
    chunks = _chunk_ends_and_counts(path)
    data = bytearray(path.read_bytes())
    end, lost = chunks[4]
    data[end - 100] ^= 0xFF  # inside the compressed data of chunk 4 (CRC mismatch)
    got = list(stream_messages(io.BytesIO(bytes(data))))
    assert len(got) == sum(n for _, n in chunks) - lost
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    report = recover(broken, tmp_path / "fixed.mcap")
    assert report.messages == len(got) and report.was_complete and not report.stop_reason
    assert [(d.number, d.messages) for d in report.damaged] == [(5, lost)]
