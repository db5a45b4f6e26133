"""``recover`` writes with the flight log's own MCAP writer (one writer for every file):
its chunks are ``McapFile``'s, its copy keeps attachments and channel metadata, and the
official ``mcap`` reader checks every CRC of it."""

from __future__ import annotations

from pathlib import Path

import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from drone_link.flightlog import FlightLogWriter
from drone_link.flightlog.mcap_file import ZSTD_LEVEL, McapFile
from drone_link.flightlog.recover import recover
from drone_link.messages import Estimate, Imu


def _chunks(path: Path) -> list[Chunk]:
    with open(path, "rb") as f:
        return [
            r
            for r in StreamReader(f, emit_chunks=True, validate_crcs=True).records
            if isinstance(r, Chunk)
        ]


def test_recovered_chunks_are_the_flight_log_writers(tmp_path: Path) -> None:
    source = tmp_path / "flight.mcap"
    with FlightLogWriter(source, metadata={"run": "3"}) as log:
        for i in range(3000):
            log.write(Imu(t=i * 1e-3, gyro=(0.0, 0.01 * i, 0.0), accel=(0.0, 0.0, -9.81)))
            if i % 10 == 0:
                log.write(Estimate(t=i * 1e-3, v=(0.1, 0.0, 0.0)))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(source.read_bytes()[: source.stat().st_size * 2 // 3])
    out = tmp_path / "recovered.mcap"
    report = recover(cut, out)
    assert report.messages > 0
    chunks = _chunks(out)
    assert chunks and all(c.compression == "zstd" for c in chunks)
    level = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
    for chunk in chunks:  # compressed as McapFile compresses (not mcap.Writer's level 3)
        raw = zstandard.ZstdDecompressor().decompress(chunk.data, chunk.uncompressed_size)
        assert level.compress(raw) == chunk.data
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert sum(1 for _ in reader.iter_messages()) == report.messages
        assert {m.name: m.metadata for m in reader.iter_metadata()}["session"] == {"run": "3"}


def test_recover_keeps_attachments_channel_metadata_and_the_header(tmp_path: Path) -> None:
    source = tmp_path / "other.mcap"
    with open(source, "wb") as f:
        mcap = McapFile(f, "lz4", library="some-tool/1.0", profile="x-test")
        schema = mcap.register_schema("hapteleop.A", "jsonschema", b"{}")
        a = mcap.register_channel("/a", "json", schema, {"frame": "H"})
        mcap.write_chunk([(a, 1_000, b"{}", 1_000, 0), (a, 2_000, b"{}", 2_000, 1)])
        mcap.add_attachment(5, 6, "calib.yaml", "application/yaml", b"K: [1, 0, 0]")
        mcap.write_chunk([(a, 3_000, b'{"x":1}', 3_000, 2)])
        mcap.finish()
    out = tmp_path / "copy.mcap"
    report = recover(source, out, overwrite=False)
    assert (report.messages, report.attachments) == (3, 1)
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        assert (header.library, header.profile) == ("some-tool/1.0", "x-test")
        (attachment,) = reader.iter_attachments()
        assert attachment.data == b"K: [1, 0, 0]" and attachment.log_time == 6
        summary = reader.get_summary()
        assert summary is not None and summary.channels[1].metadata == {"frame": "H"}
        messages = [(m.log_time, m.data, m.sequence) for _, _, m in reader.iter_messages()]
    assert messages == [(1_000, b"{}", 0), (2_000, b"{}", 1), (3_000, b'{"x":1}', 2)]
    assert all(c.compression == "lz4" for c in _chunks(out))
