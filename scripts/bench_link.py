"""Benchmark of the drone link on loopback: command → drone and telemetry →
station latency (p50/p99), depth-stream throughput, and the CPU each side spends.

Every figure is printed next to a bare-pyzmq baseline measured in the same run (same
machine, same message sizes, no codec, no checks), with the ratio ours / baseline.
The drone side runs in its own process (multiprocessing spawn); the station side is a
:class:`station.link_client.LinkClient` in this process. Depth frames are a real 640×480
SUN3D frame from ../shared/data when present, else a synthetic plane with noise.

    .venv/bin/python scripts/bench_link.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.server import ServerConfig, serve_until_signal
from drone_link.messages import Command, DepthImage, Estimate, Imu, Message

REPO = Path(__file__).resolve().parents[1]
SUN3D = REPO / ".." / "shared" / "data" / "sun3d_fragment1" / "depth"
TICKS = os.sysconf("SC_CLK_TCK")


def load_depth() -> tuple[np.ndarray, str]:
    """A 480×640 uint16 depth frame [mm]: real (SUN3D) if available, else synthetic."""
    frames = sorted(SUN3D.glob("*.png")) if SUN3D.is_dir() else []
    if frames:
        import cv2

        return cv2.imread(str(frames[0]), cv2.IMREAD_UNCHANGED), f"SUN3D {frames[0].name}"
    rng = np.random.default_rng(0)
    rows = np.linspace(1500, 3000, 480)[:, None] + rng.normal(0, 5, (480, 640))
    depth = rows.astype(np.uint16)
    depth[rng.random(depth.shape) < 0.02] = 0
    return depth, "synthetic plane"


class BenchBackend:
    """Vehicle stand-in: Estimate + Imu at ``telemetry_hz``, depth at ``frame_hz`` (0: none;
    negative −n: n frames per server tick, i.e. more than the link takes)."""

    def __init__(self, telemetry_hz: float, frame_hz: float, depth: np.ndarray | None) -> None:
        self._t0 = self._next_msg = self._next_frame = time.monotonic()
        self._msg_period = 1.0 / telemetry_hz if telemetry_hz > 0 else float("inf")
        self._frame_hz = frame_hz
        self._depth = depth

    def apply_command(self, command: Command) -> None:
        """Accept (nothing to move)."""

    def request_mode(self, request) -> None:
        """Ignore."""

    def hold_hover(self, reason: str) -> None:
        """Ignore."""

    def land(self, reason: str) -> None:
        """Ignore."""

    def poll_telemetry(self) -> list[Message]:
        now, out = time.monotonic(), []
        while self._next_msg <= now:
            t = self._next_msg - self._t0
            out += [Estimate(t=t, v=(0.1, 0.2, 0.3)), Imu(t=t, accel=(0.0, 0.0, -9.81))]
            self._next_msg += self._msg_period
        return out

    def poll_frames(self) -> list[DepthImage]:
        now = time.monotonic()
        if self._frame_hz == 0 or self._depth is None:
            return []
        if self._frame_hz > 0:
            if now < self._next_frame:
                return []
            self._next_frame = max(self._next_frame + 1.0 / self._frame_hz, now)
            return [DepthImage(t=now - self._t0, depth_mm=self._depth)]
        return [DepthImage(t=now - self._t0, depth_mm=self._depth)] * int(-self._frame_hz)


def _drone(port: int, telemetry_hz: float, frame_hz: float, compress: bool) -> None:
    depth, _ = load_depth()
    backend = BenchBackend(telemetry_hz, frame_hz, depth)
    serve_until_signal(backend, Endpoints(port=port), config=ServerConfig(compress_depth=compress))


def _bare_pub(port: int, payload_bytes: int, rate_hz: float, seconds: float) -> None:
    import zmq

    context = zmq.Context()
    pub = context.socket(zmq.PUB)
    pub.sndhwm = 1000
    pub.bind(f"tcp://127.0.0.1:{port}")
    body = bytes(payload_bytes)
    period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    deadline, next_t = time.monotonic() + seconds, time.monotonic()
    while time.monotonic() < deadline:
        pub.send_multipart([b"/bare", np.float64(time.time()).tobytes(), body], copy=False)
        if period:
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
    context.destroy(linger=0)


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process [s] from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def percentiles_ms(values: list[float]) -> tuple[float, float]:
    if not values:
        return float("nan"), float("nan")
    p50, p99 = np.percentile(values, [50, 99])
    return 1e3 * p50, 1e3 * p99


def bare_baseline(payload_bytes: int, rate_hz: float, seconds: float) -> dict[str, float]:
    """Bare pyzmq PUB → SUB between two processes: one-way latency and received rate."""
    import zmq

    port = free_port_pair()
    proc = multiprocessing.get_context("spawn").Process(
        target=_bare_pub, args=(port, payload_bytes, rate_hz, seconds + 1.0)
    )
    proc.start()
    context = zmq.Context()
    sub = context.socket(zmq.SUB)
    sub.rcvhwm = 1000
    sub.setsockopt(zmq.SUBSCRIBE, b"")
    sub.connect(f"tcp://127.0.0.1:{port}")
    latencies, count, t_start = [], 0, None
    deadline = time.monotonic() + seconds + 0.5
    while time.monotonic() < deadline:
        if not sub.poll(100):
            continue
        frames = sub.recv_multipart()
        now = time.time()
        if t_start is None:
            t_start = time.monotonic()
            cpu0 = time.process_time()
        latencies.append(now - float(np.frombuffer(frames[1], np.float64)[0]))
        count += 1
    elapsed = time.monotonic() - (t_start or time.monotonic())
    cpu = time.process_time() - cpu0 if t_start is not None else 0.0
    context.destroy(linger=0)
    proc.join(5.0)
    p50, p99 = percentiles_ms(latencies[20:])
    return {
        "p50_ms": p50,
        "p99_ms": p99,
        "rate_hz": count / max(elapsed, 1e-9),
        "rx_cpu": cpu / max(elapsed, 1e-9),
    }


def run_link(seconds: float, telemetry_hz: float, frame_hz: float, compress: bool) -> dict:
    """Drone process + LinkClient: latencies, rates and CPU shares over ``seconds``."""
    from station.link_client import ClientConfig, LinkClient

    port = free_port_pair()
    drone = multiprocessing.get_context("spawn").Process(
        target=_drone, args=(port, telemetry_hz, frame_hz, compress)
    )
    drone.start()
    config = ClientConfig(stats_window_s=seconds)
    try:
        with LinkClient(Endpoints(port=port), config=config) as client:
            deadline = time.monotonic() + 10.0
            while client.link_lost and time.monotonic() < deadline:
                time.sleep(0.01)
            stop = threading.Event()

            def pilot() -> None:
                while not stop.is_set():
                    client.set_command(Command(t=time.time(), v_des=(0.1, 0.0, 0.0)))
                    time.sleep(0.005)

            feeder = threading.Thread(target=pilot)
            feeder.start()
            time.sleep(0.5)
            client.drain()
            before = client.stats()
            cpu_drone0, cpu_station0, t0 = (
                cpu_seconds(drone.pid),
                time.process_time(),
                time.monotonic(),
            )
            small: list[float] = []
            while time.monotonic() - t0 < seconds:
                small += [r.latency_s for r in client.drain()]
                time.sleep(0.01)
            elapsed = time.monotonic() - t0
            cpu_drone = cpu_seconds(drone.pid) - cpu_drone0
            cpu_station = time.process_time() - cpu_station0
            stats = client.stats()
            stop.set()
            feeder.join()
    finally:
        os.kill(drone.pid, signal.SIGTERM)
        drone.join(5.0)
        if drone.is_alive():
            drone.kill()
    p50, p99 = percentiles_ms(small)
    return {
        "telemetry_p50_ms": p50,
        "telemetry_p99_ms": p99,
        "all_p50_ms": 1e3 * stats.latency_p50_s,
        "all_p99_ms": 1e3 * stats.latency_p99_s,
        "command_p50_ms": 1e3 * stats.drone.command_latency_p50,
        "command_p99_ms": 1e3 * stats.drone.command_latency_p99,
        "estimate_hz": stats.rates_hz.get(Estimate.TOPIC, 0.0),
        "frames_hz": stats.rates_hz.get(DepthImage.TOPIC, 0.0),
        "received_hz": (stats.received - before.received) / elapsed,
        "lost": stats.lost - before.lost,
        "cpu_drone": cpu_drone / elapsed,
        "cpu_station": cpu_station / elapsed,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="per phase (default 5)")
    parser.add_argument(
        "--flood", type=int, default=12, help="depth frames offered per 4 ms tick (default 12)"
    )
    args = parser.parse_args()
    depth, source = load_depth()
    import lz4.block

    ratio = len(lz4.block.compress(depth, store_size=False)) / depth.nbytes
    mb = depth.nbytes / 1e6
    print(f"depth frame: {source}, {depth.shape}, {mb:.3f} MB raw, LZ4 block {100 * ratio:.0f} %")
    print(f"{os.cpu_count()} CPUs; {args.seconds:.0f} s per phase; CPU = core-seconds/s\n")

    print("[1/5] bare pyzmq PUB→SUB, 200-byte messages at 200 Hz (baseline) ...", flush=True)
    bare_small = bare_baseline(200, 200.0, args.seconds)
    print("[2/5] link: telemetry 100 Hz × 2 topics, commands 100 Hz, no frames ...", flush=True)
    small = run_link(args.seconds, 100.0, 0.0, compress=False)
    print("[3/5] link: + depth 30 Hz raw, then LZ4 ...", flush=True)
    raw30 = run_link(args.seconds, 100.0, 30.0, compress=False)
    lz30 = run_link(args.seconds, 100.0, 30.0, compress=True)
    print(
        "[4/5] bare pyzmq PUB→SUB, depth-sized messages as fast as possible (baseline) ...",
        flush=True,
    )
    bare_big = bare_baseline(depth.nbytes, 0.0, args.seconds)
    print(
        f"[5/5] link: depth flood ({args.flood} frames per 4 ms tick offered), raw ...", flush=True
    )
    flood = run_link(args.seconds, 0.0, -float(args.flood), compress=False)

    def row(name: str, ours: float, base: float | None = None, unit: str = "ms") -> None:
        extra = f"   baseline {base:8.3f} {unit}   ratio {ours / base:6.2f}" if base else ""
        print(f"  {name:44s} {ours:8.3f} {unit}{extra}")

    print("\nLatency, one way, wall clocks on loopback")
    row("telemetry → station p50", small["telemetry_p50_ms"], bare_small["p50_ms"])
    row("telemetry → station p99", small["telemetry_p99_ms"], bare_small["p99_ms"])
    row("command → drone p50", small["command_p50_ms"], bare_small["p50_ms"])
    row("command → drone p99", small["command_p99_ms"], bare_small["p99_ms"])
    row("telemetry p50 with depth 30 Hz raw", raw30["telemetry_p50_ms"], bare_small["p50_ms"])
    row("telemetry p99 with depth 30 Hz raw", raw30["telemetry_p99_ms"], bare_small["p99_ms"])
    row("command p99 with depth 30 Hz raw", raw30["command_p99_ms"], bare_small["p99_ms"])
    row("telemetry p99 with depth 30 Hz LZ4", lz30["telemetry_p99_ms"], bare_small["p99_ms"])
    row("depth frame p50 (flood, raw)", flood["all_p50_ms"])
    row("depth frame p99 (flood, raw)", flood["all_p99_ms"])
    print("\nRates")
    row("estimate rate (nominal 100)", small["estimate_hz"], unit="Hz")
    row("depth rate, 30 Hz raw", raw30["frames_hz"], unit="Hz")
    row("depth rate, 30 Hz LZ4", lz30["frames_hz"], unit="Hz")
    flood_hz = flood["received_hz"] - 10.0  # minus the 10 Hz drone heartbeat
    row("depth throughput, flood, raw", flood_hz, bare_big["rate_hz"], unit="Hz")
    row("depth throughput, flood, raw", flood_hz * mb, bare_big["rate_hz"] * mb, unit="MB/s")
    lost = small["lost"] + raw30["lost"] + lz30["lost"]
    print(f"  {'messages lost (sequence gaps), phases 2–3':44s} {lost:8d}")
    print(f"  {'frames dropped by high-water marks, flood':44s} {flood['lost']:8d}")
    print("\nCPU (core-seconds per second)")
    for name, result in (
        ("telemetry+commands", small),
        ("+ depth 30 Hz raw", raw30),
        ("+ depth 30 Hz LZ4", lz30),
        ("depth flood raw", flood),
    ):
        print(
            f"  {name:24s} drone {result['cpu_drone']:6.3f}   station {result['cpu_station']:6.3f}"
        )
    print(f"  {'bare SUB receiving depth flood':24s} station {bare_big['rx_cpu']:6.3f}")
    print("\nCPU per depth frame in the flood [µs]")
    row(
        "station (LinkClient)",
        1e6 * flood["cpu_station"] / flood_hz,
        1e6 * bare_big["rx_cpu"] / bare_big["rate_hz"],
        unit="µs",
    )
    row("drone (LinkServer + backend)", 1e6 * flood["cpu_drone"] / flood_hz, unit="µs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
