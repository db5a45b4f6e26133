"""CPU of the recorder's own work, without processes or sockets (docs/recording.md, *CPU*).

The traffic of ``scripts/bench_recorder_cpu.py`` (a training flight: five drone topics at
100 Hz, the obstacle and 320×240 depth + colour at 30 Hz, 1 kHz haptic states in batches of
10) for ``--seconds`` of drone time, built first, then timed in this process:

* the link's decode of the small drone messages (``drone_link.link.protocol.decode``), typed
  and as received (``raw_topics``, what the recorder's link client asks for);
* the recorder's loop (:class:`~station.processes.recorder.Recorder` into a
  :class:`~drone_link.flightlog.FlightLogWriter`, one write per 50 ms) on the decoded messages
  of each kind.

    .venv/bin/python scripts/bench_recorder_loop.py [--seconds 10] [--repeat 5]

Prints CPU time (``time.process_time``) per second of traffic, medians over the repeats, the
two kinds alternating, and the ratio as received / typed.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_recorder_cpu import haptic_states, small_messages

from drone_link.flightlog import FlightLogWriter
from drone_link.link.protocol import (
    DRONE_TO_STATION,
    Sequencer,
    decode,
    encode_message,
)
from drone_link.messages import (
    ColorImage,
    DepthImage,
)
from station.link_client import Received
from station.processes.recorder import RAW_TOPICS, Recorder

WALL0 = 1.8e9
POLL_S = 0.05
TICKS_PER_POLL = 5  # the drone's 100 Hz


def traffic(seconds: float) -> tuple[list[list[bytes]], list[tuple[list, list, float]]]:
    """The small messages on the wire, and per poll the frames, the haptic states and the
    poll's wall time."""
    rng = np.random.default_rng(0)
    depth = rng.integers(500, 4000, (240, 320), dtype=np.uint16)
    rgb = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    seq = Sequencer(3)
    wire: list[list[bytes]] = []
    polls = []
    for p in range(round(seconds / POLL_S)):
        frames: list[Received] = []
        states = []
        for k in range(TICKS_PER_POLL):
            tick = p * TICKS_PER_POLL + k
            t = tick * 0.01
            now = WALL0 + t
            small = small_messages(t, tick)
            if tick % 3 == 0:
                for image in (DepthImage(t=t, depth_mm=depth), ColorImage(t=t, rgb=rgb)):
                    frames.append(Received(image.TOPIC, image, 0, now, now + 0.002))
            wire += [encode_message(m, seq.next(now)) for m in small]
            states += haptic_states(now)
        polls.append((frames, states, WALL0 + (p + 1) * POLL_S))
    return wire, polls


def decode_all(wire: list[list[bytes]], raw_topics: frozenset[str]) -> tuple[float, list]:
    """CPU seconds to decode ``wire``, and the received messages."""
    t0 = time.process_time()
    out = []
    for frames in wire:
        envelope = decode(frames, DRONE_TO_STATION, raw_topics)
        h = envelope.header
        out.append(Received(envelope.topic, envelope.message, h.seq, h.stamp, h.stamp + 1e-3))
    return time.process_time() - t0, out


def record(small: list[Received], polls: list[tuple[list, list, float]], tmp: Path) -> float:
    """CPU seconds of the recorder's loop over the whole traffic."""
    per_poll = len(small) // len(polls)
    path = tmp / "bench.mcap"
    path.unlink(missing_ok=True)
    t0 = time.process_time()
    recorder = Recorder(FlightLogWriter(path))
    for i, (frames, states, now) in enumerate(polls):
        recorder.add_received(small[i * per_poll : (i + 1) * per_poll])
        recorder.add_received(frames)
        recorder.add_haptic(states)
        recorder.write_ready(now)
    recorder.close()
    return time.process_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="drone time of traffic [s]")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each kind")
    args = parser.parse_args()
    wire, polls = traffic(args.seconds)
    results: dict[str, list[tuple[float, float]]] = {"typed": [], "as received": []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            for kind, topics in (("typed", frozenset()), ("as received", RAW_TOPICS)):
                decode_s, small = decode_all(wire, topics)
                results[kind].append((decode_s, record(small, polls, Path(tmp))))
    n = len(wire)
    print(f"{args.seconds:g} s of traffic ({n} small messages), medians of {args.repeat}:")
    medians = {}
    for kind, runs in results.items():
        decode_s = statistics.median(r[0] for r in runs)
        loop_s = statistics.median(r[1] for r in runs)
        medians[kind] = (decode_s, loop_s)
        print(
            f"  {kind:>11}: decode {decode_s / n * 1e6:5.2f} µs per message, "
            f"{decode_s / args.seconds * 1e3:5.1f} ms/s; recorder loop "
            f"{loop_s / args.seconds * 1e3:5.1f} ms/s"
        )
    typed, raw = medians["typed"], medians["as received"]
    print(f"  as received / typed: decode {raw[0] / typed[0]:.2f}, loop {raw[1] / typed[1]:.2f}")


if __name__ == "__main__":
    main()
