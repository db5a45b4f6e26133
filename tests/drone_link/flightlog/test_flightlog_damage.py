"""A flipped byte inside a chunk: the reader, ``log-info`` and ``recover``."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, ChunkIndex, Message
from mcap.stream_reader import breakup_chunk

from drone_link.flightlog import (
    DamagedChunkError,
    FlightLogReader,
    WriterOptions,
    log_info,
    recover,
    stream_messages,
)
from station.cli import main

Key = tuple[str, int]
"""A message by (topic, sequence)."""


@pytest.fixture
def intact(tmp_path, rng, make_flight, write_log) -> Path:
    """A 2 s log of every topic (no camera) in chunks of ≈ 16 kB."""
    options = WriterOptions(chunk_size_bytes=16 << 10)
    return write_log(
        tmp_path / "intact.mcap", make_flight(rng, 2.0), options=options, metadata={"run": "15"}
    )


def chunks_in_file_order(path: Path) -> list[tuple[ChunkIndex, set[Key]]]:
    """Every chunk's index and the messages it holds, read from the intact file."""
    out = []
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            f.seek(index.chunk_start_offset + 1 + 8)  # opcode + record length
            records = breakup_chunk(Chunk.read(ReadDataStream(f)), validate_crc=True)
            keys = {
                (summary.channels[r.channel_id].topic, r.sequence)
                for r in records
                if isinstance(r, Message)
            }
            out.append((index, keys))
    return out


def flip_byte_in_chunk(src: Path, dst: Path, index: ChunkIndex) -> Path:
    """Copy ``src`` to ``dst`` with one byte flipped in the middle of the compressed records of
    the chunk ``index`` (its header, and so its time span, stay intact)."""
    data = bytearray(src.read_bytes())
    at = index.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4  # opcode, length, times, size, crc
    (codec_len,) = struct.unpack_from("<I", data, at)
    records_at = at + 4 + codec_len + 8
    data[records_at + index.compressed_size // 2] ^= 0xFF
    dst.write_bytes(bytes(data))
    return dst


def all_keys(path: Path) -> list[Key]:
    """Every message of a log that ``mcap``'s own reader opens with CRC validation."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        return [(c.topic, m.sequence) for _, c, m in reader.iter_messages(log_time_order=False)]


@pytest.fixture
def damaged(intact, tmp_path) -> tuple[Path, ChunkIndex, set[Key], int]:
    """The intact log with a byte flipped in its 4th chunk: path, that chunk's index, its
    messages and its number."""
    chunks = chunks_in_file_order(intact)
    assert len(chunks) >= 8
    index, keys = chunks[3]
    path = flip_byte_in_chunk(intact, tmp_path / "flipped.mcap", index)
    return path, index, keys, 4


def test_the_reader_names_the_damaged_chunk(damaged) -> None:
    path, index, keys, number = damaged
    with FlightLogReader(path) as reader:
        (damage,) = reader.damaged_chunks()
        assert (damage.number, damage.offset_bytes) == (number, index.chunk_start_offset)
        assert (damage.start_ns, damage.end_ns) == (
            index.message_start_time,
            index.message_end_time,
        )
        assert damage.messages == len(keys) and damage.reason == "CRC mismatch"
        with pytest.raises(DamagedChunkError, match=f"chunk {number} .*hapteleop recover"):
            list(reader.iter_messages())
        after = list(reader.iter_messages(start_time=index.message_end_time * 1e-9 + 0.1))
        assert after  # windows that do not need the chunk read as before


def test_log_info_reports_the_chunk_time_range_and_loss_and_exits_1(damaged, capsys) -> None:
    path, index, keys, number = damaged
    assert main(["log-info", str(path)]) == 1
    out = capsys.readouterr().out
    assert f"DAMAGED: 1 chunk(s), {len(keys):,} messages lost" in out
    assert f"hapteleop recover {path}" in out
    t0, t1 = index.message_start_time * 1e-9, index.message_end_time * 1e-9
    assert f"chunk {number} at byte {index.chunk_start_offset:,} (t = {t0:.3f} – {t1:.3f} s" in out
    assert main(["log-info", "--json", str(path)]) == 1
    (entry,) = json.loads(capsys.readouterr().out)["damaged_chunks"]
    assert entry["number"] == number and entry["messages"] == len(keys)
    assert entry["start_ns"] == index.message_start_time


def test_log_info_of_the_intact_log_exits_0(intact, capsys) -> None:
    assert main(["log-info", str(intact)]) == 0
    assert "DAMAGED" not in capsys.readouterr().out
    assert log_info(intact).damaged == ()


def test_recover_rebuilds_without_only_the_damaged_chunk(damaged, intact, tmp_path, capsys) -> None:
    path, index, keys, number = damaged
    out = tmp_path / "fixed.mcap"
    assert main(["recover", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"left out damaged chunk {number} at byte {index.chunk_start_offset:,}" in printed
    got = all_keys(out)  # mcap's reader, CRCs validated
    assert len(got) == len(set(got))
    assert set(got) == set(all_keys(intact)) - keys
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert {m.name: m.metadata for m in reader.iter_metadata()}["session"] == {"run": "15"}
    assert log_info(out).damaged == ()


def test_recover_keeps_channels_first_defined_in_the_damaged_chunk(intact, tmp_path) -> None:
    (index, keys), *_ = chunks_in_file_order(intact)  # the chunk where the channels appear
    path = flip_byte_in_chunk(intact, tmp_path / "first.mcap", index)
    report = recover(path, tmp_path / "fixed.mcap")
    assert [d.number for d in report.damaged] == [1] and report.orphaned_messages == 0
    assert set(all_keys(tmp_path / "fixed.mcap")) == set(all_keys(intact)) - keys


def test_a_truncated_log_skips_a_damaged_chunk_and_goes_on(damaged, intact, tmp_path) -> None:
    path, index, keys, number = damaged
    chunks = chunks_in_file_order(intact)
    end = chunks[6][0].chunk_start_offset + chunks[6][0].chunk_length  # a cut after chunk 7
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: end + 200])
    want = set().union(*(k for _, k in chunks[:7])) - keys
    got = [(e.topic, e.sequence) for e in stream_messages(cut)]
    assert len(got) == len(set(got)) and set(got) == want
    info = log_info(cut)
    assert not info.indexed and info.chunk_count == 6
    (damage,) = info.damaged
    assert (damage.number, damage.offset_bytes, damage.messages) == (
        number,
        index.chunk_start_offset,
        len(keys),
    )
    report = recover(cut, tmp_path / "fixed.mcap")
    assert report.messages == len(want) and [d.number for d in report.damaged] == [number]
    assert set(all_keys(tmp_path / "fixed.mcap")) == want
