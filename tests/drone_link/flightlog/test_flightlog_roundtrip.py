"""Record → read round trip, checked with our reader and with the ``mcap`` package's own."""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from drone_link.flightlog import (
    ColorFormat,
    Compression,
    FlightLogReader,
    FlightLogWriter,
    ImagePolicy,
    RecordingError,
    WriterOptions,
    stream_messages,
)
from drone_link.messages import ColorImage, DepthImage, Imu, Message


def _typed(entries) -> list:
    return [e.message for e in entries]


def test_round_trip_is_exact_in_log_time_order(
    tmp_path, rng, make_flight, write_log, same_item, small_frames, lossless
) -> None:
    items = make_flight(rng, 1.5, frames=small_frames)
    path = write_log(tmp_path / "f.mcap", items, options=lossless, metadata={"gain": "7.5"})
    with FlightLogReader(path) as r:
        back = _typed(r.iter_messages())
        meta = r.metadata()
    assert len(back) == len(items)
    times = [round(m.t * 1e9) for m in back]
    assert times == sorted(times)
    # per topic in write order; across topics, ties in file order (frames fill chunks of
    # their own, WriterOptions.separate_frame_chunks, so a frame and a small message of the
    # same time come in the order of their chunks)
    for topic in {m.TOPIC for m in items}:
        written = sorted((m for m in items if topic == m.TOPIC), key=lambda m: round(m.t * 1e9))
        read = [m for m in back if topic == m.TOPIC]
        assert all(same_item(a, b) for a, b in zip(read, written, strict=True)), topic
    assert meta["session"] == {"gain": "7.5"}
    assert meta["hapteleop"]["format_version"] == "2"


def test_mcap_package_reads_the_layout(tmp_path, rng, make_flight, write_log, small_frames):
    items = make_flight(rng, 0.5, frames=small_frames)
    opts = WriterOptions(compression=Compression.LZ4, images=ImagePolicy(max_rate_hz=None))
    path = write_log(tmp_path / "f.mcap", items, options=opts, metadata={"a": "b"})
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert {c.compression for c in summary.chunk_indexes} == {"lz4"}
        assert summary.statistics.message_count == len(items)
        records = list(reader.iter_messages(log_time_order=False))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert metadata["session"] == {"a": "b"}
    assert len(records) == len(items)
    depth_seen = 0
    # frames and small topics fill chunks of their own: file order is write order per topic
    by_topic = sorted(records, key=lambda r: r[1].topic)  # stable
    in_order = sorted(items, key=lambda m: m.TOPIC)
    for item, (schema, channel, msg) in zip(in_order, by_topic, strict=True):
        assert channel.topic == item.TOPIC
        assert channel.message_encoding == "json"
        assert schema.encoding == "jsonschema"
        assert msg.log_time == msg.publish_time == round(item.t * 1e9)
        doc = json.loads(msg.data)
        assert doc["t"] == item.t
        if isinstance(item, Message):
            assert schema.name == "hapteleop." + type(item).__name__
            assert doc == json.loads(json.dumps(item.to_dict()))
        elif isinstance(item, DepthImage):
            assert schema.name == "foxglove.RawImage"
            assert json.loads(schema.data)["properties"]["data"]["contentEncoding"] == "base64"
            h, w = item.depth_mm.shape
            assert (doc["width"], doc["height"], doc["encoding"], doc["step"]) == (
                w,
                h,
                "16UC1",
                2 * w,
            )
            pixels = np.frombuffer(base64.b64decode(doc["data"]), "<u2").reshape(h, w)
            np.testing.assert_array_equal(pixels, item.depth_mm)
            ns = round(item.t * 1e9)
            assert doc["timestamp"] == {"sec": ns // 10**9, "nsec": ns % 10**9}
            assert doc["frame_id"] == "C"
            depth_seen += 1
        else:
            assert schema.name == "foxglove.CompressedImage"
            assert doc["format"] == "jpeg"
            jpeg = cv2.imdecode(np.frombuffer(base64.b64decode(doc["data"]), np.uint8), 1)
            assert jpeg.shape == item.rgb.shape
    assert depth_seen == 15


@pytest.mark.dataset
def test_real_frames_depth_lossless_and_jpeg_close(tmp_path, sun3d_frames) -> None:
    path = tmp_path / "cam.mcap"
    with FlightLogWriter(path, options=WriterOptions(images=ImagePolicy(max_rate_hz=None))) as w:
        for k, (depth, rgb) in enumerate(sun3d_frames):
            assert w.write_depth(DepthImage(t=k / 30, depth_mm=depth))
            assert w.write_color(ColorImage(t=k / 30, rgb=rgb))
    with FlightLogReader(path) as r:
        depth_back = _typed(r.iter_messages(topics="/camera/depth"))
        rgb_back = _typed(r.iter_messages(topics=["/camera/rgb"]))
    assert len(depth_back) == len(rgb_back) == len(sun3d_frames)
    for (depth, rgb), d, c in zip(sun3d_frames, depth_back, rgb_back, strict=True):
        np.testing.assert_array_equal(d.depth_mm, depth)
        err = np.abs(c.rgb.astype(int) - rgb.astype(int))
        assert err.mean() < 3.0 and c.rgb.dtype == np.uint8  # JPEG q90 of real images
    per_frame = path.stat().st_size / len(sun3d_frames)
    assert per_frame < 250e3  # ≈ 170 kB a depth + colour pair (docs/recording.md)


def test_topic_and_time_filters_match_brute_force(
    tmp_path, rng, make_flight, write_log, same_item
) -> None:
    items = make_flight(rng, 3.0)
    path = write_log(tmp_path / "f.mcap", items)
    with FlightLogReader(path) as r:
        for topics, start, end in [
            (None, 1.0, 2.0),
            ("/drone/imu", None, 0.5),
            (["/station/command", "/drone/status"], 0.999, None),
            (["/camera/depth"], None, None),
            ("/drone/imu", 2.0, 2.0),
        ]:
            wanted = {topics} if isinstance(topics, str) else set(topics or ())
            expected = [
                m
                for m in items
                if (not wanted or m.TOPIC in wanted)
                and (start is None or round(m.t * 1e9) >= round(start * 1e9))
                and (end is None or round(m.t * 1e9) < round(end * 1e9))
            ]
            expected.sort(key=lambda m: round(m.t * 1e9))
            got = _typed(r.iter_messages(topics=topics, start_time=start, end_time=end))
            assert len(got) == len(expected), (topics, start, end)
            assert all(same_item(a, b) for a, b in zip(got, expected, strict=True))


class _CountingFile(io.FileIO):
    bytes_read = 0

    def read(self, size: int = -1) -> bytes:
        data = super().read(size)
        self.bytes_read += len(data)
        return data


def test_time_window_reads_only_its_chunks(tmp_path, rng, make_flight, write_log) -> None:
    path = write_log(tmp_path / "f.mcap", make_flight(rng, 10.0))
    with _CountingFile(path, "rb") as raw, FlightLogReader(io.BufferedReader(raw)) as r:
        raw.bytes_read = 0
        window = list(r.iter_messages(start_time=4.0, end_time=5.0))
        assert window and all(4.0 <= e.message.t < 5.0 for e in window)
        assert raw.bytes_read < 0.3 * path.stat().st_size


def test_chunks_span_at_most_the_duration_limit(tmp_path, rng, make_flight, write_log) -> None:
    path = write_log(tmp_path / "f.mcap", make_flight(rng, 5.0))
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 5
    assert max(c.message_end_time - c.message_start_time for c in chunks) < 1e9


def test_wall_clock_closes_old_chunks(tmp_path) -> None:
    now = [0.0]
    path = tmp_path / "slow.mcap"
    w = FlightLogWriter(path, clock=lambda: now[0])
    w.write(Imu(t=0.0))
    size_open = path.stat().st_size
    now[0] = 1.5  # the drone sends slowly: the chunk is old by the wall clock
    w.write(Imu(t=0.001))
    assert path.stat().st_size > size_open  # the chunk went to the OS before close()
    w.close()


def test_a_crash_loses_at_most_about_a_second(tmp_path, rng, make_flight) -> None:
    items = make_flight(rng, 4.0)
    path = tmp_path / "crash.mcap"
    w = FlightLogWriter(path)
    for m in items:
        w.write(m)
    on_disk = path.read_bytes()  # the process dies here: no close()
    w.close()
    kept = [e.message for e in stream_messages(io.BytesIO(on_disk))]
    assert kept == items[: len(kept)]
    assert kept[-1].t >= items[-1].t - 1.0


def test_image_rate_limit_keeps_every_other_30hz_frame(tmp_path, small_frames) -> None:
    depth, rgb = small_frames[0]
    path = tmp_path / "rate.mcap"
    with FlightLogWriter(path) as w:
        kept = [w.write_depth(DepthImage(t=k / 30, depth_mm=depth)) for k in range(30)]
        kept_rgb = [w.write_color(ColorImage(t=k / 30, rgb=rgb)) for k in range(30)]
    assert kept == kept_rgb == [k % 2 == 0 for k in range(30)]
    assert w.frames_skipped == 30
    with FlightLogReader(path) as r:
        times = [e.message.t for e in r.iter_messages(topics="/camera/depth")]
    assert times == [k / 30 for k in range(0, 30, 2)]


def test_lossless_colour_is_raw_rgb8(tmp_path, small_frames, lossless, same_item) -> None:
    rgb = small_frames[1][1]
    path = tmp_path / "raw.mcap"
    frames = [ColorImage(t=k / 30, rgb=rgb) for k in range(5)]
    with FlightLogWriter(path, options=lossless) as w:
        assert all(w.write_color(f) for f in frames)
    with open(path, "rb") as f:
        (schema, _, msg), *_ = make_reader(f).iter_messages()
        assert schema.name == "foxglove.RawImage"
        assert json.loads(msg.data)["encoding"] == "rgb8"
    with FlightLogReader(path) as r:
        assert all(same_item(a, e.message) for a, e in zip(frames, r.iter_messages(), strict=True))
    assert lossless.images.color is ColorFormat.RAW


def test_bad_input_raises(tmp_path, small_frames) -> None:
    depth, rgb = small_frames[0]
    path = tmp_path / "bad.mcap"
    with FlightLogWriter(path) as w:
        for bad in (-0.1, float("nan"), float("inf")):
            with pytest.raises(RecordingError, match="time"):
                w.write(Imu(t=bad))
        with pytest.raises(RecordingError, match="uint16"):
            w.write_depth(DepthImage(t=0.0, depth_mm=depth.astype(np.float32)))
        with pytest.raises(RecordingError, match="uint8"):
            w.write_color(ColorImage(t=0.0, rgb=rgb[:, :, 0]))
        with pytest.raises(RecordingError, match="strings"):
            w.add_metadata("gains", {"k_v": 7.5})  # type: ignore[dict-item]
    with pytest.raises(RecordingError, match="closed"):
        w.write(Imu(t=1.0))
    with pytest.raises(FileExistsError):
        FlightLogWriter(path)
    with pytest.raises(RecordingError):
        WriterOptions(images=ImagePolicy(jpeg_quality=0))
    with pytest.raises(RecordingError):
        FlightLogWriter(Path(tmp_path / "m.mcap"), metadata={1: "x"})  # type: ignore[dict-item]


def test_decoder_reads_png_images_and_rejects_unknown_ones(small_frames) -> None:
    from drone_link.flightlog.images import COMPRESSED_IMAGE, RAW_IMAGE, decode_image

    depth, rgb = small_frames[0]
    stamp = {"sec": 1, "nsec": 500_000_000}

    def png(img: np.ndarray) -> str:
        return base64.b64encode(cv2.imencode(".png", img)[1].tobytes()).decode()

    d = decode_image("/camera/depth", COMPRESSED_IMAGE, {"timestamp": stamp, "data": png(depth)})
    assert d.t == 1.5 and d.depth_mm.dtype == np.uint16
    np.testing.assert_array_equal(d.depth_mm, depth)
    c = decode_image("/camera/rgb", COMPRESSED_IMAGE, {"t": 2.0, "data": png(rgb[:, :, ::-1])})
    np.testing.assert_array_equal(c.rgb, rgb)
    eight_bytes = base64.b64encode(bytes(8)).decode()
    raw = {"t": 0.0, "width": 2, "height": 1, "step": 8, "encoding": "32FC1", "data": eight_bytes}
    for schema, doc in [
        (RAW_IMAGE, raw),
        (RAW_IMAGE, {**raw, "encoding": "16UC1", "step": 6}),
        (COMPRESSED_IMAGE, {"t": 0.0, "data": "not base64!"}),
        ("foxglove.PointCloud", raw),
    ]:
        with pytest.raises(RecordingError):
            decode_image("/camera/depth", schema, doc)


@pytest.mark.slow
@pytest.mark.dataset
def test_one_minute_default_flight_stays_under_200_mb(
    tmp_path, rng, make_flight, write_log, sun3d_all_frames
) -> None:
    """Size target: one minute with its 30 Hz camera streams, default settings."""
    frames = sun3d_all_frames
    path = write_log(tmp_path / "minute.mcap", make_flight(rng, 60.0, frames=frames))
    assert path.stat().st_size < 200e6
    with FlightLogReader(path) as r:
        depth = [e.message for e in r.iter_messages(topics="/camera/depth")]
    assert len(depth) == 900  # every other frame at the default 15 Hz
    np.testing.assert_array_equal(depth[450].depth_mm, frames[900 % len(frames)][0])
