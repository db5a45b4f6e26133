"""CPU of the recorder process per second of recording, on a fixed stream (docs/recording.md).

A publisher thread in this process plays a training flight's traffic to a
:class:`~station.processes.recorder_process.RecorderProcess`: on the drone's link, every 10 ms an
estimate, ground truth, IMU sample, status and yaw rate, an obstacle at 30 Hz and 320×240
depth + colour frames at 30 Hz (the training camera); on the haptic process's state stream,
every 10 ms a batch of 10 haptic states (1 kHz) and a command. The figure is the recorder's
user + system CPU time [s] (Linux /proc) over the wall time of ``--seconds`` of recording
(each run also by thread: the recorder's loop, the link client's receive thread, ZeroMQ's),
also as a ratio to ``scripts/bench_sim_loop.py``'s reference loop (10⁷ Python additions in a
child process) timed before each run (machines of this kind differ up to ~4× in speed).

    .venv/bin/python scripts/bench_recorder_cpu.py [--seconds 20] [--repeat 3] [--only haptic|drone]
        [--poll-s S]

``--only haptic`` plays the haptic stream and, as the time base, the drone's estimates alone;
``--only drone`` the drone's stream alone. ``--poll-s`` sets the recorder's write period
(``RecorderConfig.poll_s``; default: the recorder's own).

Only the public ``RecorderProcess`` API is used, so the same script measures an older tree
(``PYTHONPATH=old-tree python scripts/bench_recorder_cpu.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import zmq
from bench_sim_loop import REFERENCE

from drone_link.cli.arguments import float_in
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.protocol import Sequencer, encode_image, encode_message
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    GroundTruth,
    HapticState,
    Imu,
    Message,
    Obstacle,
    YawRate,
)
from station.processes.haptic_ipc import TOPIC_BATCH, pack
from station.processes.recorder_process import RecorderConfig, RecorderProcess

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of ``pid`` so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """User + system CPU time [s] of the threads of ``pid`` so far, summed as ``main`` (the
    recorder's loop), ``zeromq`` (ZeroMQ's I/O threads) and ``other`` (the link client's
    receive thread; the rest are idle)."""
    out = {"main": 0.0, "zeromq": 0.0, "other": 0.0}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            comm = (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended meanwhile
            continue
        kind = "main" if task.name == str(pid) else "zeromq" if comm.startswith("ZMQ") else "other"
        out[kind] += (int(fields[11]) + int(fields[12])) / TICKS
    return out


def reference_loop_s() -> float:
    """CPU time [s] of ``bench_sim_loop.REFERENCE`` in a child process (its own output)."""
    out = subprocess.run([sys.executable, "-c", REFERENCE], check=True, capture_output=True)
    return float(out.stdout)


def small_messages(t: float, tick: int) -> list[Message]:
    """The drone's small messages of 100 Hz tick ``tick`` at drone time ``t`` [s] (the
    obstacle on every third tick, with the frames)."""
    small: list[Message] = [
        Estimate(t=t, v=(0.3, 0.0, 0.0)),
        GroundTruth(t=t, v=(0.3, 0.0, 0.0), position=(1.0, 0.0, 1.0)),
        Imu(t=t, gyro=(0.0, 0.01, 0.0), accel=(0.0, 0.0, -9.81)),
        DroneStatus(t=t),
        YawRate(t=t, commanded=0.1, measured=0.09),
    ]
    if tick % 3 == 0:
        small.append(Obstacle(t=t, v_obs=(-0.1, 0.0, 0.0), points=((1.2, 0.1, 0.0),) * 8))
    return small


def haptic_states(now: float) -> list[dict]:
    """The ten haptic states (as the IPC carries them) of the 10 ms ending at ``now``."""
    return [
        HapticState(
            t=now - 1e-3 * (9 - k),
            position=(0.01, 0.002 * k, 0.0),
            velocity=(0.1, 0.0, 0.0),
            force=(-0.2, 0.0, 0.0),
            buttons=1,
        ).to_dict()
        for k in range(10)
    ]


class Traffic:
    """The publisher thread (see the module docstring); ``wall0`` is the drone clock's zero."""

    def __init__(self, state_url: str, streams: frozenset[str]) -> None:
        self.streams = streams
        self.endpoints = Endpoints("127.0.0.1", free_port_pair())
        self._context = zmq.Context()
        self._drone = self._context.socket(zmq.PUB)
        self._drone.bind(self.endpoints.telemetry_url)
        self._haptic = self._context.socket(zmq.PUB)
        self._haptic.bind(state_url)
        rng = np.random.default_rng(0)
        self._depth = rng.integers(500, 4000, (240, 320), dtype=np.uint16)
        self._rgb = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        seq = Sequencer(3)
        wall0 = time.time()
        tick = 0
        while not self._stop.is_set():
            now = time.time()
            t = now - wall0
            small = small_messages(t, tick)
            for message in small if "drone" in self.streams else small[:1]:
                self._drone.send_multipart(encode_message(message, seq.next(now)))
            if tick % 3 == 0 and "drone" in self.streams:
                for image in (
                    DepthImage(t=t, depth_mm=self._depth),
                    ColorImage(t=t, rgb=self._rgb),
                ):
                    self._drone.send_multipart(encode_image(image, seq.next(now)), copy=False)
            states = haptic_states(now)
            command = Command(t=now, v_des=(0.3, 0.0, 0.0), yaw_rate=0.0).to_dict()
            body = {"states": states, "commands": [command], "cue": None}
            if "haptic" in self.streams:
                self._haptic.send_multipart(pack(TOPIC_BATCH, body))
            tick += 1
            time.sleep(max(0.0, wall0 + 0.01 * tick - time.time()))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self._context.destroy(linger=0)


def measure(
    seconds: float, tmp: Path, run: int, streams: frozenset[str], poll_s: float | None
) -> tuple[float, dict[str, float]]:
    """Recorder CPU seconds per second of recording, one run, also by thread
    (:func:`thread_cpu_seconds`)."""
    state_url = f"ipc://{tmp}/state-{run}"
    traffic = Traffic(state_url, streams)
    traffic.start()
    config = RecorderConfig(
        path=tmp / f"flight-{run}.mcap", link=traffic.endpoints, haptic_state_url=state_url
    )
    if poll_s is not None:
        config = dataclasses.replace(config, poll_s=poll_s)
    recorder = RecorderProcess(config).start()
    try:
        time.sleep(2.0)  # connected, first chunk written
        assert recorder.pid is not None
        cpu0, t0 = cpu_seconds(recorder.pid), time.monotonic()
        threads0 = thread_cpu_seconds(recorder.pid)
        time.sleep(seconds)
        cpu = cpu_seconds(recorder.pid) - cpu0
        threads1 = thread_cpu_seconds(recorder.pid)
        wall = time.monotonic() - t0
    finally:
        recorder.stop()
        traffic.close()
    return cpu / wall, {k: (threads1[k] - threads0[k]) / wall for k in threads0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--only", choices=("haptic", "drone"), default=None)
    parser.add_argument(
        "--poll-s",
        type=float_in(0.0, 1.0, low_open=True, unit="s"),
        default=None,
        help="the recorder's write period [s] (default: RecorderConfig's)",
    )
    args = parser.parse_args()
    streams = frozenset([args.only] if args.only else ["haptic", "drone"])
    refs, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.repeat):
            refs.append(reference_loop_s())
            cpu, threads = measure(args.seconds, Path(tmp), run, streams, args.poll_s)
            cpus.append(cpu)
            split = ", ".join(f"{k} {v * 1e3:.0f}" for k, v in threads.items())
            print(f"run {run + 1}: recorder {cpu * 1e3:.0f} ms CPU per s ({split}), "
                  f"reference loop {refs[-1]:.2f} s")  # fmt: skip
    cpu, ref = statistics.median(cpus), statistics.median(refs)
    print(
        f"{' + '.join(sorted(streams))}, median over {args.repeat} runs of {args.seconds:.0f} s: "
        f"recorder {cpu * 1e3:.0f} ms "
        f"CPU per second of recording ({cpu:.1%} of a core) = {cpu / ref:.3f} × the reference "
        f"loop ({ref:.2f} s)"
    )


if __name__ == "__main__":
    main()
