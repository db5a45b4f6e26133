"""Benchmark of ``hapteleop replay`` (docs/replay.md quotes its figures; targets:
a 10-minute flight with depth at 30 Hz opens in < 2 s and seeks in < 100 ms).

Writes a synthetic log of ``--minutes`` (default 10) with every topic at its rate (IMU and
haptic state 1 kHz; command, ground truth, yaw rate 100 Hz; estimate, obstacle 30 Hz; status
10 Hz) and depth + colour at 30 Hz (``--camera``, default 640x480; frames cycled from the real
SUN3D fragment in ../shared/data, random ones if it is absent), with the default writer
settings except that every frame is kept (``ImagePolicy(max_rate_hz=None)``). Then measures,
on a warm page cache:

* open: :class:`ReplayModel` construction (summary + the first chunk shown) against the bare
  ``mcap`` summary read (``make_reader(f).get_summary()``) in the same run;
* seek: :meth:`ReplayModel.seek` to random times (frame, state and as much of the plotted
  window as the 15 ms load budget allows) against the bare ``mcap`` index read of the newest
  depth message before the same times (one open reader, ``iter_messages`` over the last
  0.1 s, undecoded);
* the time until the whole 20 s window is loaded after a seek, and the cost of a 30 Hz tick
  while playing at 1×, 10× and −10×.

    .venv/bin/python scripts/bench_replay.py [--minutes 10] [--camera 640x480] [--seeks 40]
        [--out /tmp/hapteleop_bench_replay.mcap] [--reuse]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from mcap.reader import McapReader, make_reader

from drone_link.flightlog import ImagePolicy, WriterOptions
from drone_link.messages import DepthImage
from station.replay.replay_model import ReplayModel
from station.testdata.synthetic_log import synthetic_flight, write_synthetic_log

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "sun3d_fragment1"


def camera_frames(width: int, height: int, rng: np.random.Generator) -> tuple[list, str]:
    """(depth uint16 mm, colour uint8 RGB) pairs: the real SUN3D frames if present."""
    depth_files = sorted((DATA / "depth").glob("*.png"))
    rgb_files = sorted((DATA / "rgb").glob("*.png"))
    if depth_files and rgb_files:
        pairs = []
        for d, c in zip(depth_files, rgb_files, strict=False):
            depth = cv2.imread(str(d), cv2.IMREAD_UNCHANGED)
            rgb = cv2.cvtColor(cv2.imread(str(c)), cv2.COLOR_BGR2RGB)
            size = (width, height)
            pairs.append((cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST),
                          cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)))  # fmt: skip
        return pairs, f"SUN3D fragment, {len(pairs)} real frames cycled"
    pairs = [
        (rng.integers(800, 3500, (height, width), dtype=np.uint16),
         rng.integers(0, 256, (height, width, 3), dtype=np.uint8))
        for _ in range(4)
    ]  # fmt: skip
    return pairs, "random frames (SUN3D data not found)"


def write_log(path: Path, minutes: float, width: int, height: int) -> None:
    rng = np.random.default_rng(0)
    frames, source = camera_frames(width, height, rng)
    seconds = 60.0 * minutes
    print(f"writing {seconds:.0f} s, depth + colour {width}x{height} at 30 Hz ({source}) to "
          f"{path}", file=sys.stderr)  # fmt: skip
    t0 = time.perf_counter()

    def progress(t: float) -> None:
        print(f"\r  {t:6.1f} / {seconds:.0f} s", end="", file=sys.stderr, flush=True)

    options = WriterOptions(images=ImagePolicy(max_rate_hz=None))
    items = synthetic_flight(seconds, np.random.default_rng(1), frames)
    n = write_synthetic_log(path, items, options, progress)
    print(f"\r  {n} messages in {time.perf_counter() - t0:.0f} s", file=sys.stderr)


def timed(call) -> float:
    t0 = time.perf_counter()
    call()
    return time.perf_counter() - t0


def p95(values: list[float]) -> float:
    return float(np.percentile(values, 95))


def ms(values: list[float]) -> str:
    return f"median {1e3 * statistics.median(values):7.1f} ms, p95 {1e3 * p95(values):7.1f} ms"


def bare_summary(path: Path) -> None:
    with open(path, "rb") as f:
        make_reader(f).get_summary()


def bare_newest_depth(reader: McapReader, t: float) -> None:
    last = None
    for item in reader.iter_messages(
        topics=[DepthImage.TOPIC],
        starting_at=round((t - 0.1) * 1e9),
        ending_before=round(t * 1e9),
    ):
        last = item
    assert last is not None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--camera", default="640x480", help="WxH of depth and colour")
    parser.add_argument("--seeks", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=5, help="opens measured")
    parser.add_argument("--out", type=Path, default=Path("/tmp/hapteleop_bench_replay.mcap"))
    parser.add_argument("--reuse", action="store_true", help="reuse --out if it exists")
    args = parser.parse_args()
    width, height = (int(v) for v in args.camera.split("x"))
    if not (args.reuse and args.out.exists()):
        write_log(args.out, args.minutes, width, height)
    size = args.out.stat().st_size
    load = os.getloadavg()
    print(f"log {args.out}: {size / 1e9:.2f} GB; load average {load[0]:.2f} {load[1]:.2f}")
    bare_summary(args.out)  # warm the page cache

    base_open = [timed(lambda: bare_summary(args.out)) for _ in range(args.repeat)]
    replay_open = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        replay = ReplayModel(args.out)
        replay_open.append(time.perf_counter() - t0)
        replay.close()
    print(f"open   bare mcap summary  {ms(base_open)}")
    print(f"open   ReplayModel        {ms(replay_open)}   "
          f"ratio {statistics.median(replay_open) / statistics.median(base_open):.1f}")  # fmt: skip

    replay = ReplayModel(args.out)
    print(f"       {replay.chunk_count} chunks, {replay.end_s - replay.start_s:.0f} s")
    rng = np.random.default_rng(7)
    times = rng.uniform(replay.start_s + 25.0, replay.end_s, args.seeks)
    with open(args.out, "rb") as f:
        reader = make_reader(f)
        reader.get_summary()  # read once, as ReplayModel does
        base_seek = [timed(lambda t=t: bare_newest_depth(reader, t)) for t in times]
    seeks, completes, chunks = [], [], []
    for t in times:
        seeks.append(timed(lambda t=t: replay.seek(float(t))))
        completes.append(seeks[-1] + timed(replay.complete_window))
        chunks.append(len(replay.chunks))
        assert replay.telemetry.depth is not None
    print(f"seek   bare mcap newest depth   {ms(base_seek)}")
    print(f"seek   ReplayModel.seek         {ms(seeks)}   "
          f"ratio {statistics.median(seeks) / statistics.median(base_seek):.1f}")  # fmt: skip
    print(f"seek   + whole 20 s window      {ms(completes)}   "
          f"({statistics.median(chunks):.0f} chunks decoded and kept)")  # fmt: skip

    for speed in (1.0, 10.0, -10.0):
        replay.seek(replay.start_s + 0.5 * (replay.end_s - replay.start_s))
        replay.complete_window()
        replay.playback.set_speed(speed)
        replay.playback.play()
        ticks = [timed(lambda: replay.tick(1.0 / 30.0)) for _ in range(90)]
        print(f"play   {speed:+5.0f}x  30 Hz tick       {ms(ticks)}")
    replay.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
