"""The flight log's own MCAP output against the ``mcap`` package's writer and readers."""

from __future__ import annotations

import io

import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from drone_link.flightlog.mcap_file import ChunkRecord, McapFile


def _write(out: McapWriter | McapFile) -> list[list[ChunkRecord]]:
    """The same file through either writer: metadata, two chunks (a channel registered
    between them, messages out of time order within one), metadata after the chunks."""
    out.add_metadata("session", {"run": "1"})
    s1 = out.register_schema("hapteleop.A", "jsonschema", b'{"type":"object"}')
    a = out.register_channel("/a", "json", s1)
    chunks: list[list[ChunkRecord]] = [
        [(a, 5_000, b'{"t":5e-6}', 7_000, 0), (a, 3_000, b"{}", 3_000, 1)]
    ]
    s2 = out.register_schema("hapteleop.B", "jsonschema", b"{}")
    b = out.register_channel("/b", "json", s2)
    chunks.append(
        [(b, 10_000, b"[1,2]", 10_000, 0), (a, 11_000, b"{}", 12_000, 2), (b, 9_000, b"", 9_000, 1)]
    )
    for records in chunks:
        if isinstance(out, McapFile):
            out.write_chunk(records)
        else:
            for record in records:
                out.add_message(*record)
            out.flush()
    out.add_metadata("recorder", {})
    out.finish()
    return chunks


def test_uncompressed_it_writes_the_bytes_of_the_mcap_writer() -> None:
    reference = io.BytesIO()
    writer = McapWriter(reference, chunk_size=1 << 62, compression=CompressionType.NONE)
    writer.start(profile="", library="hapteleop/test")
    _write(writer)
    ours = io.BytesIO()
    _write(McapFile(ours, "", library="hapteleop/test"))
    assert ours.getvalue() == reference.getvalue()


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_compressed_chunks_read_back_with_the_mcap_readers(compression: str) -> None:
    buffer = io.BytesIO()
    chunks = _write(McapFile(buffer, compression, library="hapteleop/test"))
    written = sorted(
        (log_ns, channel, data, publish_ns, seq)
        for records in chunks
        for channel, log_ns, data, publish_ns, seq in records
    )
    buffer.seek(0)
    reader = make_reader(buffer, validate_crcs=True)
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 5 and summary.statistics.chunk_count == 2
    assert summary.statistics.channel_message_counts == {1: 3, 2: 2}
    assert [i.compression for i in summary.chunk_indexes] == [compression] * 2
    assert [(i.message_start_time, i.message_end_time) for i in summary.chunk_indexes] == [
        (3_000, 5_000),
        (9_000, 11_000),
    ]
    read = [
        (m.log_time, c.id, m.data, m.publish_time, m.sequence)
        for _, c, m in reader.iter_messages(log_time_order=True)
    ]
    assert read == written
    assert [name for name in (r.name for r in reader.iter_metadata())] == ["session", "recorder"]
    buffer.seek(0)
    streamed = NonSeekingReader(buffer, validate_crcs=True).iter_messages()
    assert (
        sorted((m.log_time, c.id, m.data, m.publish_time, m.sequence) for _, c, m in streamed)
        == written
    )


def _write_extras(out: McapWriter | McapFile) -> None:
    """A channel with metadata, an attachment between two chunks (what ``recover`` copies)."""
    schema = out.register_schema("hapteleop.A", "jsonschema", b"{}")
    a = out.register_channel("/a", "json", schema, {"frame": "H"})
    records: list[ChunkRecord] = [(a, 1_000, b"{}", 1_000, 0)]
    for i in range(2):
        if isinstance(out, McapFile):
            out.write_chunk(records)
        else:
            out.add_message(*records[0])
            out.flush()
        if i == 0:
            out.add_attachment(5, 6, "calib.yaml", "application/yaml", b"K: [1, 0, 0]")
    out.finish()


def test_attachments_channel_metadata_and_profile_as_the_mcap_writer_writes_them() -> None:
    reference = io.BytesIO()
    writer = McapWriter(reference, chunk_size=1 << 62, compression=CompressionType.NONE)
    writer.start(profile="ros2", library="hapteleop/test")
    _write_extras(writer)
    ours = io.BytesIO()
    _write_extras(McapFile(ours, "", library="hapteleop/test", profile="ros2"))
    assert ours.getvalue() == reference.getvalue()
    ours.seek(0)
    reader = make_reader(ours, validate_crcs=True)  # the attachment's CRC is checked
    (attachment,) = reader.iter_attachments()
    assert (attachment.name, attachment.data, attachment.create_time) == (
        "calib.yaml",
        b"K: [1, 0, 0]",
        5,
    )
    summary = reader.get_summary()
    assert summary is not None and summary.statistics.attachment_count == 1
    assert summary.channels[1].metadata == {"frame": "H"}
    assert reader.get_header().profile == "ros2"
