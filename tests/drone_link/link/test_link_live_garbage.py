"""Multi-process: a live backend (stub vehicle, its own process) keeps flying and publishing
while another process throws garbage at its command port."""

from __future__ import annotations

import multiprocessing
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from link_test_helpers import sim_drone_command

from drone_link.link.control import DroneHeartbeat
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import (
    Command,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    ModeRequestKind,
)
from station.link_client import ClientConfig, LinkClient

pytestmark = pytest.mark.integration

STUB = Path(__file__).resolve().with_name("link_vehicle_stub.py")


def throw_garbage(command_url: str, seconds: float, seed: int, started) -> None:
    """Child process: random frames, oversized and unknown-topic messages, plausible forgeries,
    for ``seconds`` from its first message (``started`` is set then)."""
    import msgpack
    import zmq

    rng = np.random.default_rng(seed)
    context = zmq.Context()
    sock = context.socket(zmq.PUSH)
    sock.linger = 0
    sock.sndhwm = 100
    sock.connect(command_url)
    forged = {"proto": 1, "seq": 0, "stamp": 0.0, "sender": 99, "t": 0.0}
    deadline = None
    try:
        while deadline is None or time.monotonic() < deadline:
            choice = rng.integers(5)
            if choice == 0:
                frames = [rng.bytes(int(rng.integers(0, 64))) for _ in range(rng.integers(1, 5))]
            elif choice == 1:
                frames = [b"/station/command", rng.bytes(int(rng.integers(0, 200)))]
            elif choice == 2:
                frames = [b"/station/command", bytes(50_000)]
            elif choice == 3:
                frames = [b"/station/self_destruct", msgpack.packb(forged)]
            else:  # a well-formed command from an intruding session with crazy values
                frames = [b"/station/command", msgpack.packb({**forged, "v_des": [9, 9, 9]})]
            try:
                sock.send_multipart(frames, zmq.NOBLOCK)
            except zmq.Again:
                time.sleep(0.001)
            if deadline is None:
                deadline = time.monotonic() + seconds
                started.set()
    finally:
        context.destroy(linger=0)


def _flying(client: LinkClient) -> bool:
    status = client.latest(DroneStatus.TOPIC)
    return status is not None and status.message.mode is FlightMode.FLYING


def _backend_command(kind: str, port: int) -> list[str]:
    if kind == "stub":
        return [sys.executable, str(STUB), "--port", str(port)]
    return sim_drone_command(port)


@pytest.mark.parametrize(("kind", "speed_tolerance"), [("stub", 0.01), ("simulator", 0.1)])
def test_backend_keeps_flying_and_publishing_under_garbage(
    kind: str, speed_tolerance: float
) -> None:
    """Both the stub vehicle and the real simulated drone (``hapteleop drone --sim``)."""
    port = free_port_pair()
    backend = subprocess.Popen(
        _backend_command(kind, port),
        cwd=Path(__file__).resolve().parents[3],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    garbage = None
    try:
        if kind == "stub":
            assert backend.stdout.readline().strip() == "serving"
        # A loaded host alone can hold telemetry back for half a second (the client's default
        # loss threshold); what the garbage must not do is take the link down for a second or
        # land the vehicle. The flood test (test_link_flood.py) bounds the stalls themselves.
        with LinkClient(Endpoints(port=port), config=ClientConfig(lost_after_s=1.0)) as pilot:
            deadline = time.monotonic() + 30.0
            while pilot.link_lost and time.monotonic() < deadline:
                time.sleep(0.01)
            pilot.request_mode(ModeRequestKind.ARM)
            pilot.request_mode(ModeRequestKind.TAKE_OFF)
            deadline = time.monotonic() + (3.0 if kind == "stub" else 15.0)
            while not _flying(pilot) and time.monotonic() < deadline:
                time.sleep(0.01)
            assert _flying(pilot)
            spawn = multiprocessing.get_context("spawn")
            started = spawn.Event()
            garbage = spawn.Process(
                target=throw_garbage, args=(Endpoints(port=port).command_url, 2.0, 11, started)
            )
            garbage.start()
            # A loaded host can take seconds to start the thrower: command meanwhile.
            deadline = time.monotonic() + 60.0
            while not started.is_set() and time.monotonic() < deadline:
                pilot.set_command(Command(t=time.time(), v_des=(0.0, 0.4, 0.0)))
                started.wait(0.01)
            assert started.is_set(), "the garbage thrower never started"
            pilot.drain()
            # Command through the 2 s of garbage, then (a loaded machine can slow the
            # simulator's clock) up to 10 s more until the vehicle has reached the command
            # and 1.5 s of its 100 Hz estimates have arrived.
            t_garbage_end = time.monotonic() + 2.0
            t_end = t_garbage_end + 10.0
            lost_seen = False
            received = []
            while time.monotonic() < t_end:
                pilot.set_command(Command(t=time.time(), v_des=(0.0, 0.4, 0.0)))
                lost_seen |= pilot.link_lost
                time.sleep(0.01)
                if time.monotonic() >= t_garbage_end:
                    received += pilot.drain()
                    truth = [r.message for r in received if r.topic == GroundTruth.TOPIC]
                    n_estimates = sum(r.topic == Estimate.TOPIC for r in received)
                    reached = truth and abs(truth[-1].v[1] - 0.4) < 0.5 * speed_tolerance
                    if reached and n_estimates > 150:
                        break
            received += pilot.drain()
            assert _flying(pilot)
            stats = pilot.stats()
            garbage.join(5.0)
        assert backend.poll() is None, backend.stderr.read()
    finally:
        if garbage is not None and garbage.is_alive():
            garbage.kill()
        backend.terminate()
        try:
            backend.wait(5.0)
        except subprocess.TimeoutExpired:
            backend.kill()
    assert backend.returncode == 0  # clean SIGTERM shutdown
    assert not lost_seen
    beat: DroneHeartbeat = stats.drone
    assert beat.dropped_malformed > 50 and beat.dropped_oversized > 10
    assert beat.dropped_unknown_topic > 10 and beat.rejected_foreign > 10
    assert beat.watchdog == "fly"
    modes = [r.message.mode for r in received if r.topic == DroneStatus.TOPIC]
    assert modes and set(modes) == {FlightMode.FLYING}
    estimates = [r for r in received if r.topic == Estimate.TOPIC]
    assert len(estimates) > 150  # 100 Hz for 1.5 s of drone time at least, kept flowing
    assert np.max(np.diff([r.t_recv for r in estimates])) < 0.25  # never stalled
    truth = [r.message for r in received if r.topic == GroundTruth.TOPIC][-1]
    assert truth.v == pytest.approx((0.0, 0.4, 0.0), abs=speed_tolerance)
    assert stats.lost == 0
