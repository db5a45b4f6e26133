"""Malformed control messages over the real ipc socket to a real haptic process:
each is rejected with a reason and counted; the process stays alive, keeps looping and never
acts on a non-finite value."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import msgpack
import pytest
import zmq
from haptic_test_helpers import collect, wait_status

from station.processes.haptic_ipc import IPC_VERSION, TOPIC_CONTROL, pack
from station.teleop.haptic_loop import HapticLoopConfig

pytestmark = pytest.mark.integration

GOOD_CONFIG = dataclasses.asdict(HapticLoopConfig())
BAD_BODIES = [
    {"kind": "hand", "p_D": [0.01]},
    {"kind": "hand", "p_D": {}},
    {"kind": "hand", "p_D": [math.nan, 0.0, 0.0]},
    {"kind": "hand", "p_D": [0.0, math.inf, 0.0]},
    {"kind": "hand", "p_D": [1e308, 1e308, 0.0]},
    {"kind": "hand", "p_D": ["0.02", 0.0, 0.0]},
    {"kind": "hand", "p_D": [True, False, False]},
    {"kind": "hand"},
    {"kind": "config"},
    {"kind": "config", "config": None},
    {"kind": "config", "config": {**GOOD_CONFIG, "deadman_button": 1.5}},
    {"kind": "config", "config": {**GOOD_CONFIG, "rate_hz": math.nan}},
    {"kind": "config", "config": {**GOOD_CONFIG, "mapping": {"k_v": 1.0}}},
    {"kind": "deadman", "pressed": "yes"},
    {"kind": "forces"},
    {"kind": "mode", "request": "fly away"},
    {"kind": "warp"},
    {},
]
BAD_FRAMES = [
    [TOPIC_CONTROL, b"\xc1 not msgpack"],
    [TOPIC_CONTROL, msgpack.packb([IPC_VERSION, "hand"])],
    [TOPIC_CONTROL],
    [b"batch", msgpack.packb({"v": IPC_VERSION, "kind": "stop"})],
]


@pytest.fixture
def raw(haptic) -> Iterator[zmq.Socket]:
    """A PUSH socket of our own on the process's control endpoint, for malformed messages."""
    proc, _ = haptic
    context = zmq.Context()
    socket = context.socket(zmq.PUSH)
    socket.linger = 500
    socket.connect(proc.config.control_url)
    yield socket
    context.destroy(linger=0)


def test_malformed_control_messages_are_rejected_counted_and_the_loop_goes_on(haptic, raw) -> None:
    proc, client = haptic
    wait_status(client, lambda u: True)  # subscribed, and the loop reports
    client.set_hand_target((0.03, 0.0, 0.0))
    held = wait_status(client, lambda u: u.states and u.states[-1].position[0] > 0.02)
    assert held.states[-1].position[0] > 0.02
    for body in BAD_BODIES:
        raw.send_multipart(pack(TOPIC_CONTROL, body))
    for frames in BAD_FRAMES:
        raw.send_multipart(frames)
    n_bad = len(BAD_BODIES) + len(BAD_FRAMES)
    got = wait_status(client, lambda u: u.status.rejected >= n_bad)
    assert proc.is_alive()
    assert got.status.rejected == n_bad
    rejections = [e for e in got.errors if "control message rejected" in e]
    assert len(rejections) == n_bad
    for reason in ("p_D must be 3 numbers", "p_D must be finite", "missing 'config'"):
        assert any(reason in e for e in rejections), reason

    cycles = got.status.cycles
    after = collect(client, 1.0)
    assert proc.is_alive()
    assert after.status.cycles > cycles + 300  # still looping at about 1 kHz
    assert after.status.deadman  # the NaN and bad targets did not replace the held one
    for s in after.states:
        assert all(math.isfinite(c) for c in (*s.position, *s.velocity, *s.force))
    assert after.states[-1].position[0] == pytest.approx(6.0 / 220.0, rel=2e-3)

    client.set_hand_target((0.0, 0.0, 0.0))  # good messages still act
    moved = wait_status(client, lambda u: u.states and abs(u.states[-1].position[0]) < 1e-3)
    assert abs(moved.states[-1].position[0]) < 1e-3
    assert moved.status.rejected == n_bad
    assert proc.stop() == 0


def test_a_flood_of_bad_messages_is_counted_and_the_loop_goes_on(haptic, raw) -> None:
    proc, client = haptic
    wait_status(client, lambda u: True)
    bad = pack(TOPIC_CONTROL, {"kind": "hand", "p_D": [math.nan]})
    for _ in range(2000):
        raw.send_multipart(bad)
    got = wait_status(client, lambda u: u.status.rejected >= 2000, timeout_s=20.0)
    assert proc.is_alive()
    assert got.status.rejected == 2000
    assert collect(client, 0.5).status.cycles > got.status.cycles
