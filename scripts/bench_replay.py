"""Benchmark of ``hapteleop replay`` (docs/replay.md quotes its figures; targets: a 10-minute
flight opens with its whole-flight plots drawn in < 2 s and seeks in < 100 ms).

Writes a synthetic log of ``--minutes`` (default 10) with every topic at its rate (IMU and
haptic state 1 kHz; command, ground truth, yaw rate 100 Hz; estimate, obstacle 30 Hz; status
10 Hz; a few scripted mode changes, collisions, pushes and operator requests) and depth +
colour at 30 Hz (``--camera``, default 320x240, the training camera; frames cycled from the
real SUN3D fragment in ../shared/data, random ones if it is absent), with the default writer
settings (colour JPEG, 15 Hz kept: ≈ 0.4 GB for 10 minutes; ``--every-frame`` keeps all),
frames in chunks of their own (``--layout separate``, the writer's default) or sharing the
small topics' chunks as logs written before (``--layout shared``). Then measures, on a warm
page cache, in the offscreen Qt platform:

* open: from nothing to the replay window with its whole-flight plots drawn (the
  :class:`ReplayModel`, the whole flight's series and markers, the window built, shown and
  painted), ``--repeat`` times, with its parts, at a first open (no series cache) and with the
  series cache the first open built, against the bare ``mcap`` summary read
  (``make_reader(f).get_summary()``) in the same run;
* seek: :meth:`ReplayWindow.seek` to ``--seeks`` random times and the events that repaint
  what changed (camera frame, state, cursor; the model's 20 s window as far as its 15 ms load
  budget allows), against the
  bare ``mcap`` index read of the newest depth message before the same times (one open
  reader, ``iter_messages`` over the last 0.1 s, undecoded).

Wall times and, as the machine is shared, the process's CPU time (``time.process_time``) of
the whole open and of each seek.

    .venv/bin/python scripts/bench_replay.py [--minutes 10] [--camera 320x240]
        [--layout separate|shared] [--every-frame] [--seeks 40] [--repeat 5]
        [--out /tmp/hapteleop_bench_replay.mcap] [--reuse]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from mcap.reader import McapReader, make_reader

from drone_link.flightlog import ImagePolicy, WriterOptions
from drone_link.messages import DepthImage, FlightMode, ModeRequestKind
from station.replay.markers import find_markers
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.testdata.synthetic_log import FlightEvents, synthetic_flight, write_synthetic_log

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


def flight_events(seconds: float) -> FlightEvents:
    """Take-off, a push and a collision every minute, landing: markers to draw."""
    minutes = int(seconds // 60)
    return FlightEvents(
        modes=(
            (1.0, FlightMode.TAKING_OFF),
            (3.0, FlightMode.FLYING),
            (seconds - 5.0, FlightMode.LANDING),
        ),
        collisions=tuple(60.0 * k + 40.0 for k in range(minutes)),
        pushes=tuple((60.0 * k + 20.0, 0.5) for k in range(minutes)),
        requests=((0.5, ModeRequestKind.TAKE_OFF), (seconds - 5.5, ModeRequestKind.LAND)),
    )


def write_log(path: Path, args: argparse.Namespace, width: int, height: int) -> None:
    rng = np.random.default_rng(0)
    frames, source = camera_frames(width, height, rng)
    seconds = 60.0 * args.minutes
    print(f"writing {seconds:.0f} s, depth + colour {width}x{height} at 30 Hz ({source}), "
          f"layout {args.layout}, to {path}", file=sys.stderr)  # fmt: skip
    t0 = time.perf_counter()

    def progress(t: float) -> None:
        print(f"\r  {t:6.1f} / {seconds:.0f} s", end="", file=sys.stderr, flush=True)

    options = WriterOptions(
        images=ImagePolicy(max_rate_hz=None) if args.every_frame else ImagePolicy(),
        separate_frame_chunks=args.layout == "separate",
    )
    events = flight_events(seconds)
    items = synthetic_flight(seconds, np.random.default_rng(1), frames, events=events)
    n = write_synthetic_log(path, items, options, progress)
    print(f"\r  {n} messages in {time.perf_counter() - t0:.0f} s", file=sys.stderr)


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


def open_window(path: Path, app, cache_dir: Path | None) -> tuple[object, dict[str, float]]:
    """The replay window of ``path``, shown and painted; the seconds of each step."""
    from ui.replay_window import ReplayWindow

    steps: dict[str, float] = {}
    t0, c0 = time.perf_counter(), time.process_time()
    replay = ReplayModel(path, ReplayConfig(cache_dir=cache_dir))
    t1 = time.perf_counter()
    replay.flight()
    t2 = time.perf_counter()
    window = ReplayWindow(replay, start_timer=False)
    window.show()
    app.processEvents()
    window.plots.grab()  # paints the whole-flight plots now
    t3, c3 = time.perf_counter(), time.process_time()
    steps.update(model=t1 - t0, series=t2 - t1, window=t3 - t2, total=t3 - t0, cpu=c3 - c0)
    return window, steps


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--camera", default="320x240", help="WxH of depth and colour")
    parser.add_argument("--layout", choices=("separate", "shared"), default="separate")
    parser.add_argument("--every-frame", action="store_true", help="keep all 30 Hz frames")
    parser.add_argument("--seeks", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=5, help="opens measured")
    parser.add_argument("--out", type=Path, default=Path("/tmp/hapteleop_bench_replay.mcap"))
    parser.add_argument("--reuse", action="store_true", help="reuse --out if it exists")
    args = parser.parse_args()
    width, height = (int(v) for v in args.camera.split("x"))
    if not (args.reuse and args.out.exists()):
        write_log(args.out, args, width, height)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from ui.app import make_application

    app = make_application()
    size = args.out.stat().st_size
    load = os.getloadavg()
    print(f"log {args.out}: {size / 1e6:.0f} MB; load average {load[0]:.2f} {load[1]:.2f}")
    bare_summary(args.out)  # warm the page cache
    base_open = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        bare_summary(args.out)
        base_open.append(time.perf_counter() - t0)
    print(f"open   bare mcap summary      {ms(base_open)}")
    with tempfile.TemporaryDirectory() as cache:
        for label, cache_dir in (("first open", None), ("cached", Path(cache))):
            if cache_dir is not None:
                open_window(args.out, app, cache_dir)[0].close()  # builds the cache entry
            opens: list[dict[str, float]] = []
            for _ in range(args.repeat):
                window, steps = open_window(args.out, app, cache_dir)
                opens.append(steps)
                window.close()
                app.processEvents()
            for step in ("model", "series", "window", "total", "cpu"):
                values = [o[step] for o in opens]
                print(f"open   {label:<10} {step:<11} {ms(values)}")
            total = statistics.median(o["total"] for o in opens)
            ratio = total / statistics.median(base_open)
            print(f"       {label}: whole-flight plots drawn / bare summary read: {ratio:.0f}")

    window, _ = open_window(args.out, app, None)
    replay = window.replay
    flight = replay.flight()
    samples = sum(len(s.t_s) for s in flight.series.values())
    print(f"       {replay.chunk_count} chunks, {replay.end_s - replay.start_s:.0f} s, "
          f"{samples} plotted samples, {len(find_markers(flight))} markers")  # fmt: skip
    rng = np.random.default_rng(7)
    times = rng.uniform(replay.start_s + 25.0, replay.end_s, args.seeks)
    with open(args.out, "rb") as f:
        reader = make_reader(f)
        reader.get_summary()  # read once, as ReplayModel does
        base_seek = []
        for t in times:
            t0 = time.perf_counter()
            bare_newest_depth(reader, float(t))
            base_seek.append(time.perf_counter() - t0)
    seeks, seek_cpu, paints = [], [], []
    for t in times:
        t0, c0 = time.perf_counter(), time.process_time()
        window.seek(float(t))
        app.processEvents()  # the repaint of what changed
        seeks.append(time.perf_counter() - t0)
        seek_cpu.append(time.process_time() - c0)
        assert replay.telemetry.depth is not None
        t0 = time.perf_counter()
        window.grab()
        paints.append(time.perf_counter() - t0)
    print(f"seek   bare mcap newest depth   {ms(base_seek)}")
    print(f"seek   window.seek + events     {ms(seeks)}   "
          f"ratio {statistics.median(seeks) / statistics.median(base_seek):.1f}")  # fmt: skip
    print(f"seek   CPU time (process_time)  {ms(seek_cpu)}")
    print(f"       full repaint of the window (grab) {ms(paints)}")
    window.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
