"""CPU of the drone's link publish side with the telemetry of ``train``, without the simulator.

    PYTHONPATH=TREE .venv/bin/python scripts/bench_drone_publish.py [--seconds 20] [--repeats 3]
        [--idle]

A :class:`~drone_link.link.server.LinkServer` serves, paced to the wall clock, what
``hapteleop drone --sim`` publishes in flight (counted on a listen-only client): per 10 ms
step of the simulator an estimate, a ground truth, an IMU sample, a status and a yaw rate
(100 Hz each); at 30 Hz a 320 × 240 depth and colour frame (raw) and an obstacle of 8
points. Three subscribers in another process (everything, ``/drone/``, ``/camera/``: the
recorder, the haptic process, the window) drain the telemetry. Printed: the CPU of the
server's thread and of its ZeroMQ context's threads (I/O, reaper) [ms per second] (from
``/proc/self/task``), median over the repeats, and the time to encode one small message of
the mix [µs] (median of 5 passes). ``--idle``: the backend produces nothing, so only the
server's 250 Hz tick (the watchdog check and the empty telemetry poll) is left. Run it with
``PYTHONPATH`` set to each tree to compare them on one machine in one session.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
import zmq

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.outbox import drain
from drone_link.link.protocol import Sequencer, encode_message
from drone_link.link.server import LinkServer
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    Imu,
    Message,
    ModeRequestKind,
    Obstacle,
    YawRate,
)

TICKS = os.sysconf("SC_CLK_TCK")
STEP_S = 0.01
"""The simulator's step [s] (``SimBackend.step_s``): its messages come in batches of one step."""
FRAME_PERIOD_STEPS = 3
"""Steps per camera frame (≈ 30 Hz)."""


def step_messages(t: float) -> list[Message]:
    """The small messages of one simulator step in flight, with varying values."""
    s = np.sin(t)
    return [
        Estimate(t=t, v=(0.3 * s, 0.1, -0.02), roll=0.01 * s, pitch=-0.02, omega=(0.1, s, 0.0)),
        GroundTruth(t=t, v=(0.3 * s, 0.1, 0.0), position=(s, 0.5, 1.0), yaw=0.2),
        Imu(t=t, gyro=(0.1, s, 0.0), accel=(0.2, -0.1, -9.81)),
        DroneStatus(t=t, mode=FlightMode.FLYING, detail="take-off done"),
        YawRate(t=t, commanded=0.1, measured=0.1 * s),
    ]


def frame_messages(t: float) -> list[Message]:
    """The obstacle message of a camera frame."""
    points = tuple((1.0 + 0.1 * i, 0.2 * np.sin(t + i), 0.0) for i in range(8))
    return [Obstacle(t=t, v_obs=(0.0, -0.1, 0.0), points=points)]


class PacedBackend:
    """Vehicle stand-in: a thread appends one step's messages every ``STEP_S`` of wall time
    (and the frames of every third step) under a lock, as :class:`SimBackend` does;
    ``idle``: nothing."""

    def __init__(self, *, idle: bool = False) -> None:
        self._idle = idle
        rng = np.random.default_rng(0)
        self._depth = (1500 + rng.normal(0, 20, (240, 320))).astype(np.uint16)
        self._rgb = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
        self._lock = threading.Lock()
        self._telemetry: deque[Message] = deque()
        self._frames: deque[DepthImage | ColorImage] = deque()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        start = time.monotonic()
        step = 0
        if self._idle:
            self._stop.wait()
        while not self._stop.wait(max(0.0, start + step * STEP_S - time.monotonic())):
            t = step * STEP_S
            messages = step_messages(t)
            frames: list[DepthImage | ColorImage] = []
            if step % FRAME_PERIOD_STEPS == 0:
                messages += frame_messages(t)
                frames = [DepthImage(t=t, depth_mm=self._depth), ColorImage(t=t, rgb=self._rgb)]
            with self._lock:
                self._telemetry.extend(messages)
                self._frames.extend(frames)
            step += 1

    def apply_command(self, command: Command) -> None:
        """Nothing to move."""

    def request_mode(self, request: ModeRequestKind) -> None:
        """Ignored."""

    def hold_hover(self, reason: str) -> None:
        """Ignored."""

    def land(self, reason: str) -> None:
        """Ignored."""

    def poll_telemetry(self) -> list[Message]:
        return drain(self._lock, self._telemetry)

    def poll_frames(self) -> list[DepthImage | ColorImage]:
        return drain(self._lock, self._frames)


def _subscribers(url: str, stop: multiprocessing.synchronize.Event) -> None:
    context = zmq.Context()
    poller = zmq.Poller()
    for prefix in (b"", b"/drone/", b"/camera/"):
        sub = context.socket(zmq.SUB)
        sub.setsockopt(zmq.SUBSCRIBE, prefix)
        sub.connect(url)
        poller.register(sub, zmq.POLLIN)
    while not stop.is_set():
        for sock, _ in poller.poll(100):
            while True:
                try:
                    sock.recv_multipart(zmq.NOBLOCK, copy=False)
                except zmq.Again:
                    break
    context.destroy(linger=0)


def thread_cpu_s(native_id: int) -> float:
    """utime + stime [s] of one thread of this process."""
    fields = Path(f"/proc/self/task/{native_id}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def thread_ids() -> set[int]:
    """Native ids of the threads of this process."""
    return {int(t.name) for t in Path("/proc/self/task").iterdir()}


def run_once(seconds: float, *, idle: bool) -> tuple[float, float]:
    """Server thread and ZeroMQ CPU [ms per second] over ``seconds`` of serving."""
    port = free_port_pair()
    backend = PacedBackend(idle=idle)
    before = thread_ids()
    server = LinkServer(backend, Endpoints(port=port))
    io_threads = sorted(thread_ids() - before)  # ZeroMQ's I/O and reaper threads
    spawn = multiprocessing.get_context("spawn")
    stop_subs = spawn.Event()
    subs = spawn.Process(target=_subscribers, args=(f"tcp://127.0.0.1:{port + 1}", stop_subs))
    subs.start()
    stop = threading.Event()
    native: list[int] = []

    def serve() -> None:
        native.append(threading.get_native_id())
        server.run(stop)

    thread = threading.Thread(target=serve)
    backend.start()
    thread.start()
    time.sleep(2.0)  # the subscribers connect; their handshake is not measured
    server_0 = thread_cpu_s(native[0])
    io_0 = sum(thread_cpu_s(t) for t in io_threads)
    wall_0 = time.monotonic()
    time.sleep(seconds)
    wall = time.monotonic() - wall_0
    server_s = thread_cpu_s(native[0]) - server_0
    io_s = sum(thread_cpu_s(t) for t in io_threads) - io_0
    stop.set()
    thread.join()
    backend.stop()
    stop_subs.set()
    subs.join()
    server.close()
    return 1e3 * server_s / wall, 1e3 * io_s / wall


def encode_us() -> float:
    """Median over 5 passes of the time to encode one small message of the mix [µs]."""
    sequencer = Sequencer(1)
    messages: list[Message] = []
    for step in range(300):
        messages += step_messages(step * STEP_S)
        if step % FRAME_PERIOD_STEPS == 0:
            messages += frame_messages(step * STEP_S)
    passes = []
    for _ in range(5):
        start = time.perf_counter()
        for message in messages:
            encode_message(message, sequencer.next(0.0))
        passes.append((time.perf_counter() - start) / len(messages))
    return 1e6 * statistics.median(passes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="serving time per repeat")
    parser.add_argument("--repeats", type=int, default=3, help="runs; the median is printed")
    parser.add_argument(
        "--idle", action="store_true", help="publish nothing: the cost of the server's tick"
    )
    args = parser.parse_args()
    import drone_link

    print(f"tree {Path(drone_link.__file__).parents[1]}, load {os.getloadavg()[0]:.2f}")
    print(f"encode one small message: {encode_us():.2f} µs")
    runs = [run_once(args.seconds, idle=args.idle) for _ in range(args.repeats)]
    for server_ms, io_ms in runs:
        print(f"  run: server thread {server_ms:.1f} ms/s, ZeroMQ {io_ms:.1f} ms/s")
    print(
        f"median of {args.repeats}: server thread {statistics.median(r[0] for r in runs):.1f} "
        f"ms/s, ZeroMQ {statistics.median(r[1] for r in runs):.1f} ms/s, "
        f"load {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
