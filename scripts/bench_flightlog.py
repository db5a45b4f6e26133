"""Benchmark of the flight-log writer (docs/recording.md quotes its figures).

Writes a simulated flight of ``--seconds`` (default 60) with every topic at its rate (IMU and
haptic state 1 kHz, command / ground truth / yaw rate 100 Hz, estimate / obstacle 30 Hz) and
30 Hz depth + colour frames cycled from the real SUN3D fragment in ../shared/data (random
frames if it is absent), under several writer settings. Prints the file size per minute, the
write throughput (messages/s, MB/s of file) and the real-time factor, plus the median rate of
small messages against a baseline measured in the same run (``mcap.Writer.add_message`` of
pre-encoded bytes) and the read-back rate.

    .venv/bin/python scripts/bench_flightlog.py [--seconds 60] [--repeat 5] [--codecs] [--protobuf]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from mcap.writer import Writer as McapWriter

from drone_link.flightlog import (
    Compression,
    FlightLogReader,
    FlightLogWriter,
    ImagePolicy,
    WriterOptions,
    recover,
)
from drone_link.flightlog.schemas import encode_message
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    Estimate,
    GroundTruth,
    HapticState,
    Imu,
    Obstacle,
    YawRate,
)

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "sun3d_fragment1"


def camera_frames(rng: np.random.Generator) -> tuple[list[np.ndarray], list[np.ndarray], str]:
    """Depth (uint16 mm) and colour (uint8 RGB) frames: real SUN3D ones if available."""
    depth_files = sorted((DATA / "depth").glob("*.png"))
    rgb_files = sorted((DATA / "rgb").glob("*.png"))
    if depth_files and rgb_files:
        depth = [cv2.imread(str(p), cv2.IMREAD_UNCHANGED) for p in depth_files]
        rgb = [cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB) for p in rgb_files]
        return depth, rgb, f"SUN3D fragment ({len(depth)} real frames, cycled)"
    depth = [rng.integers(800, 3500, (480, 640), dtype=np.uint16) for _ in range(4)]
    rgb = [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(4)]
    return depth, rgb, "random frames (SUN3D data not found)"


def small_messages(seconds: float, rng: np.random.Generator) -> list:
    """Every small message of a flight, in time order."""
    out = []
    for i in range(round(seconds * 1000)):
        t = i / 1000.0
        g, a = rng.normal(size=3), rng.normal(size=3)
        out.append(Imu(t=t, gyro=tuple(g.tolist()), accel=tuple(a.tolist())))
        out.append(HapticState(t=t, position=tuple(g.tolist()), velocity=(0.0, 0.1, 0.0)))
        if i % 10 == 0:
            out.append(Command(t=t, v_des=(0.3, 0.0, 0.0), yaw_rate=0.1))
            out.append(GroundTruth(t=t, v=(0.3, 0.0, 0.0), position=(1.0, 2.0, 1.0)))
            out.append(YawRate(t=t, commanded=0.1, measured=0.098))
        if i % 33 == 0:
            out.append(Estimate(t=t, v=(0.29, 0.01, 0.0), roll=0.01, pitch=-0.05))
            out.append(Obstacle(t=t, v_obs=(-0.1, 0.0, 0.0), points=((1.2, 0.1, 0.0),) * 8))
    return out


def write_flight(path: Path, options: WriterOptions, msgs: list, depth, rgb, seconds) -> dict:
    """Write one flight; returns wall time, message count and file size."""
    n_frames = round(seconds * 30)
    frames = [
        (
            DepthImage(t=k / 30.0, depth_mm=depth[k % len(depth)]),
            ColorImage(t=k / 30.0, rgb=rgb[k % len(rgb)]),
        )
        for k in range(n_frames)
    ]
    k = 0
    t0 = time.perf_counter()
    with FlightLogWriter(path, options=options, overwrite=True) as w:
        for msg in msgs:
            while k < n_frames and frames[k][0].t <= msg.t:
                w.write_depth(frames[k][0])
                w.write_color(frames[k][1])
                k += 1
            w.write(msg)
    wall = time.perf_counter() - t0
    return {"wall": wall, "messages": w.messages_written, "bytes": path.stat().st_size}


def median_rate(fn, n: int, repeat: int) -> float:
    """Median of ``repeat`` runs of ``fn`` (which handles ``n`` items) in items per second."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times)


def protobuf_comparison(depth: list[np.ndarray], n: int) -> None:
    """Depth frames as JSON+base64 RawImage (ours) vs protobuf ``foxglove.RawImage``.

    Needs ``mcap-protobuf-support`` and ``foxglove-schemas-protobuf`` (not dependencies of
    hapteleop); both files zstd-chunked at 4 MiB.
    """
    try:
        from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
        from mcap_protobuf.writer import Writer as ProtobufWriter
    except ImportError as exc:
        print(f"protobuf comparison skipped: {exc}")
        return
    import io

    def protobuf() -> int:
        buf = io.BytesIO()
        w = ProtobufWriter(buf, chunk_size=4 << 20)
        for k in range(n):
            d = depth[k % len(depth)]
            h, width = d.shape
            msg = RawImage(width=width, height=h, encoding="16UC1", step=2 * width)
            msg.data, msg.frame_id = d.tobytes(), "C"
            msg.timestamp.FromNanoseconds(k * 33_333_333)
            w.write_message("/camera/depth", msg, log_time=k * 33_333_333)
        w.finish()
        return len(buf.getvalue())

    def json_b64() -> int:
        buf = io.BytesIO()
        with FlightLogWriter(buf, options=WriterOptions(images=ImagePolicy.lossless())) as w:
            for k in range(n):
                w.write_depth(DepthImage(t=k / 30, depth_mm=depth[k % len(depth)]))
        return len(buf.getvalue())

    for label, fn in (("protobuf", protobuf), ("JSON+base64", json_b64)):
        times, size = [], 0
        for _ in range(3):
            t0 = time.perf_counter()
            size = fn()
            times.append(time.perf_counter() - t0)
        per = statistics.median(times) / n * 1e3
        print(f"depth as {label}: {size / n / 1e3:.1f} kB per frame, {per:.2f} ms per frame")


def codec_comparison(depth: list[np.ndarray], rgb: list[np.ndarray]) -> None:
    """Per-frame size and time of the candidate encodings of one depth and one colour frame."""
    import base64

    import zstandard

    def timed(fn, n: int = 5) -> tuple[float, bytes]:
        times, out = [], b""
        for _ in range(n):
            t0 = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
        return statistics.median(times) * 1e3, out

    d, c = depth[0], cv2.cvtColor(rgb[0], cv2.COLOR_RGB2BGR)
    for level in (1, 3, 6, 9):
        ms, png = timed(
            lambda lv=level: cv2.imencode(".png", d, [cv2.IMWRITE_PNG_COMPRESSION, lv])[1]
        )
        print(f"depth 16-bit PNG level {level}: {len(png) / 1e3:.1f} kB, {ms:.2f} ms")
    raw = d.tobytes()
    ms, z = timed(lambda: zstandard.compress(raw))
    ms64, z64 = timed(lambda: zstandard.compress(base64.b64encode(raw)))
    print(
        f"depth raw + zstd: {len(z) / 1e3:.1f} kB, {ms:.2f} ms; as base64 + zstd: "
        f"{len(z64) / 1e3:.1f} kB, {ms64:.2f} ms"
    )
    for q in (75, 90, 95):
        ms, jpeg = timed(lambda q=q: cv2.imencode(".jpg", c, [cv2.IMWRITE_JPEG_QUALITY, q])[1])
        b64z = zstandard.compress(base64.b64encode(jpeg.tobytes()))
        print(
            f"colour JPEG q{q}: {len(jpeg) / 1e3:.1f} kB, {ms:.2f} ms; as base64 + zstd "
            f"{len(b64z) / 1e3:.1f} kB"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated flight length [s]")
    ap.add_argument("--repeat", type=int, default=5, help="runs per small-message median")
    ap.add_argument(
        "--codecs", action="store_true", help="also compare PNG / zstd / JPEG per frame"
    )
    ap.add_argument(
        "--protobuf",
        action="store_true",
        help="also compare depth frames as protobuf foxglove.RawImage (needs extra packages)",
    )
    args = ap.parse_args()
    rng = np.random.default_rng(7)
    depth, rgb, source = camera_frames(rng)
    msgs = small_messages(args.seconds, rng)
    print(f"flight of {args.seconds:.0f} s: {len(msgs)} small messages, 30 Hz camera: {source}")

    if args.codecs:
        codec_comparison(depth, rgb)
    if args.protobuf:
        protobuf_comparison(depth, 300)
    imus = [m for m in msgs if isinstance(m, Imu)][:20000]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mcap"

        def ours() -> None:
            with FlightLogWriter(out, overwrite=True) as w:
                for m in imus:
                    w.write(m)

        encoded = [encode_message(m) for m in imus]

        def baseline() -> None:
            with open(out, "wb") as f:
                mw = McapWriter(f)
                mw.start()
                cid = mw.register_channel("/drone/imu", "json", mw.register_schema("s", "", b""))
                for i, data in enumerate(encoded):
                    mw.add_message(cid, i, data, i, i)
                mw.finish()

        r_ours = median_rate(ours, len(imus), args.repeat)
        r_base = median_rate(baseline, len(imus), args.repeat)
        print(
            f"IMU messages: {r_ours:,.0f} msg/s through FlightLogWriter (median of "
            f"{args.repeat}); baseline mcap.Writer of pre-encoded bytes {r_base:,.0f} msg/s; "
            f"ratio {r_ours / r_base:.2f}"
        )

        def read_back() -> None:
            with FlightLogReader(out) as r:
                for _ in r.iter_messages():
                    pass

        ours()
        print(f"read back: {median_rate(read_back, len(imus), args.repeat):,.0f} msg/s typed")

        settings = {
            "default (zstd, JPEG q90 colour, raw depth, 15 Hz)": WriterOptions(),
            "default at 30 Hz (max_rate_hz=None)": WriterOptions(
                images=ImagePolicy(max_rate_hz=None)
            ),
            "lz4, JPEG, 15 Hz": WriterOptions(compression=Compression.LZ4),
            "lossless images with zstd": WriterOptions(images=ImagePolicy.lossless()),
            "WriterOptions.lossless() (lz4, raw rgb8 + 16UC1, every frame)": (
                WriterOptions.lossless()
            ),
        }
        for label, options in settings.items():
            res = write_flight(out, options, msgs, depth, rgb, args.seconds)
            mb = res["bytes"] / 1e6
            print(
                f"{label}: {mb * 60 / args.seconds:,.1f} MB per minute; wrote "
                f"{res['messages']:,} messages in {res['wall']:.2f} s "
                f"({res['messages'] / res['wall']:,.0f} msg/s, {mb / res['wall']:.1f} MB/s, "
                f"{args.seconds / res['wall']:.1f}× real time)"
            )
            if options == WriterOptions():
                recover_timing(out, Path(tmp))


def recover_timing(path: Path, tmp: Path) -> None:
    """Cut a default log at 70 % of its size and time ``recover`` on it."""
    cut = tmp / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) * 7 // 10])
    t0 = time.perf_counter()
    report = recover(cut, tmp / "recovered.mcap", overwrite=True)
    wall = time.perf_counter() - t0
    mb = cut.stat().st_size / 1e6
    print(
        f"  recover of that log cut at 70 %: {report.messages:,} messages from {mb:.1f} MB "
        f"in {wall:.2f} s ({mb / wall:.1f} MB/s)"
    )


if __name__ == "__main__":
    main()
